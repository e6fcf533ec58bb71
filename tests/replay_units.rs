//! `gyrofix replay`, `fit` and `report` with several gyros, through the real binary
//! (`--gyro NAME=FILE`, issue 27): the rows follow the gyro the output follows, as the daemon's
//! would, the `gyro` column names it, the corrected heading does not jump at a switch, and the
//! summary counts the switches and each gyro's rows. Also what is refused: a bad unit name, and
//! the same file under two names.

mod common;

use common::{att, hdt, Scratch, S};
use gyrofix::time::{iso_string, parse_iso, Micros};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// 2014-08-01T00:00:00Z.
const T0: Micros = 1_406_851_200 * S;
/// The logs' length, and gyro1's hole (from its start, in seconds).
const END_S: i64 = 45 * 60;
const HOLE_S: (i64, i64) = (10 * 60, 30 * 60);
/// The fleet's defaults (`FleetParams::single`): stale after 2 s, back after a 60 s hold.
const STALE: Micros = 2 * S;
const HOLD: Micros = 60 * S;

/// The ship's true heading: a slow yaw of ±5° over 5 minutes, at most 0.105°/s.
fn ship(t: Micros) -> f64 {
    let s = (t - T0) as f64 / 1e6;
    100.0 + 5.0 * (s * std::f64::consts::TAU / 300.0).sin()
}

fn in_hole(t: Micros) -> bool {
    (T0 + HOLE_S.0 * S..T0 + HOLE_S.1 * S).contains(&t)
}

/// Two 10 Hz gyros reading 1° and 2° low (gyro2's lines 50 ms after gyro1's), gyro1 silent
/// over [`HOLE_S`], and a 1 Hz GPS.
fn write_logs(s: &Scratch) -> [PathBuf; 3] {
    let (mut g1, mut g2, mut a) = (String::new(), String::new(), String::new());
    for k in 0..END_S * 10 {
        let t = T0 + k * S / 10;
        if !in_hole(t) {
            let _ = writeln!(g1, "{} {}", iso_string(t), hdt("HE", ship(t) - 1.0));
        }
        let t2 = t + 50_000;
        let _ = writeln!(g2, "{} {}", iso_string(t2), hdt("HE", ship(t2) - 2.0));
        if k % 10 == 5 {
            let _ = writeln!(a, "{} {}", iso_string(t), att(ship(t)));
        }
    }
    let paths = [s.path("g1.log"), s.path("g2.log"), s.path("a.log")];
    for (p, text) in paths.iter().zip([g1, g2, a]) {
        std::fs::write(p, text).unwrap();
    }
    paths
}

fn gyrofix(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(args)
        .output()
        .unwrap()
}

fn text(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A CSV row: time, corrected heading, source, gyro.
struct Row {
    t: Micros,
    corrected: f64,
    gyro: String,
}

fn rows(o: &Output) -> Vec<Row> {
    let out = String::from_utf8_lossy(&o.stdout);
    let mut lines = out.lines();
    assert_eq!(
        lines.next(),
        Some("time,gyro_heading,correction,corrected_heading,source,uncertainty,speed_error,gyro,lead")
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c.len(), 9, "{l}");
            Row {
                t: parse_iso(c[0].as_bytes()).unwrap(),
                corrected: c[3].parse().unwrap(),
                gyro: c[7].to_string(),
            }
        })
        .collect()
}

/// `a − b` in (−180, 180].
fn diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

