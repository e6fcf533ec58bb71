//! The engine's behaviour on synthetic ships whose truth is known: GPS present, GPS gaps with
//! and without course changes, the real-time reaction inside a gap, outliers, turns, gyro gaps,
//! the clock stepping, a change of the gyro's curve and the lag. Restarts: tests/engine_restart.rs.

mod common;
mod engine_support;

use common::*;
use engine_support::*;
use gyrofix::angle::{diff, wrap360};
use gyrofix::config::{Config, ModelForm};
use gyrofix::engine::estimator::datafrac;
use gyrofix::engine::model::{ErrorModel, Form};
use gyrofix::engine::Source;

#[test]
fn with_gps_the_correction_is_the_gps_minus_gyro() {
    let mut d = Drive::new(&fixed_lag_cfg());
    let end = sail(&mut d, DAY334, 300.0, &|_| 123.4, &|_| 2.5, &|_| true);
    let c = d.last();
    assert_eq!(c.source, Source::Gps);
    assert!((c.correction - 2.5).abs() < 0.02, "{c:?}");
    assert!(diff(c.corrected_heading, 123.4).abs() < 0.02);
    assert!(c.uncertainty < 0.05, "{}", c.uncertainty);
    assert!(end > DAY334);
}

#[test]
fn before_any_correction_the_gyro_passes_through_flagged() {
    let mut d = Drive::new(&Config::default());
    let c = d.gyro(DAY334, &hdt("HE", 10.0)).unwrap();
    assert_eq!(c.source, Source::None);
    assert_eq!(c.correction, 0.0);
    assert_eq!(c.corrected_heading, 10.0);
}

#[test]
fn a_nominal_model_applies_from_the_start() {
    let mut cfg = Config::default();
    cfg.correction.theta_m = Some(-1.11);
    cfg.correction.theta_i = Some(-2.89);
    let mut d = Drive::new(&cfg);
    let c = d.gyro(DAY334, &hdt("HE", 180.0)).unwrap();
    assert_eq!(c.source, Source::Model);
    assert!((c.correction - -2.89).abs() < 1e-9);
}

#[test]
fn a_gap_on_a_steady_course_holds_the_last_gps_value() {
    let mut cfg = fixed_lag_cfg();
    cfg.correction.theta_m = Some(-1.11);
    cfg.correction.theta_i = Some(-2.89);
    let mut d = Drive::new(&cfg);
    // The gyro's real error on this course is 0.6° off the model: the data must win.
    let t = sail(&mut d, DAY334, 600.0, &|_| 90.0, &|_| 1.0, &|_| true);
    let t = sail(&mut d, t, 1800.0, &|_| 90.0, &|_| 1.0, &|_| false);
    let c = d.last();
    assert_eq!(c.source, Source::Estimator);
    assert!((c.correction - 1.0).abs() < 0.02, "{c:?}");
    // The uncertainty grew with the time since GPS.
    assert!(
        c.uncertainty > 0.05 && c.uncertainty < 0.2,
        "{}",
        c.uncertainty
    );
    assert!(t > DAY334);
}

