//! Reports for the report tests: `gyrofix report` through the real binary on simulated logs and
//! on the NBP1406 logs cut to start mid-minute, and the Chromium to render them with.
#![allow(dead_code)]

use crate::common;
pub use crate::web_support::headless;
use gyrofix::cli::simulate::write_run;
use gyrofix::sim::{Scenario, SimConfig};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Six hours of the box (two legs and a turn, GPS gaps) as raw logs, reported into `out`.
pub fn report(dir: &Path) -> PathBuf {
    let sim = dir.join("sim");
    write_run(
        SimConfig {
            scenario: Scenario::Box,
            hours: 6.0,
            gyro_lag_s: 0.0,
            ..SimConfig::default()
        },
        &sim,
    )
    .unwrap();
    report_of(
        dir,
        "report",
        &sim.join("gyro.log"),
        &sim.join("attitude.log"),
    )
}

/// Chromium under any of its names, or the test fails naming Debian's package.
pub fn chromium() -> PathBuf {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find_map(common::find_tool)
        .unwrap_or_else(|| common::require_tool("chromium", "chromium"))
}

/// `gyrofix report` on `gyro` and `attitude` into `dir/name`.
pub fn report_of(dir: &Path, name: &str, gyro: &Path, attitude: &Path) -> PathBuf {
    let out = dir.join(name);
    let r = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("report")
        .arg("--gyro")
        .arg(gyro)
        .arg("--attitude")
        .arg(attitude)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    out
}

/// Two hours of the box from 23:39:49, as the daemon's own logs start: mid-minute, and across
/// midnight into the paper's day 334.
pub fn report_mid_minute(dir: &Path) -> PathBuf {
    let sim = dir.join("sim-mid");
    write_run(
        SimConfig {
            scenario: Scenario::Box,
            hours: 2.0,
            start: gyrofix::sim::PAPER_DAY_334 - (20 * 60 + 11) * 1_000_000,
            ..SimConfig::default()
        },
        &sim,
    )
    .unwrap();
    report_of(
        dir,
        "report-mid",
        &sim.join("gyro.log"),
        &sim.join("attitude.log"),
    )
}

/// The NBP1406 logs cut to start at 00:03:17 (an odd second), reported.
pub fn report_nbp1406_cut(dir: &Path) -> PathBuf {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nbp1406"));
    let cut = |name: &str| {
        let text = std::fs::read_to_string(src.join(name)).unwrap();
        let kept: String = text
            .lines()
            .filter(|l| l.get(..19).is_some_and(|t| t >= "2014-08-01T00:03:17"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(kept.starts_with("2014-08-01T00:03:17"), "{name}");
        let p = dir.join(name);
        std::fs::write(&p, kept).unwrap();
        p
    };
    let gyro = cut("NBP1406_gyr1-2014-08-01");
    let att = cut("NBP1406_s330-2014-08-01");
    report_of(dir, "report-nbp", &gyro, &att)
}
