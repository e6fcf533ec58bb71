//! Test harness for the daemon: real pseudo-terminals (openpty) for the serial lines, the real
//! `gyrofix` binary, a feeder thread that plays a gyro and an Ashtech attitude receiver, and
//! readers that collect what comes out. It carries tests/common inside it (the sentence
//! builders, the scratch directory, polling) and re-exports what it needs of it, because
//! benches/latency.rs includes this module by path, alone: a test binary declares only
//! `mod daemon_support;` and imports `daemon_support::*`.
#![allow(dead_code)]

pub mod in_process;
pub mod rig;
#[allow(unused_imports)]
pub use in_process::*;
#[allow(unused_imports)]
pub use rig::*;

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::pty::openpty;
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::SeqCst};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub const GYRO_HZ: f64 = 20.0;
/// GPS heading minus gyro heading that the feeder plays: the correction the daemon must find.
pub const TRUE_CORRECTION: f64 = 1.5;

#[path = "../common/mod.rs"]
pub mod common;

#[allow(unused_imports)]
pub use common::{checksum, find_tool, hdt, nmea, require_tool, wait_until, Scratch};

/// What the played Ashtech receiver sends after the heading: pitch, roll, MRMS, BRMS, then the
/// reacquisition flag, good (0).
const ATT_TAIL: &str = "0.0390,-0.9052,0.0024,0.0144,0";

/// The Ashtech `$PASHR,ATT` record (no line end) the played receiver sends `t` s into a run: time
/// of week 300000 + `t`, GPS heading `heading`, the rest fixed and good.
pub fn att(t: f64, heading: f64) -> String {
    common::pashr_att(&format!("{:.4}", 300_000.0 + t), heading, ATT_TAIL)
}

/// GPS time of week now, seconds, less 50 ms: what a receiver stamps on the record it sends now
/// (the PC's clock is the GPS's here, so the daemon measures a 50-ms latency and no clock fault).
pub fn tow_now() -> f64 {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64;
    let week = 7 * 86_400 * 1_000_000;
    gyrofix::time::gps_micros(now - 50_000).rem_euclid(week) as f64 / 1e6
}

/// The played receiver's record sent now: stamped with [`tow_now`], GPS heading `heading`.
pub fn att_now(heading: f64) -> String {
    common::pashr_att(&format!("{:.4}", tow_now()), heading, ATT_TAIL)
}

/// The same receiver's record at time of week `tow` while it reacquires its ambiguities (flag 1).
pub fn att_reacquiring(tow: f64, heading: f64) -> String {
    common::pashr_att(
        &format!("{tow:.4}"),
        heading,
        "0.0390,-0.9052,0.0024,0.0144,1",
    )
}

/// A valid heading sentence we emitted: (talker, type, heading).
pub fn parse_heading(s: &str) -> Option<(String, String, f64)> {
    let body = s.strip_prefix('$')?;
    let (body, cs) = body.rsplit_once('*')?;
    let want = checksum(body);
    if cs.len() != 2 || u8::from_str_radix(cs, 16).ok()? != want || cs != cs.to_uppercase() {
        return None;
    }
    let mut f = body.split(',');
    let addr = f.next()?;
    if addr.len() != 5 {
        return None;
    }
    let h: f64 = f.next()?.parse().ok()?;
    if !(0.0..360.0).contains(&h) {
        return None;
    }
    Some((addr[..2].to_string(), addr[2..].to_string(), h))
}

/// The gyro heading the feeder plays at `t` seconds: a slow sinusoidal yaw, well under the
/// engine's turn-rate limit.
pub fn gyro_heading(t: f64) -> f64 {
    (100.0 + 5.0 * (t * std::f64::consts::TAU / 60.0).sin()).rem_euclid(360.0)
}

/// One pseudo-terminal, its slave reachable through a symlink (like /dev/serial/by-id/...).
pub struct Pty {
    pub master: File,
    _slave: OwnedFd,
    pub link: PathBuf,
    /// Tells this pty's reader threads to close their copies of the master.
    unplugged: Arc<AtomicBool>,
    /// This pty's reader threads still holding a copy of the master.
    readers: Arc<AtomicUsize>,
}

