//! Logging to journald under systemd: a tracing layer that writes the journal's native protocol
//! to `/run/systemd/journal/socket` from a non-blocking socket of its own.
//!
//! Not the `tracing-journald` crate: its socket is a blocking one it keeps to itself, and the
//! engine task logs from the loop that emits the heading. A journald that is not reading (busy
//! flushing to a slow disk, rotating, being restarted) leaves its socket's queue full after
//! `net.unix.max_dgram_qlen` datagrams (10 by default), and every blocking send after that
//! would hold the heading back until it reads again, as it would the notifier's (`notify.rs`).
//! Here a message that does not fit is dropped and counted, and the next one that
//! gets through says how many were lost (`GYROFIX_JOURNAL_DROPPED=`, and in its text).
//!
//! The fields are those `tracing-journald` writes, so the same `journalctl` filters work:
//! `MESSAGE`, `PRIORITY` (error 3, warn 4, info 5, debug 6, trace 7: `journalctl -p warning`
//! shows the problems), `TARGET`, `CODE_FILE`, `CODE_LINE`, `SYSLOG_IDENTIFIER`, and each field
//! of the event as `F_<NAME>` (`journalctl -u gyrofix F_EMITTING=false`). Every value is
//! length-encoded, so a value with a newline in it (a garbage line quoted) cannot break the
//! message apart. gyrofix opens no spans, so span fields are not written.

use std::fmt::{self, Write as _};
use std::io;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::Context;

/// Where journald listens for native-protocol datagrams.
pub const JOURNAL_SOCKET: &str = "/run/systemd/journal/socket";

pub struct JournalLayer {
    sock: UnixDatagram,
    /// Sent to by path, not connected: a connected datagram socket stays refused after journald
    /// restarts and binds its socket again.
    path: PathBuf,
    identifier: String,
    /// Messages dropped and not yet reported in one that got through.
    dropped: Arc<AtomicU64>,
}

impl JournalLayer {
    /// A layer writing to journald's own socket; an error when journald is not there.
    pub fn new() -> io::Result<JournalLayer> {
        JournalLayer::to(Path::new(JOURNAL_SOCKET))
    }

    /// A layer writing to the native-protocol socket at `path`.
    pub fn to(path: &Path) -> io::Result<JournalLayer> {
        let sock = UnixDatagram::unbound()?;
        sock.set_nonblocking(true)?;
        let identifier = std::env::current_exe()
            .ok()
            .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "gyrofix".into());
        // An empty datagram, which journald discards: is anybody there? A full queue is
        // somebody busy, not nobody.
        match sock.send_to(&[], path) {
            Err(e) if e.kind() != io::ErrorKind::WouldBlock => return Err(e),
            _ => {}
        }
        Ok(JournalLayer {
            sock,
            path: path.to_path_buf(),
            identifier,
            dropped: Arc::new(AtomicU64::new(0)),
        })
    }

    /// Messages dropped since the last one that got through.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// `tracing-journald`'s mapping of levels to syslog priorities.
fn priority(level: &Level) -> u8 {
    match *level {
        Level::ERROR => b'3',
        Level::WARN => b'4',
        Level::INFO => b'5',
        Level::DEBUG => b'6',
        Level::TRACE => b'7',
    }
}

/// Appends `NAME\n<length, u64 LE><value>\n`; `name` must already be a journal field name.
fn put(buf: &mut Vec<u8>, name: &str, value: &[u8]) {
    buf.extend_from_slice(name.as_bytes());
    buf.push(b'\n');
    buf.extend_from_slice(&(value.len() as u64).to_le_bytes());
    buf.extend_from_slice(value);
    buf.push(b'\n');
}

/// `F_` and the field's name as journald takes it: upper case, digits and `_` only.
fn field_name(name: &str) -> String {
    let mut out = String::from("F_");
    out.extend(
        name.chars()
            .map(|c| if c == '.' { '_' } else { c })
            .filter(|c| c.is_ascii_alphanumeric() || *c == '_')
            .map(|c| c.to_ascii_uppercase()),
    );
    out
}

/// The event's `message`, and its other fields written as `F_` fields.
struct Fields<'a> {
    buf: &'a mut Vec<u8>,
    message: String,
    value: String,
}

impl Visit for Fields<'_> {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            put(self.buf, &field_name(field.name()), value.as_bytes());
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            self.value.clear();
            let _ = write!(self.value, "{value:?}");
            put(self.buf, &field_name(field.name()), self.value.as_bytes());
        }
    }
}

