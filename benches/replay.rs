//! Replay throughput on a multi-million-line log: sentences per second of wall time (the replay
//! reads and parses each file on its own thread and runs the engine on another), and the peak
//! resident memory, which must not grow with the log's length.
//!
//! Then, after the RSS is read, each stage alone on one core: reading and merging the lines,
//! parsing them, the engine (`Fleet::handle_parsed` of one gyro and one receiver, as the replay
//! runs it), the CSV. Their sum over the cores is the
//! least wall time any pipeline of these stages can reach on this machine, and the engine alone
//! the least its engine thread can.
//!
//! `cargo bench --bench replay` (env `REPLAY_LINES`, default 3 000 000 lines; or
//! `REPLAY_GYRO` and `REPLAY_ATTITUDE`, raw logs to use instead). The log is made here (a 20 Hz
//! gyro and a 10 Hz Ashtech receiver with GGA/VTG once a second) and written to the target
//! directory once; `REPLAY_FORMAT=usap|scs|uhdas|plain` writes it in that time format instead
//! of ISO 8601 (plain: with a ZDA once a second in each file), the sentences the same.
//! `REPLAY_STAGES=0` leaves out the stages alone (`scripts/bench-formats.sh` times a 30-day
//! cruise in each format that way).

use gyrofix::config::Config;
use gyrofix::engine::{Corrected, Engine, Fleet, FleetParams, Input};
use gyrofix::replay::{replay, GyroName, LogMerge, RowWriter};
use gyrofix::sentence;
use gyrofix::time::format_iso;
use std::io::{BufWriter, Write};
use std::ops::Range;
use std::path::PathBuf;
use std::time::Instant;

fn nmea(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

fn make_logs(dir: &std::path::Path, lines: usize) -> (PathBuf, PathBuf) {
    // `REPLAY_FORMAT`: the logs in another time format (docs/formats.md), the same sentences.
    let fmt = std::env::var("REPLAY_FORMAT").unwrap_or_else(|_| "iso".into());
    // A UHDAS file's name gives its year (the log starts on 2024-11-30).
    let suffix = match fmt.as_str() {
        "iso" => String::new(),
        "uhdas" => "-uhdas2024_334_75200".into(),
        other => format!("-{other}"),
    };
    let g = dir.join(format!("bench-gyro-{lines}{suffix}.log"));
    let a = dir.join(format!("bench-attitude-{lines}{suffix}.log"));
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
        if fmt == "plain" && i % 20 == 0 {
            // Plain sentences are timed by the file's own UTC: a ZDA once a second in each.
            for w in [&mut gw, &mut aw] {
                writeln!(w, "{}", zda(t)).unwrap();
            }
            n += 2;
        }
        put(&mut gw, &fmt, &ts, &nmea(&format!("HEHDT,{gyro:.2},T")));
        n += 1;
        if i % 2 == 0 {
            format_iso(t + 20_000, &mut ts);
            let rec = nmea(&format!(
                "PASHR,ATT,{:.1},{h:.4},0.50,-1.20,0.0020,0.0150,0",
                (s % 604800.0)
            ));
            put(&mut aw, &fmt, &ts, &rec);
            n += 1;
        }
        if i % 20 == 0 {
            put(
                &mut aw,
                &fmt,
                &ts,
                &nmea("GPVTG,215.11,T,239.79,M,9.1,N,16.9,K,A"),
            );
            n += 1;
        }
        i += 1;
    }
    (g, a)
}

/// One log line: `sentence` at the ISO 8601 stamp `ts`, written in the time format `fmt`.
fn put(w: &mut impl Write, fmt: &str, ts: &[u8; 27], sentence: &str) {
    let iso = std::str::from_utf8(ts).unwrap();
    let t = gyrofix::time::parse_iso(ts).unwrap();
    let (y, mo, d) = (&iso[0..4], &iso[5..7], &iso[8..10]);
    let year: i64 = y.parse().unwrap();
    let jan1 = gyrofix::time::days_from_civil(year, 1, 1) * gyrofix::time::MICROS_PER_DAY;
    match fmt {
        "iso" => writeln!(w, "{iso} {sentence}"),
        // 14+213:00:00:00.183
        "usap" => {
            let doy = (t - jan1) / gyrofix::time::MICROS_PER_DAY + 1;
            writeln!(w, "{}+{doy:03}:{} {sentence}", &y[2..], &iso[11..23])
        }
        "scs" => writeln!(w, "{mo}/{d}/{y},{},{sentence}", &iso[11..23]),
        "uhdas" => {
            let dday = (t - jan1) as f64 / gyrofix::time::MICROS_PER_DAY as f64;
            writeln!(w, "$UNIXD,{dday:.7},1.0312500\n{sentence}")
        }
        "plain" => writeln!(w, "{sentence}"),
        other => panic!("REPLAY_FORMAT={other}: one of iso, usap, scs, uhdas, plain"),
    }
    .unwrap();
}

