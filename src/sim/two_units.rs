//! Tests of a ship with two gyros and two attitude receivers (issue 27): the second units'
//! offsets, their own outages, the primary gyro's failure, and the primary's lines unchanged by
//! the second units' presence.

use super::*;
use crate::angle::wrap180;
use std::collections::HashMap;

const HOUR: Micros = 3600 * MICROS_PER_SEC;

fn run(cfg: SimConfig) -> Vec<SimEvent> {
    Simulator::new(cfg).unwrap().collect()
}

fn two(hours: f64, seed: u64) -> SimConfig {
    SimConfig {
        hours,
        seed,
        gyros: 2,
        receivers: 2,
        faults: false,
        ..SimConfig::default()
    }
}

/// (time, input, line) of one unit's events.
fn lines_of(evs: &[SimEvent], unit: usize) -> Vec<(Micros, Input, &str)> {
    evs.iter()
        .filter(|e| e.unit == unit)
        .map(|e| (e.t, e.input, e.line.as_str()))
        .collect()
}

/// Equal, or says where they first differ (rather than printing thousands of lines).
fn same<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], what: &str) {
    if let Some(i) = (0..a.len().min(b.len())).find(|&i| a[i] != b[i]) {
        panic!("{what}: line {i} differs: {:?} vs {:?}", a[i], b[i]);
    }
    assert_eq!(a.len(), b.len(), "{what}: lengths");
}

fn gyro_heading(line: &str) -> f64 {
    line[7..13].parse().unwrap()
}

/// Ashtech records by time of week (hundredths of a second): heading.
fn records(evs: &[SimEvent], unit: usize) -> HashMap<i64, f64> {
    evs.iter()
        .filter(|e| e.unit == unit && e.line.starts_with("$PASHR,ATT,"))
        .map(|e| {
            let f: Vec<&str> = e.line.split(',').collect();
            let tow: f64 = f[2].parse().unwrap();
            ((tow * 100.0).round() as i64, f[3].parse().unwrap())
        })
        .collect()
}

#[test]
fn the_default_is_one_gyro_and_one_receiver() {
    let d = SimConfig {
        hours: 0.2,
        ..SimConfig::default()
    };
    assert_eq!((d.gyros, d.receivers, d.gyro_fail), (1, 1, None));
    let explicit = SimConfig {
        gyros: 1,
        receivers: 1,
        gyro_fail: None,
        ..d
    };
    let a = run(d);
    assert!(a.len() > 5000, "{}", a.len());
    assert!(a.iter().all(|e| e.unit == 0));
    assert_eq!(a, run(explicit));
}

/// The primary's lines (times, order, bytes, faults included) do not move when the second units
/// are added, in any scenario; with one receiver its truth does not either.
#[test]
fn second_units_leave_the_primarys_lines_as_they_were() {
    for scenario in Scenario::ALL {
        for seed in [1, 4] {
            let mut one = SimConfig {
                scenario,
                seed,
                hours: 0.3,
                ..SimConfig::default()
            };
            if scenario == Scenario::Powerfail {
                one.start += (15 * 3600 + 55 * 60) * MICROS_PER_SEC;
            }
            let base = run(one);
            let both = run(SimConfig {
                gyros: 2,
                receivers: 2,
                ..one
            });
            same(
                &lines_of(&base, 0),
                &lines_of(&both, 0),
                &format!("{scenario} {seed}"),
            );
            // Powerfail: five minutes before the cut, three after it.
            assert!(lines_of(&both, 1).len() > 2000, "{scenario} {seed}");
            let gyros2 = run(SimConfig { gyros: 2, ..one });
            let primary: Vec<&SimEvent> = gyros2.iter().filter(|e| e.unit == 0).collect();
            assert_eq!(primary.len(), base.len());
            assert!(primary.iter().zip(&base).all(|(a, b)| *a == b));
            let mut t = 0;
            for e in &both {
                assert!(e.t >= t, "{scenario} {seed}: out of order");
                t = e.t;
            }
        }
    }
}

