//! A daemon test's rig: a scratch directory with the gyro and attitude ptys and the test
//! configuration, the real binary started on it, and the checks on what it said and wrote.

use super::*;
use gyrofix::daemon::status::Snapshot;
use gyrofix::engine::EngineState;
use std::path::{Path, PathBuf};
use std::time::Duration;

pub const SERIAL_OUT: &str = "[[output]]\nkind = \"serial\"\nport = \"{d}/out\"\n";

pub fn serial_out(dir: &Path, name: &str, extra: &str) -> String {
    format!(
        "[[output]]\nkind = \"serial\"\nport = \"{}/{name}\"\n{extra}\n",
        dir.display()
    )
}

pub fn logs(dir: &Path, which: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("log"))
        .map(|r| r.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    v.retain(|p| {
        p.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(&format!("{which}-"))
    });
    v.sort();
    v
}

pub fn count_lines(paths: &[PathBuf]) -> usize {
    paths
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap().lines().count())
        .sum()
}

/// One test's instruments and configuration: a scratch directory `{d}`, the gyro and attitude
/// ptys at `{d}/gyro` and `{d}/att`, and `{d}/gyrofix.toml`, the test configuration for those
/// lines with the given outputs.
pub struct Rig {
    pub dir: Scratch,
    pub gyro: Option<Pty>,
    pub att: Option<Pty>,
    pub cfg: PathBuf,
}

/// One of the rig's two input lines.
#[derive(Clone, Copy)]
pub enum Instrument {
    Gyro,
    Attitude,
}

impl Rig {
    /// `outputs`: the `[[output]]` tables, `{d}` standing for the scratch directory.
    pub fn new(name: &str, outputs: &str) -> Rig {
        let dir = Scratch::new(name);
        let gyro = Pty::new(&dir.path("gyro")).nonblocking();
        let att = Pty::new(&dir.path("att")).nonblocking();
        let cfg = dir.path("gyrofix.toml");
        std::fs::write(
            &cfg,
            config(
                &dir.0,
                &outputs.replace("{d}", &dir.0.display().to_string()),
            ),
        )
        .unwrap();
        Rig {
            dir,
            gyro: Some(gyro),
            att: Some(att),
            cfg,
        }
    }

    /// Rewrites the configuration file (before the daemon starts). The edit must change it, so a
    /// test never runs on the plain configuration believing it edited it.
    #[track_caller]
    pub fn edit_config(&self, edit: impl FnOnce(String) -> String) {
        let old = std::fs::read_to_string(&self.cfg).unwrap();
        let new = edit(old.clone());
        assert_ne!(new, old, "the edit left the configuration as it was");
        std::fs::write(&self.cfg, new).unwrap();
    }

    /// The serial output port `{d}/out` that [`SERIAL_OUT`] configures, and a reader of what the
    /// daemon writes to it. Keep the pty for as long as the output should stay plugged in.
    pub fn output(&self) -> (Pty, Lines) {
        let out = Pty::new(&self.dir.path("out"));
        let lines = out.reader();
        (out, lines)
    }

    /// The adapter of `which` is pulled: the feeder stops playing into it, its device path
    /// disappears and the line hangs up.
    pub fn unplug(&mut self, which: Instrument, feeder: &Feeder) {
        let (pty, played) = match which {
            Instrument::Gyro => (&mut self.gyro, &feeder.gyro),
            Instrument::Attitude => (&mut self.att, &feeder.attitude),
        };
        *played.lock().unwrap() = None;
        pty.take().expect("not plugged in").unplug();
    }

    /// A new adapter for `which` appears at the same device path, and the feeder plays into it.
    pub fn plug(&mut self, which: Instrument, feeder: &Feeder) {
        let (pty, played, name) = match which {
            Instrument::Gyro => (&mut self.gyro, &feeder.gyro, "gyro"),
            Instrument::Attitude => (&mut self.att, &feeder.attitude, "att"),
        };
        let p = Pty::new(&self.dir.path(name)).nonblocking();
        *played.lock().unwrap() = Some(p.master.try_clone().unwrap());
        *pty = Some(p);
    }

    /// A [`Feeder`] playing into the ptys plugged in.
    pub fn feeder(&self) -> Feeder {
        self.feeder_with(gyro_heading)
    }

    /// The same, the gyro heading `h` of the seconds since the start.
    pub fn feeder_with(&self, h: fn(f64) -> f64) -> Feeder {
        Feeder::start_with(
            self.gyro.as_ref().map(|p| p.master.try_clone().unwrap()),
            self.att.as_ref().map(|p| p.master.try_clone().unwrap()),
            h,
        )
    }

