//! The raw-log writer: every received sentence, stamped as the engine saw it, one file per input
//! per UTC day under `[log] dir`, named after the input (`gyro-2026-12-13.log`,
//! `attitude-2026-12-13.log`; with several, `gyro2-2026-12-13.log` and so on), each line
//! `2026-12-13T09:17:54.123456Z $HEHDT,274.07,T*19`, the NBP1406 / OpenRVDAS layout that
//! `gyrofix replay` reads.
//!
//! It runs on its own thread with blocking file I/O, fed through a bounded channel that the engine
//! task only ever `try_send`s into: a slow, full or read-only disk drops log lines (counted,
//! reported once, then every minute) and never delays the heading. Lines reach the OS within half
//! a second (buffered, then flushed on a monotonic deadline), are fsynced every minute, and are
//! flushed and fsynced on rotation, on SIGHUP (reopen, for logrotate) and at shutdown.
//!
//! The day of a line is the UTC day of its own stamp, so the file a line lands in is the one a
//! replay of that day expects, even if the system clock steps across midnight; files are opened
//! in append mode, so a step back into a previous day appends to that day's file. A last line left
//! torn (a flush the full disk cut short, a kill mid-flush) is ended before anything is appended.

use super::disk_space::{self, Notice, SpaceWatch};
use crate::engine::Input;
use crate::time::{date_string, day_of, format_iso, Micros};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::mpsc::{self, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{error, info, warn};

const FLUSH_WITHIN: Duration = Duration::from_millis(500);
const FSYNC_EVERY: Duration = Duration::from_secs(60);
const RETRY_EVERY: Duration = Duration::from_secs(10);
const REPORT_EVERY: Duration = Duration::from_secs(60);
const SPACE_EVERY: Duration = Duration::from_secs(60);
/// Writing must have gone on this long without a failure before "writing again" is said: at the
/// edge of a full disk one short write still fits and the next file's does not, and the journal
/// would flap.
const STEADY: Duration = Duration::from_secs(10);
/// Lines held for the writer before new ones are dropped (minutes of input at 20 Hz).
pub const CHANNEL: usize = 16_384;

enum Msg {
    Line {
        t: Micros,
        /// Index into the writer's names: the gyros, then the attitude receivers.
        stream: usize,
        line: Vec<u8>,
    },
    Reopen,
    Shutdown(SyncSender<()>),
}

#[derive(Debug)]
pub struct RawLogCounters {
    pub written: AtomicU64,
    /// Lines the writer could not take (channel full) or could not write (disk).
    pub dropped: AtomicU64,
    /// A reopen asked for (SIGHUP) and not yet done: a flag beside the channel, not only a
    /// message in it, so that a channel full of lines (a slow disk) cannot lose it, and the
    /// writer does not go on into a file logrotate has moved away.
    pub reopen: AtomicBool,
    /// Bytes free on the log disk at the last look, `u64::MAX` before one.
    pub available: AtomicU64,
    /// Seconds of logging left at the current rate, `u64::MAX` while not known.
    pub left_s: AtomicU64,
}

/// Not derived: a derived default would say 0 bytes free before anyone looked.
impl Default for RawLogCounters {
    fn default() -> RawLogCounters {
        RawLogCounters {
            written: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            reopen: AtomicBool::new(false),
            available: AtomicU64::new(u64::MAX),
            left_s: AtomicU64::new(u64::MAX),
        }
    }
}

impl RawLogCounters {
    /// Bytes free on the log disk, once looked at.
    pub fn available(&self) -> Option<u64> {
        Some(self.available.load(Relaxed)).filter(|&a| a != u64::MAX)
    }

    /// Logging left at the current rate, once there is one.
    pub fn left(&self) -> Option<Duration> {
        Some(self.left_s.load(Relaxed))
            .filter(|&s| s != u64::MAX)
            .map(Duration::from_secs)
    }
}

/// The engine task's handle on the writer.
#[derive(Clone)]
pub struct RawLog {
    tx: SyncSender<Msg>,
    /// Gyros configured: a receiver's stream comes after them.
    gyros: usize,
    pub counters: Arc<RawLogCounters>,
}

impl RawLog {
    /// Starts the writer thread; it warns when less than `low_space` of logging is left on the
    /// disk (zero: never).
    pub fn start(dir: PathBuf, low_space: Duration) -> RawLog {
        Self::start_named(dir, low_space, &["gyro".into()], &["attitude".into()])
    }

    /// [`RawLog::start`] for inputs of these names (in their priority order).
    pub fn start_named(
        dir: PathBuf,
        low_space: Duration,
        gyros: &[String],
        attitudes: &[String],
    ) -> RawLog {
        let (tx, rx) = mpsc::sync_channel(CHANNEL);
        let counters = Arc::new(RawLogCounters::default());
        let c = counters.clone();
        let names: Vec<String> = gyros.iter().chain(attitudes).cloned().collect();
        std::thread::Builder::new()
            .name("gyrofix-rawlog".into())
            .spawn(move || Writer::new(dir, c, low_space, names).run(rx))
            .expect("cannot spawn the raw-log thread");
        RawLog {
            tx,
            gyros: gyros.len(),
            counters,
        }
    }

    /// Queues one line of the primary `input`; never blocks.
    pub fn submit(&self, t: Micros, input: Input, line: Vec<u8>) {
        self.submit_unit(t, input, 0, line)
    }

    /// Queues one line of `input`'s `unit` (0: the primary); never blocks.
    pub fn submit_unit(&self, t: Micros, input: Input, unit: u8, line: Vec<u8>) {
        let stream = match input {
            Input::Gyro => unit as usize,
            Input::Attitude => self.gyros + unit as usize,
        };
        match self.tx.try_send(Msg::Line { t, stream, line }) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.counters.dropped.fetch_add(1, Relaxed);
            }
        }
    }

    /// Closes and reopens the files (SIGHUP, after logrotate moved them).
    pub fn reopen(&self) {
        self.counters.reopen.store(true, Relaxed);
        // Only a wake-up: when the channel is full, the writer sees the flag at its next line.
        let _ = self.tx.try_send(Msg::Reopen);
    }

    /// Flushes, fsyncs and stops the writer, after it has written what was queued before.
    /// Waits at most `deadline` of real time; false if the writer did not finish by then.
    pub async fn shutdown(&self, deadline: Duration) -> bool {
        let tx = self.tx.clone();
        tokio::task::spawn_blocking(move || super::send_and_wait(&tx, Msg::Shutdown, deadline))
            .await
            .unwrap_or(false)
    }
}

