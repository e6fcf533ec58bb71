//! Replay throughput on a multi-million-line log: sentences per second of wall time (the replay
//! reads and parses each file on its own thread and runs the engine on another), and the peak
//! resident memory, which must not grow with the log's length.
//!
//! Then, after the RSS is read, the engine alone: the lines read, merged and parsed a chunk at a
//! time and only `Engine::handle_parsed` timed — what the replay's engine thread must do at
//! least, so the floor of the pipeline's wall time on any number of cores.
//!
//! `cargo bench --bench replay` (env `REPLAY_LINES`, default 3 000 000 lines; or
//! `REPLAY_GYRO` and `REPLAY_ATTITUDE`, raw logs to use instead). The log is made here (a 20 Hz
//! gyro and a 10 Hz Ashtech receiver with GGA/VTG once a second) and written to the target
//! directory once.

use gyrofix::config::Config;
use gyrofix::engine::{Engine, Input};
use gyrofix::replay::{replay, LogMerge};
use gyrofix::sentence;
use gyrofix::time::format_iso;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::time::Instant;

fn nmea(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

fn make_logs(dir: &std::path::Path, lines: usize) -> (PathBuf, PathBuf) {
    let g = dir.join(format!("bench-gyro-{lines}.log"));
    let a = dir.join(format!("bench-attitude-{lines}.log"));
    if g.exists() && a.exists() {
        return (g, a);
    }
    let mut gw = BufWriter::new(std::fs::File::create(&g).unwrap());
    let mut aw = BufWriter::new(std::fs::File::create(&a).unwrap());
    let t0: i64 = 1_733_000_000_000_000;
    let mut ts = [0u8; 27];
    let mut n = 0usize;
    let mut i: i64 = 0;
    while n < lines {
        let t = t0 + i * 50_000; // 20 Hz
        let s = i as f64 * 0.05;
        // Legs of 2 h on four courses, with yaw.
        let course = [0.0, 90.0, 180.0, 270.0][((s / 7200.0) as usize) % 4];
        let h = (course + 1.5 * (s * 0.6).sin() + 360.0) % 360.0;
        format_iso(t, &mut ts);
        let gyro = (h - 1.8 + 360.0) % 360.0;
        writeln!(
            gw,
            "{} {}",
            std::str::from_utf8(&ts).unwrap(),
            nmea(&format!("HEHDT,{gyro:.2},T"))
        )
        .unwrap();
        n += 1;
        if i % 2 == 0 {
            format_iso(t + 20_000, &mut ts);
            let rec = nmea(&format!(
                "PASHR,ATT,{:.1},{h:.4},0.50,-1.20,0.0020,0.0150,0",
                (s % 604800.0)
            ));
            writeln!(aw, "{} {}", std::str::from_utf8(&ts).unwrap(), rec).unwrap();
            n += 1;
        }
        if i % 20 == 0 {
            writeln!(
                aw,
                "{} {}",
                std::str::from_utf8(&ts).unwrap(),
                nmea("GPVTG,215.11,T,239.79,M,9.1,N,16.9,K,A")
            )
            .unwrap();
            n += 1;
        }
        i += 1;
    }
    (g, a)
}

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else to parse.
    let lines: usize = std::env::var("REPLAY_LINES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3_000_000);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let (g, a) = match (
        std::env::var_os("REPLAY_GYRO"),
        std::env::var_os("REPLAY_ATTITUDE"),
    ) {
        (Some(g), Some(a)) => (PathBuf::from(g), PathBuf::from(a)),
        _ => make_logs(&dir, lines),
    };
    let bytes = std::fs::metadata(&g).unwrap().len() + std::fs::metadata(&a).unwrap().len();
    let mut best = f64::INFINITY;
    let mut total = 0;
    for _ in 0..3 {
        let mut e = Engine::new(&Config::default());
        let mut sink = std::io::sink();
        let start = Instant::now();
        replay(
            &mut e,
            std::slice::from_ref(&g),
            std::slice::from_ref(&a),
            &mut sink,
        )
        .unwrap();
        let el = start.elapsed().as_secs_f64();
        best = best.min(el);
        let s = e.stats();
        total = s.gyro_lines + s.attitude_lines;
    }
    println!(
        "replay: {total} sentences ({:.0} MB) in {best:.3} s = {:.2} M sentences/s, peak RSS {} KiB",
        bytes as f64 / 1e6,
        total as f64 / best / 1e6,
        peak_rss_kib().unwrap_or(0)
    );

    // Parsed in chunks small enough to stay in cache, and only the engine timed over each: the
    // replay's engine thread gets its records the same way, a batch at a time.
    let probe = Engine::new(&Config::default());
    let opts = [Input::Gyro, Input::Attitude].map(|i| probe.parse_options(i));
    let mut best = f64::INFINITY;
    let mut events = 0;
    for _ in 0..3 {
        let mut e = Engine::new(&Config::default());
        let mut chunk = Vec::with_capacity(CHUNK);
        let mut spent = 0.0;
        let mut run = |e: &mut Engine, chunk: &mut Vec<_>| {
            let start = Instant::now();
            for &(t, input, parsed) in chunk.iter() {
                std::hint::black_box(e.handle_parsed(t, input, parsed));
            }
            spent += start.elapsed().as_secs_f64();
            chunk.clear();
        };
        LogMerge::open(std::slice::from_ref(&g), std::slice::from_ref(&a))
            .unwrap()
            .for_each(|t, input, _stamp, line| {
                chunk.push((t, input, sentence::parse(line, opts[input as usize])));
                if chunk.len() == CHUNK {
                    run(&mut e, &mut chunk);
                }
            });
        run(&mut e, &mut chunk);
        events = e.stats().gyro_lines + e.stats().attitude_lines;
        best = best.min(spent);
    }
    println!(
        "engine alone (lines parsed beforehand, {CHUNK} at a time): {events} events in {best:.3} s = {:.0} ns/event",
        best * 1e9 / events as f64
    );
}

/// Records parsed ahead of the engine at a time, in the engine-alone figure.
const CHUNK: usize = 4096;
