//! The fleet on a made-up ship whose every heading is known: two gyros whose raw headings differ
//! by 1°, two receivers 0.84° apart (NBP1406's two Seapaths), and the faults of issue 27.

use super::fleet::{FleetParams, GyroUnit, ReceiverUnit, SwitchWhy};
use super::params::{AttitudeFormat, Lag};
use super::{Engine, Fleet, Input, Params, Source};
use crate::time::Micros;

const S: Micros = 1_000_000;
/// The gyros' corrections (GPS − gyro): their raw headings differ by 1°.
const CORR: [f64; 2] = [1.8, 0.8];
/// What each receiver reads above the ship's heading (the second's antenna is 0.84° off).
const RX: [f64; 2] = [0.0, 0.84];

fn nmea(body: &str) -> Vec<u8> {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}").into_bytes()
}

/// The ship's true heading at `t`: slow turns of ±20°, under any turn-rate screen.
fn truth(t: Micros) -> f64 {
    let s = t as f64 / 1e6;
    (100.0 + 20.0 * (s * std::f64::consts::TAU / 900.0).sin()).rem_euclid(360.0)
}

fn params(gyros: usize, receivers: usize) -> FleetParams {
    let mut engine = Params::default();
    engine.correction.lag = Lag::Fixed(0.0);
    FleetParams {
        gyros: (0..gyros)
            .map(|g| GyroUnit {
                name: format!("gyro{}", g + 1),
                allow_missing_checksum: false,
            })
            .collect(),
        receivers: (0..receivers)
            .map(|r| ReceiverUnit {
                name: format!("seapath{}", r + 1),
                format: AttitudeFormat::Auto,
                allow_missing_checksum: false,
            })
            .collect(),
        engine,
        stale_after: 2 * S,
        hold: 60 * S,
        backup: false,
    }
}

/// One line of the ship at `t`, in time order: `Some((input, unit, line))`.
struct Ship {
    t: Micros,
    /// Gyro `g` is silent over these (seconds).
    gyro_off: [Option<(f64, f64)>; 2],
    /// Receiver `r` reports reacquiring over these (seconds).
    rx_bad: [Option<(f64, f64)>; 2],
}

impl Ship {
    fn new() -> Ship {
        Ship {
            t: 0,
            gyro_off: [None; 2],
            rx_bad: [None; 2],
        }
    }

    /// Every line of the next 50 ms tick (20 Hz gyros, 10 Hz receivers).
    fn tick(&mut self) -> Vec<(Micros, Input, usize, Vec<u8>)> {
        self.t += 50_000;
        let t = self.t;
        let s = t as f64 / 1e6;
        let within = |w: Option<(f64, f64)>| w.is_some_and(|(a, b)| s >= a && s < b);
        let mut out = Vec::new();
        for (g, (off, corr)) in self.gyro_off.iter().zip(CORR).enumerate() {
            if !within(*off) {
                let h = (truth(t) - corr).rem_euclid(360.0);
                out.push((t, Input::Gyro, g, nmea(&format!("HEHDT,{h:.2},T"))));
            }
        }
        if (t / 50_000) % 2 == 0 {
            for (r, (bad, rx)) in self.rx_bad.iter().zip(RX).enumerate() {
                let h = (truth(t) + rx).rem_euclid(360.0);
                let flag = if within(*bad) { 1 } else { 0 };
                let line = nmea(&format!(
                    "PASHR,ATT,{:.1},{h:.4},0.50,-1.20,0.0020,0.0150,{flag}",
                    s % 604800.0
                ));
                out.push((t + 1, Input::Attitude, r, line));
            }
        }
        out
    }
}

/// The outputs of `fleet` over `secs` of `ship`: (t, gyro, receiver, corrected, source).
fn run(fleet: &mut Fleet, sea: &mut Ship, secs: f64) -> Vec<(Micros, usize, usize, f64, Source)> {
    let mut out = Vec::new();
    while (sea.t as f64) < secs * 1e6 {
        for (t, input, i, line) in sea.tick() {
            let units = match input {
                Input::Gyro => fleet.gyros(),
                Input::Attitude => fleet.receivers(),
            };
            if i >= units {
                continue;
            }
            if let Some(o) = fleet.handle(t, input, i, &line) {
                out.push((
                    t,
                    o.gyro,
                    o.receiver,
                    o.corrected.corrected_heading,
                    o.corrected.source,
                ));
            }
        }
    }
    out
}

fn diff(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

#[test]
fn one_gyro_and_one_receiver_is_the_engine_bit_for_bit() {
    let p = params(1, 1);
    let mut fleet = Fleet::new(&p);
    let mut engine = Engine::new(&p.engine_params(0, 0));
    let mut sea = Ship::new();
    let mut n = 0;
    while sea.t < 600 * S {
        for (t, input, i, line) in sea.tick() {
            if i != 0 {
                continue;
            }
            let a = fleet.handle(t, input, i, &line).map(|o| o.corrected);
            let b = engine.handle(t, input, &line);
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert_eq!(a.corrected_heading.to_bits(), b.corrected_heading.to_bits());
                    assert_eq!(a.uncertainty.to_bits(), b.uncertainty.to_bits());
                    assert_eq!(a.source, b.source);
                    n += 1;
                }
                (None, None) => {}
                (a, b) => panic!("at {t}: fleet {a:?}, engine {b:?}"),
            }
        }
    }
    assert!(n > 11_000, "{n}");
}

