//! An input line's task: opens its port (with backoff, and at once when a missing device
//! appears), frames what it reads, hands each sentence to the inlet, and reopens on loss.

use super::cap::RateCap;
use super::{Inlet, InputCounters, InputSource, LineState};
use crate::daemon::Shutdown;
use crate::engine::Input;
use crate::sentence::framer::Framer;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt};
use tracing::{debug, info, warn};

pub(super) const BACKOFF_START: Duration = Duration::from_millis(100);
pub(super) const BACKOFF_MAX: Duration = Duration::from_secs(5);

/// One input line's task.
pub struct InputTask {
    pub input: Input,
    /// Its place among the inputs of its kind (0: the primary), which the engine task's fleet
    /// keys its engines by.
    pub unit: u8,
    /// The entry's `name`, in every journal line about it.
    pub name: Arc<str>,
    pub source: InputSource,
    /// Silence longer than this reopens the line.
    pub timeout: Duration,
    pub max_len: usize,
    pub inlet: Inlet,
    pub counters: Arc<InputCounters>,
}

pub(super) enum Port {
    Serial(tokio_serial::SerialStream),
    Reader(Box<dyn AsyncRead + Send + Sync + Unpin>),
}

/// Why reading stopped.
pub(super) enum End {
    Shutdown,
    HangUp,
    Error(std::io::Error),
    Silent,
}

/// Opens a serial port for reading or writing: non-exclusive, raw, at `baud` (ignored on ptys).
pub fn open_serial(
    path: &std::path::Path,
    baud: u32,
) -> std::io::Result<tokio_serial::SerialStream> {
    use tokio_serial::SerialPortBuilderExt;
    tokio_serial::new(path.to_string_lossy(), baud)
        .exclusive(false)
        .timeout(Duration::from_secs(1))
        .open_native_async()
        .map_err(std::io::Error::from)
}

