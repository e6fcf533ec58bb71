//! The engine across restarts: a gyro restart or power cut stops predicting from the old curve,
//! a gyro silent past `restart_gap` is fitted again, a marked clock step is no restart, and the
//! state survives a restart through TOML.

mod common;
mod engine_support;

use common::*;
use engine_support::*;
use gyrofix::engine::model::{ErrorModel, Form};
use gyrofix::engine::{Engine, EngineState, Input, Source};
use gyrofix::sentence::marker;
use gyrofix::time::Micros;

/// The day-334 curve learnt from a box of 30-min legs with GPS, then 10 min on 000°: returns
/// the time, and the correction held there, which the curve would move by more than 1° on 180°.
fn learn_the_curve_then_hold_on_000(d: &mut Drive) -> (Micros, f64) {
    let legs = [0.0, 90.0, 180.0, 90.0];
    let mut t = DAY334;
    for k in 0..8 {
        let h = legs[k % 4];
        t = sail(d, t, 1800.0, &|_| h, &err_of(CURVE334), &|_| true);
    }
    let m = d.engine.usable_model().expect("the curve learnt");
    t = sail(d, t, 600.0, &|_| 0.0, &err_of(CURVE334), &|_| true);
    let held = d.last().correction;
    assert!(
        (m.value(180.0) - held).abs() > 1.0,
        "the old curve would move the correction on 180°"
    );
    (t, held)
}

/// A gyro power cut voids the curve learnt before it (the paper's day 334 to 335): through the
/// GPS gap after the cut the correction holds the last GPS value instead of following the old
/// curve, until steps after the cut fit a new one. Following the old curve made the powerfail
/// scenario's gaps worse than holding the last correction.
#[test]
fn a_gyro_restart_stops_predicting_from_the_old_curve() {
    let mut d = Drive::new(&fixed_lag_cfg());
    let (mut t, held) = learn_the_curve_then_hold_on_000(&mut d);
    // The gyro is off for 10 min (restart_gap is 5 min) and comes back on 180° with no GPS.
    t += 600 * S;
    sail(&mut d, t, 3600.0, &|_| 180.0, &err_of(CURVE334), &|_| false);
    let c = d.last();
    assert_eq!(c.source, Source::Estimator, "{c:?}");
    assert!((c.correction - held).abs() < 0.01, "{c:?}: held {held}");
    assert!(d.engine.stats().rejected.contains_key("gyro restart"));
    assert_eq!(
        d.engine.usable_model(),
        None,
        "no curve in force until one is fitted again"
    );
}

/// The same power cut with the logging PC going down too, which is how it happens at sea: the
/// daemon restarts from the state it saved, and the downtime counts as the gyro's silence. A
/// quick restart of the daemon alone (a minute) keeps the curve.
#[test]
fn a_restart_after_a_power_cut_stops_predicting_from_the_old_curve() {
    let cfg = fixed_lag_cfg();
    let mut d = Drive::new(&cfg);
    let (t, held) = learn_the_curve_then_hold_on_000(&mut d);
    let state = d.engine.state(t);
    let back_after = |down_s: i64| {
        let mut d = Drive::new(&cfg);
        d.engine.restore(&state).unwrap();
        sail(
            &mut d,
            t + down_s * S,
            3600.0,
            &|_| 180.0,
            &err_of(CURVE334),
            &|_| false,
        );
        d
    };
    // Down for 10 min (restart_gap is 5 min), back on 180° with no GPS: the correction holds.
    let d = back_after(600);
    let c = d.last();
    assert_eq!(c.source, Source::Estimator, "{c:?}");
    assert!((c.correction - held).abs() < 0.01, "{c:?}: held {held}");
    assert_eq!(d.engine.stats().rejected.get("gyro restart"), Some(&1));
    assert_eq!(
        d.engine.usable_model(),
        None,
        "no curve in force until one is fitted again"
    );
    // Down for a minute: the restored curve carries the correction round to 180°.
    let d = back_after(60);
    let c = d.last();
    assert!(!d.engine.stats().rejected.contains_key("gyro restart"));
    assert_eq!(d.engine.usable_model(), state.model);
    assert!((c.correction - held).abs() > 1.0, "{c:?}: held {held}");
}