#[test]
fn the_second_gyro_takes_over_without_a_jump_and_the_first_returns_after_the_hold() {
    let mut fleet = Fleet::new(&params(2, 1));
    let mut sea = Ship::new();
    sea.gyro_off[0] = Some((900.0, 1500.0));
    let out = run(&mut fleet, &mut sea, 1800.0);
    // Every output is the ship's heading, whichever gyro carries it.
    let settled: Vec<_> = out.iter().filter(|o| o.0 > 300 * S).collect();
    let worst = settled
        .iter()
        .map(|o| diff(o.3, truth(o.0)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.1, "worst {worst}°");
    // The switches: at the start, within stale_after of the failure, and 60 s after the return.
    let switches: Vec<_> = out.windows(2).filter(|w| w[0].1 != w[1].1).collect();
    assert_eq!(switches.len(), 2, "{switches:?}");
    let (a, b) = (switches[0][0], switches[0][1]);
    assert_eq!((a.1, b.1), (0, 1));
    let at = b.0 as f64 / 1e6;
    assert!((900.0..=902.1).contains(&at), "took over at {at} s");
    let turned = diff(truth(b.0), truth(a.0));
    let moved = diff(b.3, a.3);
    assert!(
        (moved - turned).abs() <= 0.1,
        "the output moved {moved}° while the ship turned {turned}°"
    );
    let (a, b) = (switches[1][0], switches[1][1]);
    assert_eq!((a.1, b.1), (1, 0));
    let back = b.0 as f64 / 1e6;
    assert!((1560.0..=1561.0).contains(&back), "returned at {back} s");
    assert!((diff(b.3, a.3) - diff(truth(b.0), truth(a.0))).abs() <= 0.1);
    let why: Vec<_> = fleet.take_switches().iter().map(|s| s.why).collect();
    assert_eq!(
        why,
        [SwitchWhy::Start, SwitchWhy::Failed, SwitchWhy::Returned]
    );
}

#[test]
fn a_flapping_gyro_does_not_flap_the_output() {
    let mut fleet = Fleet::new(&params(2, 1));
    let mut sea = Ship::new();
    sea.gyro_off[0] = Some((600.0, 610.0));
    let _ = run(&mut fleet, &mut sea, 640.0);
    // Back for 30 s, then gone again for 10 s: the hold of 60 s never ran out.
    sea.gyro_off[0] = Some((640.0, 650.0));
    let out = run(&mut fleet, &mut sea, 700.0);
    assert!(
        out.iter().all(|o| o.1 == 1),
        "returned to gyro 1 within the hold"
    );
    let why: Vec<_> = fleet.take_switches().iter().map(|s| s.why).collect();
    assert_eq!(why, [SwitchWhy::Start, SwitchWhy::Failed]);
}

#[test]
fn a_receiver_reacquiring_hands_over_to_the_next_aligned_to_the_primary() {
    let mut fleet = Fleet::new(&params(1, 2));
    let mut sea = Ship::new();
    sea.rx_bad[0] = Some((1200.0, 1800.0));
    let out = run(&mut fleet, &mut sea, 1800.0);
    // The offset learnt while both were good: the second reads 0.84° more.
    let off = fleet.offset(1).known().unwrap();
    assert!((off + 0.84).abs() < 0.02, "offset {off}");
    let before = out.iter().rev().find(|o| o.0 < 1200 * S).unwrap();
    assert_eq!(before.2, 0);
    let after: Vec<_> = out.iter().filter(|o| o.0 > 1230 * S).collect();
    assert!(after.iter().all(|o| o.2 == 1 && o.4 == Source::Gps));
    // The correction moves by less than 0.05° across the hand-over.
    let corr = |o: &(Micros, usize, usize, f64, Source)| diff(o.3, truth(o.0) - CORR[0]);
    let worst = out
        .iter()
        .filter(|o| o.0 > 1100 * S && o.0 < 1400 * S)
        .map(|o| (corr(o) - corr(before)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.05, "the correction moved {worst}°");
    assert!(after.iter().all(|o| diff(o.3, truth(o.0)).abs() < 0.05));
}

#[test]
fn with_every_gyro_gone_the_backup_carries_the_receivers_heading_aligned_to_the_primary() {
    let mut p = params(2, 2);
    p.backup = true;
    let mut fleet = Fleet::new(&p);
    let mut sea = Ship::new();
    sea.gyro_off = [Some((900.0, 1500.0)), Some((900.0, 1500.0))];
    // The primary receiver reacquires for the second half of the gap: the second carries on.
    sea.rx_bad[0] = Some((1200.0, 1500.0));
    let out = run(&mut fleet, &mut sea, 1800.0);
    let gap: Vec<_> = out
        .iter()
        .filter(|o| o.0 > 903 * S && o.0 < 1500 * S)
        .collect();
    assert!(
        gap.iter().all(|o| o.4 == Source::Backup),
        "{:?}",
        gap.first()
    );
    // At the receivers' 10 Hz, from the primary, then (aligned) from the second.
    assert!(gap.len() > 5_900, "{}", gap.len());
    assert!(gap.iter().filter(|o| o.0 < 1199 * S).all(|o| o.2 == 0));
    assert!(gap.iter().filter(|o| o.0 > 1203 * S).all(|o| o.2 == 1));
    let worst = gap
        .iter()
        .map(|o| diff(o.3, truth(o.0)).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.03, "backup {worst}° off the ship's heading");
    // Before and after: the gyros, corrected.
    let after: Vec<_> = out.iter().filter(|o| o.0 > 1501 * S).collect();
    assert!(!after.is_empty() && after.iter().all(|o| o.4 == Source::Gps));
    // Off by default: nothing goes out without a gyro.
    let mut fleet = Fleet::new(&params(2, 2));
    let mut sea = Ship::new();
    sea.gyro_off = [Some((900.0, 1500.0)), Some((900.0, 1500.0))];
    let out = run(&mut fleet, &mut sea, 1200.0);
    assert!(out.iter().all(|o| o.0 < 901 * S && o.4 != Source::Backup));
}
