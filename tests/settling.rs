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
use gyrofix::engine::sigma::{percent, Coverage};
use gyrofix::engine::{Engine, Source};
use gyrofix::sim::score::{Score, Scorer};
use gyrofix::sim::{Scenario, Simulator};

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
    // The σ of its hold-over rows (issue 28's 60–76 % within 1σ): the warm-up, a cold day, misses
    // by a degree at its returns while the model and τ are still learnt; kept, those put 98 %
    // of the estimator's rows within 1σ (`engine::sigma::GapCalibration`: a grown engine's
    // returns only). Its model rows, the longest gaps', are still wide (docs/method.md).
    let est = auto.coverage(Source::Estimator);
    let share = est.share_1().unwrap();
    assert!(est.n > 100_000, "{}", est.n);
    assert!(
        (0.60..=0.76).contains(&share),
        "estimator {share:.3} within 1σ"
    );
}

/// Figure 4 is one day of one seed, and a day holds a handful of long gaps, each a draw of its
/// own: over the simulator's seeds 1–8 the RMS in the gaps runs 0.09–0.18° and the estimator's
/// rows within 1σ 70–90 % (docs/method.md). Pooled over the eight, the gaps are within issue
/// 28's 0.15° (0.137°; 0.173° when seed 7's warm-up took a turn for a change of the curve).
/// The coverage is printed, not held: pooled, the estimator's rows are 80 % within 1σ and the
/// model's 83 %, wider than the target (issue 28 is open for it).
#[test]
#[ignore = "slow tier (eight 24-h boxes): cargo test --release --test settling -- --ignored"]
fn figure_4_pooled_over_eight_seeds_is_within_0_15_in_the_gaps() {
    let (mut n, mut sq) = (0u64, 0.0);
    let sources = [Source::Gps, Source::Estimator, Source::Model];
    let mut cov = [Coverage::default(); 3];
    eprintln!("| seed | in gaps | τ | GPS within 1σ | estimator | model |");
    for seed in 1..=8 {
        let (s, _, tau) = run(box_plan(600.0, 24.0, 24.0, seed), Settling::Auto, true);
        let gap = &s.corrected_gap;
        n += gap.n;
        sq += gap.n as f64 * gap.rms_deg * gap.rms_deg;
        let mut line = format!("| {seed} | {:.3}° | {tau:.0} s |", gap.rms_deg);
        for (c, src) in cov.iter_mut().zip(sources) {
            let k = *s.coverage(src);
            *c += k;
            line += &format!(" {} |", percent(k.share_1()));
        }
        eprintln!("{line}");
    }
    let rms = (sq / n as f64).sqrt();
    let pooled: Vec<String> = cov
        .iter()
        .map(|c| format!("{:.1} %", 100.0 * c.share_1().unwrap()))
        .collect();
    eprintln!("| pooled | {rms:.3}° | | {} |", pooled.join(" | "));
    assert!(rms <= 0.15, "pooled in gaps {rms:.3}°");
}

