//! The lead (issue 28) on the simulator, scored against its truth: a gyro with a first-order
//! response of 0.8 s and a pure delay of 0.4 s is brought to the ship's heading of the instant
//! (figure 2), and a gyro that is already on time is left as it was (figure 3). Each run is
//! scored after a first hour in which the correction, the lag and the lead are learnt.

use gyrofix::config::{Config, LeadMode};
use gyrofix::engine::{Engine, Input};
use gyrofix::sim::score::{Score, Scorer};
use gyrofix::sim::{Scenario, SimConfig, Simulator};
use gyrofix::time::MICROS_PER_SEC;

const WARM_UP_S: i64 = 3600;

fn run(sim: SimConfig, lead: LeadMode) -> Score {
    let mut cfg = Config::default();
    cfg.correction.lead = lead;
    let mut engine = Engine::new(&cfg.engine_params());
    let mut score = Scorer::new();
    let start = sim.start;
    for ev in Simulator::new(sim).unwrap() {
        let out = engine.handle(ev.t, ev.input, ev.line.as_bytes());
        if ev.t - start < WARM_UP_S * MICROS_PER_SEC {
            continue;
        }
        if let (Some(c), Input::Gyro, Some(t)) = (out, ev.input, ev.truth) {
            score.add(&t, c.corrected_heading, c.source);
        }
    }
    score.score()
}

fn ship(response: f64, delay: f64) -> SimConfig {
    SimConfig {
        scenario: Scenario::Box,
        hours: 4.0,
        gyro_hz: 5.0,
        attitude_hz: 2.0,
        gyro_lag_s: response,
        gyro_delay_s: delay,
        ..SimConfig::default()
    }
}

/// Figure 2: 0.8 s + 0.4 s, at most 0.12° with GPS present, and the gaps no worse.
#[test]
fn a_slow_late_gyro_is_brought_to_the_instant() {
    let off = run(ship(0.8, 0.4), LeadMode::Off);
    let led = run(ship(0.8, 0.4), LeadMode::Auto);
    eprintln!(
        "GPS present {:.3}° (without the lead {:.3}°), gaps {:.3}° ({:.3}°), {} rows",
        led.corrected_gps.rms_deg,
        off.corrected_gps.rms_deg,
        led.corrected_gap.rms_deg,
        off.corrected_gap.rms_deg,
        led.corrected_gps.n
    );
    assert!(led.corrected_gps.n > 10_000, "{}", led.corrected_gps.n);
    assert!(
        off.corrected_gps.rms_deg > 0.3,
        "{}",
        off.corrected_gps.rms_deg
    );
    assert!(
        led.corrected_gps.rms_deg <= 0.12,
        "{}",
        led.corrected_gps.rms_deg
    );
    assert!(led.corrected_gap.rms_deg <= off.corrected_gap.rms_deg);
}

/// Figure 3: a gyro on time (the GPS 0.2 s late), read to 0.01° as R/V Palmer's Meridian is,
/// keeps its figure.
#[test]
fn a_gyro_on_time_stays_as_good() {
    let on_time = SimConfig {
        gyro_resolution: 0.01,
        ..ship(0.0, 0.0)
    };
    let off = run(on_time, LeadMode::Off);
    let led = run(on_time, LeadMode::Auto);
    eprintln!(
        "GPS present {:.4}° (without the lead {:.4}°), gaps {:.4}° ({:.4}°)",
        led.corrected_gps.rms_deg,
        off.corrected_gps.rms_deg,
        led.corrected_gap.rms_deg,
        off.corrected_gap.rms_deg
    );
    assert!(
        off.corrected_gps.rms_deg <= 0.045,
        "{}",
        off.corrected_gps.rms_deg
    );
    assert!(
        led.corrected_gps.rms_deg <= 0.045,
        "{}",
        led.corrected_gps.rms_deg
    );
    assert!(led.corrected_gps.rms_deg <= 1.02 * off.corrected_gps.rms_deg);
    assert!(led.corrected_gap.rms_deg <= 1.02 * off.corrected_gap.rms_deg);
}