struct Open {
    day: i64,
    path: PathBuf,
    file: BufWriter<File>,
    /// Lines in `file`'s buffer since its last flush: counted written once they reach the OS,
    /// dropped if the buffer is thrown away.
    unflushed: u64,
}

struct Writer {
    dir: PathBuf,
    /// Each stream's name, which its files are named after.
    names: Vec<String>,
    files: Vec<Option<Open>>,
    counters: Arc<RawLogCounters>,
    dirty: bool,
    flush_at: Option<Instant>,
    last_fsync: Instant,
    /// While the disk refuses: the error, when it was last reported, when to try again.
    failing: Option<(String, Instant)>,
    retry_at: Option<Instant>,
    dropped_at_report: u64,
    /// While failing: since when every flush has gone through ([`STEADY`]).
    ok_since: Option<Instant>,
    /// Bytes handed to the files, for the rate the disk fills at.
    bytes: u64,
    started: Instant,
    space: SpaceWatch,
    space_at: Instant,
}

/// `gyro-2026-12-13.log`: the primary input's file of `day`.
pub fn file_name(input: Input, day: i64) -> String {
    let which = match input {
        Input::Gyro => "gyro",
        Input::Attitude => "attitude",
    };
    named_file(which, day)
}

/// `<name>-2026-12-13.log`.
pub fn named_file(name: &str, day: i64) -> String {
    format!("{name}-{}.log", date_string(day))
}

/// A file whose last line was cut short (a flush the disk refused halfway, a kill or a power loss
/// mid-flush) gets that line ended, so the next line starts on a line of its own.
fn end_torn_line(f: &mut File) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    let len = f.metadata()?.len();
    let mut last = [b'\n'];
    if len > 0 {
        f.read_exact_at(&mut last, len - 1)?;
    }
    if last[0] != b'\n' {
        f.write_all(b"\n")?;
    }
    Ok(())
}

