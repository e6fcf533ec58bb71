//! The threaded `gyrofix replay` (a reader thread per file, the engine on its own thread, the
//! CSV on the caller's) against the engine fed one line at a time on one thread through
//! `LogMerge`: the same CSV byte for byte and the same summary, on a simulated survey with its
//! bad lines, and on logs with the reader's own hazards — blank lines, CRLF, lines without a
//! time, a line longer than the read buffer, equal times across files, several files per input.

mod common;

use gyrofix::config::Config;
use gyrofix::engine::{Engine, Input};
use gyrofix::replay::{
    push_row, replay, summary_line, LogMerge, ReplayCounts, Welford, CSV_HEADER,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn simulate(dir: &Path, hours: &str) {
    common::run_ok(
        Command::new(env!("CARGO_BIN_EXE_gyrofix"))
            .args([
                "simulate",
                "--scenario",
                "box",
                "--hours",
                hours,
                "--gyro-hz",
                "10",
            ])
            .arg("--out")
            .arg(dir),
    );
}

/// The one-thread reference: every line through `Engine::handle`, in `LogMerge`'s order.
fn sequential(gyro: &[PathBuf], attitude: &[PathBuf]) -> (Vec<u8>, String) {
    let mut e = Engine::new(&Config::default().engine_params());
    let mut csv = CSV_HEADER.as_bytes().to_vec();
    let mut rows = 0;
    let mut row_correction = Welford::default();
    let mut counts = LogMerge::open(gyro, attitude)
        .unwrap()
        .for_each(|t, input, ts, line| {
            if let Some(c) = e.handle(t, input, line) {
                push_row(&mut csv, ts, &c, "gyro");
                rows += 1;
                row_correction.push(c.correction);
            }
        });
    counts.rows = rows;
    counts.row_correction = row_correction;
    (csv, summary_line(&e, &counts))
}

fn threaded(gyro: &[PathBuf], attitude: &[PathBuf]) -> (Vec<u8>, String, ReplayCounts) {
    let mut e = Engine::new(&Config::default().engine_params());
    let mut csv = Vec::new();
    let counts = replay(&mut e, gyro, attitude, &mut csv).unwrap();
    let summary = summary_line(&e, &counts);
    (csv, summary, counts)
}

#[test]
fn a_simulated_survey_replays_the_same_on_threads() {
    let dir = common::Scratch::new("pipeline-sim");
    simulate(&dir, "6");
    let gyro = [dir.join("gyro.log")];
    let att = [dir.join("attitude.log")];
    let (want_csv, want_sum) = sequential(&gyro, &att);
    let (csv, sum, counts) = threaded(&gyro, &att);
    assert!(counts.rows > 200_000, "{counts:?}");
    assert_eq!(sum, want_sum);
    assert!(csv == want_csv, "the CSVs differ");
}

#[test]
fn reader_hazards_replay_the_same_on_threads() {
    let dir = common::Scratch::new("pipeline-hazards");
    simulate(&dir, "2");
    let gyro = std::fs::read_to_string(dir.join("gyro.log")).unwrap();
    let att = std::fs::read_to_string(dir.join("attitude.log")).unwrap();
    let g: Vec<&str> = gyro.lines().collect();
    let half = g.len() / 2;
    // Two gyro files, the first with hazards between its lines.
    let mut g1 = std::fs::File::create(dir.join("g1.log")).unwrap();
    for (i, l) in g[..half].iter().enumerate() {
        match i % 997 {
            1 => write!(g1, "\n   \n").unwrap(),
            2 => writeln!(g1, "garbage without a time").unwrap(),
            3 => writeln!(g1, "2014-13-45T99:00:00Z $HEHDT,1.0,T*00").unwrap(),
            4 => write!(g1, "{l}\r\n").unwrap(),
            _ => {}
        }
        if i == half / 2 {
            // Longer than the reader's 256 KiB buffer: one bad line, and the next is intact.
            writeln!(g1, "{}", "x".repeat(300_000)).unwrap();
        }
        writeln!(g1, "{l}").unwrap();
    }
    std::fs::write(dir.join("g2.log"), g[half..].join("\n")).unwrap(); // no final newline
                                                                       // A second attitude file whose lines carry exactly the gyro lines' times: ties. Some are
                                                                       // an attitude unit's HDT (a Seapath's `$INHDT`): attitude, not gyro, though parsed alike.
    let mut a2 = std::fs::File::create(dir.join("a2.log")).unwrap();
    for (i, l) in g.iter().step_by(50).enumerate() {
        let stamp = l.split(' ').next().unwrap();
        writeln!(a2, "{stamp} $GPVTG,179.98,T,,M,9.6,N,17.7,K,A*0D").unwrap();
        if i % 3 == 0 {
            writeln!(a2, "{stamp} {}", common::hdt("IN", 181.5)).unwrap();
        }
    }
    drop((g1, a2));
    std::fs::write(dir.join("a1.log"), &att).unwrap();
    let gyro = [dir.join("g1.log"), dir.join("g2.log")];
    let att = [dir.join("a1.log"), dir.join("a2.log")];
    let (want_csv, want_sum) = sequential(&gyro, &att);
    let (csv, sum, counts) = threaded(&gyro, &att);
    // Per 997 lines one without a time and one with an impossible one; and the long line.
    let bad = (0..half).filter(|i| matches!(i % 997, 2 | 3)).count() + 1;
    assert!(sum.contains(&format!(" bad_log_lines={bad} ")), "{sum}");
    assert_eq!(sum, want_sum);
    assert!(csv == want_csv, "the CSVs differ");
    assert_eq!(
        counts.rows as usize,
        csv.iter().filter(|&&b| b == b'\n').count() - 1
    );
}

/// The readers parse a sentence once and reuse the result while the next lines repeat its text
/// exactly: a line that differs by one byte (its checksum, its heading, a trailing space, a
/// THS's mode) must be parsed again, and a repeated line that was refused stays refused.
#[test]
fn repeated_sentences_replay_the_same_on_threads() {
    let dir = common::Scratch::new("pipeline-repeats");
    let good = common::hdt("HE", 182.2);
    let bad_checksum = format!("{}00", &good[..good.len() - 2]); // same length, checksum wrong
    let ths_a = common::nmea("HETHS,182.20,A");
    let ths_v = common::nmea("HETHS,182.20,V");
    let cycle = [
        good.as_str(),
        good.as_str(),
        bad_checksum.as_str(),
        bad_checksum.as_str(),
        good.as_str(),
        &format!("{good} "),
        &common::hdt("HE", 182.3),
        &ths_a,
        &ths_a,
        &ths_v,
        &ths_a,
        "$HEHDT,182.2,T",
        "$HEHDT,182.2,T",
    ];
    let mut g = String::new();
    let mut a = String::new();
    for i in 0..20_000i64 {
        let t = |us: i64| gyrofix::time::iso_string(1_400_000_000_000_000 + us);
        let line = cycle[i as usize % cycle.len()];
        g.push_str(&format!("{} {line}\n", t(i * 50_000)));
        if i % 2 == 1 {
            a.push_str(&format!(
                "{} {}\n",
                t(i * 50_000 + 7_000),
                common::att(180.1)
            ));
        }
    }
    std::fs::write(dir.join("g.log"), g).unwrap();
    std::fs::write(dir.join("a.log"), a).unwrap();
    let gyro = [dir.join("g.log")];
    let att = [dir.join("a.log")];
    let (want_csv, want_sum) = sequential(&gyro, &att);
    let (csv, sum, _) = threaded(&gyro, &att);
    assert!(sum.contains("rejected.checksum="), "{sum}");
    assert_eq!(sum, want_sum);
    assert!(csv == want_csv, "the CSVs differ");
}

/// An attitude file with a compass's headings in it (some with a bad checksum: counted by their
/// text alone) is counted alike by the threads and by `LogMerge`, and named in a warning.
#[test]
fn compass_headings_under_attitude_are_counted_the_same_on_threads() {
    let dir = common::Scratch::new("pipeline-compass");
    simulate(&dir, "1");
    let att = std::fs::read_to_string(dir.join("attitude.log")).unwrap();
    let n = att.lines().count() as u64;
    let mut mixed = String::new();
    for (i, l) in att.lines().enumerate() {
        mixed.push_str(&format!("{l}\n"));
        let stamp = l.split_once(' ').unwrap().0;
        match i % 100 {
            0 => mixed.push_str(&format!("{stamp} {}\n", common::hdt("HE", 181.0))),
            50 => mixed.push_str(&format!("{stamp} $HNTHS,181.00,A*00\n")),
            _ => {}
        }
    }
    std::fs::write(dir.join("mixed.log"), mixed).unwrap();
    let gyro = [dir.join("gyro.log")];
    let att = [dir.join("mixed.log")];
    let mut e = Engine::new(&Config::default().engine_params());
    let want = LogMerge::open(&gyro, &att)
        .unwrap()
        .for_each_corrected(|t, input, _, line| e.handle(t, input, line));
    let (_, _, counts) = threaded(&gyro, &att);
    assert_eq!(counts, want);
    assert_eq!(
        counts.files[1].compass_lines,
        n.div_ceil(100) + (n - 50).div_ceil(100)
    );
    assert_eq!(counts.files[1].compass_first, Some(*b"HEHDT"));
    let w = counts.warnings();
    assert!(
        w.iter()
            .any(|w| w.contains("headings from a compass's talker (the first $HEHDT)")),
        "{w:?}"
    );
}

#[test]
fn a_missing_file_is_an_error_naming_it() {
    let mut e = Engine::new(&Config::default().engine_params());
    let err = replay(
        &mut e,
        &[PathBuf::from("/nonexistent/gyro.log")],
        &[],
        &mut Vec::new(),
    )
    .unwrap_err();
    assert!(err.contains("/nonexistent/gyro.log"), "{err}");
}

#[test]
fn a_closed_output_ends_the_replay_with_an_error() {
    struct Closed;
    impl Write for Closed {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::ErrorKind::BrokenPipe.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let dir = common::Scratch::new("pipeline-closed");
    simulate(&dir, "1");
    let mut e = Engine::new(&Config::default().engine_params());
    let err = replay(
        &mut e,
        &[dir.join("gyro.log")],
        &[dir.join("attitude.log")],
        &mut Closed,
    )
    .unwrap_err();
    assert!(err.contains("writing the CSV"), "{err}");
}

/// The logs of a run whose PC clock stepped (back 10 min, forward an hour, back an hour, back
/// 3 s), with a GPS dropout across the first step and longer than it, and one between steps:
/// the replay, on one thread and on threads, gives byte for byte what the engine gave live,
/// where it took the lines in the order they arrived. Merged by stamp alone, every step back
/// would have fed the lines after it before the other file's lines logged just before it. (A
/// GPS dropout that starts before a step and ends within the step's span is what stamps cannot
/// tell: `src/replay/order.rs`.)
#[test]
fn a_replay_across_clock_steps_gives_what_went_out_live() {
    use gyrofix::time::{format_iso, parse_iso};
    let dir = common::Scratch::new("pipeline-steps");
    simulate(&dir, "2");
    // The live order: the simulator's lines by their (unstepped) time, gyro first on ties.
    let mut live: Vec<(i64, Input, String)> = Vec::new();
    for (file, input) in [("gyro.log", Input::Gyro), ("attitude.log", Input::Attitude)] {
        for l in std::fs::read_to_string(dir.join(file)).unwrap().lines() {
            let (stamp, sentence) = l.split_once(' ').unwrap();
            live.push((
                parse_iso(stamp.as_bytes()).unwrap(),
                input,
                sentence.to_string(),
            ));
        }
    }
    live.sort_by_key(|(t, input, _)| (*t, *input as u8));
    let t0 = live[0].0;
    let min = 60_000_000i64;
    let steps = [
        (30 * min, -10 * min),
        (50 * min, 60 * min),
        (70 * min, -60 * min),
        (100 * min, -3_000_000),
    ];
    let dropout = (29 * min..41 * min, 85 * min..86 * min);
    let clock = |real: i64| {
        real + steps
            .iter()
            .filter(|(at, _)| real - t0 >= *at)
            .map(|s| s.1)
            .sum::<i64>()
    };
    let mut e = Engine::new(&Config::default().engine_params());
    let mut want = CSV_HEADER.as_bytes().to_vec();
    let (mut g, mut a) = (String::new(), String::new());
    let mut ts = [0u8; 27];
    for (real, input, sentence) in &live {
        let r = real - t0;
        if input == &Input::Attitude && (dropout.0.contains(&r) || dropout.1.contains(&r)) {
            continue;
        }
        let t = clock(*real);
        format_iso(t, &mut ts);
        let stamp = std::str::from_utf8(&ts).unwrap();
        if let Some(c) = e.handle(t, *input, sentence.as_bytes()) {
            push_row(&mut want, stamp.as_bytes(), &c, "gyro");
        }
        let log = if *input == Input::Gyro {
            &mut g
        } else {
            &mut a
        };
        log.push_str(&format!("{stamp} {sentence}\n"));
    }
    assert!(e.stats().rejected.get("clock step").copied().unwrap_or(0) >= 3);
    std::fs::write(dir.join("g.log"), g).unwrap();
    std::fs::write(dir.join("a.log"), a).unwrap();
    let (gyro, att) = ([dir.join("g.log")], [dir.join("a.log")]);
    let (one, _) = sequential(&gyro, &att);
    let (threads, _, _) = threaded(&gyro, &att);
    let first_diff = |x: &[u8]| {
        let (xs, ws) = (String::from_utf8_lossy(x), String::from_utf8_lossy(&want));
        xs.lines()
            .zip(ws.lines())
            .position(|(p, q)| p != q)
            .map(|i| {
                (
                    i,
                    xs.lines().nth(i).map(str::to_string),
                    ws.lines().nth(i).map(str::to_string),
                )
            })
    };
    assert!(
        one == want,
        "one thread differs from live: {:?}",
        first_diff(&one)
    );
    assert!(
        threads == want,
        "threads differ from live: {:?}",
        first_diff(&threads)
    );
}

/// What the replay counts of each file (lines, bad lines, gyro talkers) and the warnings it
/// gives are the same on threads as on one: a gyro input that mixes a GPS's `$GPHDT` file into
/// the gyro's, a file of CR-ended lines, a file of lines without a readable time.
#[test]
fn file_counts_and_warnings_are_the_same_on_threads() {
    let dir = common::Scratch::new("pipeline-counts");
    simulate(&dir, "1");
    let gyro = std::fs::read_to_string(dir.join("gyro.log")).unwrap();
    let att = std::fs::read_to_string(dir.join("attitude.log")).unwrap();
    // The GPS's headings as a second gyro file, CR-ended; and the attitude with every other
    // line's stamp in Unix seconds, and two more: more than half of it bad.
    let gps: String = att
        .lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(stamp, _)| format!("{stamp} {}\r", common::hdt("GP", 90.0)))
        .collect();
    std::fs::write(dir.join("gps-as-gyro.log"), gps).unwrap();
    let mut bad = String::new();
    for (i, l) in att.lines().enumerate() {
        if i % 2 == 0 {
            bad.push_str(&format!("{l}\n"));
        } else {
            bad.push_str(&format!(
                "1406851200.183 {}\n",
                l.split_once(' ').unwrap().1
            ));
        }
    }
    bad.push_str("no time at all\n\nnor here\n");
    std::fs::write(dir.join("a-bad.log"), bad).unwrap();
    let gyro_files = [dir.join("gyro.log"), dir.join("gps-as-gyro.log")];
    let att_files = [dir.join("a-bad.log")];

    let mut e = Engine::new(&Config::default().engine_params());
    let mut want_csv = CSV_HEADER.as_bytes().to_vec();
    let want = LogMerge::open(&gyro_files, &att_files)
        .unwrap()
        .for_each_corrected(|t, input, ts, line| {
            let c = e.handle(t, input, line);
            if let Some(c) = &c {
                push_row(&mut want_csv, ts, c, "gyro");
            }
            c
        });
    let want_sum = summary_line(&e, &want);
    let (csv, sum, counts) = threaded(&gyro_files, &att_files);
    assert_eq!(counts, want);
    assert_eq!(sum, want_sum);
    assert!(csv == want_csv, "the CSVs differ");
    // The numbers themselves.
    let n_gyro = gyro.lines().count() as u64;
    let n_att = att.lines().count() as u64;
    let f = &counts.files;
    assert_eq!((f[0].lines, f[0].bad), (n_gyro, 0));
    assert_eq!(
        (f[1].lines, f[1].bad),
        (n_att, 0),
        "CR-ended lines are lines"
    );
    assert_eq!((f[2].lines, f[2].bad), (n_att.div_ceil(2), n_att / 2 + 2));
    let talkers = |i: usize| {
        f[i].talkers
            .counts()
            .iter()
            .map(|(t, n)| (t.as_str().to_string(), *n))
            .collect::<Vec<_>>()
    };
    // Every heading the engine took, by the file and talker it came from (the simulator's
    // gyro log has a bad line or so of its own: not a heading).
    let he = talkers(0)[0].1;
    assert!(n_gyro - he < 10, "{he} of {n_gyro}");
    assert_eq!(talkers(0), [("HE".to_string(), he)]);
    assert_eq!(talkers(1), [("GP".to_string(), n_att)]);
    assert_eq!(he + n_att, e.stats().gyro_accepted);
    let w = counts.warnings();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w[0].starts_with(&format!(
        "{}: {} of {} lines dropped",
        att_files[0].display(),
        n_att / 2 + 2,
        n_att + 2
    )));
    assert!(w[1].contains("from 2 talkers"), "{w:?}");
}