#[test]
fn a_course_change_inside_a_gap_moves_to_the_model_at_once() {
    let mut cfg = fixed_lag_cfg();
    cfg.correction.theta_m = Some(CURVE334.theta_m);
    cfg.correction.theta_i = Some(CURVE334.theta_i);
    let mut d = Drive::new(&cfg);
    let err = err_of(CURVE334);
    let t = sail(&mut d, DAY334, 600.0, &|_| 0.0, &err, &|_| true);
    assert!((d.last().correction - CURVE334.value(0.0)).abs() < 0.03);
    // GPS gone; the ship turns from 000° to 180° at 1°/s, then holds.
    let course = |s: f64| if s < 30.0 { 0.0 } else { (s - 30.0).min(180.0) };
    let before = d.out.len();
    let _ = sail(&mut d, t, 400.0, &course, &err, &|_| false);
    let after: Vec<_> = d.out[before..].to_vec();
    // 30 s after the turn ends (well inside the 60-s step), the correction is the model's: the
    // recursion carries a little of the previous steps' estimates at nearby headings.
    let at = after.iter().find(|c| c.t >= t + 240 * S).unwrap();
    assert!(
        matches!(at.source, Source::Model | Source::Estimator),
        "{at:?}"
    );
    assert!(
        (at.correction - CURVE334.value(180.0)).abs() < 0.1,
        "{at:?}"
    );
    // Holding the last GPS value would be 1.78° off here.
    assert!((at.correction - CURVE334.value(0.0)).abs() > 1.6, "{at:?}");
    // Mid-turn, 45° round, the estimator already leans to the model.
    let mid = after.iter().find(|c| c.t >= t + 75 * S).unwrap();
    let model_mid = CURVE334.value(mid.gyro_heading);
    assert!(
        (mid.correction - model_mid).abs() < 0.6 * (CURVE334.value(0.0) - model_mid).abs(),
        "mid-turn, nearer the model than the held value: {mid:?}"
    );
    // The corrected heading tracked the truth through the whole gap within the model's error.
    for c in &after {
        let truth = course((c.t - t) as f64 / 1e6);
        assert!(
            diff(c.corrected_heading, truth).abs() < 0.4,
            "{c:?} vs {truth}"
        );
    }
    // Uncertainty grows with heading change.
    assert!(at.uncertainty > after[0].uncertainty);
}

#[test]
fn the_estimator_follows_the_paper_recursion_step_by_step() {
    // 15-minute steps, gyro error of the model but 1° off, GPS then a gap with a 25° change per
    // step: each step's anchor must be datafrac·previous + (1 − datafrac)·model.
    let mut cfg = fixed_lag_cfg();
    cfg.correction.step = gyrofix::config::Dur::secs(900);
    cfg.correction.theta_m = Some(CURVE334.theta_m);
    cfg.correction.theta_i = Some(CURVE334.theta_i);
    let mut d = Drive::new(&cfg);
    let t = sail(&mut d, DAY334, 900.0, &|_| 10.0, &|_| 0.0, &|_| true);
    let c0 = d.last().correction;
    assert!(c0.abs() < 0.02);
    let mut expect = c0;
    let mut prev_h = 10.0;
    let mut t = t;
    for k in 1..=3 {
        let h = 10.0 + 25.0 * k as f64;
        t = sail(&mut d, t, 900.0, &|_| h, &|_| 0.0, &|_| false);
        expect = datafrac(h - prev_h) * expect + (1.0 - datafrac(h - prev_h)) * CURVE334.value(h);
        prev_h = h;
    }
    // One more gyro sentence on the same heading, right after the last step closed.
    let c = d.gyro(t, &hdt("HE", prev_h)).unwrap();
    assert!(
        (c.correction - expect).abs() < 0.01,
        "{} vs {expect}",
        c.correction
    );
}

#[test]
fn ambiguity_errors_are_screened_out() {
    let mut d = Drive::new(&fixed_lag_cfg());
    let mut t = DAY334;
    for i in 0..2000 {
        t = DAY334 + i * S / 10;
        d.gyro(t, &hdt("HE", 200.0));
        if i % 5 == 0 {
            // Records 40° off (beyond any correction) and 6° off, both flagged good; every
            // 11th has the reset flag.
            let h = if i % 35 == 0 {
                241.5
            } else if i % 65 == 0 {
                207.5
            } else {
                201.5
            };
            d.attitude(t, &if i % 55 == 0 { att_bad(h) } else { att(h) });
        }
    }
    let s = d.engine.stats();
    assert!(
        s.rejected.get("outlier").copied().unwrap_or(0) >= 20
            && s.rejected.get("too large").copied().unwrap_or(0) >= 40,
        "{:?}",
        s.rejected
    );
    assert!(
        s.rejected.get("reacquisition flag").copied().unwrap_or(0) >= 5,
        "{:?}",
        s.rejected
    );
    assert!((d.last().correction - 1.5).abs() < 0.01, "{:?}", d.last());
    assert!(t > DAY334);
}

