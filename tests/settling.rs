//! The gyro's settling after turns (issue 28): a simulated gyro whose heading-dependent error
//! settles with a 10-min time constant (`SimConfig::gyro_settle_s`) on the box survey, scored
//! inside the GPS gaps against the simulator's truth, with `[correction] settling` learnt
//! (`auto`, the default) and off; and a gyro that settles at once (the default simulation),
//! which must not get worse for the learning.
//!
//! The 24-h figure is in the slow tier (`cargo test --release --test settling -- --ignored`);
//! the fast tier runs a few hours.

mod common;

use common::Scratch;
use gyrofix::config::Settling;
use gyrofix::demo::{self, Plan};
use gyrofix::engine::Engine;
use gyrofix::sim::score::Score;
use gyrofix::sim::Scenario;

/// The box after the demo's warm-up, through the pure engine, with `settling`: the warm-up's
/// engine carries on, or (`restore`, as the demo's daemon does) the survey's engine starts from
/// the state the warm-up saved. The score, and the time constants learnt by the end of the
/// warm-up and of the survey.
fn run(plan: Plan, settling: Settling, restore: bool) -> (Score, f64, f64) {
    let dir = Scratch::new("settling");
    let mut cfg = demo::demo_config(&dir, demo::Pace::Simulated);
    cfg.correction.settling = settling;
    let (mut engine, warm): (Engine, _) =
        demo::warm_up(&cfg, &plan, &mut demo::progress::Progress::hidden()).unwrap();
    if restore {
        engine = Engine::new(&cfg.engine_params());
        engine.restore(&warm.state).unwrap();
    }
    let learnt = engine.settle_s();
    let s = demo::replay_score(&mut engine, plan.survey()).unwrap();
    (s, learnt, engine.settle_s())
}

fn box_plan(settle_s: f64, hours: f64, warmup_hours: f64, seed: u64) -> Plan {
    Plan {
        scenario: Scenario::Box,
        hours,
        warmup_hours,
        seed,
        gyro_settle_s: settle_s,
        ..Plan::default()
    }
}

fn row(name: &str, s: &Score, tau: f64) {
    eprintln!(
        "| {name} | {:.3} | {:.3} | {:.3} | {:.3} | {:.0} s |",
        s.raw.rms_deg,
        s.corrected_gps.rms_deg,
        s.corrected_gap.rms_deg,
        s.hold_last_gap.rms_deg,
        tau
    );
}

/// `plan` with `settling = "auto"` and with `"off"`, each row printed under `name`: auto's
/// score, off's, and the τ auto had learnt by the end of the warm-up and of the survey.
fn auto_and_off(plan: Plan, restore: bool, name: &str) -> (Score, Score, f64, f64) {
    let (auto, warm_tau, tau) = run(plan, Settling::Auto, restore);
    let (off, _, _) = run(plan, Settling::Off, restore);
    row(&format!("{name}, auto"), &auto, tau);
    row(&format!("{name}, off"), &off, 0.0);
    (auto, off, warm_tau, tau)
}

/// Inside the gaps `auto` is at least `by` degrees RMS better than `off`.
fn assert_gaps_better(auto: &Score, off: &Score, by: f64) {
    assert!(
        auto.corrected_gap.rms_deg <= off.corrected_gap.rms_deg - by,
        "auto {:.4}° off {:.4}°",
        auto.corrected_gap.rms_deg,
        off.corrected_gap.rms_deg
    );
}

/// Figure 4: `gyrofix demo --scenario box --gyro-settle 10min`. Learnt from the warm-up day's
/// turns, τ is near the simulator's 10 min, and inside the gaps the correction that follows it
/// is within issue 28's 0.15° RMS of the truth (at once: about 0.4°).
#[test]
#[ignore = "slow tier (24-h box): cargo test --release --test settling -- --ignored"]
fn a_gyro_settling_in_10_min_is_followed_inside_the_gaps_within_0_15() {
    let plan = box_plan(600.0, 24.0, 24.0, 1);
    let (auto, off, warm_tau, tau) = auto_and_off(plan, true, "box, settles in 10 min");
    eprintln!("learnt τ: {warm_tau:.0} s after the warm-up, {tau:.0} s after the survey");
    eprintln!("{}", gyrofix::cli::demo::table(&auto));
    for t in [warm_tau, tau] {
        assert!((t / 600.0 - 1.0).abs() < 0.4, "learnt τ {t} s");
    }
    assert!(auto.corrected_gap.n > 10_000, "{}", auto.corrected_gap.n);
    assert!(
        auto.corrected_gap.rms_deg <= 0.15,
        "in gaps {:.3}° (off {:.3}°)",
        auto.corrected_gap.rms_deg,
        off.corrected_gap.rms_deg
    );
    assert!(auto.corrected_gps.rms_deg <= off.corrected_gps.rms_deg + 0.005);
}

/// A gyro that settles at once (the simulator's default): `auto` learns nothing slower, and the
/// gaps are as good as with `settling = "off"`, on a few hours of the box after a short warm-up.
#[test]
fn a_gyro_that_settles_at_once_is_not_worse_inside_the_gaps() {
    let plan = box_plan(0.0, 4.0, 10.0, 1);
    let (auto, off, _, tau) = auto_and_off(plan, false, "box, settles at once");
    assert_eq!(tau, 0.0);
    assert!(auto.corrected_gap.n > 1000, "{}", auto.corrected_gap.n);
    assert_gaps_better(&auto, &off, 0.0);
}

/// The same gyro, but the survey's engine starts from the state the warm-up saved (as the
/// demo's daemon does): a τ chosen in the warm-up would be carried into the survey, so the
/// warm-up must not choose one either.
#[test]
fn a_gyro_that_settles_at_once_is_not_worse_after_a_restart() {
    let plan = box_plan(0.0, 4.0, 10.0, 1);
    let (auto, off, warm_tau, tau) = auto_and_off(plan, true, "box, settles at once, restored");
    assert_eq!((warm_tau, tau), (0.0, 0.0));
    assert_gaps_better(&auto, &off, 0.0);
}

/// An engine that starts cold on two days of the box with a gyro settling in 10 min: τ is
/// learnt from the first day's turns and the gaps are better than with `settling = "off"`.
/// Not figure 4's 0.15°: on the second day's long legs the diurnal term's slow rise looks like
/// a slower settling and τ wanders up (docs/method.md, "The gyro's settling after turns").
#[test]
#[ignore = "slow tier (48-h box): cargo test --release --test settling -- --ignored"]
fn a_cold_engine_learns_the_settling_and_beats_off_inside_the_gaps() {
    let plan = box_plan(600.0, 48.0, 0.0, 1);
    let (auto, off, _, tau) = auto_and_off(plan, false, "box 48 h from cold, settles in 10 min");
    assert!(tau > 0.0, "nothing learnt");
    assert_gaps_better(&auto, &off, 0.03);
}
