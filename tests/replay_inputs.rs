//! Inputs that `gyrofix replay`, `fit` and `report` once lost without an error, through the real
//! binary: a directory or an unreadable file given as a log, a file given twice, a gyro input
//! that mixes in a GPS's headings, logs given under the wrong input (the gyro's and the GPS's
//! swapped, a gyro file without a gyro heading), a file of lines gyrofix cannot read,
//! timestamps with a UTC offset or a space for the `T`, CR line endings, and a gyro heading
//! that rounds to 360.
//!
//! Each is refused with a one-line `gyrofix: ...` error and exit 1, or read as it should be,
//! or named in a `gyrofix: warning:` line (exit 0: the lines are counted).

mod common;

use common::Scratch;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const GYRO: &str = "NBP1406_gyr1-2014-08-01";
const SEAP: &str = "NBP1406_seap-2014-08-01";

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/nbp1406")
        .join(name)
}

/// Writes `name` in `s` with each line of the NBP1406 file `from` through `f`, joined by `end`.
fn rewrite(s: &Scratch, name: &str, from: &str, end: &str, f: impl Fn(&str) -> String) -> PathBuf {
    let text = std::fs::read_to_string(data(from)).unwrap();
    let out: String = text.lines().map(|l| f(l) + end).collect();
    let p = s.path(name);
    std::fs::write(&p, out).unwrap();
    p
}

/// `gyrofix CMD --gyro G... --attitude A...` with what `CMD` needs besides (report: `--out`).
fn run(cmd: &str, gyro: &[&Path], attitude: &[&Path], scratch: &Scratch) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gyrofix"));
    c.arg(cmd)
        .arg("--gyro")
        .args(gyro)
        .arg("--attitude")
        .args(attitude);
    if cmd == "report" {
        c.arg("--out").arg(scratch.path("report"));
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exit 1 and a last stderr line `gyrofix: <...>` containing every one of `want`.
fn assert_fails_with(o: &Output, want: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(last.starts_with("gyrofix: "), "{err}");
    for w in want {
        assert!(last.contains(w), "{w:?} not in {last:?}");
    }
}

/// The CSV rows of `gyrofix replay` on the NBP1406 gyro and Seapath files as given.
fn rows(o: &Output) -> Vec<String> {
    stdout(o).lines().skip(1).map(str::to_string).collect()
}

#[test]
fn a_directory_as_a_log_is_refused_by_replay_fit_and_report() {
    let s = Scratch::new("dir");
    let att = data(SEAP);
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &[&s.0], &[&att], &s);
        let dir = s.0.display().to_string();
        assert_fails_with(&o, &[&dir, "is a directory"]);
        assert!(stdout(&o).is_empty(), "{cmd}: {}", stdout(&o));
    }
}

/// `/proc/self/mem` opens, and every read of it at offset 0 fails with EIO: a file a read error
/// ends. What the other files hold goes through, then the command fails naming it.
#[test]
fn a_read_error_fails_replay_fit_and_report_after_what_was_read() {
    let s = Scratch::new("eio");
    let mem = Path::new("/proc/self/mem");
    let (gyro, att) = (data(GYRO), data(SEAP));
    let o = run("replay", &[&gyro, mem], &[&att], &s);
    assert_fails_with(
        &o,
        &["/proc/self/mem: read error after 0 lines: ", "os error 5"],
    );
    assert_eq!(rows(&o).len(), 5000, "the gyro file's rows are all written");
    // The summary of what was read comes before the error.
    let err = stderr(&o);
    let summary = err.lines().rev().nth(1).unwrap_or_default();
    assert!(summary.starts_with("summary: gyro_lines=5000 "), "{err}");
    assert!(summary.contains(" rows=5000 "), "{err}");
    let o = run("fit", &[&gyro], &[&att, mem], &s);
    assert_fails_with(&o, &["/proc/self/mem: read error after 0 lines"]);
    assert!(stdout(&o).contains("2014-08-01"), "{}", stdout(&o));
    let o = run("report", &[&gyro], &[mem, &att], &s);
    assert_fails_with(&o, &["/proc/self/mem: read error after 0 lines"]);
    assert!(s.path("report/index.html").exists());
}

#[test]
fn a_file_given_twice_is_refused_by_any_path_to_it() {
    let s = Scratch::new("twice");
    let (gyro, att) = (data(GYRO), data(SEAP));
    let link = s.path("link");
    std::os::unix::fs::symlink(&gyro, &link).unwrap();
    let g = gyro.display().to_string();
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &[&gyro, &gyro], &[&att], &s);
        assert_fails_with(&o, &[&g, "given twice", "each file may be given once"]);
        assert!(stdout(&o).is_empty(), "{cmd}");
    }
    let o = run("replay", &[&gyro], &[&att, &link], &s);
    assert_fails_with(
        &o,
        &[
            &link.display().to_string(),
            &format!("--gyro as {g}"),
            "--attitude",
        ],
    );
}