/// A turn's transient is not a change of the gyro's curve, even before the settling is clear
/// enough to be learnt. Figure 4's gyro on the simulator's seed 7: for 21 h of the cold warm-up
/// the turns did not yet halve τ = 0's score, and five one-minute steps after a turn lay more
/// than `change_threshold` (0.75°) off the model taken at once. They were taken for a change of
/// the curve (the paper's power failure), which voided the model for the rest of the warm-up and
/// 4.7 h into the survey, whose first gap then held the last GPS value through two turns and was
/// off by 1.2° (0.35° RMS in the survey's gaps, against 0.18° now). The slow candidate the
/// scores favour explains the transient (`Settling::step`), so the model is kept; the paper's
/// power failure is still found (`tests/engine.rs`).
#[test]
#[ignore = "slow tier (24-h box): cargo test --release --test settling -- --ignored"]
fn a_turn_s_transient_before_the_settling_is_learnt_is_not_a_curve_change() {
    let plan = box_plan(600.0, 1.0, 24.0, 7);
    let dir = Scratch::new("settling-transient");
    let cfg = demo::demo_config(&dir, demo::Pace::Simulated);
    let (engine, _) = demo::warm_up(&cfg, &plan, &mut demo::progress::Progress::hidden()).unwrap();
    let rejected = engine.stats().rejected;
    assert!(!rejected.contains_key("curve change"), "{rejected:?}");
    assert!(engine.usable_model().is_some());
    assert!(engine.settle_s() > 300.0, "τ {}", engine.settle_s());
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

/// An engine that starts cold on two days of the box with a gyro settling in 10 min. The first
/// day teaches it the curve (until the model is fitted, the gaps are 0.6–0.8° whatever the
/// settling) and the settling; on the second day the gaps are within figure 4's 0.15° and
/// better than with `settling = "off"`, and τ is still near 10 min: the diurnal term's slow rise
/// on the long legs does not pass for a slower settling (`settling::change_sse`'s drift).
#[test]
#[ignore = "slow tier (48-h box): cargo test --release --test settling -- --ignored"]
fn a_cold_engine_learns_the_settling_and_keeps_it_on_the_second_day() {
    let plan = box_plan(600.0, 48.0, 0.0, 1);
    let (auto, auto_day2, tau) = cold(plan, Settling::Auto);
    let (off, off_day2, _) = cold(plan, Settling::Off);
    let name = "box 48 h from cold, settles in 10 min";
    row(&format!("{name}, auto"), &auto, tau);
    row(&format!("{name}, off"), &off, 0.0);
    row(&format!("{name}, second day, auto"), &auto_day2, tau);
    row(&format!("{name}, second day, off"), &off_day2, 0.0);
    assert!((tau / 600.0 - 1.0).abs() < 0.4, "learnt τ {tau} s");
    assert!(
        auto_day2.corrected_gap.rms_deg <= 0.15,
        "{}",
        auto_day2.corrected_gap.rms_deg
    );
    assert_gaps_better(&auto_day2, &off_day2, 0.1);
    assert_gaps_better(&auto, &off, 0.03);
}

/// `plan`'s survey through an engine that starts cold, with `settling`: the score of the
/// whole, of its second day, and the τ learnt by the end.
fn cold(plan: Plan, settling: Settling) -> (Score, Score, f64) {
    let dir = Scratch::new("settling-cold");
    let mut cfg = demo::demo_config(&dir, demo::Pace::Simulated);
    cfg.correction.settling = settling;
    let mut engine = Engine::new(&cfg.engine_params());
    let (mut all, mut day2) = (Scorer::new(), Scorer::new());
    let mut start = None;
    for ev in Simulator::new(plan.survey()).unwrap() {
        let out = engine.handle(ev.t, ev.input, ev.line.as_bytes());
        if let (Some(c), Some(truth)) = (out, &ev.truth) {
            all.add(truth, c.corrected_heading, c.source);
            if truth.t - *start.get_or_insert(truth.t) >= 24 * 3_600_000_000 {
                day2.add(truth, c.corrected_heading, c.source);
            }
        }
    }
    (all.score(), day2.score(), engine.settle_s())
}

/// The check of the hold-over at the GPS's return, which calibrates its σ, is made with the
/// settling the estimate carried: a turn between the gap's last step (every 15 min) and the
/// return is in the estimate checked. An engine that has learnt τ on ten hours of the box holds
/// the warm-up's last heading for 40 min with GPS and 35 min without, turns by 180° (3°/s), and
/// the GPS returns four minutes later, when the gyro has settled a third of the way to the new
/// heading's error. Checked without the settling since the gap's last step, the estimate was
/// off by that much and the σ's scales took it for the hold-over's error.
#[test]
fn a_turn_late_in_a_gap_is_in_the_estimate_its_return_is_checked_against() {
    let plan = box_plan(600.0, 1.0, 10.0, 1);
    let dir = Scratch::new("settling-return");
    let cfg = demo::demo_config(&dir, demo::Pace::Simulated);
    let (engine, _) = demo::warm_up(&cfg, &plan, &mut demo::progress::Progress::hidden()).unwrap();
    assert!(engine.settle_s() > 300.0, "τ {}", engine.settle_s());
    let m = engine.usable_model().expect("a model after ten hours");
    let t0 = plan.start;
    // Carry on from where the warm-up's ship was (another heading would be a turn the engine
    // takes the gyro to be settling from).
    let h0 = engine.state(t0).anchor.expect("a GPS anchor").heading;
    let mut d = common::Drive {
        engine,
        out: Vec::new(),
    };
    let (turn, back, end) = (4260.0, 4560.0, 4700.0);
    let heading = |s: f64| h0 + (3.0 * (s - turn)).clamp(0.0, 180.0);
    // The gyro's error, settled until the turn, then relaxing with the simulator's 10 min
    // towards its value at the heading it reads.
    let mut c = m.value(h0);
    for i in 0..(end * 10.0) as i64 {
        let s = i as f64 / 10.0;
        let h = heading(s);
        c += (m.value(h) - c) * (1.0 - (-0.1f64 / 600.0).exp());
        let t = t0 + i * common::S / 10;
        let g = gyrofix::angle::wrap360(h - c);
        d.gyro(t, &common::hdt("HE", (g * 100.0).round() / 100.0));
        if i % 5 == 2 && !(2400.0..back).contains(&s) {
            d.attitude(t + 30_000, &common::att(h));
        }
    }
    let (at, miss) = d.engine.last_return().expect("the return checked");
    let at_s = (at - t0) as f64 / 1e6;
    assert!((back..back + 15.0).contains(&at_s), "returned at {at_s} s");
    let settled =
        (m.value(h0 + 180.0) - m.value(h0)) * (1.0 - (-(back - turn - 60.0) / 600.0f64).exp());
    assert!(
        settled.abs() > 0.4,
        "the turn settles {settled:.2}° by the return"
    );
    assert!(
        miss.abs() < 0.15,
        "off by {miss:.3}° at the return, settled {settled:.3}°"
    );
}