#[test]
fn no_pairing_while_turning_fast_or_across_gyro_gaps() {
    let mut d = Drive::new(&fixed_lag_cfg());
    // 5°/s turn.
    for i in 0..600 {
        let t = DAY334 + i * S / 10;
        let h = wrap360(i as f64 * 0.5);
        d.gyro(t, &hdt("HE", h));
        if i % 5 == 0 {
            d.attitude(t, &att(h + 1.0));
        }
    }
    assert!(
        d.engine
            .stats()
            .rejected
            .get("turn rate")
            .copied()
            .unwrap_or(0)
            > 50
    );
    assert_eq!(d.engine.stats().pairs_accepted, 0);
    // Gyro every 5 s only: attitude between samples is not paired.
    let mut d = Drive::new(&fixed_lag_cfg());
    for i in 0..100 {
        let t = DAY334 + i * 5 * S;
        d.gyro(t, &hdt("HE", 45.0));
        d.attitude(t + 2 * S, &att(46.0));
    }
    assert!(
        d.engine
            .stats()
            .rejected
            .get("gyro gap")
            .copied()
            .unwrap_or(0)
            > 90
    );
    assert_eq!(d.engine.stats().pairs_accepted, 0);
}

#[test]
fn the_clock_stepping_back_or_forward_does_not_corrupt_the_correction() {
    let mut d = Drive::new(&fixed_lag_cfg());
    let t = sail(&mut d, DAY334, 300.0, &|_| 30.0, &|_| -1.7, &|_| true);
    let before = d.last().correction;
    // Back an hour, then carry on with GPS.
    let t2 = sail(&mut d, t - 3600 * S, 120.0, &|_| 30.0, &|_| -1.7, &|_| true);
    assert!((d.last().correction - before).abs() < 0.02);
    assert!(d.engine.stats().rejected.get("clock step").copied() == Some(1));
    // Forward a day, without GPS: still the same correction, on the estimator.
    let _ = sail(&mut d, t2 + 86_400 * S, 60.0, &|_| 30.0, &|_| -1.7, &|_| {
        false
    });
    let c = d.last();
    assert!((c.correction - before).abs() < 0.02, "{c:?}");
    assert!(c.corrected_heading.is_finite() && (0.0..360.0).contains(&c.corrected_heading));
}

#[test]
fn the_lag_of_the_gyro_is_found_and_used() {
    // A yawing ship; the gyro reports the heading 0.9 s late.
    let yaw = |s: f64| 250.0 + 2.0 * (s * 0.7).sin() + 0.8 * (s * 1.9).sin();
    let mut d = Drive::new(&Config::default());
    for i in 0..(1200 * 10) {
        let ts = i as f64 / 10.0;
        let t = DAY334 + i * S / 10;
        d.gyro(
            t,
            &hdt("HE", ((yaw(ts - 0.9) + 1.2) * 100.0).round() / 100.0),
        );
        if i % 5 == 0 {
            d.attitude(t, &att(yaw(ts)));
        }
    }
    let lag = d.engine.lag_s();
    assert!((lag - 0.9).abs() < 0.05, "lag {lag}");
    let (mean, sd) = d.engine.accepted_mean_sd().unwrap();
    assert!((mean - -1.2).abs() < 0.02, "{mean}");
    assert!(
        sd < 0.15,
        "sd {sd} (the early pairs, before the lag was known, widen it)"
    );
}

#[test]
fn auto_notices_the_power_failure_change_of_curve() {
    // The box survey: legs of 30 min at 0°, 90°, 180°, 90° with the day-334 cos curve, then the
    // gyro's curve becomes day 335's sin curve.
    let mut cfg = fixed_lag_cfg();
    cfg.correction.model = ModelForm::Auto;
    let mut d = Drive::new(&cfg);
    let legs = [0.0, 90.0, 180.0, 90.0];
    let mut t = DAY334;
    let day335 = ErrorModel {
        form: Form::Sin,
        theta_m: -2.77,
        theta_i: -1.34,
    };
    for (curve, n) in [(CURVE334, 8), (day335, 12)] {
        for k in 0..n {
            let h = legs[k % 4];
            t = sail(&mut d, t, 1800.0, &|_| h, &err_of(curve), &|_| true);
        }
        let m = d.engine.usable_model().unwrap();
        assert_eq!(m.form, curve.form, "{m:?}");
        assert!(
            (m.theta_m - curve.theta_m).abs() < 0.1 && (m.theta_i - curve.theta_i).abs() < 0.1,
            "{m:?} vs {curve:?}"
        );
    }
    assert!(d.engine.stats().rejected.contains_key("curve change"));
}