impl Pty {
    pub fn new(link: &Path) -> Pty {
        let p = openpty(None, None).expect("openpty");
        // openpty(3) does not set close-on-exec: without it the daemon we spawn would inherit the
        // master, and closing ours would never hang the line up.
        for fd in [p.master.as_raw_fd(), p.slave.as_raw_fd()] {
            fcntl(fd, FcntlArg::F_SETFD(nix::fcntl::FdFlag::FD_CLOEXEC)).unwrap();
        }
        let mut t = tcgetattr(p.slave.as_fd()).expect("tcgetattr");
        cfmakeraw(&mut t);
        tcsetattr(p.slave.as_fd(), SetArg::TCSANOW, &t).expect("tcsetattr");
        let name = nix::unistd::ttyname(p.slave.as_fd()).expect("ttyname");
        let _ = std::fs::remove_file(link);
        std::os::unix::fs::symlink(&name, link).expect("symlink");
        Pty {
            master: File::from(p.master),
            _slave: p.slave,
            link: link.to_owned(),
            unplugged: Arc::default(),
            readers: Arc::default(),
        }
    }

    /// Writes from the test never block (a pty whose reader is gone just refuses).
    pub fn nonblocking(self) -> Pty {
        let fd = self.master.as_raw_fd();
        let fl = OFlag::from_bits_truncate(fcntl(fd, FcntlArg::F_GETFL).unwrap());
        fcntl(fd, FcntlArg::F_SETFL(fl | OFlag::O_NONBLOCK)).unwrap();
        self
    }

    /// Suspends output on the line (as XOFF would): whoever writes to the slave blocks.
    pub fn stop_output(&self) {
        nix::sys::termios::tcflow(self._slave.as_fd(), nix::sys::termios::FlowArg::TCOOFF)
            .expect("tcflow");
    }

    /// The adapter is pulled: the device path disappears and the line hangs up.
    pub fn unplug(self) {
        let _ = std::fs::remove_file(&self.link);
        self.unplugged.store(true, SeqCst);
        // The readers poll the flag every 100 ms and close their copies of the master; the line
        // hangs up once the last copy (this one, dropped on return) is closed.
        assert!(
            wait_until(Duration::from_secs(10), || self.readers.load(SeqCst) == 0),
            "the pty's readers did not close the master"
        );
    }

    /// Collects the lines written to the slave side (what the daemon sends).
    pub fn reader(&self) -> Lines {
        let f = self.master.try_clone().expect("dup");
        let stop = self.unplugged.clone();
        let readers = self.readers.clone();
        readers.fetch_add(1, SeqCst);
        let lines = Lines::default();
        let l = lines.clone();
        std::thread::spawn(move || {
            use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
            let mut buf = [0u8; 4096];
            let mut cur = Vec::new();
            let mut r = &f;
            while !stop.load(SeqCst) {
                let mut fds = [PollFd::new(f.as_fd(), PollFlags::POLLIN)];
                if !matches!(poll(&mut fds, PollTimeout::from(100u16)), Ok(n) if n > 0) {
                    continue;
                }
                match r.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => l.push_bytes(&buf[..n], &mut cur),
                    Err(_) => std::thread::sleep(Duration::from_millis(20)),
                }
            }
            drop(f);
            readers.fetch_sub(1, SeqCst);
        });
        lines
    }
}

/// Lines read from a stream, with the instant each arrived.
#[derive(Clone, Default)]
pub struct Lines(pub Arc<Mutex<Vec<(Instant, String)>>>);

impl Lines {
    pub fn spawn(mut r: impl Read + Send + 'static) -> Lines {
        let lines = Lines::default();
        let l = lines.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            let mut cur = Vec::new();
            loop {
                match r.read(&mut buf) {
                    Ok(0) => return,
                    Ok(n) => l.push_bytes(&buf[..n], &mut cur),
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(_) => std::thread::sleep(Duration::from_millis(20)),
                }
            }
        });
        lines
    }

    fn push_bytes(&self, bytes: &[u8], cur: &mut Vec<u8>) {
        for &b in bytes {
            if b == b'\n' {
                let s = String::from_utf8_lossy(cur)
                    .trim_end_matches('\r')
                    .to_string();
                self.0.lock().unwrap().push((Instant::now(), s));
                cur.clear();
            } else {
                cur.push(b);
            }
        }
    }

    pub fn len(&self) -> usize {
        self.0.lock().unwrap().len()
    }

    pub fn all(&self) -> Vec<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .map(|(_, s)| s.clone())
            .collect()
    }

    pub fn since(&self, t: Instant) -> Vec<String> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, _)| *at >= t)
            .map(|(_, s)| s.clone())
            .collect()
    }

    pub fn first_after(&self, t: Instant) -> Option<Instant> {
        self.0
            .lock()
            .unwrap()
            .iter()
            .find(|(at, _)| *at >= t)
            .map(|(at, _)| *at)
    }
}

