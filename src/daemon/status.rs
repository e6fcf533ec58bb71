//! The status socket: `gyrofix status` asks the running daemon what it is doing.
//!
//! The engine task builds a [`Snapshot`] every tick (1 s) and on transitions (emitting starts or
//! stops, the source changes) and publishes it through a `tokio::sync::watch` channel; publishing
//! replaces the value and never waits. The socket task only reads the latest snapshot, so however
//! many clients come, and however badly they behave, they can never delay the heading.
//!
//! The protocol is read-only: the client sends one line (`status`, or an empty line), the daemon
//! answers the snapshot as one line of JSON and closes. Anything else gets
//! `{"error":"unknown request"}`; a request longer than [`MAX_REQUEST`] bytes, or not complete
//! within [`CLIENT_TIMEOUT`], is dropped unanswered. At most [`MAX_CLIENTS`] connections are served
//! at once; more are closed at once. Nothing a client sends can change the daemon.
//!
//! The socket is created mode 0660 (root and the service's group only). A socket file left over
//! from a previous run is removed; one that another live daemon answers on is left alone (and this
//! daemon runs without a status socket, with a warning).

use super::Shutdown;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{UnixListener, UnixStream};
use tokio::sync::{watch, Semaphore};
use tracing::{debug, info};

/// Longest request line accepted, bytes.
pub const MAX_REQUEST: usize = 256;
/// A client has this long to send its request and take the answer.
pub const CLIENT_TIMEOUT: Duration = Duration::from_secs(2);
/// Connections served at once.
pub const MAX_CLIENTS: usize = 8;

/// Everything `gyrofix status` shows, as the daemon publishes it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// The daemon's version.
    pub version: String,
    /// When this snapshot was made (UTC, ISO 8601).
    pub at: String,
    pub uptime_s: f64,
    /// True while corrected headings go out (a fresh gyro sentence within `stale_after`).
    pub emitting: bool,
    /// Where the correction comes from now: gps, estimator, model, none. That of the last gyro
    /// sentence, except that `gps` is never shown once the GPS has been absent for
    /// `gps_timeout` (the next sentence's would not be).
    pub source: String,
    /// True while what goes out is the gyro's own heading, uncorrected (source `none` under
    /// `startup = "pass-through"`).
    #[serde(default)]
    pub uncorrected: bool,
    /// The correction applied (GPS − gyro), degrees.
    pub correction: Option<f64>,
    /// Its one-sigma uncertainty, degrees.
    pub uncertainty: Option<f64>,
    /// Seconds since the last good GPS attitude pair (None: none yet).
    pub gps_age_s: Option<f64>,
    /// Lag of the gyro behind the GPS in use, seconds; `None` (null) while `lag = "auto"` has
    /// no estimate yet.
    pub lag_s: Option<f64>,
    /// The attitude receiver's own latency in use (of the receiver the correction comes
    /// from), seconds: how long after their own time tags its sentences reach the PC. The
    /// figure assumes the PC's clock is disciplined by NTP or PTP. `None` (null) while no tag
    /// has been seen, or when it is not trusted ([`Snapshot::clock_warning`]).
    #[serde(default)]
    pub attitude_latency_s: Option<f64>,
    /// What it was measured from: `records` (the attitude records' own tags) or `navigation`
    /// (the GGA/RMC/ZDA/GST on the attitude line).
    #[serde(default)]
    pub attitude_latency_from: Option<String>,
    /// Set, in words, when the latency measured is negative or longer than any receiver's:
    /// the PC's clock looks off, and the latency is not used.
    #[serde(default)]
    pub clock_warning: Option<String>,
    /// The lead (`[correction] lead`): how it is set (`auto`, `off`, or seconds), whether the
    /// heading is carried forward now, by the gyro's lag behind real time (seconds), and the
    /// heading's RMS error against the GPS at the same instant with it and without (degrees).
    #[serde(default)]
    pub lead: LeadSnapshot,
    pub model: ModelSnapshot,
    pub inputs: Vec<InputSnapshot>,
    pub outputs: Vec<OutputSnapshot>,
    /// What the engine counted since the start.
    pub engine: EngineSnapshot,
    pub rawlog: Option<RawLogSnapshot>,
    pub engine_panics: u64,
    /// The gyro the output follows (by name; none before its first sentence).
    #[serde(default)]
    pub following: Option<String>,
    /// Switches of the gyro followed since the start, and the last, in words.
    #[serde(default)]
    pub switches: u64,
    #[serde(default)]
    pub last_switch: Option<String>,
    /// Every gyro, in priority order.
    #[serde(default)]
    pub gyros: Vec<GyroUnitSnapshot>,
    /// Every attitude receiver, in priority order.
    #[serde(default)]
    pub receivers: Vec<ReceiverSnapshot>,
}

/// The lead's part of the status ([`Snapshot::lead`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LeadSnapshot {
    pub mode: String,
    pub on: bool,
    pub behind_real_time_s: Option<f64>,
    pub rms_with_deg: Option<f64>,
    pub rms_without_deg: Option<f64>,
}

