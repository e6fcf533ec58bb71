//! Tests of the engine as a whole that look at its inside: the steps kept for the fit, the
//! outlier hold, the model it will predict with. (Tests through the public interface only are
//! in `tests/engine.rs`.)

use super::model::{ErrorModel, Form};
use super::params::{Lag, Params};
use super::{Corrected, Engine, Input, Source};
use crate::angle::{diff, wrap360};
use crate::time::{Micros, MICROS_PER_SEC};

const S: Micros = MICROS_PER_SEC;
const T0: Micros = 722_995_200 * S; // 1992-11-29, a multiple of 60 s

fn nmea(body: &str) -> String {
    let x = crate::sentence::checksum::xor(body.as_bytes());
    format!("${body}*{x:02X}")
}
fn hdt(h: f64) -> String {
    nmea(&format!("HEHDT,{:.2},T", wrap360(h)))
}
fn att(h: f64) -> String {
    nmea(&format!(
        "PASHR,ATT,100000.0,{:.4},0.5000,-1.2000,0.0020,0.0150,0",
        wrap360(h)
    ))
}
fn fixed() -> Params {
    let mut c = Params::default();
    c.correction.lag = Lag::Fixed(0.0);
    c
}
/// 10 Hz gyro reading `truth(s) - corr`, 2 Hz GPS reading `gps(s)` (None = no record).
fn run(
    e: &mut Engine,
    t0: Micros,
    secs: i64,
    gyro: &dyn Fn(f64) -> f64,
    gps: &dyn Fn(f64) -> Option<f64>,
    out: &mut Vec<Corrected>,
) -> Micros {
    for i in 0..secs * 10 {
        let s = i as f64 / 10.0;
        let t = t0 + i * S / 10;
        if let Some(c) = e.handle(t, Input::Gyro, hdt(gyro(s)).as_bytes()) {
            out.push(c);
        }
        if i % 5 == 2 {
            if let Some(g) = gps(s) {
                e.handle(t + 30_000, Input::Attitude, att(g).as_bytes());
            }
        }
    }
    t0 + secs * S
}

/// A ship-wide power cut (gyro and GPS both silent past `restart_gap`): the fit must start
/// again from steps after the cut only.
#[test]
fn no_pre_cut_step_survives_a_gyro_restart() {
    let mut e = Engine::new(&fixed());
    let mut out = Vec::new();
    // 200 s on 000°, gyro 1.11° low: steps [0,60) [60,120) [120,180) close, [180,240) open.
    let t = run(&mut e, T0, 200, &|_| 360.0 - 1.11, &|_| Some(0.0), &mut out);
    let cut = t + 360 * S; // six minutes of silence: a restart
    e.handle(cut, Input::Gyro, hdt(10.0).as_bytes());
    assert_eq!(e.stats().rejected.get("gyro restart").copied(), Some(1));
    let old: Vec<_> = e.curve.steps.iter().filter(|s| s.t < cut).collect();
    assert!(
        old.is_empty(),
        "pre-cut steps in the post-restart fit: {old:?}"
    );
}

/// `clock_stepped` promises to keep the age of the GPS behind the anchor.
#[test]
fn clock_step_back_keeps_the_gps_age() {
    let mut e = Engine::new(&fixed());
    let mut out = Vec::new();
    let t = run(&mut e, T0, 120, &|_| 88.5, &|_| Some(90.0), &mut out);
    // Two hours of gyro only (2 Hz is enough here).
    let mut t = t;
    for _ in 0..(2 * 3600 * 2) {
        t += S / 2;
        out.push(e.handle(t, Input::Gyro, hdt(88.5).as_bytes()).unwrap());
    }
    let before = out.last().unwrap().uncertainty;
    // The PC's clock steps back an hour.
    let after = e
        .handle(t - 3600 * S, Input::Gyro, hdt(88.5).as_bytes())
        .unwrap()
        .uncertainty;
    assert!(
        after > 0.9 * before,
        "uncertainty {before:.3}° two hours into a gap, {after:.3}° after a clock step"
    );
}

/// Ambiguity errors that the a-ghdg screens reject must not reach the lag estimator either:
/// a few records far off would otherwise dominate its correlation and move the lag.
#[test]
fn ambiguity_errors_do_not_stop_the_lag_estimate() {
    let yaw = |s: f64| 250.0 + 2.0 * (s * 0.7).sin() + 0.8 * (s * 1.9).sin();
    let mut lags = Vec::new();
    for spikes in [false, true] {
        let mut e = Engine::new(&Params::default());
        let mut out = Vec::new();
        run(
            &mut e,
            T0,
            1800,
            &|s| ((yaw(s - 0.9) + 1.2) * 100.0).round() / 100.0,
            // One record a minute 40° off, flagged good (rejected as "too large").
            &|s| {
                let k = (s * 2.0).round() as i64;
                Some(yaw(s) + if spikes && k % 120 == 8 { 40.0 } else { 0.0 })
            },
            &mut out,
        );
        let tail = &out[out.len() - 12_000..];
        let rms = (tail
            .iter()
            .map(|c| (c.correction + 1.2).powi(2))
            .sum::<f64>()
            / tail.len() as f64)
            .sqrt();
        lags.push((e.lag_s(), e.accepted_mean_sd().unwrap().1, rms));
    }
    assert!((lags[0].0 - 0.9).abs() < 0.05, "{lags:?}");
    assert!(
        (lags[1].0 - 0.9).abs() < 0.05,
        "(lag s, sd of accepted a-ghdg °, rms correction error last 20 min °): clean {:?}, one bad record a minute {:?}",
        lags[0], lags[1]
    );
}

