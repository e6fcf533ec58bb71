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
mod tests {
    use super::*;

    /// A directory of this test's own under the temp dir, empty (not created).
    fn fresh_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap()
    }
    #[test]
    fn names_and_lines() {
        let t = crate::time::parse_iso(b"2026-12-13T09:17:54.123456Z").unwrap();
        assert_eq!(file_name(Input::Gyro, day_of(t)), "gyro-2026-12-13.log");
        assert_eq!(
            file_name(Input::Attitude, day_of(t)),
            "attitude-2026-12-13.log"
        );
        assert_eq!(trim_eol(b"$HEHDT,274.07,T*19\r\n"), b"$HEHDT,274.07,T*19");
        assert_eq!(named_file("sperry2", day_of(t)), "sperry2-2026-12-13.log");
    }

    /// Each input of several has its own file, by its name.
    #[test]
    fn several_inputs_each_log_under_their_names() {
        let d = fresh_dir("gyrofix-rawlog-named");
        let rt = runtime();
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let log = RawLog::start_named(
            d.clone(),
            Duration::ZERO,
            &names(&["sperry", "anschutz"]),
            &names(&["seapath", "seapath2"]),
        );
        let t = crate::time::parse_iso(b"2026-12-13T09:00:00Z").unwrap();
        log.submit_unit(t, Input::Gyro, 1, b"$HEHDT,183.00,T*17".to_vec());
        log.submit_unit(t + 1, Input::Attitude, 1, b"$X".to_vec());
        log.submit_unit(t + 2, Input::Gyro, 0, b"$Y".to_vec());
        rt.block_on(log.shutdown(Duration::from_secs(5)));
        let read = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
        assert_eq!(
            read("anschutz-2026-12-13.log"),
            "2026-12-13T09:00:00.000000Z $HEHDT,183.00,T*17\n"
        );
        assert_eq!(
            read("seapath2-2026-12-13.log"),
            "2026-12-13T09:00:00.000001Z $X\n"
        );
        assert_eq!(
            read("sperry-2026-12-13.log"),
            "2026-12-13T09:00:00.000002Z $Y\n"
        );
        assert!(!d.join("seapath-2026-12-13.log").exists());
        std::fs::remove_dir_all(d).unwrap();
    }

    /// The first flush looks at the disk: the free space is published for the status, and the
    /// days left only once there is a write rate (10 min).
    #[test]
    fn the_free_space_is_published_after_the_first_flush() {
        let d = fresh_dir("gyrofix-rawlog-space");
        let rt = runtime();
        let log = RawLog::start(d.clone(), Duration::from_secs(86_400));
        assert_eq!(log.counters.available(), None);
        let t = crate::time::parse_iso(b"2026-12-13T11:15:35.400000Z").unwrap();
        log.submit(t, Input::Gyro, b"$HEHDT,183.00,T*17".to_vec());
        // Flushed within half a second; waited for generously, a loaded machine is slow.
        let until = Instant::now() + Duration::from_secs(30);
        while log.counters.available().is_none() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(50));
        }
        rt.block_on(log.shutdown(Duration::from_secs(5)));
        let free = log.counters.available().expect("looked at the disk");
        let now = super::disk_space::available(&d).unwrap();
        assert!(free.abs_diff(now) < 1 << 30, "{free} against {now}");
        assert_eq!(log.counters.left(), None);
        std::fs::remove_dir_all(d).unwrap();
    }

    /// A line is written when it reaches the OS, not when it is buffered: with the disk still
    /// full, a buffered line is lost with the flush, and must count as dropped.
    /// (A log file that is /dev/full: every write is buffered fine, every flush fails, ENOSPC.)
    #[test]
    fn lines_lost_with_a_buffer_the_disk_refused_count_as_dropped() {
        let d = fresh_dir("gyrofix-rawlog-full");
        std::fs::create_dir_all(&d).unwrap();
        let t = crate::time::parse_iso(b"2026-12-13T11:15:35.400000Z").unwrap();
        std::os::unix::fs::symlink("/dev/full", d.join(file_name(Input::Gyro, day_of(t)))).unwrap();
        let rt = runtime();
        let log = RawLog::start(d.clone(), Duration::ZERO);
        for i in 0..3 {
            log.submit(t + i * 50_000, Input::Gyro, b"$HEHDT,183.00,T*17".to_vec());
        }
        // Past the flush deadline: the flush has failed.
        std::thread::sleep(FLUSH_WITHIN + Duration::from_millis(500));
        assert_eq!(log.counters.written.load(Relaxed), 0);
        assert_eq!(log.counters.dropped.load(Relaxed), 3);
        rt.block_on(log.shutdown(Duration::from_secs(5)));
        std::fs::remove_dir_all(d).unwrap();
    }

    /// A file whose last line was cut short (a full disk mid-flush, a kill or a power loss) gets
    /// a line end before the next line is appended, or the first good sentence after it is glued
    /// to the fragment and lost to the replay.
    #[test]
    fn a_torn_last_line_is_ended_before_appending() {
        let d = fresh_dir("gyrofix-rawlog-torn");
        std::fs::create_dir_all(&d).unwrap();
        let file = d.join("gyro-2026-12-13.log");
        std::fs::write(
            &file,
            "2026-12-13T11:15:35.400000Z $HEHDT,183.00,T*17\n2026-12-13T11:15:35.464084Z",
        )
        .unwrap();
        let rt = runtime();
        rt.block_on(async {
            let log = RawLog::start(d.clone(), Duration::ZERO);
            let t = crate::time::parse_iso(b"2026-12-13T11:15:56.164229Z").unwrap();
            log.submit(t, Input::Gyro, b"$HEHDT,183.10,T*14".to_vec());
            assert!(log.shutdown(Duration::from_secs(5)).await);
        });
        assert_eq!(
            std::fs::read_to_string(&file).unwrap(),
            "2026-12-13T11:15:35.400000Z $HEHDT,183.00,T*17\n\
             2026-12-13T11:15:35.464084Z\n\
             2026-12-13T11:15:56.164229Z $HEHDT,183.10,T*14\n"
        );
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn writes_one_file_per_input_per_day_and_flushes_on_shutdown() {
        let d = fresh_dir("gyrofix-rawlog");
        let rt = runtime();
        rt.block_on(async {
            let log = RawLog::start(d.clone(), Duration::ZERO);
            let t = crate::time::parse_iso(b"2026-12-13T23:59:59.900000Z").unwrap();
            log.submit(t, Input::Gyro, b"$HEHDT,274.07,T*19".to_vec());
            log.submit(t + 200_000, Input::Gyro, b"$HEHDT,274.08,T*18".to_vec());
            log.submit(t + 300_000, Input::Attitude, b"$X".to_vec());
            assert!(log.shutdown(Duration::from_secs(5)).await);
        });
        let read = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
        assert_eq!(
            read("gyro-2026-12-13.log"),
            "2026-12-13T23:59:59.900000Z $HEHDT,274.07,T*19\n"
        );
        assert_eq!(
            read("gyro-2026-12-14.log"),
            "2026-12-14T00:00:00.100000Z $HEHDT,274.08,T*18\n"
        );
        assert_eq!(
            read("attitude-2026-12-14.log"),
            "2026-12-14T00:00:00.200000Z $X\n"
        );
        std::fs::remove_dir_all(d).unwrap();
    }

    /// A disk at the edge of full takes one write and refuses the next: one episode, reported
    /// once, until the writing has gone on for [`STEADY`], so that the journal does not flap.
    #[test]
    fn a_disk_at_the_edge_of_full_is_one_episode() {
        let d = fresh_dir("gyrofix-rawlog-edge");
        std::fs::create_dir_all(&d).unwrap();
        let t = crate::time::parse_iso(b"2026-12-13T09:00:00Z").unwrap();
        let path = d.join(file_name(Input::Gyro, day_of(t)));
        let real = d.join("real.log");
        let point = |to: &Path| {
            let _ = std::fs::remove_file(&path);
            std::os::unix::fs::symlink(to, &path).unwrap();
        };
        let counters = Arc::new(RawLogCounters::default());
        let mut w = Writer::new(
            d.clone(),
            counters.clone(),
            Duration::ZERO,
            vec!["gyro".into(), "attitude".into()],
        );
        let hdt = b"$HEHDT,183.00,T*17";
        // Each line opens the file anew, as after the failure that closed it: here the disk
        // takes it or not.
        let line = |w: &mut Writer, to: &Path| {
            point(to);
            w.files[0] = None;
            w.retry_at = None; // the retry is due
            w.write(t, 0, hdt);
            w.flush();
        };
        line(&mut w, Path::new("/dev/full"));
        let first = w.failing.clone().expect("failing").1;
        line(&mut w, &real);
        assert!(w.failing.is_some(), "one good flush is not the end of it");
        line(&mut w, Path::new("/dev/full"));
        assert_eq!(
            w.failing.as_ref().map(|f| f.1),
            Some(first),
            "the same episode"
        );
        line(&mut w, &real);
        assert!(w.failing.is_some());
        w.ok_since = Some(Instant::now() - STEADY);
        line(&mut w, &real);
        assert!(w.failing.is_none(), "steady for STEADY: writing again");
        assert_eq!(std::fs::read_to_string(&real).unwrap().lines().count(), 3);
        std::fs::remove_dir_all(d).unwrap();
    }

    /// SIGHUP while the channel is full of lines (a slow disk): the reopen must not be lost, or
    /// the writer goes on into the file logrotate moved away. Here the channel holds one line and
    /// the reopen asked for finds it full.
    #[test]
    fn a_reopen_asked_for_while_the_channel_is_full_is_not_lost() {
        let d = fresh_dir("gyrofix-rawlog-hup");
        let t = crate::time::parse_iso(b"2026-12-13T09:00:00Z").unwrap();
        let counters = Arc::new(RawLogCounters::default());
        let (tx, rx) = mpsc::sync_channel(1);
        let log = RawLog {
            tx: tx.clone(),
            gyros: 1,
            counters: counters.clone(),
        };
        let mut w = Writer::new(
            d.clone(),
            counters.clone(),
            Duration::ZERO,
            vec!["gyro".into(), "attitude".into()],
        );
        let hdt = b"$HEHDT,183.00,T*17".to_vec();
        w.write(t, 0, &hdt);
        w.flush();
        let path = d.join(file_name(Input::Gyro, day_of(t)));
        std::fs::rename(&path, d.join("rotated.log")).unwrap(); // logrotate
        log.submit(t + 1, Input::Gyro, hdt.clone());
        log.reopen(); // the channel is full: only the flag gets through
        drop((log, tx));
        w.run(rx);
        let read = |p: &Path| std::fs::read_to_string(p).unwrap().lines().count();
        assert_eq!(read(&d.join("rotated.log")), 1);
        assert_eq!(
            read(&path),
            1,
            "the line after SIGHUP went into the rotated file"
        );
        std::fs::remove_dir_all(d).unwrap();
    }
}