impl<S: Subscriber> tracing_subscriber::Layer<S> for JournalLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        let mut buf = Vec::with_capacity(256);
        put(&mut buf, "PRIORITY", &[priority(meta.level())]);
        put(&mut buf, "SYSLOG_IDENTIFIER", self.identifier.as_bytes());
        put(&mut buf, "TARGET", meta.target().as_bytes());
        if let Some(f) = meta.file() {
            put(&mut buf, "CODE_FILE", f.as_bytes());
        }
        if let Some(l) = meta.line() {
            put(&mut buf, "CODE_LINE", l.to_string().as_bytes());
        }
        let mut fields = Fields {
            buf: &mut buf,
            message: String::new(),
            value: String::new(),
        };
        event.record(&mut fields);
        let mut message = fields.message;
        let lost = self.dropped.load(Ordering::Relaxed);
        if lost > 0 {
            put(
                &mut buf,
                "GYROFIX_JOURNAL_DROPPED",
                lost.to_string().as_bytes(),
            );
            let _ = write!(
                message,
                " ({lost} earlier messages dropped: journald was not reading)"
            );
        }
        put(&mut buf, "MESSAGE", message.as_bytes());
        match self.sock.send_to(&buf, &self.path) {
            Ok(_) => {
                self.dropped.fetch_sub(lost, Ordering::Relaxed);
            }
            Err(_) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::sync::mpsc;
    use tracing_subscriber::prelude::*;

    /// A datagram of the native protocol as journald reads it (systemd's `journal-send` spec:
    /// `NAME=value\n`, or `NAME\n` then a 64-bit little-endian length, the value and `\n`).
    fn fields(mut d: &[u8]) -> HashMap<String, String> {
        let mut out = HashMap::new();
        while !d.is_empty() {
            let nl = d
                .iter()
                .position(|&b| b == b'\n')
                .expect("a newline ends the name");
            let head = std::str::from_utf8(&d[..nl]).unwrap();
            if let Some((k, v)) = head.split_once('=') {
                out.insert(k.to_string(), v.to_string());
                d = &d[nl + 1..];
                continue;
            }
            let len = u64::from_le_bytes(d[nl + 1..nl + 9].try_into().unwrap()) as usize;
            let v = &d[nl + 9..nl + 9 + len];
            assert_eq!(d[nl + 9 + len], b'\n', "the value ends with a newline");
            out.insert(head.to_string(), String::from_utf8(v.to_vec()).unwrap());
            d = &d[nl + 10 + len..];
        }
        out
    }

    fn socket(name: &str) -> (PathBuf, UnixDatagram) {
        let dir =
            std::env::temp_dir().join(format!("gyrofix-journal-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("socket");
        let listener = UnixDatagram::bind(&path).unwrap();
        (path, listener)
    }

    fn recv(l: &UnixDatagram) -> HashMap<String, String> {
        let mut buf = vec![0u8; 1 << 16];
        let n = l.recv(&mut buf).unwrap();
        fields(&buf[..n])
    }

    #[test]
    fn writes_the_fields_journalctl_filters_on() {
        let (path, listener) = socket("fields");
        let layer = JournalLayer::to(&path).unwrap();
        let mut buf = [0u8; 16];
        assert_eq!(listener.recv(&mut buf).unwrap(), 0, "the empty probe");
        tracing::subscriber::with_default(tracing_subscriber::registry().with(layer), || {
            tracing::warn!(
                output = "adcp",
                suppressed = 3,
                line = "$HEHDT\n,1*00",
                "queue full"
            );
            tracing::info!(emitting = false, "status: NOT EMITTING");
        });
        let f = recv(&listener);
        assert_eq!(f["MESSAGE"], "queue full");
        assert_eq!(f["PRIORITY"], "4");
        assert_eq!(f["F_OUTPUT"], "adcp");
        assert_eq!(f["F_SUPPRESSED"], "3");
        assert_eq!(
            f["F_LINE"], "$HEHDT\n,1*00",
            "a newline stays inside its value"
        );
        assert_eq!(f["TARGET"], module_path!());
        assert!(f["CODE_FILE"].ends_with("journal.rs"));
        assert!(f["CODE_LINE"].parse::<u32>().unwrap() > 0);
        assert!(!f["SYSLOG_IDENTIFIER"].is_empty());
        assert!(!f.contains_key("GYROFIX_JOURNAL_DROPPED"));
        let f = recv(&listener);
        assert_eq!(f["PRIORITY"], "5");
        assert_eq!(f["F_EMITTING"], "false");
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    /// A journald that does not read: the messages past its queue are dropped, never waited
    /// for, and the first one through afterwards says how many.
    #[test]
    fn a_journald_not_reading_drops_messages_instead_of_blocking() {
        const N: u64 = 2000;
        let (path, listener) = socket("full");
        let layer = JournalLayer::to(&path).unwrap();
        let counter = Arc::clone(&layer.dropped);
        let mut probe = [0u8; 16];
        listener.recv(&mut probe).unwrap();
        let (done_tx, done_rx) = mpsc::channel();
        let subscriber = Arc::new(tracing_subscriber::registry().with(layer));
        let s = Arc::clone(&subscriber);
        std::thread::spawn(move || {
            tracing::subscriber::with_default(s, || {
                for i in 0..N {
                    tracing::warn!(i, "output queue full: oldest sentence dropped");
                }
            });
            done_tx.send(()).unwrap();
        });
        // Liveness, not speed: a blocking send would never finish until the socket is read.
        done_rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("logging blocked on a journald that does not read");
        let dropped = counter.load(Ordering::Relaxed);
        assert!(dropped > 0 && dropped < N, "dropped {dropped} of {N}");
        listener.set_nonblocking(true).unwrap();
        let mut got = 0;
        let mut buf = vec![0u8; 1 << 16];
        while listener.recv(&mut buf).is_ok() {
            got += 1;
        }
        assert_eq!(got + dropped, N);
        tracing::subscriber::with_default(subscriber, || tracing::warn!("journald reads again"));
        listener.set_nonblocking(false).unwrap();
        let f = recv(&listener);
        assert_eq!(f["GYROFIX_JOURNAL_DROPPED"], dropped.to_string());
        assert!(
            f["MESSAGE"].starts_with("journald reads again ("),
            "{}",
            f["MESSAGE"]
        );
        assert!(f["MESSAGE"].contains(&format!("{dropped} earlier messages dropped")));
        assert_eq!(counter.load(Ordering::Relaxed), 0);
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn no_journald_is_an_error() {
        let dir = std::env::temp_dir().join(format!("gyrofix-journal-none-{}", std::process::id()));
        assert!(JournalLayer::to(&dir.join("missing")).is_err());
    }

    #[test]
    fn field_names_are_journal_names() {
        assert_eq!(field_name("stale_after_s"), "F_STALE_AFTER_S");
        assert_eq!(field_name("log.target"), "F_LOG_TARGET");
        assert_eq!(field_name("r#type"), "F_RTYPE");
    }
}
