//! Shared helpers for the integration tests: sentences built with an independent checksum, a
//! scratch directory that removes itself, the tools a test needs, polling for a state, and a
//! driver that feeds timed lines through the engine. The daemon's harness (tests/daemon_support)
//! includes this module itself (as `daemon_support::common`).
#![allow(dead_code)]

pub mod alloc;

use gyrofix::config::Config;
use gyrofix::engine::{Corrected, Engine, Input};
use gyrofix::time::Micros;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::{Duration, Instant};

/// The NMEA checksum of `body` (what goes between `$` and `*`), computed here, not by the crate
/// under test.
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0u8, |a, b| a ^ b)
}

/// `$` + body + `*hh`.
pub fn nmea(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body))
}

/// An HDT sentence (no line end) from `talker`, the heading to the hundredth: what a gyro
/// (`HE`) sends, and what the daemon writes in the HDT format.
pub fn hdt(talker: &str, h: f64) -> String {
    nmea(&format!("{talker}HDT,{h:.2},T"))
}

/// An Ashtech `$PASHR,ATT` record (no line end): the time of week as written, the heading to
/// four decimals, then `tail` as written (pitch, roll, MRMS, BRMS, reacquisition flag).
pub fn pashr_att(tow: &str, heading: f64, tail: &str) -> String {
    nmea(&format!("PASHR,ATT,{tow},{heading:.4},{tail}"))
}

/// A good Ashtech attitude record.
pub fn att(h: f64) -> String {
    pashr_att(
        "100000.0",
        gyrofix::angle::wrap360(h),
        "0.5000,-1.2000,0.0020,0.0150,0",
    )
}

/// An Ashtech record with the reacquisition flag set.
pub fn att_bad(h: f64) -> String {
    pashr_att("100000.0", h, "0.5000,-1.2000,0.0020,5.0000,1")
}

/// A scratch directory, made empty at the start and removed when dropped, unless the test
/// failed (what it left is the evidence) or `GYROFIX_KEEP_TEST_DIRS` is set.
pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Scratch {
        static N: AtomicUsize = AtomicUsize::new(0);
        let n = N.fetch_add(1, Relaxed);
        let p =
            std::env::temp_dir().join(format!("gyrofix-test-{name}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Scratch(p)
    }

    pub fn path(&self, s: &str) -> PathBuf {
        self.0.join(s)
    }
}

/// The directory itself, so that a test writes `dir.join(..)`, `&dir`, `dir.display()`.
impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for Scratch {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() && std::env::var_os("GYROFIX_KEEP_TEST_DIRS").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Where `name` is on the PATH, if it is.
pub fn find_tool(name: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// The path of the tool `name` a test runs; a test never skips for a missing tool, it fails
/// with one line naming the package that has it.
#[track_caller]
pub fn require_tool(name: &str, package: &str) -> PathBuf {
    find_tool(name).unwrap_or_else(|| panic!("{name} not found: apt-get install {package}"))
}

/// Polls `f` until it holds or `d` passes; true if it held. The deadline only bounds a failure:
/// make it generous (a loaded CI machine is slow), the wait ends as soon as `f` holds.
pub fn wait_until(d: Duration, mut f: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + d;
    while Instant::now() < end {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    f()
}

pub const S: Micros = 1_000_000;
/// 1992-11-29T00:00:00Z, the paper's day 334.
pub const DAY334: Micros = 722_995_200 * S;

pub struct Drive {
    pub engine: Engine,
    pub out: Vec<Corrected>,
}

impl Drive {
    pub fn new(cfg: &Config) -> Self {
        Drive {
            engine: Engine::new(&cfg.engine_params()),
            out: Vec::new(),
        }
    }

    pub fn gyro(&mut self, t: Micros, line: &str) -> Option<Corrected> {
        let c = self.engine.handle(t, Input::Gyro, line.as_bytes());
        if let Some(c) = c {
            self.out.push(c);
        }
        c
    }

    pub fn attitude(&mut self, t: Micros, line: &str) {
        assert!(self
            .engine
            .handle(t, Input::Attitude, line.as_bytes())
            .is_none());
    }

    pub fn last(&self) -> Corrected {
        *self.out.last().expect("a corrected heading")
    }
}

/// Runs a ship for `secs` seconds from `t0`: gyro at 10 Hz reading `true − correction(true)`
/// (so that GPS − gyro is `correction`), GPS at 2 Hz reading the true heading while `gps(t)` says
/// it is there.
pub fn sail(
    d: &mut Drive,
    t0: Micros,
    secs: f64,
    heading: &dyn Fn(f64) -> f64,
    correction: &dyn Fn(f64) -> f64,
    gps: &dyn Fn(f64) -> bool,
) -> Micros {
    let n = (secs * 10.0) as i64;
    for i in 0..n {
        let ts = i as f64 / 10.0;
        let t = t0 + i * S / 10;
        let truth = heading(ts);
        let g = gyrofix::angle::wrap360(truth - correction(truth));
        d.gyro(t, &hdt("HE", (g * 100.0).round() / 100.0));
        if i % 5 == 2 && gps(ts) {
            d.attitude(t + 30_000, &att(truth));
        }
    }
    t0 + n * S / 10
}

/// Runs `cmd` to the end and returns its output, failing the test with the command's stderr if
/// it did not succeed.
pub fn run_ok(cmd: &mut std::process::Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
