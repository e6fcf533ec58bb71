//! A udp input: NMEA datagrams received on the address it is told (nothing listens unless
//! configured), plain (one or more sentences, CR LF or LF between them, the last line end
//! optional) or IEC 61162-450 (`UdPbC` NUL, a tag block before each sentence:
//! [`crate::sentence::tag_block`]).
//!
//! Every sentence goes through the same [`Framer`] and inlet as a serial line's, so garbage is
//! counted and dropped the same way, and a network input's lines reach the raw log in the same
//! format. What a datagram costs before that is counted too: a sender not in `allow`
//! (`not_allowed`), a datagram longer than [`MAX_DATAGRAM`] (`oversize`, dropped whole: it is no
//! 61162-450 datagram, and a cut one may end in a half sentence), a damaged tag block (`bad_tag`,
//! its sentence dropped). Nothing here waits on the engine: the socket is read into one buffer,
//! and a sentence the engine task's queue has no room for is dropped and counted
//! ([`super::Inlet::submit_or_shed`]), so a flood costs only CPU and counts, and memory stays
//! what the socket's kernel buffer and the bounded queue hold.
//!
//! A socket that cannot be bound (the address is not local, or taken) is retried with the
//! serial lines' backoff, 100 ms doubling to 5 s; `gyrofix check-config` tries the bind first.

use super::task::{Line, BACKOFF_MAX, BACKOFF_START};
use super::LineState;
use crate::config::UdpSource;
use crate::daemon::Shutdown;
use crate::sentence::framer::Framer;
use crate::sentence::tag_block::{self, TagError};
use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::Ordering::Relaxed;
use std::time::Duration;
use tokio::net::UdpSocket;
use tracing::{debug, info, warn};

/// The longest datagram taken: the payload of one Ethernet frame (1500 bytes less the IPv4 and
/// UDP headers). 61162-450 keeps a datagram within one frame, and no NMEA sender fragments.
pub const MAX_DATAGRAM: usize = 1472;

/// Binds (and joins the group), as the daemon and `gyrofix check-config` do.
pub fn bind(spec: &UdpSource) -> std::io::Result<std::net::UdpSocket> {
    let sock = std::net::UdpSocket::bind(spec.bind)?;
    if let Some((group, iface)) = spec.group {
        sock.join_multicast_v4(&group, &iface)?;
    }
    sock.set_nonblocking(true)?;
    Ok(sock)
}

/// The input's life: bind with backoff, then receive until shutdown. A silence longer than the
/// line's timeout is told once (the socket needs no reopening: it is still bound).
pub(super) async fn run(
    line: &Line<'_>,
    spec: UdpSource,
    framer: &mut Framer,
    shutdown: &mut Shutdown,
) {
    let Line {
        name,
        timeout,
        counters,
        ..
    } = *line;
    let what = crate::config::Source::Udp(spec.clone()).describe();
    let mut backoff = BACKOFF_START;
    let mut failing = false;
    let sock = loop {
        match bind(&spec).and_then(UdpSocket::from_std) {
            Ok(s) => break s,
            Err(e) => {
                counters.set_state(LineState::Reconnecting);
                if !failing {
                    warn!(line = name, source = %what, error = %e, "cannot bind; retrying with backoff up to 5s");
                    failing = true;
                }
                if shutdown.sleep(backoff).await {
                    return;
                }
                backoff = (backoff * 2).min(BACKOFF_MAX);
            }
        }
    };
    counters.opens.fetch_add(1, Relaxed);
    counters.set_state(LineState::Open);
    info!(line = name, source = %what, "open");
    // One more byte than the limit, so a datagram past it is seen as one (recv truncates).
    let mut buf = vec![0u8; MAX_DATAGRAM + 1];
    let mut silent = false;
    loop {
        let r = tokio::select! {
            r = tokio::time::timeout(timeout, sock.recv_from(&mut buf)) => r,
            _ = shutdown.wait() => return,
        };
        let (n, from) = match r {
            Err(_) => {
                if !silent {
                    warn!(line = name, timeout_s = timeout.as_secs_f64(), "silent");
                    silent = true;
                }
                counters.set_state(LineState::Silent);
                continue;
            }
            Ok(Ok(r)) => r,
            // ICMP errors of earlier sends, or an interrupted call: nothing to do but go on.
            Ok(Err(e)) => {
                debug!(line = name, error = %e, "receive failed");
                tokio::time::sleep(Duration::from_millis(1)).await;
                continue;
            }
        };
        if silent {
            info!(line = name, "receiving again");
            silent = false;
        }
        counters.set_state(LineState::Open);
        counters.bytes.fetch_add(n as u64, Relaxed);
        datagram(line, &spec.allow, from, &buf[..n], framer);
        // A flood keeps the socket always ready, and tokio would let this task read a whole
        // burst before the gyro's task and the engine's run: let them in after each datagram.
        tokio::task::yield_now().await;
    }
}

/// One datagram from `from`: checked, framed, submitted.
fn datagram(line: &Line<'_>, allow: &[IpAddr], from: SocketAddr, d: &[u8], framer: &mut Framer) {
    let counters = line.counters;
    if !allow.is_empty() && !allow.contains(&canonical(from.ip())) {
        counters.not_allowed.fetch_add(1, Relaxed);
        return;
    }
    if d.len() > MAX_DATAGRAM {
        counters.oversize.fetch_add(1, Relaxed);
        return;
    }
    let is_450 = tag_block::for_each_line(d, |l| match l {
        Ok(s) => {
            framer.push(s, |s| line.submit(s));
            framer.push(b"\r\n", |s| line.submit(s));
        }
        Err(TagError::Unterminated | TagError::NotHex | TagError::Checksum { .. }) => {
            counters.bad_tag.fetch_add(1, Relaxed);
        }
    });
    if !is_450 {
        framer.push(d, |s| line.submit(s));
        // The last sentence of a datagram may come without its line end; a datagram is whole,
        // so it ends there (and nothing is glued to the next datagram, which may be another
        // sender's).
        framer.push(b"\r\n", |s| line.submit(s));
    }
    counters.publish(framer.stats());
}

/// An IPv4 sender seen on a dual-stack socket as `::ffff:a.b.c.d` is `a.b.c.d` for `allow`.
fn canonical(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
        v4 => v4,
    }
}