/// A sustained ambiguity error (6° off for a minute, flagged good) against a steady 1.5°.
#[test]
fn a_minute_of_wrong_ambiguity_does_not_move_the_correction() {
    let mut e = Engine::new(&fixed());
    let mut out = Vec::new();
    let t = run(&mut e, T0, 300, &|_| 198.5, &|_| Some(200.0), &mut out);
    let n = out.len();
    let t = run(&mut e, t, 60, &|_| 198.5, &|_| Some(206.0), &mut out);
    run(&mut e, t, 60, &|_| 198.5, &|_| Some(200.0), &mut out);
    let worst = out[n..]
        .iter()
        .map(|c| (c.correction - 1.5).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 0.5,
        "correction off by up to {worst:.2}° (outlier limit 3°)"
    );
}

/// With GPS present through a turn and a model known (day 334's, as yesterday's fit would
/// give it), the correction follows the heading-dependent error rather than lagging it by
/// half the window, as the plain mean of a-ghdg does.
#[test]
fn gps_present_through_a_turn_follows_the_curve() {
    let m = ErrorModel {
        form: Form::Cos,
        theta_m: -1.11,
        theta_i: -2.89,
    };
    let mut c = fixed();
    c.correction.theta_m = Some(m.theta_m);
    c.correction.theta_i = Some(m.theta_i);
    let course = |s: f64| {
        if s < 300.0 {
            0.0
        } else {
            (s - 300.0).min(180.0)
        }
    };
    let errors = |cfg: &Params| {
        let mut e = Engine::new(cfg);
        let mut out = Vec::new();
        let gyro = |s: f64| course(s) - m.value(course(s));
        run(&mut e, T0, 600, &gyro, &|s| Some(course(s)), &mut out);
        let errs: Vec<f64> = out
            .iter()
            .enumerate()
            .filter(|(i, c)| *i >= 3000 && c.source == Source::Gps)
            .map(|(i, c)| diff(c.corrected_heading, course(i as f64 / 10.0)))
            .collect();
        let worst = errs.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let rms = (errs.iter().map(|x| x * x).sum::<f64>() / errs.len() as f64).sqrt();
        (errs.len(), worst, rms)
    };
    let (n, worst, rms) = errors(&c);
    assert!(n > 2500, "{n}");
    // What is left is the test's own skew: the GPS line comes 30 ms after the gyro's, and
    // 30 ms of a 1°/s turn is 0.03°.
    assert!(
        worst < 0.08 && rms < 0.04,
        "worst {worst:.3}°, rms {rms:.3}°"
    );
    // No model: the plain mean, which lags (what the window did before, for every case).
    let (_, worst, _) = errors(&fixed());
    assert!(worst > 0.3, "worst {worst:.3}° without a model");
}

/// A new a-ghdg level that lasts (another gyro switched in, 4° apart) is rejected for
/// `OUTLIER_HOLD`, then taken as real: the correction follows it, not the old level.
#[test]
fn a_new_level_that_lasts_is_adopted_after_the_hold() {
    let mut e = Engine::new(&fixed());
    let mut out = Vec::new();
    let t = run(&mut e, T0, 300, &|_| 198.5, &|_| Some(200.0), &mut out);
    let n = out.len();
    run(&mut e, t, 400, &|_| 194.5, &|_| Some(200.0), &mut out);
    let at = |s: i64| out[n + s as usize * 10].correction;
    assert!(
        (at(100) - 1.5).abs() < 0.01,
        "held the old level at 100 s: {}",
        at(100)
    );
    assert!(
        (at(399) - 5.5).abs() < 0.01,
        "new level by the end: {}",
        at(399)
    );
    let first_new = (0..400).find(|&s| (at(s) - 5.5).abs() < 0.5).unwrap();
    assert!(
        (120..=190).contains(&first_new),
        "followed at {first_new} s"
    );
    assert_eq!(
        e.stats().rejected.get("a-ghdg level change").copied(),
        Some(1)
    );
}

/// `known`: "Until both have [been set], the model is not used to predict".
#[test]
fn one_configured_theta_is_not_a_model() {
    let mut c = fixed();
    c.correction.theta_m = Some(-1.11);
    let e = Engine::new(&c);
    assert_eq!(
        e.usable_model(),
        None,
        "Θi was never given, yet the model is {:?}",
        e.usable_model()
    );
}
