//! The simulator against the paper's figures and its own promises: determinism, time order,
//! truth that matches the printed lines, the coverage pattern of §2/§5, the turn-rate limit, the
//! power failure of day 334, the Drake Passage latitudes, valid checksums, constant memory.

use gyrofix::angle::{diff, wrap180};
use gyrofix::engine::{Input, Source};
use gyrofix::sim::coverage::{CoverageMeter, CoverageStats};
use gyrofix::sim::gyro::{CurveForm, DAY_334, DAY_335};
use gyrofix::sim::nmea::checksum_ok;
use gyrofix::sim::score::{score, Scorer};
use gyrofix::sim::{AttitudeKind, Scenario, SimConfig, SimEvent, Simulator, Truth};
use gyrofix::time::{Micros, MICROS_PER_SEC};
mod common;

use common::alloc::live;

#[global_allocator]
static ALLOC: common::alloc::Counting = common::alloc::Counting;

fn run(cfg: SimConfig) -> Vec<SimEvent> {
    Simulator::new(cfg).unwrap().collect()
}

fn cfg(scenario: Scenario, hours: f64) -> SimConfig {
    SimConfig {
        scenario,
        hours,
        ..SimConfig::default()
    }
}

const H: Micros = 3600 * MICROS_PER_SEC;

#[test]
fn same_seed_same_lines_and_different_seeds_differ() {
    let a = run(cfg(Scenario::Box, 2.0));
    let b = run(cfg(Scenario::Box, 2.0));
    assert_eq!(a, b);
    let c = run(SimConfig {
        seed: 2,
        ..cfg(Scenario::Box, 2.0)
    });
    assert_ne!(a.len(), 0);
    let same = a.iter().zip(&c).filter(|(x, y)| x.line == y.line).count();
    assert!(same < a.len() / 10, "{same} of {} lines equal", a.len());
}

#[test]
fn faults_change_nothing_but_the_lines() {
    let on = run(cfg(Scenario::Box, 3.0));
    let off = run(SimConfig {
        faults: false,
        ..cfg(Scenario::Box, 3.0)
    });
    let truths = |v: &[SimEvent]| -> Vec<Truth> { v.iter().filter_map(|e| e.truth).collect() };
    assert_eq!(truths(&on), truths(&off));
}

#[test]
fn events_are_in_time_order_in_every_scenario_and_format() {
    for s in Scenario::ALL {
        for f in AttitudeKind::ALL {
            let c = SimConfig {
                attitude_format: f,
                ..cfg(s, 1.0)
            };
            let mut last = c.start;
            let mut n = 0;
            for ev in Simulator::new(c).unwrap() {
                assert!(ev.t >= last, "{s} {f}: {} after {}", ev.t, last);
                assert!(ev.t < c.end());
                last = ev.t;
                n += 1;
            }
            assert!(n > 20_000, "{s} {f}: {n}");
        }
    }
}

#[test]
fn every_gyro_line_prints_its_truth() {
    let mut n = 0;
    let mut damaged = 0;
    for ev in Simulator::new(cfg(Scenario::Box, 6.0)).unwrap() {
        if ev.input != Input::Gyro {
            assert!(ev.truth.is_none());
            continue;
        }
        let t = ev.truth.expect("every gyro line has its truth");
        assert_eq!(t.t, ev.t);
        assert_eq!(t.true_correction, wrap180(t.true_heading - t.gyro_heading));
        assert!((0.0..360.0).contains(&t.true_heading) && (0.0..360.0).contains(&t.gyro_heading));
        // 0.1° inside, two decimals printed.
        assert!(((t.gyro_heading * 10.0).round() - t.gyro_heading * 10.0).abs() < 1e-9);
        if !checksum_ok(&ev.line) {
            damaged += 1;
            continue;
        }
        let field = ev
            .line
            .strip_prefix("$HEHDT,")
            .unwrap()
            .split(',')
            .next()
            .unwrap();
        assert_eq!(field.len(), 6, "{}", ev.line);
        assert_eq!(field.parse::<f64>().unwrap(), t.gyro_heading, "{}", ev.line);
        assert!(ev.line.ends_with(&format!(
            ",T*{:02X}",
            gyrofix::sim::nmea::checksum(ev.line.as_bytes())
        )));
        n += 1;
    }
    assert!(n > 100_000);
    // Gyro lines are damaged at 1 in 20 000.
    assert!(damaged < 20, "{damaged}");
}

