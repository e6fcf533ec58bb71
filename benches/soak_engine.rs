//! The engine over a simulated cruise of many days (default 30): heap live after every day (a
//! counting global allocator), cost per event for each day's events, allocations per event, and
//! the corrected heading scored against the simulator's truth, day by day.
//!
//! `cargo bench --bench soak_engine [-- --days 30 --gyro-hz 5 --attitude-hz 2 --scenario box]`
//!
//! The simulator streams (its state has a fixed size), so nothing is written to disk and the heap
//! is the engine's plus a constant. The events of a day are taken from the simulator in chunks
//! and only the engine's `handle` calls over a chunk are timed, so the simulator's own cost is not
//! in ns/event. Timing is reported, never asserted: tests/soak_engine.rs asserts the memory and
//! tracking parts on a few days.

use gyrofix::config::Config;
use gyrofix::engine::{Engine, Input};
use gyrofix::sim::score::Scorer;
use gyrofix::sim::{Scenario, SimConfig, SimEvent, Simulator};
use gyrofix::time::MICROS_PER_DAY;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering::Relaxed};
use std::time::Instant;

struct Counting;

static LIVE: AtomicI64 = AtomicI64::new(0);
static ALLOCS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LIVE.fetch_add(l.size() as i64, Relaxed);
        ALLOCS.fetch_add(1, Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size() as i64, Relaxed);
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE.fetch_add(new as i64 - l.size() as i64, Relaxed);
        ALLOCS.fetch_add(1, Relaxed);
        System.realloc(p, l, new)
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

const CHUNK: usize = 4096;

struct Day {
    day: i64,
    events: u64,
    engine_ns: u128,
    engine_allocs: u64,
    heap: i64,
    raw: f64,
    hold: f64,
    rms: f64,
    rms_gps: f64,
    rms_gap: f64,
    hold_gap: f64,
    gap_n: u64,
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let days: f64 = arg(&args, "--days", 30.0);
    let cfg = SimConfig {
        scenario: arg(&args, "--scenario", Scenario::Box),
        hours: days * 24.0,
        gyro_hz: arg(&args, "--gyro-hz", 5.0),
        attitude_hz: arg(&args, "--attitude-hz", 2.0),
        seed: arg(&args, "--seed", 1),
        gyro_lag_s: arg(&args, "--gyro-lag", 0.8),
        ..SimConfig::default()
    };
    println!(
        "engine soak: {} scenario, {days} days, gyro {} Hz, attitude {} Hz, faults on",
        cfg.scenario, cfg.gyro_hz, cfg.attitude_hz
    );

