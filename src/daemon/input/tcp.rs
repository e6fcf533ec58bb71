//! A tcp input: a connection to a receiver's or a logger's NMEA server (`HOST:PORT`), read as a
//! serial line is (the same framer, read loop and inlet), and, like a serial line, reconnected
//! whenever it is lost: refused, hung up, failed, or silent for the line's timeout (a server
//! that died without a FIN leaves a connection that never reads again). Connecting retries with
//! the serial lines' backoff, 100 ms doubling to 5 s, started again once data has flowed; each
//! transition is logged once. The name is resolved at each connect, so a logger that moves to
//! another address is found again.

use super::task::{read_loop, End, Line, Port, BACKOFF_MAX, BACKOFF_START};
use super::LineState;
use crate::daemon::Shutdown;
use crate::sentence::framer::Framer;
use std::sync::atomic::Ordering::Relaxed;
use std::time::Duration;
use tracing::{debug, info, warn};

/// A connect that takes longer than this is given up and retried (a host that drops SYNs).
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

pub(super) async fn run(
    line: &Line<'_>,
    addr: &str,
    framer: &mut Framer,
    buf: &mut [u8],
    shutdown: &mut Shutdown,
) {
    let Line {
        name,
        timeout,
        counters,
        ..
    } = *line;
    let mut backoff = BACKOFF_START;
    // Told once each: `failing` while connects fail, `problem` from a loss until data flows.
    let mut failing = false;
    let mut problem = false;
    let mut ever = false;
    loop {
        let connect = tokio::time::timeout(CONNECT_TIMEOUT, tokio::net::TcpStream::connect(addr));
        let r = tokio::select! {
            r = connect => r,
            _ = shutdown.wait() => return,
        };
        let stream = match r {
            Ok(Ok(s)) => s,
            Ok(Err(e)) => {
                lost_connect(name, addr, &e.to_string(), &mut failing);
                counters.set_state(LineState::Reconnecting);
                if shutdown.sleep(backoff).await {
                    return;
                }
                backoff = (backoff * 2).min(BACKOFF_MAX);
                continue;
            }
            Err(_) => {
                lost_connect(name, addr, "timed out", &mut failing);
                counters.set_state(LineState::Reconnecting);
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        counters.opens.fetch_add(1, Relaxed);
        if counters.line_state() != LineState::Silent {
            counters.set_state(LineState::Open);
        }
        if failing || !ever {
            info!(line = name, source = %format!("tcp {addr}"), "open");
        } else {
            debug!(line = name, "reconnected");
        }
        failing = false;
        ever = true;
        // What was left of a line from the last connection is no part of this one's first.
        framer.reset();
        counters.publish(framer.stats());
        let before = counters.bytes.load(Relaxed);
        let mut port = Port::Reader(Box::new(stream));
        let end = read_loop(line, &mut port, framer, buf, shutdown, &mut problem).await;
        drop(port);
        if counters.bytes.load(Relaxed) != before {
            backoff = BACKOFF_START;
        }
        counters.set_state(match end {
            End::Silent => LineState::Silent,
            _ => LineState::Reconnecting,
        });
        let pause = match end {
            End::Shutdown => return,
            End::Silent => {
                if !problem {
                    warn!(
                        line = name,
                        timeout_s = timeout.as_secs_f64(),
                        "silent; reconnecting"
                    );
                    problem = true;
                }
                Duration::ZERO
            }
            End::HangUp => {
                if !problem {
                    warn!(line = name, source = %format!("tcp {addr}"), "closed by the server; reconnecting");
                    problem = true;
                }
                backoff
            }
            End::Error(e) => {
                if !problem {
                    warn!(line = name, source = %format!("tcp {addr}"), error = %e, "lost; reconnecting");
                    problem = true;
                }
                backoff
            }
        };
        if shutdown.sleep(pause).await {
            return;
        }
        if pause > Duration::ZERO {
            backoff = (backoff * 2).min(BACKOFF_MAX);
        }
    }
}

fn lost_connect(name: &str, addr: &str, error: &str, failing: &mut bool) {
    if !*failing {
        warn!(line = name, source = %format!("tcp {addr}"), error, "cannot connect; retrying with backoff up to 5s");
        *failing = true;
    } else {
        debug!(line = name, error, "still cannot connect");
    }
}