/// One gyro's part: its health and its own correction.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GyroUnitSnapshot {
    pub name: String,
    /// An accepted sentence within `stale_after`.
    pub healthy: bool,
    /// The output follows it.
    pub followed: bool,
    /// Where its correction comes from now (gps, estimator, model, none).
    pub source: String,
    pub correction: Option<f64>,
    pub uncertainty: Option<f64>,
    /// The receiver its correction comes from.
    pub receiver: String,
}

/// One attitude receiver's part.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReceiverSnapshot {
    pub name: String,
    /// Its records pass screening now (the followed gyro's correction from it is from the GPS).
    pub good: bool,
    /// The followed gyro's correction comes from it.
    pub in_use: bool,
    /// How much more than the primary it reads (antenna alignment), degrees, learnt while
    /// both are good; none until known. The primary's is 0.
    pub offset_deg: Option<f64>,
    /// Its own latency in use, seconds (see [`Snapshot::attitude_latency_s`]).
    #[serde(default)]
    pub latency_s: Option<f64>,
    /// True when its latency says the PC's clock looks off (and is not used).
    #[serde(default)]
    pub clock_off: bool,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelSnapshot {
    /// cos or sin.
    pub form: String,
    /// Correction at heading 0°, degrees.
    pub theta_m: Option<f64>,
    /// Correction at heading 180°, degrees.
    pub theta_i: Option<f64>,
    /// When the model was last fitted (UTC, ISO 8601); None: never in this run.
    pub fitted_at: Option<String>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InputSnapshot {
    /// gyro or attitude.
    pub name: String,
    pub port: String,
    /// starting, open, silent, reconnecting, ended.
    pub state: String,
    pub opens: u64,
    pub bytes: u64,
    /// Lines framed and handed to the engine.
    pub lines: u64,
    /// Lines the engine rejected for what they are, by reason (checksum, malformed, brms, ...).
    pub rejected: BTreeMap<String, u64>,
    /// Bytes outside any sentence.
    pub garbage_bytes: u64,
    /// Lines longer than the framer's limit, dropped.
    pub overlong: u64,
    /// Lines with bytes no NMEA sentence has, dropped.
    pub bad_bytes: u64,
    /// Lines cut by a reconnect, dropped.
    pub partial: u64,
    /// Lines dropped because the engine task's queue was full.
    pub dropped: u64,
    /// A network input's datagrams dropped: from a sender not in `allow`, over 1472 bytes, or
    /// with a 61162-450 tag block that failed its checks.
    #[serde(default)]
    pub not_allowed: u64,
    #[serde(default)]
    pub oversize: u64,
    #[serde(default)]
    pub bad_tag: u64,
    /// A network attitude input's sentences over its rate cap (heading records past 200 a
    /// second, any sentence past 1000), dropped before they were stamped or logged.
    #[serde(default)]
    pub over_rate: u64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OutputSnapshot {
    pub name: String,
    /// starting, open, retrying (not open: the port is missing or cannot be opened), blocked
    /// (writes do not finish within `stale_after`).
    #[serde(default)]
    pub state: String,
    pub written: u64,
    /// Dropped because the queue was full (the output is slower than the gyro, or blocked).
    pub dropped_full: u64,
    /// Dropped because they waited longer than `stale_after`.
    pub dropped_stale: u64,
    /// Dropped because the serial line's baud rate could not carry them in time.
    #[serde(default)]
    pub dropped_line: u64,
    /// Share of the serial line used over the last minute (1 is all of it); none before a
    /// minute has passed, and for other outputs.
    #[serde(default)]
    pub line_use: Option<f64>,
    pub errors: u64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EngineSnapshot {
    pub gyro_lines: u64,
    pub gyro_accepted: u64,
    pub attitude_lines: u64,
    pub attitude_records: u64,
    pub pairs: u64,
    /// Pairs that passed every screen and feed the correction.
    pub accepted: u64,
    pub ignored: u64,
    /// Every rejection, by reason (the lines' own and the pairs').
    pub rejected: BTreeMap<String, u64>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RawLogSnapshot {
    pub written: u64,
    pub dropped: u64,
    /// Bytes free on the log disk, once looked at.
    #[serde(default)]
    pub available: Option<u64>,
    /// Seconds of logging left at the current rate, once there is one.
    #[serde(default)]
    pub left_s: Option<u64>,
}

/// The socket server. Binds now (so a failure is reported at start), serves in [`Server::run`].
pub struct Server {
    listener: UnixListener,
    path: PathBuf,
}

impl Server {
    /// Binds `path` mode 0660. `Err` says why there is no status socket; the daemon runs on.
    pub fn bind(path: &Path) -> Result<Server, String> {
        use std::os::unix::fs::{FileTypeExt, PermissionsExt};
        if let Ok(m) = std::fs::symlink_metadata(path) {
            if !m.file_type().is_socket() {
                return Err(format!("{} exists and is not a socket", path.display()));
            }
            if std::os::unix::net::UnixStream::connect(path).is_ok() {
                return Err(format!(
                    "{} is answered by another running gyrofix",
                    path.display()
                ));
            }
            std::fs::remove_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let listener = UnixListener::bind(path).map_err(|e| format!("{}: {e}", path.display()))?;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Server {
            listener,
            path: path.to_owned(),
        })
    }

    /// Serves until shutdown, then removes the socket file.
    pub async fn run(self, snapshots: watch::Receiver<Arc<Snapshot>>, mut shutdown: Shutdown) {
        info!(socket = %self.path.display(), "status socket");
        let slots = Arc::new(Semaphore::new(MAX_CLIENTS));
        loop {
            let conn = tokio::select! {
                c = self.listener.accept() => c,
                _ = shutdown.wait() => break,
            };
            match conn {
                Ok((stream, _)) => {
                    let Ok(permit) = slots.clone().try_acquire_owned() else {
                        debug!("status socket: too many clients; connection closed");
                        continue;
                    };
                    let snap = snapshots.clone();
                    tokio::spawn(async move {
                        let _ = tokio::time::timeout(CLIENT_TIMEOUT, serve(stream, snap)).await;
                        drop(permit);
                    });
                }
                Err(e) => {
                    // EMFILE and the like: do not spin.
                    debug!(error = %e, "status socket: accept failed");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

/// One client: one request line, one answer, close.
async fn serve(mut stream: UnixStream, snapshots: watch::Receiver<Arc<Snapshot>>) {
    let mut req = Vec::with_capacity(64);
    let mut buf = [0u8; 64];
    loop {
        match stream.read(&mut buf).await {
            Ok(0) => break,
            Ok(n) => {
                req.extend_from_slice(&buf[..n]);
                if req.len() > MAX_REQUEST {
                    return;
                }
                if req.contains(&b'\n') {
                    break;
                }
            }
            Err(_) => return,
        }
    }
    let line = req.split(|&b| b == b'\n').next().unwrap_or(&[]);
    let line = String::from_utf8_lossy(line);
    let answer = match line.trim() {
        "" | "status" => {
            let snap = snapshots.borrow().clone();
            serde_json::to_string(&*snap).unwrap_or_else(|_| r#"{"error":"internal"}"#.into())
        }
        _ => r#"{"error":"unknown request"}"#.to_string(),
    };
    let _ = stream.write_all(answer.as_bytes()).await;
    let _ = stream.write_all(b"\n").await;
    let _ = stream.shutdown().await;
}

/// Most of an answer `query` takes: a snapshot is a few kB; this only bounds what a socket that
/// is not gyrofix's can make the command line hold.
pub const MAX_ANSWER: u64 = 1 << 20;

/// Asks the daemon at `socket` for its snapshot (blocking, for the command line): the bytes it
/// sent, up to [`MAX_ANSWER`], unchecked (the caller says what a bad answer is). `timeout`
/// bounds the whole exchange, not each read, so a peer that trickles bytes cannot hold the
/// command; running out of it is [`std::io::ErrorKind::TimedOut`].
pub fn query(socket: &Path, timeout: Duration) -> std::io::Result<Vec<u8>> {
    use std::io::{Read, Write};
    use std::time::Instant;
    let deadline = Instant::now() + timeout;
    // What is left of the exchange's time; none left is a timeout (a socket refuses a zero one).
    let left = || match deadline.saturating_duration_since(Instant::now()) {
        d if d.is_zero() => Err(std::io::Error::from(std::io::ErrorKind::TimedOut)),
        d => Ok(d),
    };
    let mut s = connect_within(socket, timeout)?;
    s.set_write_timeout(Some(left()?))?;
    // A send timeout shows as EAGAIN; say what it means.
    s.write_all(b"status\n").map_err(timed_out)?;
    let mut out = Vec::new();
    let mut buf = [0u8; 8192];
    while (out.len() as u64) < MAX_ANSWER {
        s.set_read_timeout(Some(left()?))?;
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(timed_out(e)),
        }
    }
    out.truncate(MAX_ANSWER as usize);
    Ok(out)
}

/// `UnixStream::connect`, given up after `timeout`. A daemon that has stopped accepting leaves
/// its listening socket's backlog full, and a connect to a full backlog waits for room with no
/// end: the operator's command (or a monitoring script) would hang just when the daemon is in
/// trouble. The connect runs on a thread of its own, left behind if it never returns: the
/// command exits soon after.
fn connect_within(
    socket: &Path,
    timeout: Duration,
) -> std::io::Result<std::os::unix::net::UnixStream> {
    let (tx, rx) = std::sync::mpsc::channel();
    let path = socket.to_path_buf();
    std::thread::Builder::new()
        .name("status-connect".into())
        .spawn(move || {
            let _ = tx.send(std::os::unix::net::UnixStream::connect(path));
        })?;
    rx.recv_timeout(timeout)
        .unwrap_or_else(|_| Err(std::io::ErrorKind::TimedOut.into()))
}

/// A socket timeout (EAGAIN / EWOULDBLOCK) as the timeout it is.
fn timed_out(e: std::io::Error) -> std::io::Error {
    if e.kind() == std::io::ErrorKind::WouldBlock {
        std::io::ErrorKind::TimedOut.into()
    } else {
        e
    }
}