    let base = LIVE.load(Relaxed);
    let mut sim = Simulator::new(cfg).unwrap();
    let mut engine = Engine::new(&Config::default().engine_params());
    let mut chunk: Vec<SimEvent> = Vec::with_capacity(CHUNK);
    let mut results: Vec<(gyrofix::sim::Truth, f64, gyrofix::engine::Source)> =
        Vec::with_capacity(CHUNK);
    let mut out: Vec<Day> = Vec::with_capacity(days as usize + 2);
    let t_all = Instant::now();
    let mut day = 0i64;
    let mut scorer = Scorer::new();
    let (mut events, mut ns, mut allocs) = (0u64, 0u128, 0u64);
    let mut done = false;
    while !done {
        // A chunk of this day's events (a day's end closes the chunk).
        chunk.clear();
        let mut next_day = false;
        for ev in sim.by_ref() {
            let d = (ev.t - cfg.start).div_euclid(MICROS_PER_DAY);
            if d != day {
                next_day = true;
                // The first event of the next day: handled after the day's figures are taken.
                chunk.push(ev);
                break;
            }
            chunk.push(ev);
            if chunk.len() == CHUNK {
                break;
            }
        }
        if chunk.is_empty() {
            done = true;
        }
        let carry = if next_day { chunk.pop() } else { None };
        results.clear();
        let a0 = ALLOCS.load(Relaxed);
        let t0 = Instant::now();
        for ev in &chunk {
            if let Some(c) = engine.handle(ev.t, ev.input, ev.line.as_bytes()) {
                if let (Input::Gyro, Some(t)) = (ev.input, ev.truth) {
                    results.push((t, c.corrected_heading, c.source));
                }
            }
        }
        ns += t0.elapsed().as_nanos();
        // `results` has its capacity: pushes inside the timed loop do not allocate.
        allocs += ALLOCS.load(Relaxed) - a0;
        events += chunk.len() as u64;
        for (t, h, s) in &results {
            scorer.add(t, *h, *s);
        }
        if next_day || done {
            chunk.clear();
            let s = scorer.score();
            out.push(Day {
                day: day + 1,
                events,
                engine_ns: ns,
                engine_allocs: allocs,
                heap: LIVE.load(Relaxed) - base,
                raw: s.raw.rms_deg,
                hold: s.hold_last.rms_deg,
                rms: s.corrected.rms_deg,
                rms_gps: s.corrected_gps.rms_deg,
                rms_gap: s.corrected_gap.rms_deg,
                hold_gap: s.hold_last_gap.rms_deg,
                gap_n: s.corrected_gap.n,
            });
            scorer = Scorer::new();
            (events, ns, allocs) = (0, 0, 0);
            day += 1;
            // The next day's first event, handled (and timed) as the start of that day.
            if let Some(first) = carry {
                let a0 = ALLOCS.load(Relaxed);
                let t0 = Instant::now();
                let c = engine.handle(first.t, first.input, first.line.as_bytes());
                ns += t0.elapsed().as_nanos();
                allocs += ALLOCS.load(Relaxed) - a0;
                events += 1;
                if let (Some(c), Input::Gyro, Some(t)) = (c, first.input, first.truth) {
                    scorer.add(&t, c.corrected_heading, c.source);
                }
            }
        }
    }
    let wall = t_all.elapsed();

    println!(
        "{:>4} {:>9} {:>9} {:>10} {:>10} {:>7} {:>7} {:>7} {:>7} {:>7} {:>8}",
        "day",
        "events",
        "ns/event",
        "allocs/ev",
        "heap B",
        "raw °",
        "hold °",
        "RMS °",
        "GPS °",
        "gap °",
        "holdgap°"
    );
    for d in &out {
        if d.events == 0 {
            continue;
        }
        let gap = |x: f64| {
            if d.gap_n == 0 {
                "-".to_string()
            } else {
                format!("{x:.3}")
            }
        };
        println!(
            "{:>4} {:>9} {:>9.1} {:>10.4} {:>10} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7} {:>8}",
            d.day,
            d.events,
            d.engine_ns as f64 / d.events as f64,
            d.engine_allocs as f64 / d.events as f64,
            d.heap,
            d.raw,
            d.hold,
            d.rms,
            d.rms_gps,
            gap(d.rms_gap),
            gap(d.hold_gap),
        );
    }
    let full: Vec<&Day> = out.iter().filter(|d| d.events > 0).collect();
    if let (Some(first), Some(last)) = (full.first(), full.last()) {
        let per = |d: &Day| d.engine_ns as f64 / d.events as f64;
        println!();
        println!(
            "day {} vs day {}: heap {} → {} bytes ({:+}), {:.1} → {:.1} ns/event ({:+.1} %), RMS {:.3}° → {:.3}° (gaps {:.3}° vs hold-last {:.3}°)",
            first.day,
            last.day,
            first.heap,
            last.heap,
            last.heap - first.heap,
            per(first),
            per(last),
            100.0 * (per(last) / per(first) - 1.0),
            first.rms,
            last.rms,
            last.rms_gap,
            last.hold_gap,
        );
        let heaps: Vec<i64> = full.iter().map(|d| d.heap).collect();
        println!(
            "heap over the run: min {} max {} bytes; wall {:.1} s for {} events",
            heaps.iter().min().unwrap(),
            heaps.iter().max().unwrap(),
            wall.as_secs_f64(),
            full.iter().map(|d| d.events).sum::<u64>()
        );
    }
}