/// Plays a gyro at 20 Hz and an Ashtech ATT receiver at 10 Hz whose heading is the gyro's plus
/// [`TRUE_CORRECTION`], into pty masters that may be swapped (unplug, replug) at any time.
pub struct Feeder {
    pub gyro: Arc<Mutex<Option<File>>>,
    pub attitude: Arc<Mutex<Option<File>>>,
    pub gyro_sent: Arc<AtomicU64>,
    pub attitude_sent: Arc<AtomicU64>,
    /// Bytes injected before the next gyro / attitude sentence (garbage tests).
    pub gyro_extra: Arc<Mutex<Vec<u8>>>,
    pub attitude_extra: Arc<Mutex<Vec<u8>>>,
    /// While false the attitude receiver is silent (a GPS dropout).
    pub attitude_on: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Feeder {
    pub fn start(gyro: Option<File>, attitude: Option<File>) -> Feeder {
        Feeder::start_with(gyro, attitude, gyro_heading)
    }

    /// With the gyro heading as a function of seconds since the start.
    pub fn start_with(
        gyro: Option<File>,
        attitude: Option<File>,
        heading: fn(f64) -> f64,
    ) -> Feeder {
        let mut f = Feeder {
            gyro: Arc::new(Mutex::new(gyro)),
            attitude: Arc::new(Mutex::new(attitude)),
            gyro_sent: Arc::default(),
            attitude_sent: Arc::default(),
            gyro_extra: Arc::default(),
            attitude_extra: Arc::default(),
            attitude_on: Arc::new(AtomicBool::new(true)),
            stop: Arc::default(),
            thread: None,
        };
        let (g, a, gs, as_, ge, ae, on, stop) = (
            f.gyro.clone(),
            f.attitude.clone(),
            f.gyro_sent.clone(),
            f.attitude_sent.clone(),
            f.gyro_extra.clone(),
            f.attitude_extra.clone(),
            f.attitude_on.clone(),
            f.stop.clone(),
        );
        let thread = std::thread::spawn(move || {
            let start = Instant::now();
            let period = Duration::from_secs_f64(1.0 / GYRO_HZ);
            let mut n: u64 = 0;
            while !stop.load(SeqCst) {
                let t = n as f64 / GYRO_HZ;
                let h = heading(t);
                let mut extra = std::mem::take(&mut *ge.lock().unwrap());
                extra.extend_from_slice(format!("{}\r\n", hdt("HE", h)).as_bytes());
                if let Some(m) = g.lock().unwrap().as_mut() {
                    if m.write_all(&extra).is_ok() {
                        gs.fetch_add(1, SeqCst);
                    }
                }
                if n % 2 == 0 && on.load(SeqCst) {
                    let gh = (h + TRUE_CORRECTION).rem_euclid(360.0);
                    let mut extra = std::mem::take(&mut *ae.lock().unwrap());
                    extra.extend_from_slice(format!("{}\r\n", att_now(gh)).as_bytes());
                    if let Some(m) = a.lock().unwrap().as_mut() {
                        if m.write_all(&extra).is_ok() {
                            as_.fetch_add(1, SeqCst);
                        }
                    }
                }
                n += 1;
                // The instruments' own pace: 20 Hz, on a schedule that does not drift.
                let next = start + period * n as u32;
                if let Some(d) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
            }
        });
        f.thread = Some(thread);
        f
    }

    pub fn stop(&mut self) {
        self.stop.store(true, SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Feeder {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The test configuration: short steps, so a correction exists within seconds.
pub fn config(dir: &Path, outputs: &str) -> String {
    format!(
        r#"[gyro]
port = "{d}/gyro"
timeout = "3s"

[attitude]
port = "{d}/att"
format = "ashtech"
timeout = "3s"

[correction]
step = "2s"
min_pairs = 5
gps_window = "10s"
lag = "0s"

[policy]
stale_after = "2s"
# These tests watch the output stop when the gyro does; the backup has tests of its own.
backup = "none"

[log]
dir = "{d}/log"

[state]
path = "{d}/state/state.toml"
interval = "1s"

[status]
socket = "{d}/status.sock"

{outputs}
"#,
        d = dir.display()
    )
}

/// The real `gyrofix run` binary.
pub struct Daemon {
    pub child: Child,
    pub stderr: PathBuf,
}

impl Daemon {
    pub fn start(config: &Path, stderr: &Path) -> Daemon {
        Daemon::start_with(config, stderr, &[])
    }

    pub fn start_with(config: &Path, stderr: &Path, env: &[(&str, &str)]) -> Daemon {
        let mut c = Command::new(env!("CARGO_BIN_EXE_gyrofix"));
        c.arg("run").arg("--config").arg(config);
        c.env_remove("NOTIFY_SOCKET")
            .env_remove("JOURNAL_STREAM")
            .env("RUST_LOG", "info");
        for (k, v) in env {
            c.env(k, v);
        }
        let stdout = File::create(stderr.with_extension("stdout")).unwrap();
        c.stdin(Stdio::null())
            .stdout(stdout)
            .stderr(File::create(stderr).unwrap());
        Daemon {
            child: c.spawn().expect("spawn gyrofix"),
            stderr: stderr.to_owned(),
        }
    }

    /// What the daemon wrote to its stdout (a `kind = "stdout"` output).
    pub fn stdout(&self) -> String {
        std::fs::read_to_string(self.stderr.with_extension("stdout")).unwrap_or_default()
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// Sends `sig` to the daemon: SIGHUP to reopen the raw logs, SIGTERM to stop it.
    pub fn signal(&self, sig: nix::sys::signal::Signal) {
        nix::sys::signal::kill(nix::unistd::Pid::from_raw(self.child.id() as i32), sig).unwrap();
    }

    /// SIGTERM; returns the exit status and how long the exit took.
    pub fn term(&mut self) -> (ExitStatus, Duration) {
        let t = Instant::now();
        self.signal(nix::sys::signal::SIGTERM);
        let st = wait_timeout(&mut self.child, Duration::from_secs(20))
            .expect("gyrofix did not exit after SIGTERM");
        (st, t.elapsed())
    }

    /// The end of a test that stops the daemon the way systemd does: SIGTERM, and the exit must be
    /// clean (status 0). Returns the daemon's log, for the checks of what it said on the way.
    #[track_caller]
    pub fn term_ok(&mut self) -> String {
        let (status, _) = self.term();
        let log = self.log();
        assert!(status.success(), "exit {status:?}: {log}");
        log
    }

    /// Checks that the daemon started is still running: it neither died nor exited on its own
    /// along the way (a supervisor would have restarted it).
    #[track_caller]
    pub fn assert_running(&mut self) {
        assert!(
            self.child.try_wait().unwrap().is_none(),
            "the daemon restarted or died: {}",
            self.log()
        );
    }

    /// Waits up to `timeout` until the daemon's log satisfies `ok` (it has opened a line, has
    /// reported a fault); fails the test with `what` and the log if it never does.
    #[track_caller]
    pub fn wait_for_log(&self, timeout: Duration, what: &str, ok: impl Fn(&str) -> bool) {
        assert!(
            wait_until(timeout, || ok(&self.log())),
            "{what}: {}",
            self.log()
        );
    }

    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

pub fn wait_timeout(c: &mut Child, d: Duration) -> Option<ExitStatus> {
    let end = Instant::now() + d;
    while Instant::now() < end {
        if let Ok(Some(s)) = c.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

/// The corrections (emitted − gyro, wrapped) in a list of our HDT sentences, for a gyro played by
/// [`gyro_heading`]: we cannot know which gyro sentence each one answers, so this returns the
/// corrected headings only.
pub fn headings(lines: &[String]) -> Vec<f64> {
    lines
        .iter()
        .filter_map(|l| parse_heading(l))
        .map(|(_, _, h)| h)
        .collect()
}

pub fn wrap180(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}