#[test]
fn the_second_gyro_reads_about_a_degree_lower() {
    let sim = Simulator::new(two(3.0, 2)).unwrap();
    let (m0, m1) = (
        sim.gyro_model().clone(),
        sim.gyro_model_of(1).unwrap().clone(),
    );
    assert!(sim.gyro_model_of(2).is_none());
    let evs: Vec<SimEvent> = sim.collect();
    let g = |u: usize| -> Vec<&SimEvent> {
        evs.iter()
            .filter(|e| e.unit == u && e.input == Input::Gyro)
            .collect()
    };
    let (g0, g1) = (g(0), g(1));
    assert_eq!(g0.len(), g1.len());
    assert!((53_990..=54_000).contains(&g0.len()), "{}", g0.len());
    let (mut sum, mut resid) = (0.0, 0.0);
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (a, b) in g0.iter().zip(&g1) {
        // The same nominal tick, each with up to 2 ms of its own timing jitter.
        assert!((a.t - b.t).abs() < 2000, "{} {}", a.t, b.t);
        let (h0, h1) = (gyro_heading(&a.line), gyro_heading(&b.line));
        let d = wrap180(h0 - h1);
        sum += d;
        lo = lo.min(d);
        hi = hi.max(d);
        let (ta, tb) = (a.truth.unwrap(), b.truth.unwrap());
        // Each line carries its own gyro's truth: one ship, two gyros.
        assert_eq!((ta.gyro_heading, tb.gyro_heading), (h0, h1));
        assert!(wrap180(ta.true_heading - tb.true_heading).abs() < 0.05);
        assert!((wrap180(tb.true_correction - ta.true_correction) - d).abs() < 0.06);
        // What the two error models say, apart from jitter and quantisation.
        let want = m1.correction(b.t, h1, tb.latitude) - m0.correction(a.t, h0, ta.latitude);
        resid += wrap180(tb.true_correction - ta.true_correction) - want;
    }
    let n = g0.len() as f64;
    let (mean, resid) = (sum / n, resid / n);
    eprintln!("gyro 1 − gyro 2: mean {mean:.3}°, range {lo:.2}..{hi:.2}, vs models {resid:.4}°");
    assert!((0.7..=1.3).contains(&mean), "{mean}");
    // Its own error curve and drift, not noise.
    assert!(resid.abs() < 0.02, "{resid}");
    assert!(lo > 0.3 && hi < 1.9, "{lo} {hi}");
}