impl InputTask {
    /// Reads the line until shutdown. Long because each arm is the whole life of one kind of
    /// source (open, read, reopen), with the log state that tells each transition once held
    /// across its loop; split up, that state would have to travel between the parts.
    pub async fn run(self, mut shutdown: Shutdown) {
        let InputTask {
            input,
            unit,
            name,
            source,
            timeout,
            max_len,
            inlet,
            counters,
        } = self;
        let name: &str = &name;
        let network = matches!(source, InputSource::Udp(_) | InputSource::Tcp(_));
        let line = Line {
            input,
            unit,
            name,
            timeout,
            inlet: &inlet,
            counters: &counters,
            shed: network,
            cap: (network && input == Input::Attitude)
                .then(|| Mutex::new(RateCap::new(tokio::time::Instant::now()))),
        };
        let mut framer = Framer::new(max_len);
        let mut buf = vec![0u8; 4096];
        match source {
            InputSource::Serial { path, baud } => {
                let mut backoff = BACKOFF_START;
                // Log state, so each transition is told once: `missing` while opening fails,
                // `problem` from a loss or silence until data flows again.
                let mut missing = false;
                let mut problem = false;
                let mut ever_open = false;
                loop {
                    if shutdown.is_set() {
                        return;
                    }
                    let port = match open_serial(&path, baud) {
                        Ok(p) => p,
                        Err(e) => {
                            counters.set_state(LineState::Reconnecting);
                            if !missing {
                                warn!(line = name, port = %path.display(), error = %e, "cannot open; retrying with backoff up to 5s");
                                missing = true;
                            } else {
                                debug!(line = name, error = %e, "still cannot open");
                            }
                            match wait_backoff(&path, backoff, &mut shutdown).await {
                                Waited::Shutdown => return,
                                // Start the backoff again: udev may still be setting the new
                                // node's group, and the first open can fail for that alone.
                                Waited::Appeared => backoff = BACKOFF_START,
                                Waited::Elapsed => backoff = (backoff * 2).min(BACKOFF_MAX),
                            }
                            continue;
                        }
                    };
                    // What waited on the line before the open (in a pty, a USB adapter's FIFO)
                    // has no arrival time: stamped now it would go out as a fresh heading.
                    {
                        use tokio_serial::SerialPort;
                        if let Err(e) = port.clear(tokio_serial::ClearBuffer::Input) {
                            debug!(line = name, error = %e, "cannot discard input waiting before the open");
                        }
                    }
                    counters.opens.fetch_add(1, Relaxed);
                    // Reopened after a silence: still silent until bytes arrive.
                    if counters.line_state() != LineState::Silent {
                        counters.set_state(LineState::Open);
                    }
                    if missing || !ever_open {
                        info!(line = name, port = %path.display(), baud, "open");
                    }
                    missing = false;
                    ever_open = true;
                    // A partial line from before the reopen must not be glued to the next bytes;
                    // it is counted `partial`, as the status documents.
                    framer.reset();
                    counters.publish(framer.stats());
                    let mut port = Port::Serial(port);
                    let before = counters.bytes.load(Relaxed);
                    let end = read_loop(
                        &line,
                        &mut port,
                        &mut framer,
                        &mut buf,
                        &mut shutdown,
                        &mut problem,
                    )
                    .await;
                    drop(port);
                    // The backoff starts again only once the line has really delivered data, so a
                    // port that opens and hangs up at once is not reopened in a tight loop.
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
                                // A line that has sent nothing since this open has not fallen
                                // silent: it has not started (off, wrong baud, RX unwired).
                                if counters.bytes.load(Relaxed) == before {
                                    warn!(
                                        line = name,
                                        timeout_s = timeout.as_secs_f64(),
                                        "no data since it was opened {} ago; reopening",
                                        humantime::format_duration(timeout)
                                    );
                                } else {
                                    warn!(
                                        line = name,
                                        timeout_s = timeout.as_secs_f64(),
                                        "silent; reopening"
                                    );
                                }
                                problem = true;
                            }
                            Duration::ZERO
                        }
                        End::HangUp => {
                            if !problem {
                                warn!(line = name, port = %path.display(), "hang-up (read 0 bytes); reopening");
                                problem = true;
                            }
                            backoff
                        }
                        End::Error(e) => {
                            if !problem {
                                warn!(line = name, port = %path.display(), error = %e, "lost; reopening");
                                problem = true;
                            }
                            backoff
                        }
                    };
                    match wait_backoff(&path, pause, &mut shutdown).await {
                        Waited::Shutdown => return,
                        Waited::Appeared => backoff = BACKOFF_START,
                        Waited::Elapsed if pause > Duration::ZERO => {
                            backoff = (backoff * 2).min(BACKOFF_MAX)
                        }
                        Waited::Elapsed => {}
                    }
                }
            }
            InputSource::Reader(r) => {
                counters.set_state(LineState::Open);
                let mut port = Port::Reader(r);
                let mut problem = false;
                loop {
                    let end = read_loop(
                        &line,
                        &mut port,
                        &mut framer,
                        &mut buf,
                        &mut shutdown,
                        &mut problem,
                    )
                    .await;
                    counters.set_state(match end {
                        End::Silent => LineState::Silent,
                        _ => LineState::Ended,
                    });
                    match end {
                        End::Silent => {
                            if !problem {
                                warn!(line = name, "silent");
                                problem = true;
                            }
                        }
                        End::Shutdown => return,
                        End::HangUp | End::Error(_) => {
                            info!(line = name, "stream ended");
                            return;
                        }
                    }
                }
            }
            InputSource::Udp(spec) => {
                super::udp::run(&line, spec, &mut framer, &mut shutdown).await
            }
            InputSource::Tcp(addr) => {
                super::tcp::run(&line, &addr, &mut framer, &mut buf, &mut shutdown).await
            }
            InputSource::Bytes(mut rx) => loop {
                tokio::select! {
                    chunk = rx.recv() => match chunk {
                        Some(c) => {
                            counters.set_state(LineState::Open);
                            counters.bytes.fetch_add(c.len() as u64, Relaxed);
                            framer.push(&c, |s| inlet.submit(input, unit, s, &counters));
                            counters.publish(framer.stats());
                        }
                        None => {
                            counters.set_state(LineState::Ended);
                            info!(line = name, "channel closed");
                            return;
                        }
                    },
                    _ = shutdown.wait() => return,
                }
            },
        }
    }
}