fn close(o: Open, counters: &RawLogCounters) -> std::io::Result<()> {
    let Open {
        mut file,
        unflushed,
        ..
    } = o;
    if let Err(e) = file.flush() {
        counters.dropped.fetch_add(unflushed, Relaxed);
        return Err(e);
    }
    counters.written.fetch_add(unflushed, Relaxed);
    file.get_ref().sync_all()
}

impl Writer {
    fn new(
        dir: PathBuf,
        counters: Arc<RawLogCounters>,
        low_space: Duration,
        names: Vec<String>,
    ) -> Writer {
        Writer {
            dir,
            files: names.iter().map(|_| None).collect(),
            names,
            counters,
            dirty: false,
            flush_at: None,
            last_fsync: Instant::now(),
            failing: None,
            retry_at: None,
            dropped_at_report: 0,
            ok_since: None,
            bytes: 0,
            started: Instant::now(),
            space: SpaceWatch::new(low_space),
            space_at: Instant::now(),
        }
    }

    fn run(mut self, rx: mpsc::Receiver<Msg>) {
        loop {
            let msg = match self.flush_at {
                Some(at) => match rx.recv_timeout(at.saturating_duration_since(Instant::now())) {
                    Ok(m) => Some(m),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => break,
                },
                None => match rx.recv() {
                    Ok(m) => Some(m),
                    Err(_) => break,
                },
            };
            if self.counters.reopen.swap(false, Relaxed) {
                self.close_all();
                info!("raw logs reopened");
            }
            match msg {
                Some(Msg::Line { t, stream, line }) => self.write(t, stream, &line),
                Some(Msg::Reopen) => {} // the flag did it
                Some(Msg::Shutdown(ack)) => {
                    // Everything queued before the shutdown is already written (FIFO).
                    self.close_all();
                    let _ = ack.send(());
                    return;
                }
                None => {}
            }
            if self.flush_at.is_some_and(|at| Instant::now() >= at) {
                self.flush();
            }
        }
        self.close_all();
    }

    fn fail(&mut self, what: &str, path: &Path, e: std::io::Error) {
        self.ok_since = None;
        let msg = format!("{what} {}: {e}", path.display());
        match &self.failing {
            None => {
                error!(error = %msg, "raw log failing: lines are dropped, the heading keeps going out");
                self.failing = Some((msg, Instant::now()));
                self.dropped_at_report = self.counters.dropped.load(Relaxed);
            }
            Some((_, at)) if at.elapsed() >= REPORT_EVERY => {
                let d = self.counters.dropped.load(Relaxed);
                warn!(error = %msg, dropped = d - self.dropped_at_report, "raw log still failing");
                self.failing = Some((msg, Instant::now()));
                self.dropped_at_report = d;
            }
            Some(_) => {}
        }
        self.retry_at = Some(Instant::now() + RETRY_EVERY);
    }

    /// A flush went through while failing: the episode ends once that has lasted [`STEADY`]; a
    /// failure before then is the same episode, not a new one to report.
    fn recovered(&mut self) {
        let now = Instant::now();
        let since = *self.ok_since.get_or_insert(now);
        self.retry_at = None;
        if now.duration_since(since) < STEADY {
            return;
        }
        self.ok_since = None;
        if self.failing.take().is_some() {
            info!(
                dropped = self.counters.dropped.load(Relaxed) - self.dropped_at_report,
                "raw log writing again"
            );
        }
    }

