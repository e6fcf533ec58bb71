//! The cheap part of the engine soak (benches/soak_engine.rs runs the 30 days): a few simulated
//! days through the engine, the heap watched by a counting allocator (its own test binary, so
//! the allocator watches nobody else's tests). Memory flat from day 1 on, and the correction
//! still tracking the truth on the last day. No timing here.

use gyrofix::config::Config;
use gyrofix::engine::{Engine, Input};
use gyrofix::sim::score::Scorer;
use gyrofix::sim::{Scenario, SimConfig, Simulator};
use gyrofix::time::MICROS_PER_DAY;
mod common;

use common::alloc::live;

#[global_allocator]
static ALLOC: common::alloc::Counting = common::alloc::Counting;

const DAYS: i64 = 4;

/// What may still grow after day 1, all bounded: the 24-hour window of steps the model is refitted
/// over reaches its largest count (its deque's capacity doubles once more) on day 2, and the fit
/// history keeps one record a day (up to 400; the deque grows by doubling). The slack bounds
/// both with room; benches/soak_engine.rs runs 30 days at 5 Hz to show the growth stays under it.
const HEAP_SLACK: i64 = 16 * 1024;

#[test]
fn days_of_box_survey_in_flat_memory_still_tracking_the_truth() {
    // Low rates keep a debug build quick; the engine's windows are in time, so it holds the
    // same steps and fits as at 20 Hz, fewer pairs in each.
    let cfg = SimConfig {
        scenario: Scenario::Box,
        hours: DAYS as f64 * 24.0,
        gyro_hz: 1.0,
        attitude_hz: 1.0,
        ..SimConfig::default()
    };
    let before = live();
    let sim = Simulator::new(cfg).unwrap();
    // The correction's tracking over days is what is scored, so without the lead (tests/lead.rs
    // has its own figures): what the lead takes off the wave yaw varies with each day's sea
    // and would hide the drift this looks for.
    let mut cfg_engine = Config::default();
    cfg_engine.correction.lead = gyrofix::config::LeadMode::Off;
    let mut engine = Engine::new(&cfg_engine.engine_params());
    let mut heap_at_day_end = Vec::new();
    let mut day = 0;
    // Day 1 (from the start) and the last day, each scored against the truth.
    let mut scores = [Scorer::new(), Scorer::new()];
    for ev in sim {
        let d = (ev.t - cfg.start).div_euclid(MICROS_PER_DAY);
        if d != day {
            day = d;
            // `ev` (a line of the next day) is live here on every day alike.
            heap_at_day_end.push(live() - before);
        }
        let out = engine.handle(ev.t, ev.input, ev.line.as_bytes());
        let which = match d {
            0 => 0,
            d if d == DAYS - 1 => 1,
            _ => continue,
        };
        if let (Some(c), Input::Gyro, Some(t)) = (out, ev.input, ev.truth) {
            scores[which].add(&t, c.corrected_heading, c.source);
        }
    }
    assert_eq!(heap_at_day_end.len() as i64, DAYS - 1);
    let first = heap_at_day_end[0];
    for (i, &h) in heap_at_day_end.iter().enumerate() {
        assert!(
            (h - first).abs() <= HEAP_SLACK,
            "heap after day {} is {h} bytes, after day 1 {first}: {heap_at_day_end:?}",
            i + 1
        );
    }
    // The engine's whole state is small: windows of pairs, a day of steps, the fit history.
    assert!(first < 4 << 20, "{first} bytes after day 1");

    // Still tracking at the end: the last day no worse than the first, far better than the raw
    // gyro, and inside GPS gaps better than holding the last correction. (Absolute figures are
    // the bench's business: against the instantaneous truth, the simulated gyro's 0.8 s lag
    // behind wave yaw puts a floor of about 0.45° under any slowly varying correction.)
    let [d1, last] = scores.map(|s| s.score());
    println!(
        "heap after each day: {heap_at_day_end:?}; RMS day 1 {:.3}°, last day {:.3}° (raw {:.3}°, gaps {:.3}° vs hold-last {:.3}°)",
        d1.corrected.rms_deg,
        last.corrected.rms_deg,
        last.raw.rms_deg,
        last.corrected_gap.rms_deg,
        last.hold_last_gap.rms_deg
    );
    assert!(
        last.corrected.n > 80_000,
        "{} gyro sentences scored",
        last.corrected.n
    );
    assert!(
        last.corrected.rms_deg <= 1.2 * d1.corrected.rms_deg,
        "RMS day 1 {} last day {}",
        d1.corrected.rms_deg,
        last.corrected.rms_deg
    );
    assert!(
        last.corrected.rms_deg < last.raw.rms_deg / 3.0,
        "corrected {} vs raw {}",
        last.corrected.rms_deg,
        last.raw.rms_deg
    );
    assert!(
        last.corrected_gap.n > 0 && last.corrected_gap.rms_deg < last.hold_last_gap.rms_deg,
        "gaps: {} vs hold-last {}",
        last.corrected_gap.rms_deg,
        last.hold_last_gap.rms_deg
    );
}