#[test]
fn mirrored_output_keeps_the_gyros_sentence_and_talker() {
    use gyrofix::engine::{OutputFormat, SentenceChoice};
    use gyrofix::sentence::format::SentenceBuf;
    let mut d = Drive::new(&Config::default());
    let c = d.gyro(DAY334, &nmea("INTHS,359.996,A")).unwrap();
    let mut out = SentenceBuf::default();
    c.format(&OutputFormat::default(), &mut out);
    // No correction yet: pass-through, flagged E, rounded into [0, 360).
    assert_eq!(out.as_str(), format!("{}\r\n", nmea("INTHS,0.00,E")));
    c.format(
        &OutputFormat {
            sentence: Some(SentenceChoice::Hdt),
            talker: Some(gyrofix::sentence::Talker::GP),
            decimals: 1,
        },
        &mut out,
    );
    assert_eq!(out.as_str(), format!("{}\r\n", nmea("GPHDT,0.0,T")));
}

#[test]
fn a_mirrored_talker_the_gyro_spelled_oddly_is_still_emitted() {
    // The parser takes a lowercase talker; a mirrored output must not go silent over it (the
    // formatter refuses what is not two capitals or digits). Found by tests/bad_input.rs.
    use gyrofix::engine::OutputFormat;
    use gyrofix::sentence::format::SentenceBuf;
    let mut out = SentenceBuf::default();
    for (talker, want) in [("he", "HE"), ("hE", "HE"), ("a1", "A1"), ("HC", "HC")] {
        let mut d = Drive::new(&Config::default());
        let c = d
            .gyro(DAY334, &nmea(&format!("{talker}HDT,12.5,T")))
            .unwrap();
        c.format(&OutputFormat::default(), &mut out);
        assert_eq!(
            out.as_str(),
            format!("{}\r\n", nmea(&format!("{want}HDT,12.50,T")))
        );
    }
}

#[test]
fn wave_yaw_in_a_long_gap_does_not_wear_the_gps_value_away() {
    // Two hours without GPS on a steady course with ±2° of yaw: the correction must stay with the
    // last GPS value, 0.6° off the model, not decay to the model step by step.
    let mut cfg = fixed_lag_cfg();
    cfg.correction.theta_m = Some(CURVE334.theta_m);
    cfg.correction.theta_i = Some(CURVE334.theta_i);
    let mut d = Drive::new(&cfg);
    let yaw = |s: f64| 90.0 + 2.0 * (s * 0.6).sin();
    let off = |h: f64| CURVE334.value(h) + 0.6;
    let t = sail(&mut d, DAY334, 600.0, &yaw, &off, &|_| true);
    let _ = sail(&mut d, t, 7200.0, &yaw, &off, &|_| false);
    let c = d.last();
    assert!(
        (c.correction - off(c.gyro_heading)).abs() < 0.1,
        "{c:?} vs {}",
        off(c.gyro_heading)
    );
}

#[test]
fn the_offset_estimator_carries_the_gps_offset_across_a_turn() {
    let mut cfg = fixed_lag_cfg();
    cfg.correction.estimator = gyrofix::config::EstimatorKind::Offset;
    // No refit in so short a run: the offset stays a drift the model does not know about.
    cfg.correction.coverage_steps = 10_000;
    cfg.correction.theta_m = Some(CURVE334.theta_m);
    cfg.correction.theta_i = Some(CURVE334.theta_i);
    let mut d = Drive::new(&cfg);
    // The gyro is 0.5° off its model (a drift the model does not know about).
    let off = |h: f64| CURVE334.value(h) + 0.5;
    let t = sail(&mut d, DAY334, 600.0, &|_| 0.0, &off, &|_| true);
    let course = |s: f64| (s * 1.0).min(180.0);
    let _ = sail(&mut d, t, 400.0, &course, &off, &|_| false);
    let c = d.last();
    assert!((c.correction - off(180.0)).abs() < 0.05, "{c:?}");
    // The paper's estimator takes the model's absolute value there instead.
    let mut cfg = cfg.clone();
    cfg.correction.estimator = gyrofix::config::EstimatorKind::Paper;
    let mut d = Drive::new(&cfg);
    let t = sail(&mut d, DAY334, 600.0, &|_| 0.0, &off, &|_| true);
    let _ = sail(&mut d, t, 400.0, &course, &off, &|_| false);
    assert!(
        (d.last().correction - CURVE334.value(180.0)).abs() < 0.05,
        "{:?}",
        d.last()
    );
}