#[test]
fn the_state_survives_a_restart_through_toml() {
    let mut cfg = fixed_lag_cfg();
    cfg.correction.theta_m = Some(-1.0);
    cfg.correction.theta_i = Some(-2.0);
    let mut d = Drive::new(&cfg);
    let t = sail(&mut d, DAY334, 300.0, &|_| 45.0, &|_| 0.8, &|_| true);
    let state = d.engine.state(t);
    // The gyro read 45 − 0.8 throughout: the heading the GPS window holds its correction at.
    let a = state.anchor.unwrap();
    assert!((a.heading - 44.2).abs() < 1e-9, "{a:?}");
    let text = toml::to_string(&state).unwrap();
    let back: EngineState = toml::from_str(&text).unwrap();
    assert_eq!(back, state);
    let mut e = Engine::new(&cfg.engine_params());
    e.restore(&back).unwrap();
    let c = e
        .handle(t + 5 * S, Input::Gyro, hdt("HE", 45.0).as_bytes())
        .unwrap();
    assert_eq!(c.source, Source::Estimator);
    assert!((c.correction - 0.8).abs() < 0.02, "{c:?}");
    // A foreign state is refused, not half-applied.
    let mut bad = state.clone();
    bad.version = 99;
    assert!(Engine::new(&cfg.engine_params()).restore(&bad).is_err());
    let mut wild = state;
    wild.anchor.as_mut().unwrap().correction = 1e9;
    assert!(Engine::new(&cfg.engine_params()).restore(&wild).is_err());
}

/// The hold-over σ's calibration, learnt from the GPS's returns after gaps, is in the state
/// and comes back from it: a restart at sea does not begin again from the prior.
#[test]
fn the_uncertainty_calibration_survives_a_restart() {
    let mut d = Drive::new(&fixed_lag_cfg());
    let mut t = DAY334;
    // Twelve hours on the box's legs, GPS for the first 20 min of each 45-min leg: every leg
    // ends in a 25-min gap, and the GPS's return at the next leg calibrates the σ (once the
    // engine has grown: its model found, and half a fit window since).
    for k in 0..16 {
        let h = [0.0, 90.0, 180.0, 90.0][k % 4];
        t = sail(&mut d, t, 2700.0, &|_| h, &err_of(CURVE334), &|ts| {
            ts < 1200.0
        });
    }
    let (scales, gaps) = d.engine.sigma_scales();
    assert!(gaps >= 6, "{gaps} returns");
    let state = d.engine.state(t);
    let back: EngineState = toml::from_str(&toml::to_string(&state).unwrap()).unwrap();
    assert_eq!(back, state);
    let mut e = Engine::new(&fixed_lag_cfg().engine_params());
    e.restore(&back).unwrap();
    assert_eq!(e.sigma_scales(), (scales, gaps));
    assert_ne!(
        scales,
        Engine::new(&fixed_lag_cfg().engine_params())
            .sigma_scales()
            .0
    );
}

/// A restart is not a gap: the estimator did not run while the daemon was down, so the first
/// GPS correction after it, against the anchor the state held, says nothing about the
/// hold-over and must not calibrate its σ. The same hour as a gap while running does. (In the
/// demo the warm-up's last heading and the survey's first are another ship's: its first return
/// was a 5σ miss that set the model's scale at 1.8 for the day.)
#[test]
fn a_restart_s_downtime_does_not_calibrate_the_uncertainty() {
    let cfg = fixed_lag_cfg();
    let mut d = Drive::new(&cfg);
    let mut t = DAY334;
    for k in 0..8 {
        let h = [0.0, 90.0, 180.0, 90.0][k % 4];
        t = sail(&mut d, t, 1800.0, &|_| h, &err_of(CURVE334), &|_| true);
    }
    let before = d.engine.sigma_scales();
    let state = d.engine.state(t);
    // The gyro is 1° further off than the curve when it is next seen, on 180°, an hour on.
    let later = |h: f64| CURVE334.value(h) + 1.0;
    let mut restarted = Drive::new(&cfg);
    restarted.engine.restore(&state).unwrap();
    sail(
        &mut restarted,
        t + 3600 * S,
        120.0,
        &|_| 180.0,
        &later,
        &|_| true,
    );
    assert!(restarted.last().source == Source::Gps);
    assert_eq!(
        restarted.engine.sigma_scales(),
        before,
        "the restart calibrated"
    );
    // Running through the same hour without GPS: one return, and a 1° miss moves the scales.
    let t = sail(&mut d, t, 3600.0, &|_| 180.0, &later, &|_| false);
    sail(&mut d, t, 120.0, &|_| 180.0, &later, &|_| true);
    let (scales, gaps) = d.engine.sigma_scales();
    assert_eq!(gaps, before.1 + 1);
    assert_ne!(scales, before.0);
}