#[test]
fn the_rows_follow_the_second_gyro_through_the_first_ones_hole_and_return_after_the_hold() {
    let s = Scratch::new("units");
    let [g1, g2, a] = write_logs(&s);
    let (n1, n2) = (
        format!("gyro1={}", text(&g1)),
        format!("gyro2={}", text(&g2)),
    );
    let o = gyrofix(&[
        "replay",
        "--gyro",
        &n1,
        "--gyro",
        &n2,
        "--attitude",
        text(&a),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    let rows = rows(&o);

    // The runs of one gyro: gyro1, gyro2 through the hole, gyro1 again.
    let mut runs: Vec<(String, usize, usize)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        match runs.last_mut() {
            Some((g, _, end)) if *g == r.gyro => *end = i,
            _ => runs.push((r.gyro.clone(), i, i)),
        }
    }
    let names: Vec<&str> = runs.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(names, ["gyro1", "gyro2", "gyro1"], "{err}");

    // gyro1's last line before the hole, and its first after.
    let last_before = T0 + HOLE_S.0 * S - S / 10;
    let back = T0 + HOLE_S.1 * S;
    assert_eq!(rows[runs[0].2].t, last_before);
    let switch = rows[runs[1].1].t;
    assert!(
        switch > last_before + STALE && switch <= last_before + STALE + S / 10,
        "gyro2 from {}, gyro1's last line at {}",
        iso_string(switch),
        iso_string(last_before)
    );
    let returned = rows[runs[2].1].t;
    assert!(
        returned >= back + HOLD && returned <= back + HOLD + S / 10,
        "gyro1 again from {}, back at {}",
        iso_string(returned),
        iso_string(back)
    );
    // One row per sentence of the gyro followed, and none of the other's meanwhile.
    assert_eq!(rows[0].t, T0);
    assert_eq!(rows.last().unwrap().t, T0 + END_S * S - S / 10);
    let through = (back + HOLD - (last_before + STALE)) / (S / 10);
    assert_eq!((runs[1].2 - runs[1].1 + 1) as i64, through);

    // No jump at a switch: within 0.1° plus the ship's own turn between the two rows.
    for w in [runs[0].2, runs[1].2] {
        let (x, y) = (&rows[w], &rows[w + 1]);
        let turn = diff(ship(y.t), ship(x.t)).abs();
        let jump = diff(y.corrected, x.corrected).abs();
        assert!(
            jump <= 0.1 + turn,
            "{} to {} at {}: {jump:.4}° (the ship turned {turn:.4}°)",
            x.gyro,
            y.gyro,
            iso_string(y.t)
        );
    }

    // The summary: the two switches (the start is none), and each gyro's rows.
    let summary = err.lines().last().unwrap();
    assert!(summary.starts_with("summary: "), "{err}");
    let field = |k: &str| -> String {
        summary
            .split(' ')
            .find_map(|f| f.strip_prefix(&format!("{k}=")).map(str::to_string))
            .unwrap_or_else(|| panic!("no {k} in {summary}"))
    };
    assert_eq!(field("switches"), "2", "{summary}");
    let (r1, r2) = (
        runs[0].2 + 1 + runs[2].2 - runs[2].1 + 1,
        runs[1].2 - runs[1].1 + 1,
    );
    assert_eq!(field("rows.gyro1"), r1.to_string(), "{summary}");
    assert_eq!(field("rows.gyro2"), r2.to_string(), "{summary}");
    assert_eq!(field("rows"), rows.len().to_string(), "{summary}");
    // The primary pair's counts: every line of gyro1's file.
    let g1_lines = std::fs::read_to_string(&g1).unwrap().lines().count();
    assert_eq!(field("gyro_lines"), g1_lines.to_string(), "{summary}");
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn without_names_the_csv_says_gyro_and_the_summary_is_one_engines() {
    let s = Scratch::new("units-none");
    let [g1, _, a] = write_logs(&s);
    let o = gyrofix(&["replay", "--gyro", text(&g1), "--attitude", text(&a)]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    // gyro1's hole is carried by the GPS heading (the default backup), whose rows name no gyro.
    let all = rows(&o);
    let (named, backup): (Vec<&Row>, Vec<&Row>) = all.iter().partition(|r| r.gyro == "gyro");
    assert!(named.len() > 10_000, "{}", named.len());
    assert!(!backup.is_empty() && backup.iter().all(|r| r.gyro.is_empty()));
    let summary = err.lines().last().unwrap();
    assert!(!summary.contains("switches=") && !summary.contains("rows.gyro"));
    // One named gyro is that gyro's name, with one engine's summary still.
    let named = format!("sperry={}", text(&g1));
    let o = gyrofix(&["replay", "--gyro", &named, "--attitude", text(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(rows(&o)
        .iter()
        .all(|r| r.gyro == "sperry" || r.gyro.is_empty()));
}

#[test]
fn fit_and_report_take_named_logs() {
    let s = Scratch::new("units-fit");
    let [g1, g2, a] = write_logs(&s);
    let (n1, n2) = (
        format!("gyro1={}", text(&g1)),
        format!("gyro2={}", text(&g2)),
    );
    let o = gyrofix(&[
        "fit",
        "--gyro",
        &n1,
        "--gyro",
        &n2,
        "--attitude",
        text(&a),
        "--csv",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("day,date,"), "{out}");
    let dir = s.path("report");
    let o = gyrofix(&[
        "report",
        "--gyro",
        &n1,
        "--gyro",
        &n2,
        "--attitude",
        text(&a),
        "--out",
        text(&dir),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("index.html").is_file());
}

#[test]
fn a_bad_unit_name_is_refused_naming_it() {
    let s = Scratch::new("units-bad");
    let [g1, _, a] = write_logs(&s);
    for bad in ["gyro 1", "gyro.1", "", &"x".repeat(33)] {
        let arg = format!("{bad}={}", text(&g1));
        let o = gyrofix(&["replay", "--gyro", &arg, "--attitude", text(&a)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("\"{bad}\"")), "{err}");
        assert!(err.contains("--gyro"), "{err}");
        assert!(o.stdout.is_empty());
    }
    let arg = format!("seapath/1={}", text(&a));
    let o = gyrofix(&["replay", "--gyro", text(&g1), "--attitude", &arg]);
    assert!(stderr(&o).contains("\"seapath/1\""), "{}", stderr(&o));
}

#[test]
fn the_same_file_under_two_names_is_refused() {
    let s = Scratch::new("units-twice");
    let [g1, _, a] = write_logs(&s);
    let (n1, n2) = (
        format!("gyro1={}", text(&g1)),
        format!("gyro2={}", text(&g1)),
    );
    for cmd in ["replay", "fit"] {
        let o = gyrofix(&[cmd, "--gyro", &n1, "--gyro", &n2, "--attitude", text(&a)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        let last = err.lines().last().unwrap();
        assert!(
            last.contains("given twice (under --gyro gyro1, and under --gyro gyro2)")
                && last.contains(text(&g1)),
            "{last}"
        );
        assert!(o.stdout.is_empty(), "{cmd}");
    }
}

/// The threaded replay of several units and [`LogMerge::run_fleet`] (every line parsed and fed
/// through `Fleet::handle_parsed` on one thread) give the same CSV and counts: the pipeline's
/// fast path for gyro headings (`Fleet::handle_gyro_heading`) is `handle_parsed`'s gyro branch.
#[test]
fn the_threaded_replay_of_several_units_is_the_one_thread_merge() {
    use gyrofix::engine::Fleet;
    use gyrofix::replay::{
        fleet_params_for, parse_named_log, push_row, replay_fleet_into, sink::Csv, LogMerge, Logs,
        ReadOptions, CSV_HEADER,
    };
    let s = Scratch::new("units-threads");
    let [g1, g2, a] = write_logs(&s);
    // A second receiver, 0.3° off the first's alignment, silent for a while.
    let mut a2 = String::new();
    for k in 0..END_S * 2 {
        let t = T0 + k * S / 2 + 200_000;
        if !(1200 * S..1500 * S).contains(&(t - T0)) {
            let _ = writeln!(a2, "{} {}", iso_string(t), att(ship(t) + 0.3));
        }
    }
    let a2_path = s.path("a2.log");
    std::fs::write(&a2_path, a2).unwrap();
    let named = |x: String| parse_named_log(&x).unwrap();
    let logs = Logs::new(
        &[
            named(format!("gyro1={}", text(&g1))),
            named(format!("gyro2={}", text(&g2))),
        ],
        &[
            named(format!("seapath={}", text(&a))),
            named(format!("ashtech={}", text(&a2_path))),
        ],
    );
    let params = fleet_params_for(
        gyrofix::config::Config::default().engine_params(),
        &logs.gyros,
        &logs.receivers,
    );
    let read = ReadOptions::default();

    let mut threaded = Vec::new();
    let mut fleet = Fleet::new(&params);
    let got = replay_fleet_into(&mut fleet, &logs, &read, &mut Csv::new(&mut threaded)).unwrap();

    let mut want_csv = CSV_HEADER.as_bytes().to_vec();
    let mut one = Fleet::new(&params);
    let want =
        LogMerge::open_logs(&logs, &read)
            .unwrap()
            .run_fleet(&mut one, |f, _, stamp, row| {
                if let Some(r) = row {
                    let name = &f.params().gyros[r.gyro].name;
                    push_row(&mut want_csv, stamp, &r.corrected, name);
                }
            });
    assert!(threaded == want_csv, "the CSVs differ");
    assert_eq!(got, want);
    assert_eq!(got.switches, 2);
    assert_eq!(got.gyro_rows.iter().sum::<u64>(), got.rows);
    assert_eq!(
        gyrofix::replay::fleet_summary_line(&fleet, &got),
        gyrofix::replay::fleet_summary_line(&one, &want)
    );
}