    /// The daemon, once it has opened both input lines. What waits on a line before the open is
    /// discarded (as on a real line nobody listened to), so a test that counts every line sent
    /// starts its feeder after this.
    pub fn daemon_listening(&self) -> Daemon {
        let d = self.daemon();
        d.wait_for_log(
            Duration::from_secs(10),
            "the daemon never opened both input lines",
            |log| log.matches("open line=").count() >= 2,
        );
        d
    }

    /// The daemon on this configuration, started now, with a log file of its own (the kill -9
    /// test starts two on one rig, and the first one's log must survive the second).
    pub fn daemon(&self) -> Daemon {
        static STARTED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = STARTED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Daemon::start(&self.cfg, &self.dir.path(&format!("stderr-{n}.log")))
    }
}

/// What `gyrofix status --json` answers, or None while the daemon does not (yet) answer.
pub fn snapshot(rig: &Rig) -> Option<Snapshot> {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("status")
        .arg("--json")
        .arg("--socket")
        .arg(rig.dir.path("status.sock"))
        .output()
        .unwrap();
    if !out.status.success() {
        return None;
    }
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

/// Asks `gyrofix status` until its answer satisfies `ok` or `timeout` passes. `Ok`: the answer
/// that did; `Err`: the last one seen, `{:?}`-formatted for the message (`None`: the daemon never
/// answered).
pub fn poll_status(
    rig: &Rig,
    timeout: Duration,
    mut ok: impl FnMut(&Snapshot) -> bool,
) -> Result<Snapshot, String> {
    let mut last = None;
    if wait_until(timeout, || {
        last = snapshot(rig);
        last.as_ref().is_some_and(&mut ok)
    }) {
        Ok(last.unwrap())
    } else {
        Err(format!("{last:?}"))
    }
}

/// The line `name` (`gyro`, `attitude`) in a status answer.
pub fn input_snapshot<'a>(
    s: &'a Snapshot,
    name: &str,
) -> &'a gyrofix::daemon::status::InputSnapshot {
    s.inputs
        .iter()
        .find(|i| i.name == name)
        .unwrap_or_else(|| panic!("no input {name}: {s:?}"))
}

/// Waits (up to 30 s) until at least `n` lines have come out on `lines`; fails the test with
/// `what` and the daemon's log otherwise.
#[track_caller]
pub fn wait_for_output(lines: &Lines, n: usize, d: &Daemon, what: &str) {
    assert!(
        wait_until(Duration::from_secs(30), || lines.len() >= n),
        "{what} ({} of {n} lines): {}",
        lines.len(),
        d.log()
    );
}

/// Checks that every line is a valid `$HEHDT` sentence with a heading the feeder's gyro
/// (100° ± 5°) plus a correction of a few degrees can give.
#[track_caller]
pub fn assert_corrected_hdt(lines: &[String]) {
    for l in lines {
        let (talker, kind, h) =
            parse_heading(l).unwrap_or_else(|| panic!("bad output sentence {l:?}"));
        assert_eq!((talker.as_str(), kind.as_str()), ("HE", "HDT"), "{l}");
        assert!((90.0..110.0).contains(&h), "{l}");
    }
}

/// How many lines of the daemon's `log` say `what` about the input line `line` (`line="gyro"`).
pub fn log_count(log: &str, what: &str, line: &str) -> usize {
    let line = format!("line=\"{line}\"");
    log.lines()
        .filter(|l| l.contains(what) && l.contains(&line))
        .count()
}

/// The status line the daemon logs as it exits, with every counter.
#[track_caller]
pub fn final_status(log: &str) -> &str {
    log.lines()
        .find(|l| l.contains("final status"))
        .unwrap_or_else(|| panic!("no final status in the log: {log}"))
}

/// The engine state saved in `dir`, if there is one and it parses (not, say, half written).
pub fn try_saved_state(dir: &Path) -> Option<EngineState> {
    toml::from_str(&std::fs::read_to_string(dir.join("state/state.toml")).ok()?).ok()
}

/// Now on the system clock, in µs since the epoch (as the state's `saved_at`).
pub fn utc_now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64
}

/// The engine state saved in `dir` (the test configuration's `state/state.toml`), which must
/// parse.
pub fn saved_state(dir: &Path) -> EngineState {
    toml::from_str(&std::fs::read_to_string(dir.join("state/state.toml")).unwrap())
        .expect("state file parses")
}

pub fn steady(_t: f64) -> f64 {
    100.0
}