#[test]
fn every_line_has_a_valid_checksum_without_faults() {
    for f in AttitudeKind::ALL {
        for s in [Scenario::Box, Scenario::Powerfail] {
            let c = SimConfig {
                faults: false,
                attitude_format: f,
                ..cfg(s, 4.0)
            };
            let mut kinds = std::collections::BTreeSet::new();
            for ev in Simulator::new(c).unwrap() {
                assert!(checksum_ok(&ev.line), "{f}: {:?}", ev.line);
                assert!(ev.line.len() <= 82, "{}", ev.line);
                assert!(
                    ev.line.bytes().all(|b| (0x20..0x7f).contains(&b)),
                    "{:?}",
                    ev.line
                );
                assert!(
                    !ev.line.contains(",,,,,"),
                    "empty record without faults: {}",
                    ev.line
                );
                kinds.insert(
                    ev.line.split(',').next().unwrap().to_string()
                        + if ev.line.starts_with("$PSXN") {
                            &ev.line[5..8]
                        } else {
                            ""
                        },
                );
                if ev.line.starts_with("$PASHR,ATT") {
                    assert!(
                        ev.line.ends_with(&format!(
                            ",0*{:02X}",
                            gyrofix::sim::nmea::checksum(ev.line.as_bytes())
                        )),
                        "{}",
                        ev.line
                    );
                }
            }
            let want: &[&str] = match f {
                AttitudeKind::Ashtech => &["$HEHDT", "$PASHR", "$GPGGA", "$GPVTG"],
                AttitudeKind::PosMv => &["$HEHDT", "$PASHR", "$INGGA", "$INVTG"],
                AttitudeKind::Seapath => &["$HEHDT", "$PSXN,20", "$PSXN,23", "$INGGA", "$INVTG"],
            };
            for w in want {
                assert!(kinds.contains(*w), "{f}: {kinds:?}");
            }
        }
    }
}

#[test]
fn faults_bring_every_kind_of_bad_line() {
    let (mut flagged, mut wild, mut empty, mut bad_sum, mut truncated, mut non_ascii) =
        (0, 0, 0, 0, 0, 0);
    let mut last_good: Option<f64> = None;
    for ev in Simulator::new(cfg(Scenario::Box, 24.0)).unwrap() {
        if ev.input != Input::Attitude {
            if let Some(t) = ev.truth {
                last_good = Some(t.true_heading);
            }
            continue;
        }
        let l = &ev.line;
        if !l.is_ascii() {
            non_ascii += 1;
        }
        if !checksum_ok(l) {
            if l.contains('*') {
                bad_sum += 1;
            } else {
                truncated += 1;
            }
            continue;
        }
        if let Some(rest) = l.strip_prefix("$PASHR,ATT,") {
            let f: Vec<&str> = rest.split(['*', ',']).collect();
            if f[1].is_empty() {
                empty += 1;
            } else if f[6] == "1" {
                flagged += 1;
            } else if let (Ok(h), Some(th)) = (f[1].parse::<f64>(), last_good) {
                if diff(h, th).abs() > 10.0 {
                    wild += 1;
                }
            }
        }
    }
    assert!(flagged > 10_000, "flagged {flagged}");
    assert!(wild > 100, "wild {wild}");
    assert!(empty > 1000, "empty {empty}");
    assert!(
        bad_sum > 10 && truncated > 10 && non_ascii > 0,
        "{bad_sum} {truncated} {non_ascii}"
    );
}