/// How a wait before reopening ended.
pub(crate) enum Waited {
    Shutdown,
    /// The device path was missing and has appeared.
    Appeared,
    Elapsed,
}

/// Waits `backoff` before the next open, but comes back as soon as a device path that is missing
/// appears (a stat every 100 ms costs nothing), so a replugged adapter is read again at once
/// however long it was gone.
pub(crate) async fn wait_backoff(
    path: &std::path::Path,
    backoff: Duration,
    shutdown: &mut Shutdown,
) -> Waited {
    let deadline = tokio::time::Instant::now() + backoff;
    let was_missing = !path.exists();
    loop {
        let now = tokio::time::Instant::now();
        if now >= deadline {
            return if shutdown.is_set() {
                Waited::Shutdown
            } else {
                Waited::Elapsed
            };
        }
        let step = (deadline - now).min(Duration::from_millis(100));
        if shutdown.sleep(step).await {
            return Waited::Shutdown;
        }
        if was_missing && path.exists() {
            return Waited::Appeared;
        }
    }
}

/// What every read of one input's task shares, whichever port it reads.
pub(super) struct Line<'a> {
    pub(super) input: Input,
    pub(super) unit: u8,
    pub(super) name: &'a str,
    /// Silence longer than this ends the read (the line is reopened).
    pub(super) timeout: Duration,
    pub(super) inlet: &'a Inlet,
    pub(super) counters: &'a InputCounters,
    /// A network input, which may flood: [`Inlet::submit_or_shed`].
    pub(super) shed: bool,
    /// A network attitude input's rate cap (cap.rs); a Mutex, never contended, because the
    /// line is shared across the task's awaits.
    pub(super) cap: Option<Mutex<RateCap>>,
}

impl Line<'_> {
    /// Hands a framed sentence to the inlet, unless it is over the input's rate cap (counted
    /// `over_rate`, and never stamped: neither the engine nor the raw log sees it).
    pub(super) fn submit(&self, s: &[u8]) {
        if let Some(cap) = &self.cap {
            let mut cap = cap.lock().unwrap_or_else(|p| p.into_inner());
            if !cap.admit(s, tokio::time::Instant::now()) {
                self.counters.over_rate.fetch_add(1, Relaxed);
                return;
            }
        }
        if self.shed {
            self.inlet
                .submit_or_shed(self.input, self.unit, s, self.counters)
        } else {
            self.inlet.submit(self.input, self.unit, s, self.counters)
        }
    }
}

/// Reads `port` until it hangs up, fails, falls silent or shutdown comes; framed sentences go
/// to the inlet. `problem` is the task's "a loss or silence was reported" flag, cleared (and
/// "receiving again" said) when data flows.
pub(super) async fn read_loop(
    line: &Line<'_>,
    port: &mut Port,
    framer: &mut Framer,
    buf: &mut [u8],
    shutdown: &mut Shutdown,
    problem: &mut bool,
) -> End {
    let Line {
        name,
        timeout,
        counters,
        ..
    } = *line;
    loop {
        let read = async {
            match port {
                Port::Serial(p) => p.read(buf).await,
                Port::Reader(r) => r.read(buf).await,
            }
        };
        let r = tokio::select! {
            r = tokio::time::timeout(timeout, read) => r,
            _ = shutdown.wait() => return End::Shutdown,
        };
        match r {
            Err(_) => return End::Silent,
            Ok(Ok(0)) => return End::HangUp,
            Ok(Ok(n)) => {
                if *problem {
                    info!(line = name, "receiving again");
                    *problem = false;
                }
                counters.set_state(LineState::Open);
                counters.bytes.fetch_add(n as u64, Relaxed);
                framer.push(&buf[..n], |s| line.submit(s));
                counters.publish(framer.stats());
            }
            Ok(Err(e)) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Ok(Err(e)) => return End::Error(e),
        }
    }
}