#[test]
fn a_gps_compass_in_dead_reckoning_is_not_a_reference() {
    // A GPS compass sending THS: 103° against the gyro's 100°. In mode A it is the GPS and
    // pairs (+3°); in mode E it is coasting on its own rate sensor, and is screened out.
    for mode in ["A", "E"] {
        let mut d = Drive::new(&fixed_lag_cfg());
        a_minute_at_10_hz(&mut d, &hdt("HE", 100.0), |_| {
            nmea(&format!("GPTHS,103.00,{mode}"))
        });
        let (c, st) = (d.last(), d.engine.stats());
        if mode == "A" {
            assert_eq!(c.source, Source::Gps, "{c:?}");
            assert!((c.correction - 3.0).abs() < 1e-9, "{c:?}");
        } else {
            assert_eq!((c.source, st.pairs), (Source::None, 0), "{c:?}");
            assert_eq!(st.rejected.get("estimated heading").copied(), Some(120));
        }
    }
}

#[test]
fn a_gyro_in_dead_reckoning_is_corrected_and_stays_flagged() {
    // THS mode E from the gyro is usable, flagged (docs/design.md §3): corrected by the GPS like any
    // other, and the mirrored sentence still says E.
    use gyrofix::engine::OutputFormat;
    use gyrofix::sentence::format::SentenceBuf;
    let mut d = Drive::new(&fixed_lag_cfg());
    a_minute_at_10_hz(&mut d, &nmea("HETHS,100.00,E"), |_| att(103.0));
    let c = d.last();
    assert_eq!(c.source, Source::Gps, "{c:?}");
    assert!((c.correction - 3.0).abs() < 1e-6, "{c:?}");
    let mut out = SentenceBuf::default();
    c.format(&OutputFormat::default(), &mut out);
    assert_eq!(out.as_str(), format!("{}\r\n", nmea("HETHS,103.00,E")));
}

#[test]
fn a_seapath_that_stops_reporting_its_quality_is_not_trusted() {
    // `$PSXN,20` said "heading invalid" (quality 2), then no more quality records: its
    // `$PSXN,23` headings stay out once the report is older than `seapath_quality_age` (5 s),
    // as "quality stale", not trusted ungated. When the reports come back normal, they pair.
    let mut d = Drive::new(&fixed_lag_cfg());
    d.attitude(DAY334, &nmea("PSXN,20,0,0,2,0"));
    let heading = nmea("PSXN,23,0.1,0.2,103.00,0.0");
    a_minute_at_10_hz(&mut d, &hdt("HE", 100.0), |_| heading.clone());
    let st = d.engine.stats();
    assert_eq!(st.pairs_accepted, 0, "{:?}", st.rejected);
    assert_eq!(st.rejected.get("heading quality").copied(), Some(10));
    assert_eq!(st.rejected.get("quality stale").copied(), Some(110));
    for i in 600..1200i64 {
        let t = DAY334 + i * S / 10;
        d.gyro(t, &hdt("HE", 100.0));
        if i % 10 == 0 {
            d.attitude(t, &nmea("PSXN,20,0,0,0,0"));
        }
        if i % 5 == 2 {
            d.attitude(t + 30_000, &heading);
        }
    }
    let c = d.last();
    assert_eq!(c.source, Source::Gps, "{c:?}");
    assert!((c.correction - 3.0).abs() < 1e-9, "{c:?}");
    // A GPS compass that never reports a quality is screened only on what it sends.
    let mut d = Drive::new(&fixed_lag_cfg());
    a_minute_at_10_hz(&mut d, &hdt("HE", 100.0), |_| nmea("GPHDT,103.00,T"));
    assert_eq!(d.last().source, Source::Gps);
}