#[test]
fn the_second_receiver_reads_the_antenna_offset_and_has_its_own_gaps() {
    let evs = run(two(6.0, 3));
    let (r0, r1) = (records(&evs, 0), records(&evs, 1));
    let both: Vec<f64> = r0
        .iter()
        .filter_map(|(k, h0)| r1.get(k).map(|h1| wrap180(h1 - h0)))
        .collect();
    let n = both.len() as f64;
    let mean = both.iter().sum::<f64>() / n;
    let sd = (both.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    eprintln!(
        "{} common epochs: receiver 2 − 1 mean {mean:.4}°, sd {sd:.3}°",
        both.len()
    );
    assert!(both.len() > 3000, "{}", both.len());
    assert!((mean - 0.84).abs() < 0.02, "{mean}");
    // Two noises of 0.05° each (and their 4-decimal printing).
    assert!((0.055..0.09).contains(&sd), "{sd}");
    // Gaps: each has records at epochs the other has not, for at least ten minutes (1200
    // epochs at 2 Hz) of the six hours.
    let only0 = r0.keys().filter(|k| !r1.contains_key(k)).count();
    let only1 = r1.keys().filter(|k| !r0.contains_key(k)).count();
    eprintln!(
        "records: {} and {}, only 1: {only0}, only 2: {only1}",
        r0.len(),
        r1.len()
    );
    assert!(only0 > 1200 && only1 > 1200, "{only0} {only1}");
    // And GGA comes from both, once a second each.
    for u in [0, 1] {
        let gga = evs
            .iter()
            .filter(|e| e.unit == u && e.line.starts_with("$GPGGA"))
            .count();
        assert!((21_590..=21_600).contains(&gga), "unit {u}: {gga}");
    }
}

#[test]
fn the_primary_gyro_fails_between_hours_1_and_2() {
    let cfg = SimConfig {
        gyro_fail: Some((1.0, 1.0)),
        ..two(3.0, 5)
    };
    assert_eq!(
        cfg.gyro_fail_window(),
        Some((cfg.start + HOUR, cfg.start + 2 * HOUR))
    );
    let evs = run(cfg);
    let times = |u: usize| -> Vec<Micros> {
        evs.iter()
            .filter(|e| e.unit == u && e.input == Input::Gyro)
            .map(|e| e.t - cfg.start)
            .collect()
    };
    let (g0, g1) = (times(0), times(1));
    let before = g0.iter().filter(|&&t| t < HOUR).count();
    let during = g0
        .iter()
        .filter(|&&t| (HOUR..2 * HOUR).contains(&t))
        .count();
    let after = g0.iter().filter(|&&t| t >= 2 * HOUR).count();
    assert_eq!(during, 0);
    assert_eq!((before, after), (18_000, 18_000));
    // Up to the failure and from its end, at the gyro's 0.2 s.
    let last = g0.iter().copied().filter(|&t| t < HOUR).max().unwrap();
    let first = g0.iter().copied().find(|&t| t >= 2 * HOUR).unwrap();
    assert!(HOUR - last <= 200_000, "{last}");
    assert!(first - 2 * HOUR < 2000, "{first}");
    // Gyro 2 throughout: 5 Hz with no gap over 0.21 s.
    assert_eq!(g1.len(), 54_000);
    let gap = g1.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    assert!(gap < 210_000, "{gap}");
    // The receivers and gyro 2 do not notice: the same lines as without the failure.
    let healthy = run(two(3.0, 5));
    same(&lines_of(&evs, 1), &lines_of(&healthy, 1), "lane 1");
    // Receiver 1's records and times too. (Its GGA can differ in the sixth decimal of the
    // minutes: the lane's ship integrates its position at the instants it is asked for, and the
    // silent gyro asks less often.)
    let att = |evs: &[SimEvent]| -> Vec<(Micros, String)> {
        evs.iter()
            .filter(|e| e.input == Input::Attitude)
            .map(|e| {
                let gga = e.line.starts_with("$GPGGA");
                (e.t, if gga { String::new() } else { e.line.clone() })
            })
            .collect()
    };
    same(&att(&evs), &att(&healthy), "attitude");
}

#[test]
fn unit_counts_and_the_failure_are_checked() {
    let ok = SimConfig::default();
    for (c, says) in [
        (SimConfig { gyros: 0, ..ok }, "gyros must be 1 or 2, not 0"),
        (SimConfig { gyros: 3, ..ok }, "gyros must be 1 or 2, not 3"),
        (
            SimConfig { receivers: 0, ..ok },
            "receivers must be 1 or 2, not 0",
        ),
        (
            SimConfig {
                gyro_fail: Some((-1.0, 1.0)),
                ..ok
            },
            "gyro_fail must start at 0 h or later into the run, not -1 h",
        ),
        (
            SimConfig {
                gyro_fail: Some((1.0, 0.0)),
                ..ok
            },
            "gyro_fail must last a positive number of hours, not 0",
        ),
        (
            SimConfig {
                gyro_fail: Some((30.0, 1.0)),
                ..ok
            },
            "gyro_fail starts at 30 h, not before the end of the 24 h run",
        ),
    ] {
        assert_eq!(c.validate().unwrap_err(), says);
    }
    assert!(SimConfig {
        gyro_fail: Some((23.0, 5.0)),
        gyros: 2,
        receivers: 2,
        ..ok
    }
    .validate()
    .is_ok());
}
