//! `gyrofix demo` through the real binary, and the scenarios through the pure engine after the
//! demo's warm-up: the corrected heading beats the raw gyro by a wide margin everywhere, and
//! beats holding the last correction inside the GPS gaps where the ship changes course.

use gyrofix::demo::{self, Plan};
use gyrofix::engine::Engine;
use gyrofix::sim::Scenario;
use std::process::Command;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gyrofix-test-demo-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A short demo in a debug build: runs the daemon's pipeline, ends by itself, exits 0, prints
/// the table, and every gyro line got exactly one corrected sentence.
#[test]
fn demo_runs_through_the_binary_and_prints_the_table() {
    let dir = scratch("bin");
    let out = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args([
            "demo",
            "--hours",
            "0.5",
            "--warmup-hours",
            "6",
            "--scenario",
            "box",
        ])
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("run gyrofix demo");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stdout:\n{stdout}\nstderr:\n{stderr}");
    for row in [
        "raw gyro",
        "gyrofix",
        "GPS present",
        "inside GPS gaps",
        "holding the last correction",
    ] {
        assert!(stdout.contains(row), "no row {row:?}:\n{stdout}");
    }
    assert!(stderr.contains("warm-up (not scored)"), "{stderr}");
    assert!(
        stderr.contains("every well-formed gyro line got exactly one corrected sentence"),
        "{stderr}"
    );
    // Half an hour at 5 Hz, the raw logs of the daemon, its state and the summary.
    assert!(stderr.contains("9000 gyro lines"), "{stderr}");
    assert!(dir.join("summary.txt").exists());
    assert!(dir.join("state/state.toml").exists());
    let raw: Vec<_> = std::fs::read_dir(dir.join("raw")).unwrap().collect();
    assert_eq!(raw.len(), 2, "{raw:?}");
    // The corrected heading is far better than the raw gyro (about 3° off on the box).
    let rms = |name: &str| -> f64 {
        let line = stdout.lines().find(|l| l.starts_with(name)).unwrap();
        line.split_whitespace()
            .rev()
            .nth(3)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(rms("raw gyro") > 1.0, "{stdout}");
    assert!(rms("gyrofix") < 0.2, "{stdout}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_arguments_are_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(["demo", "--scenario", "grid"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let out = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(["demo", "--hours", "-1", "--out", "/nonexistent/x"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}

/// The figures for the README: each scenario after a day's warm-up, through the pure engine
/// (the same engine the demo's daemon runs; `replay_score` drives it without tasks or clock).
fn scenario_score(scenario: Scenario, hours: f64) -> gyrofix::sim::score::Score {
    let plan = Plan {
        scenario,
        hours,
        ..Plan::default()
    };
    let dir = scratch(scenario.name());
    let cfg = demo::demo_config(&dir, demo::Pace::Simulated);
    let (mut engine, _warm): (Engine, _) =
        demo::warm_up(&cfg, &plan, &mut demo::progress::Progress::hidden()).unwrap();
    let s = demo::replay_score(&mut engine, plan.survey()).unwrap();
    eprintln!(
        "| {} | {hours} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
        scenario,
        s.raw.rms_deg,
        s.corrected_gps.rms_deg,
        s.corrected_gap.rms_deg,
        s.hold_last_gap.rms_deg,
        s.gap_improvement()
            .map_or("-".to_string(), |k| format!("{k:.1}×"))
    );
    eprintln!("{}", gyrofix::cli::demo::table(&s));
    s
}

fn check_common(s: &gyrofix::sim::score::Score) {
    assert!(s.corrected.n > 10_000);
    assert!(
        s.corrected.rms_deg * 5.0 < s.raw.rms_deg,
        "corrected {} raw {}",
        s.corrected.rms_deg,
        s.raw.rms_deg
    );
    // DESIGN §2: RMS ≤ 0.05° with GPS present (measured, seed 1: 0.032–0.044°).
    assert!(
        s.corrected_gps.rms_deg <= 0.05,
        "{}",
        s.corrected_gps.rms_deg
    );
}

#[test]
fn box_after_warm_up_beats_raw_and_hold_last_in_gaps() {
    let s = scenario_score(Scenario::Box, 24.0);
    check_common(&s);
    assert!(s.corrected_gap.n > 1000);
    // Measured (seed 1, lag 0): 0.136° in gaps against 0.530° holding, 3.9×. DESIGN §2 asks
    // for ≤ 0.15° (met) and ≥ 5× (not met yet); this guards what the engine does now.
    let k = s.gap_improvement().unwrap();
    assert!(
        k > 2.5,
        "in gaps only {k:.2}× better than holding the last correction"
    );
}

/// The box's gaps over three seeds, the paper's estimator against the `offset` variant (README:
/// measured 0.136/0.129/0.238° against 0.133/0.108/0.143°). Offset keeps the GPS's last offset
/// across a turn, so the drift the model cannot know does not come back with it: within
/// DESIGN §2's 0.15° on every seed, and never worse than the paper's.
#[test]
fn the_offset_estimator_holds_the_box_gaps_within_the_target_on_three_seeds() {
    use gyrofix::config::EstimatorKind;
    for seed in 1..=3 {
        let score = |estimator| {
            let plan = Plan {
                scenario: Scenario::Box,
                hours: 24.0,
                seed,
                ..Plan::default()
            };
            let dir = scratch(&format!("est-{seed}"));
            let mut cfg = demo::demo_config(&dir, demo::Pace::Simulated);
            cfg.correction.estimator = estimator;
            let (mut engine, _): (Engine, _) =
                demo::warm_up(&cfg, &plan, &mut demo::progress::Progress::hidden()).unwrap();
            demo::replay_score(&mut engine, plan.survey()).unwrap()
        };
        let (paper, offset) = (score(EstimatorKind::Paper), score(EstimatorKind::Offset));
        eprintln!(
            "box seed {seed}: in gaps paper {:.3}°, offset {:.3}°, holding {:.3}°",
            paper.corrected_gap.rms_deg, offset.corrected_gap.rms_deg, offset.hold_last_gap.rms_deg
        );
        assert!(
            offset.corrected_gap.rms_deg <= 0.15,
            "seed {seed}: {:.3}",
            offset.corrected_gap.rms_deg
        );
        assert!(
            offset.corrected_gap.rms_deg <= paper.corrected_gap.rms_deg + 0.005,
            "seed {seed}"
        );
        assert!(offset.corrected_gps.rms_deg <= 0.05, "seed {seed}");
    }
}

#[test]
fn powerfail_after_warm_up_beats_raw_and_hold_last_in_gaps() {
    let s = scenario_score(Scenario::Powerfail, 24.0);
    check_common(&s);
    // Measured (seed 1, lag 0): 0.358° in gaps against 0.560° holding, 1.6×: after the power
    // cut the old curve is void: the gaps are held until the new (sine) curve has been fitted.
    let k = s.gap_improvement().unwrap();
    assert!(
        k > 1.2,
        "in gaps only {k:.2}× better than holding the last correction"
    );
}

#[test]
fn drake_after_warm_up_beats_raw() {
    let s = scenario_score(Scenario::Drake, 24.0);
    check_common(&s);
}

#[test]
fn stationary_after_warm_up_beats_raw() {
    let s = scenario_score(Scenario::Stationary, 24.0);
    check_common(&s);
}