/// Found by a review: quality records the parser could not read (`$PSXN,20,0,0,2,x`: heading
/// invalid, roll-pitch quality garbled) were dropped as `bad field`, the input looked like one
/// that never reports a quality, and 26 of 30 headings went in. An unreadable report gates
/// like an invalid one, until a readable report.
#[test]
fn a_seapath_whose_quality_records_cannot_be_read_is_not_trusted() {
    for garbled in [
        "PSXN,20,0,0,2,x",
        "PSXN,20,0,0,2,",
        "PSXN,20,,,2,0",
        "PSXN,20,0,0,+2,0",
    ] {
        let mut d = Drive::new(&fixed_lag_cfg());
        let heading = nmea("PSXN,23,0.1,0.2,103.00,0.0");
        for i in 0..600i64 {
            let t = DAY334 + i * S / 10;
            d.gyro(t, &hdt("HE", 100.0));
            if i % 10 == 0 {
                d.attitude(t + 10_000, &nmea(garbled));
            }
            if i % 5 == 2 {
                d.attitude(t + 30_000, &heading);
            }
        }
        let st = d.engine.stats();
        assert_eq!(st.pairs_accepted, 0, "{garbled}: {:?}", st.rejected);
        assert_eq!(
            st.rejected.get("bad quality record").copied(),
            Some(60),
            "{garbled}"
        );
        assert_eq!(
            st.rejected.get("heading quality").copied(),
            Some(120),
            "{garbled}"
        );
        // Readable and normal again: the headings pair.
        for i in 600..1200i64 {
            let t = DAY334 + i * S / 10;
            d.gyro(t, &hdt("HE", 100.0));
            if i % 10 == 0 {
                d.attitude(t + 10_000, &nmea("PSXN,20,0,0,0,0"));
            }
            if i % 5 == 2 {
                d.attitude(t + 30_000, &heading);
            }
        }
        assert_eq!(d.last().source, Source::Gps, "{garbled}");
        assert!((d.last().correction - 3.0).abs() < 1e-9);
    }
}

#[test]
fn a_pos_mv_is_screened_on_its_imu_status_when_asked() {
    // The UHDAS POS MV record (heading sd 0.012°) with IMU status 1 (good) and 0: unchecked by
    // default, both pair; with `imu_ok = [1]` only the good one does.
    for (imu_ok, want) in [(vec![], 120), (vec![1u8], 60)] {
        let mut cfg = fixed_lag_cfg();
        cfg.screening.imu_ok = imu_ok;
        let mut d = Drive::new(&cfg);
        a_minute_at_10_hz(&mut d, &hdt("HE", 100.0), |i| {
            let imu = (i / 5) % 2;
            nmea(&format!(
                "PASHR,1839{:02}.{:03},103.00,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,{imu}",
                i / 10,
                (i % 10) * 100 + 30
            ))
        });
        let st = d.engine.stats();
        assert_eq!(st.attitude_records, want, "{:?}", st.rejected);
        assert_eq!(
            st.rejected.get("imu status").copied().unwrap_or(0),
            120 - want
        );
        assert_eq!(d.last().source, Source::Gps);
    }
}

#[test]
fn ignored_lines_are_counted_for_the_input_they_came_on() {
    // A gyro that also sends ROT; an Ashtech that also sends its position record.
    let mut d = Drive::new(&Config::default());
    d.gyro(DAY334, "$HEROT,0.0,A*2B");
    d.gyro(DAY334 + S / 10, "$HEROT,0.0,A*2B");
    d.attitude(DAY334 + S / 5, &nmea("PASHR,POS,0,10,123456.00,,,,,,,,,,"));
    let st = d.engine.stats();
    assert_eq!((st.ignored, st.attitude_ignored), (3, 1), "{st:?}");
}