/// Coverage of a run's Ashtech records, screened as the paper did (flag) and as UHDAS does
/// (mrms ≤ 0.015 m, brms ≤ 0.2 m), and the share of gyro lines with `gps_available`.
fn ashtech_coverage(c: SimConfig) -> (CoverageStats, f64) {
    let mut m = CoverageMeter::new(c.start, CoverageMeter::min_good_for(c.attitude_hz));
    let (mut gyro, mut avail) = (0u64, 0u64);
    for ev in Simulator::new(c).unwrap() {
        if let Some(t) = ev.truth {
            gyro += 1;
            avail += t.gps_available as u64;
            continue;
        }
        let Some(rest) = ev.line.strip_prefix("$PASHR,ATT,") else {
            continue;
        };
        if !checksum_ok(&ev.line) {
            continue;
        }
        let f: Vec<&str> = rest.split(['*', ',']).collect();
        if f[1].is_empty() {
            continue; // no solution: part of a gap
        }
        let num = |i: usize| f[i].parse::<f64>().unwrap_or(f64::INFINITY);
        m.record(ev.t, f[6] == "0" && num(4) <= 0.015 && num(5) <= 0.2);
    }
    (m.finish(c.end()), avail as f64 / gyro as f64)
}

/// The paper (§2, §5), typical 24 h at 68°S: 29 gaps over a minute, 6 over ten, 43 % of 15-min
/// intervals with acceptable data. The deck process puts exactly 29 and 6 silences in each day
/// (tolerance: ±1, for a damaged or stray record inside a silence or a gap cut at midnight); the
/// share of good intervals has a mean of 43 % and a day-to-day sd of 2.3 points (200 simulated
/// days, see `sim::outages`), so a single day must be within ±7 points (3 sd).
#[test]
fn a_day_of_box_survey_has_the_papers_coverage() {
    for seed in [1, 2, 3] {
        let c = SimConfig {
            seed,
            ..cfg(Scenario::Box, 24.0)
        };
        let (st, avail) = ashtech_coverage(c);
        eprintln!("seed {seed}: {st}");
        assert!((28..=30).contains(&st.gaps_over_1min), "seed {seed}: {st}");
        assert!((5..=7).contains(&st.gaps_over_10min), "seed {seed}: {st}");
        assert_eq!(st.intervals, 96);
        assert!(
            (st.good_fraction() - 0.43).abs() <= 0.07,
            "seed {seed}: {st}"
        );
        // gps_available is the same pattern seen from the truth.
        let good_share = st.good_records as f64 / (24.0 * 3600.0 * 2.0);
        assert!((avail - good_share).abs() < 0.02, "{avail} {good_share}");
    }
}

#[test]
fn turn_rates_stay_under_the_configured_maximum() {
    for max in [0.5, 1.0] {
        let c = SimConfig {
            max_turn_rate: max,
            ..cfg(Scenario::Box, 12.0)
        };
        let sim = Simulator::new(c).unwrap();
        let bound = sim.heading_rate_bound();
        let truths: Vec<Truth> = sim.filter_map(|e| e.truth).collect();
        let mut peak_1min: f64 = 0.0;
        for w in truths.windows(2) {
            let r = diff(w[1].true_heading, w[0].true_heading) / ((w[1].t - w[0].t) as f64 / 1e6);
            assert!(r.abs() <= bound * 1.01, "{r} > {bound}");
        }
        // Over a minute wave yaw averages out (≤ 2 × its amplitude / 60 s < 0.1°/s) and what is
        // left is the manoeuvre.
        for i in (300..truths.len()).step_by(25) {
            let (a, b) = (&truths[i - 300], &truths[i]);
            let r = diff(b.true_heading, a.true_heading).abs() / ((b.t - a.t) as f64 / 1e6);
            peak_1min = peak_1min.max(r);
        }
        assert!(peak_1min <= max + 0.1, "{peak_1min}");
        assert!(
            peak_1min >= 0.6 * max,
            "turns happen at close to the maximum: {peak_1min}"
        );
    }
}

