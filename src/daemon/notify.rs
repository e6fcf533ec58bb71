//! systemd notifications (`sd_notify`): `READY=1` once the outputs are open, `WATCHDOG=1` from
//! the engine task's own tick (so it stops when the loop that emits the heading stops, and
//! systemd restarts us), `STATUS=` lines a person sees in `systemctl status`, `STOPPING=1` at
//! shutdown. Without `NOTIFY_SOCKET` (not under systemd) every call is a no-op.
//!
//! The socket is our own and non-blocking, not the `sd-notify` crate's blocking send: the
//! engine task sends from the loop that emits the heading, and a notify socket nobody reads
//! (PID 1 busy: a long `daemon-reload`) fills after ten datagrams (`net.unix.max_dgram_qlen`),
//! after which every blocking send would hold the heading back until PID 1 reads again. A
//! notification that does not fit is dropped: PID 1 is not listening then anyway.

use std::os::unix::net::UnixDatagram;
use std::sync::Arc;

#[derive(Clone, Debug, Default)]
pub struct Notifier {
    sock: Option<Arc<UnixDatagram>>,
}

impl Notifier {
    /// Connects to `$NOTIFY_SOCKET` when `enabled` and it is set.
    pub fn new(enabled: bool) -> Notifier {
        let path = std::env::var_os("NOTIFY_SOCKET").filter(|_| enabled);
        let sock = path.and_then(|p| match connect(&p) {
            Ok(s) => Some(Arc::new(s)),
            Err(e) => {
                tracing::warn!(socket = ?p, error = %e, "cannot reach systemd's notify socket");
                None
            }
        });
        Notifier { sock }
    }

    fn send(&self, msg: &str) {
        if let Some(s) = &self.sock {
            if let Err(e) = s.send(msg.as_bytes()) {
                tracing::debug!(error = %e, "sd_notify failed");
            }
        }
    }

    pub fn ready(&self) {
        self.send("READY=1\n");
    }

    pub fn watchdog(&self) {
        self.send("WATCHDOG=1\n");
    }

    /// A line for `systemctl status` (one line: a newline would start another assignment).
    pub fn status(&self, s: &str) {
        self.send(&format!("STATUS={}\n", s.replace('\n', " ")));
    }

    pub fn stopping(&self) {
        self.send("STOPPING=1\n");
    }
}

/// A non-blocking datagram socket connected to `path`; `@name` is Linux's abstract namespace.
fn connect(path: &std::ffi::OsStr) -> std::io::Result<UnixDatagram> {
    use std::os::unix::ffi::OsStrExt;
    let sock = UnixDatagram::unbound()?;
    match path.as_bytes().strip_prefix(b"@") {
        Some(name) => {
            use std::os::linux::net::SocketAddrExt;
            let addr = std::os::unix::net::SocketAddr::from_abstract_name(name)?;
            sock.connect_addr(&addr)?;
        }
        None => sock.connect(path)?,
    }
    sock.set_nonblocking(true)?;
    Ok(sock)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A socket nobody reads takes its queue's worth and then drops, without ever blocking.
    #[test]
    fn a_full_socket_drops_instead_of_blocking() {
        let dir = std::env::temp_dir().join(format!("gyrofix-notify-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let listener = UnixDatagram::bind(&path).unwrap();
        let n = Notifier {
            sock: Some(Arc::new(connect(path.as_os_str()).unwrap())),
        };
        n.ready();
        n.status("two\nlines");
        // Liveness, not speed: a blocking send would wait until somebody reads.
        let (done_tx, done_rx) = std::sync::mpsc::channel();
        let sender = n.clone();
        std::thread::spawn(move || {
            for _ in 0..1000 {
                sender.watchdog();
            }
            done_tx.send(()).unwrap();
        });
        done_rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("a notification blocked on a socket nobody reads");
        let mut buf = [0u8; 256];
        let k = listener.recv(&mut buf).unwrap();
        assert_eq!(&buf[..k], b"READY=1\n");
        let k = listener.recv(&mut buf).unwrap();
        assert_eq!(&buf[..k], b"STATUS=two lines\n");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn abstract_names_are_reached() {
        let name = format!("gyrofix-notify-test-{}", std::process::id());
        let addr = {
            use std::os::linux::net::SocketAddrExt;
            std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes()).unwrap()
        };
        let listener = UnixDatagram::bind_addr(&addr).unwrap();
        let sock = connect(std::ffi::OsStr::new(&format!("@{name}"))).unwrap();
        sock.send(b"WATCHDOG=1\n").unwrap();
        let mut buf = [0u8; 64];
        let k = listener.recv(&mut buf).unwrap();
        assert_eq!(&buf[..k], b"WATCHDOG=1\n");
    }
}