    fn write(&mut self, t: Micros, stream: usize, line: &[u8]) {
        if self.retry_at.is_some_and(|at| Instant::now() < at) {
            self.counters.dropped.fetch_add(1, Relaxed);
            return;
        }
        let day = day_of(t);
        let i = stream;
        if i >= self.files.len() {
            return;
        }
        if self.files[i].as_ref().is_some_and(|o| o.day != day) {
            if let Some(o) = self.files[i].take() {
                let path = o.path.clone();
                if let Err(e) = close(o, &self.counters) {
                    self.fail("closing", &path, e);
                }
            }
        }
        if self.files[i].is_none() {
            let path = self.dir.join(named_file(&self.names[i], day));
            let opened = std::fs::create_dir_all(&self.dir)
                .and_then(|_| {
                    OpenOptions::new()
                        .create(true)
                        .append(true)
                        .read(true)
                        .open(&path)
                })
                .and_then(|mut f| end_torn_line(&mut f).map(|_| f));
            match opened {
                Ok(f) => {
                    self.files[i] = Some(Open {
                        day,
                        path,
                        file: BufWriter::with_capacity(64 * 1024, f),
                        unflushed: 0,
                    })
                }
                Err(e) => {
                    self.counters.dropped.fetch_add(1, Relaxed);
                    self.fail("opening", &path, e);
                    return;
                }
            }
        }
        let mut stamp = [0u8; 27];
        format_iso(t, &mut stamp);
        let line = trim_eol(line);
        let o = self.files[i].as_mut().expect("opened above");
        let r = o
            .file
            .write_all(&stamp)
            .and_then(|_| o.file.write_all(b" "))
            .and_then(|_| o.file.write_all(line))
            .and_then(|_| o.file.write_all(b"\n"));
        match r {
            Ok(()) => {
                // Written (and recovered, if failing) once the flush gets it to the OS.
                o.unflushed += 1;
                self.bytes += (stamp.len() + line.len() + 2) as u64;
                self.dirty = true;
                if self.flush_at.is_none() {
                    self.flush_at = Some(Instant::now() + FLUSH_WITHIN);
                }
            }
            Err(e) => {
                let o = self.files[i].take().expect("opened above");
                self.counters.dropped.fetch_add(1 + o.unflushed, Relaxed);
                let path = o.path.clone();
                // The buffer holds lines the disk refused; they are lost with the handle.
                let (_f, _lost) = o.file.into_parts();
                self.fail("writing", &path, e);
            }
        }
    }

    /// Once a minute while lines are written: the space left on the disk, and how long it lasts.
    fn check_space(&mut self) {
        let now = Instant::now();
        if now < self.space_at {
            return;
        }
        self.space_at = now + SPACE_EVERY;
        // No directory is the write path's to report.
        let Ok(avail) = disk_space::available(&self.dir) else {
            return;
        };
        let (left, notice) = self.space.check(now - self.started, self.bytes, avail);
        self.counters.available.store(avail, Relaxed);
        self.counters
            .left_s
            .store(left.map_or(u64::MAX, |l| l.as_secs()), Relaxed);
        let dir = self.dir.display();
        match notice {
            Some(Notice::Low { available, left }) => warn!(
                %dir,
                free = %disk_space::size(available),
                left = %disk_space::days(left),
                "log disk filling: about {} of raw logs left at the current rate",
                disk_space::days(left)
            ),
            Some(Notice::Room { available, .. }) => {
                info!(%dir, free = %disk_space::size(available), "log disk has room again")
            }
            None => {}
        }
    }

    fn flush(&mut self) {
        self.flush_at = None;
        if !self.dirty {
            return;
        }
        self.check_space();
        self.dirty = false;
        let fsync = self.last_fsync.elapsed() >= FSYNC_EVERY;
        let mut all_ok = true;
        for i in 0..self.files.len() {
            let Some(o) = self.files[i].as_mut() else {
                continue;
            };
            let r = o.file.flush().and_then(|_| {
                self.counters.written.fetch_add(o.unflushed, Relaxed);
                o.unflushed = 0;
                if fsync {
                    o.file.get_ref().sync_data()
                } else {
                    Ok(())
                }
            });
            if let Err(e) = r {
                all_ok = false;
                let o = self.files[i].take().expect("checked");
                self.counters.dropped.fetch_add(o.unflushed, Relaxed);
                let path = o.path.clone();
                let (_f, _lost) = o.file.into_parts();
                self.fail("flushing", &path, e);
            }
        }
        if fsync {
            self.last_fsync = Instant::now();
        }
        if all_ok && self.failing.is_some() {
            self.recovered();
        }
    }

    fn close_all(&mut self) {
        self.flush_at = None;
        self.dirty = false;
        for i in 0..self.files.len() {
            if let Some(o) = self.files[i].take() {
                let path = o.path.clone();
                if let Err(e) = close(o, &self.counters) {
                    self.fail("closing", &path, e);
                }
            }
        }
        self.retry_at = None;
    }
}

fn trim_eol(mut l: &[u8]) -> &[u8] {
    while let [rest @ .., b'\r' | b'\n'] = l {
        l = rest;
    }
    l
}

#[cfg(test)]
#[path = "rawlog_tests.rs"]
mod tests;
