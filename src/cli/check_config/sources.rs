//! The network inputs' addresses, tried: a udp input's address is bound (and its group joined)
//! and let go at once, so that an address that is not this machine's, or a group that cannot be
//! joined on the interface named, is refused here rather than retried by the daemon for as long
//! as it runs. A tcp input's server is not connected to: it may well be down while the file is
//! checked, and the daemon waits for it.

use crate::config::{Config, Source};
use crate::daemon::Finding;

pub(super) fn bind(cfg: &Config) -> Vec<Finding> {
    let mut out = Vec::new();
    let sources = cfg.gyro_sources().into_iter().chain(cfg.attitude_sources());
    // Every gyro's and receiver's, each named by its table (`gyro`, `gyro[1]`).
    for (keys, source) in cfg.input_keys().iter().zip(sources) {
        let Some(Source::Udp(u)) = source else {
            continue;
        };
        if let Err(e) = crate::daemon::input::bind_udp(&u) {
            let in_use = e.kind() == std::io::ErrorKind::AddrInUse;
            let key = if u.group.is_some() && !in_use && e.raw_os_error() != Some(99) {
                format!("{}.group", keys.table)
            } else {
                format!("{}.udp", keys.table)
            };
            out.push(Finding {
                key,
                // The running daemon holds its own address: not a fault of the file.
                refused: !in_use,
                message: if in_use {
                    format!(
                        "{} is in use (by the running gyrofix? then this is expected): {e}",
                        u.bind
                    )
                } else {
                    format!(
                        "cannot listen on {}: {e}",
                        Source::Udp(u.clone()).describe()
                    )
                },
            });
        }
    }
    out
}