/// Mean of `true_correction − (curve(gyro) + other terms)` over gyro lines on courses within 20°
/// of `course`, in `[from, to)`: near zero for the curve in force (the lag and jitter average out).
fn mean_residual(
    sim_model: &gyrofix::sim::gyro::GyroModel,
    truths: &[Truth],
    from: Micros,
    to: Micros,
    course: f64,
    curve: &gyrofix::sim::gyro::Curve,
) -> (f64, usize) {
    let sel: Vec<f64> = truths
        .iter()
        .filter(|t| t.t >= from && t.t < to && diff(t.gyro_heading, course).abs() < 20.0)
        .map(|t| t.true_correction - curve.at(t.gyro_heading) - sim_model.offset(t.t, t.latitude))
        .collect();
    (sel.iter().sum::<f64>() / sel.len().max(1) as f64, sel.len())
}

#[test]
fn powerfail_switches_the_curve_at_1600_on_day_334() {
    let c = cfg(Scenario::Powerfail, 24.0);
    let sim = Simulator::new(c).unwrap();
    let model = sim.gyro_model().clone();
    let (off, on) = c.power_cut().unwrap();
    assert_eq!(
        gyrofix::time::iso_string(off),
        "1992-11-29T16:00:00.000000Z"
    );
    assert_eq!(gyrofix::time::day_of_year(off), 334);
    assert_eq!(model.curve(off - 1), DAY_334);
    assert_eq!(model.curve(on), DAY_335);
    assert_eq!(
        (DAY_334.form, DAY_335.form),
        (CurveForm::Cos, CurveForm::Sin)
    );
    let ev: Vec<SimEvent> = sim.collect();
    // Everything is off during the cut.
    assert!(!ev.iter().any(|e| e.t >= off && e.t < on));
    let first_after = ev
        .iter()
        .find(|e| e.t >= on && e.input == Input::Gyro)
        .unwrap();
    assert!(first_after.t - on < MICROS_PER_SEC);
    let truths: Vec<Truth> = ev.iter().filter_map(|e| e.truth).collect();
    let start = c.start;
    for course in [0.0, 180.0] {
        let (before_cos, n1) = mean_residual(&model, &truths, start, off, course, &DAY_334);
        let (before_sin, _) = mean_residual(&model, &truths, start, off, course, &DAY_335);
        let (after_sin, n2) = mean_residual(&model, &truths, on, c.end(), course, &DAY_335);
        let (after_cos, _) = mean_residual(&model, &truths, on, c.end(), course, &DAY_334);
        assert!(n1 > 1000 && n2 > 1000, "{course}: {n1} {n2}");
        assert!(
            before_cos.abs() < 0.1 && after_sin.abs() < 0.1,
            "{course}: {before_cos} {after_sin}"
        );
        // The curves differ by 1.4–1.7° at 0° and 180°.
        assert!(
            before_sin.abs() > 1.0 && after_cos.abs() > 1.0,
            "{course}: {before_sin} {after_cos}"
        );
    }
}

#[test]
fn drake_goes_from_52_to_61_south_in_three_days_on_165() {
    // Fewer sentences per second: the ship is the same.
    let c = SimConfig {
        gyro_hz: 0.2,
        attitude_hz: 0.2,
        ..cfg(Scenario::Drake, 72.0)
    };
    let truths: Vec<Truth> = Simulator::new(c).unwrap().filter_map(|e| e.truth).collect();
    let (first, last) = (truths.first().unwrap(), truths.last().unwrap());
    assert!((first.latitude + 52.0).abs() < 0.01, "{}", first.latitude);
    assert!((last.latitude + 61.0).abs() < 0.05, "{}", last.latitude);
    for t in &truths {
        assert!(diff(t.true_heading, 165.0).abs() < 5.0);
        assert!((7.0..8.5).contains(&t.speed_kn), "{}", t.speed_kn);
    }
    // The latitude-induced drift of Fig. 3: 1.5° over the section, correction more negative to the south.
    let mean_corr = |from: Micros, to: Micros| {
        let s: Vec<f64> = truths
            .iter()
            .filter(|t| t.t >= from && t.t < to)
            .map(|t| t.true_correction)
            .collect();
        s.iter().sum::<f64>() / s.len() as f64
    };
    let d = mean_corr(c.start + 66 * H, c.start + 72 * H) - mean_corr(c.start, c.start + 6 * H);
    assert!((-2.2..-0.8).contains(&d), "{d}");
}