/// A `$GPZDA` for the start of `t`'s second.
fn zda(t: i64) -> String {
    let mut ts = [0u8; 27];
    format_iso(t, &mut ts);
    let s = std::str::from_utf8(&ts).unwrap();
    nmea(&format!(
        "GPZDA,{}{}{}.00,{},{},{},,",
        &s[11..13],
        &s[14..16],
        &s[17..19],
        &s[8..10],
        &s[5..7],
        &s[0..4]
    ))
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
        let mut e = Engine::new(&Config::default().engine_params());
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

    if std::env::var("REPLAY_STAGES").as_deref() != Ok("0") {
        stages(&g, &a);
    }
}

/// Each stage of the replay alone, on one core: reading and merging the lines, parsing them,
/// the engine, the CSV. Lines are gathered a chunk at a time (small enough to stay in cache, as
/// the pipeline's batches are) and each later stage timed over the chunk on its own. Their sum
/// over the cores is the least any pipeline of them can take, and the engine alone the least
/// its engine thread can: the replay's wall time is bounded below by the larger.
fn stages(g: &std::path::Path, a: &std::path::Path) {
    let probe = Engine::new(&Config::default().engine_params());
    let opts = [Input::Gyro, Input::Attitude].map(|i| probe.parse_options(i));
    let open = || LogMerge::open(&[g.to_path_buf()], &[a.to_path_buf()]).unwrap();
    let mut best = [f64::INFINITY; 4];
    let mut events = 0;
    for _ in 0..3 {
        let start = Instant::now();
        let mut n = 0usize;
        open().for_each(|_, _, stamp, line| n += stamp.len() + line.len());
        std::hint::black_box(n);
        let read = start.elapsed().as_secs_f64();

        let mut c = Chunk::default();
        let mut e = Fleet::new(&FleetParams::single(Config::default().engine_params()));
        open().for_each(|t, input, stamp, line| {
            c.push(t, input, stamp, line);
            if c.lines.len() == CHUNK {
                c.run(&mut e, &opts);
            }
        });
        c.run(&mut e, &opts);
        let stats = e.engine(0, 0).stats();
        events = stats.gyro_lines + stats.attitude_lines;
        for (b, v) in best
            .iter_mut()
            .zip([read, c.spent[0], c.spent[1], c.spent[2]])
        {
            *b = b.min(v);
        }
    }
    let [read, parse, engine, csv] = best;
    let sum = read + parse + engine + csv;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "engine alone (lines parsed beforehand, {CHUNK} at a time): {events} events in {engine:.3} s = {:.0} ns/event",
        engine * 1e9 / events as f64
    );
    println!(
        "stages alone, one core: read+merge {read:.3} s, parse {parse:.3} s, engine {engine:.3} s, CSV {csv:.3} s = {sum:.3} s; \
         least wall time on {cores} cores: {:.3} s",
        (sum / cores as f64).max(engine)
    );
}

/// Lines gathered for the stages, and the time each stage took over them.
#[derive(Default)]
struct Chunk {
    bytes: Vec<u8>,
    /// (time, input, stamp, line) as ranges in `bytes`.
    lines: Vec<(i64, Input, Range<usize>, Range<usize>)>,
    parsed: Vec<(i64, Input, Result<sentence::Sentence, sentence::Reject>)>,
    /// Rows with their line's index in `lines`.
    rows: Vec<(Corrected, usize)>,
    csv: RowWriter,
    /// Seconds in parse, engine, CSV.
    spent: [f64; 3],
}

impl Chunk {
    fn push(&mut self, t: i64, input: Input, stamp: &[u8], line: &[u8]) {
        let at = self.bytes.len();
        self.bytes.extend_from_slice(stamp);
        let s = self.bytes.len();
        self.bytes.extend_from_slice(line);
        self.lines.push((t, input, at..s, s..self.bytes.len()));
    }

    fn run(&mut self, e: &mut Fleet, opts: &[sentence::ParseOptions; 2]) {
        let start = Instant::now();
        for (t, input, _, line) in &self.lines {
            let parsed = sentence::parse(&self.bytes[line.clone()], opts[*input as usize]);
            self.parsed.push((*t, *input, parsed));
        }
        let parsed = Instant::now();
        for (i, &(t, input, p)) in self.parsed.iter().enumerate() {
            if let Some(o) = e.handle_parsed(t, input, 0, p) {
                self.rows.push((o.corrected, i));
            }
        }
        let engine = Instant::now();
        let name = GyroName::new("gyro");
        for (c, i) in &self.rows {
            self.csv
                .push(&self.bytes[self.lines[*i].2.clone()], c, &name);
        }
        std::hint::black_box(self.csv.take());
        let csv = Instant::now();
        self.spent[0] += (parsed - start).as_secs_f64();
        self.spent[1] += (engine - parsed).as_secs_f64();
        self.spent[2] += (csv - engine).as_secs_f64();
        self.bytes.clear();
        self.lines.clear();
        self.parsed.clear();
        self.rows.clear();
    }
}

/// Records parsed ahead of the engine at a time, in the engine-alone figure.
const CHUNK: usize = 4096;