/// Eight legs of the box survey on the day-334 curve, then `gap` without a gyro line (marked as
/// a step of the PC's clock forward when `marked`, as the daemon writes it into the gyro log),
/// then three legs on day 335's curve. The detection of a change of curve, which would also get
/// to day 335, is set out of reach: these are about the gap.
fn box_then_day335(gap: i64, marked: bool) -> (ErrorModel, gyrofix::engine::Stats) {
    let day335 = ErrorModel {
        form: Form::Cos,
        theta_m: -2.77,
        theta_i: -1.34,
    };
    let legs = [0.0, 90.0, 180.0, 270.0];
    let mut cfg = fixed_lag_cfg();
    cfg.correction.change_steps = 1000;
    let mut d = Drive::new(&cfg);
    let mut t = DAY334;
    for k in 0..8 {
        let h = legs[k % 4];
        t = sail(&mut d, t, 1800.0, &|_| h, &err_of(CURVE334), &|_| true);
    }
    t += gap;
    if marked {
        let line = marker::clock_step_line(gap as f64 * 1e-6);
        assert!(d.gyro(t, &line).is_none(), "a marker is no heading");
        t += 1;
    }
    for k in 0..3 {
        let h = legs[k % 4];
        t = sail(&mut d, t, 1800.0, &|_| h, &err_of(day335), &|_| true);
    }
    (d.engine.usable_model().unwrap(), d.engine.stats())
}

const DAY335_COS: (f64, f64) = (-2.77, -1.34);

#[test]
fn a_gyro_silent_past_restart_gap_is_fitted_again_from_what_follows() {
    // A silence of 6 min (a power cut: longer than `restart_gap`, 5 min): the fit forgets the
    // steps from before the cut, and three legs after it the model is day 335's. Without the
    // cut the same three legs are fitted together with the old ones.
    let (cut, st) = box_then_day335(360 * S, false);
    assert_eq!(st.rejected.get("gyro restart").copied(), Some(1));
    assert!(
        (cut.theta_m - DAY335_COS.0).abs() < 0.05 && (cut.theta_i - DAY335_COS.1).abs() < 0.05,
        "{cut:?}"
    );
    let (on, st) = box_then_day335(0, false);
    assert_eq!(st.rejected.get("gyro restart"), None);
    assert!((on.theta_m - DAY335_COS.0).abs() > 0.2, "{on:?}");
}

#[test]
fn a_clock_step_forward_the_daemon_marked_is_no_gyro_restart() {
    // The same 6 min, a day too, but as a step of the PC's clock that the daemon marked: the gyro
    // never stopped, so the old steps stay in the fit, exactly as with no gap at all; it counts
    // as a clock step.
    let (on, _) = box_then_day335(0, false);
    for gap in [360 * S, 86_400 * S] {
        let (stepped, st) = box_then_day335(gap, true);
        assert_eq!(st.rejected.get("gyro restart"), None, "{gap}");
        assert_eq!(st.rejected.get("clock step").copied(), Some(1), "{gap}");
        assert!(
            (stepped.theta_m - on.theta_m).abs() < 0.02
                && (stepped.theta_i - on.theta_i).abs() < 0.02,
            "{gap}: {stepped:?} against {on:?}"
        );
    }
}