#[test]
fn a_gps_file_under_gyro_is_named_in_a_warning() {
    let s = Scratch::new("talkers");
    let (gyro, att) = (data(GYRO), data(SEAP));
    let want = format!(
        "gyrofix: warning: the gyro input carried headings from 2 talkers (HE ×5000 in {}, GP ×714 in {}), all taken as one gyro's; a GPS's or attitude unit's file ($GPHDT, $INHDT) belongs under --attitude",
        gyro.display(),
        att.display()
    );
    let o = run("replay", &[&gyro, &att], &[&att], &s);
    // The same file under both inputs is refused outright.
    assert_fails_with(&o, &["given twice"]);
    let copy = s.path("seap-copy");
    std::fs::copy(&att, &copy).unwrap();
    let want = want.replace(&att.display().to_string(), &copy.display().to_string());
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &[&gyro, &copy], &[&att], &s);
        let err = stderr(&o);
        assert!(o.status.success(), "{cmd}: {err}");
        assert!(err.lines().any(|l| l == want), "{cmd}: {err}");
    }
    // The replay's summary stays the last line.
    let o = run("replay", &[&gyro, &copy], &[&att], &s);
    assert!(stderr(&o).lines().last().unwrap().starts_with("summary: "));
    // One talker: no warning.
    let o = run("replay", &[&gyro], &[&att], &s);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}

#[test]
fn a_file_of_lines_gyrofix_cannot_read_is_named_in_a_warning() {
    let s = Scratch::new("mostly-bad");
    let att = data(SEAP);
    // Unix seconds for a stamp: no line is readable.
    let epoch = rewrite(&s, "epoch.log", GYRO, "\n", |l| {
        let (stamp, sentence) = l.split_once(' ').unwrap();
        let t = gyrofix::time::parse_iso(stamp.as_bytes()).unwrap();
        format!("{:.3} {sentence}", t as f64 * 1e-6)
    });
    let want = format!(
        "gyrofix: warning: {}: 5000 of 5000 lines dropped, without a UTC timestamp gyrofix reads, the first: \"1406851200.183 $HEHDT,218.53,T*12\"; a raw-log line is \"2014-08-01T00:00:00.183000Z $HEHDT,...\"",
        epoch.display()
    );
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &[&epoch], &[&att], &s);
        let err = stderr(&o);
        assert!(o.status.success(), "{cmd}: {err}");
        assert!(err.lines().any(|l| l == want), "{cmd}: {err}");
    }
    // Half bad is not more than half: no warning; one more bad line is.
    let text = std::fs::read_to_string(data(GYRO)).unwrap();
    let half: String = text.lines().map(|l| format!("{l}\nbad\n")).collect();
    std::fs::write(s.path("half.log"), &half).unwrap();
    let o = run("replay", &[&s.path("half.log")], &[&att], &s);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    std::fs::write(s.path("half.log"), half + "bad\n").unwrap();
    let o = run("replay", &[&s.path("half.log")], &[&att], &s);
    assert!(
        stderr(&o).contains("5001 of 10001 lines dropped"),
        "{}",
        stderr(&o)
    );
}

/// The NBP1406 logs restamped in another form of the same instants give the same rows, but for
/// the time column, which is the log's text.
fn assert_same_rows(gyro: &Path, att: &Path, s: &Scratch) {
    let want = run("replay", &[&data(GYRO)], &[&data(SEAP)], s);
    let got = run("replay", &[gyro], &[att], s);
    assert!(got.status.success(), "{}", stderr(&got));
    assert!(!stderr(&got).contains("warning"), "{}", stderr(&got));
    let (want, got) = (rows(&want), rows(&got));
    assert_eq!(got.len(), 5000);
    for (w, g) in want.iter().zip(&got) {
        assert_eq!(w.split_once(',').unwrap().1, g.split_once(',').unwrap().1);
    }
}

#[test]
fn timestamps_with_a_utc_offset_are_taken_to_utc() {
    let s = Scratch::new("offset");
    // 2014-08-01T00:00:00.183000Z is 2014-08-01T02:00:00.183+02:00 and 2014-07-31T21:30:00.183-0230.
    let shift = |l: &str, hours: f64, zone: &str| {
        let (stamp, sentence) = l.split_once(' ').unwrap();
        let t = gyrofix::time::parse_iso(stamp.as_bytes()).unwrap() + (hours * 3.6e9) as i64;
        let local = gyrofix::time::iso_string(t);
        format!("{}{zone} {sentence}", &local[..23])
    };
    let g = rewrite(&s, "g.log", GYRO, "\n", |l| shift(l, 2.0, "+02:00"));
    let a = rewrite(&s, "a.log", SEAP, "\n", |l| shift(l, -2.5, "-0230"));
    assert!(std::fs::read_to_string(&g)
        .unwrap()
        .starts_with("2014-08-01T02:00:00.183+02:00 $HEHDT,218.53,T*12\n"));
    assert_same_rows(&g, &a, &s);
}