#[test]
fn stationary_is_moored_at_52s_heading_270() {
    let c = cfg(Scenario::Stationary, 12.0);
    let truths: Vec<Truth> = Simulator::new(c).unwrap().filter_map(|e| e.truth).collect();
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for t in &truths {
        assert_eq!(t.speed_kn, 0.0);
        assert!((t.latitude + 51.69).abs() < 1e-6);
        assert!(diff(t.true_heading, 270.0).abs() < 3.0);
        lo = lo.min(t.true_correction);
        hi = hi.max(t.true_correction);
    }
    // Drift, diurnal term, jitter and quantisation: a swing of some tenths, under 1.5°.
    assert!(hi - lo > 0.2 && hi - lo < 1.5, "{lo} {hi}");
}

#[test]
fn score_against_the_truth_stream() {
    let truths: Vec<Truth> = Simulator::new(cfg(Scenario::Box, 2.0))
        .unwrap()
        .filter_map(|e| e.truth)
        .collect();
    let perfect = score(truths.iter().map(|t| (*t, t.true_heading, Source::Gps)));
    assert_eq!(perfect.corrected.rms_deg, 0.0);
    assert_eq!(perfect.corrected.max_cms, 0.0);
    let off = score(truths.iter().map(|t| {
        (
            *t,
            gyrofix::angle::wrap360(t.true_heading - 0.3),
            Source::Model,
        )
    }));
    assert!((off.corrected.rms_deg - 0.3).abs() < 1e-9);
    assert!((off.corrected.mean_deg + 0.3).abs() < 1e-9);
    let mean_speed = truths.iter().map(|t| t.speed_kn).sum::<f64>() / truths.len() as f64;
    let v = mean_speed * 1852.0 / 3600.0 * 0.3f64.to_radians().sin() * 100.0;
    assert!(
        (off.corrected.rms_cms - v).abs() < 0.05,
        "{} {v}",
        off.corrected.rms_cms
    );
    // Raw gyro on the box: the 1.1–2.9° curve.
    assert!(
        (1.0..3.5).contains(&perfect.raw.rms_deg),
        "{}",
        perfect.raw.rms_deg
    );
    let mut s = Scorer::new();
    for t in &truths {
        s.add(t, t.gyro_heading, Source::None);
    }
    assert_eq!(s.score().corrected, perfect.raw);
}

/// A month streams in constant memory: the simulator holds no growing collection (two plan
/// segments, one day's deck in a fixed array, a few numbers per instrument, at most four waiting
/// lines), so the bytes live on the heap after day 1 and after day 30 are the same.
#[test]
fn thirty_days_run_in_constant_memory() {
    let c = SimConfig {
        gyro_hz: 0.2,
        attitude_hz: 0.2,
        ..cfg(Scenario::Powerfail, 30.0 * 24.0)
    };
    let mut at_day = Vec::with_capacity(64);
    let before = live();
    let mut sim = Simulator::new(c).unwrap();
    let mut day = 0;
    let mut n = 0u64;
    for ev in sim.by_ref() {
        n += 1;
        let d = (ev.t - c.start) / (24 * H);
        if d != day {
            day = d;
            at_day.push(live() - before);
        }
        drop(ev);
    }
    assert_eq!(at_day.len(), 29, "{n} events");
    let first = at_day[0];
    assert!(
        at_day.iter().all(|&b| b == first),
        "live bytes per day: {at_day:?}"
    );
    assert!(first < 64 * 1024, "{first}");
    drop(sim);
    assert_eq!(live(), before);
}