#[test]
fn a_stamp_with_a_space_for_the_t_and_no_fraction_is_read() {
    let s = Scratch::new("space");
    // Whole seconds: stamps repeat, which the replay takes as they come.
    let g = rewrite(&s, "g.log", GYRO, "\n", |l| {
        format!("{} {}Z {}", &l[..10], &l[11..19], &l[28..])
    });
    let o = run("replay", &[&g], &[&data(SEAP)], &s);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = rows(&o);
    assert_eq!(rows.len(), 5000, "{}", stderr(&o));
    assert!(
        rows[0].starts_with("2014-08-01 00:00:00Z,218.530,"),
        "{}",
        rows[0]
    );
}

#[test]
fn cr_line_endings_are_read_as_lines() {
    let s = Scratch::new("cr");
    let g = rewrite(&s, "g.log", GYRO, "\r", str::to_string);
    let a = rewrite(&s, "a.log", SEAP, "\r", str::to_string);
    assert_same_rows(&g, &a, &s);
}

#[test]
fn an_impossible_date_is_a_bad_line() {
    let s = Scratch::new("date");
    let g = rewrite(&s, "g.log", GYRO, "\n", |l| {
        l.replacen("2014-08-01", "2014-02-31", 1)
    });
    let o = run("replay", &[&g], &[&data(SEAP)], &s);
    assert!(o.status.success(), "{}", stderr(&o));
    // No row from the gyro: what rows there are, the GPS heading's, the default backup's.
    assert!(rows(&o)
        .iter()
        .all(|r| r.split(',').nth(4) == Some("backup")));
    let err = stderr(&o);
    assert!(err.contains(" bad_log_lines=5000 "), "{err}");
    assert!(err.contains("5000 of 5000 lines dropped"), "{err}");
}

#[test]
fn a_gyro_heading_that_rounds_to_360_is_written_0() {
    let s = Scratch::new("360");
    let g = rewrite(&s, "g.log", GYRO, "\n", |l| {
        format!("{} {}", &l[..27], common::nmea("HEHDT,359.999999,T"))
    });
    let o = run("replay", &[&g], &[&data(SEAP)], &s);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = rows(&o);
    assert_eq!(rows.len(), 5000);
    for r in &rows {
        let cells: Vec<&str> = r.split(',').collect();
        assert_eq!(cells[1], "0.000", "{r}");
        let corrected: f64 = cells[3].parse().unwrap();
        assert!((0.0..360.0).contains(&corrected), "{r}");
    }
}

/// The two logs given the wrong way round, and a gyro log without a gyro heading: each is named
/// in a warning by replay, fit and report (exit 0), where before the replay ended quietly with
/// an empty CSV or corrections against the wrong heading.
#[test]
fn logs_under_the_wrong_input_are_named_in_warnings() {
    let s = Scratch::new("swapped");
    let (gyro, att) = (data(GYRO), data(SEAP));
    // The Seapath's log as the gyro's: its $GPHDT are the only headings. The gyro's log as the
    // attitude's: its 5000 $HEHDT taken as GPS headings.
    let gnss =
        "gyrofix: warning: the gyro input's 714 headings are all from talker GP, a GPS's or \
                navigation system's, not a gyrocompass's (HE): the corrections are against that \
                heading; a GPS's file belongs under --attitude";
    let compass = format!(
        "gyrofix: warning: {}: 5000 headings from a compass's talker (the first $HEHDT) under \
         --attitude, taken as the GPS's; the gyro's log belongs under --gyro",
        gyro.display()
    );
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &[&att], &[&gyro], &s);
        let err = stderr(&o);
        assert!(o.status.success(), "{cmd}: {err}");
        assert!(err.lines().any(|l| l == gnss), "{cmd}: {err}");
        assert!(err.lines().any(|l| l == compass), "{cmd}: {err}");
    }
    // The Seapath's log without its HDT as the gyro's: no gyro heading at all, and no rows.
    let text = std::fs::read_to_string(&att).unwrap();
    let no_hdt: String = text
        .lines()
        .filter(|l| !l.contains("HDT,"))
        .map(|l| format!("{l}\n"))
        .collect();
    let n = no_hdt.lines().count();
    let p = s.path("no-hdt.log");
    std::fs::write(&p, no_hdt).unwrap();
    let want = format!(
        "gyrofix: warning: {}: no gyro heading ($--HDT or $--THS) gyrofix could read in its {n} \
         lines, so no rows from it; a GPS's or attitude unit's log belongs under --attitude",
        p.display()
    );
    let o = run("replay", &[&p], &[&att], &s);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.lines().any(|l| l == want), "{err}");
    // No row from the gyro: what rows there are, the GPS heading's, the default backup's.
    assert!(rows(&o)
        .iter()
        .all(|r| r.split(',').nth(4) == Some("backup")));
    // The right way round: none of these.
    let o = run("replay", &[&gyro], &[&att], &s);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
}
