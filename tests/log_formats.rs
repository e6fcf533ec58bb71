//! The ships' own raw-log formats (docs/formats.md) through the real binary: the NBP1406 logs
//! (tests/data/nbp1406, gyrofix's ISO 8601) rewritten line by line in USAP DAS, UHDAS raw and
//! NOAA SCS form give the very rows the ISO logs give; plain sentences are timed by the file's
//! own UTC, with a warning; a file in no known format is one clear error; formats mixed in a
//! file and a clock step back are read as in gyrofix's own logs. Sample lines follow each
//! format's description (and UHDAS's file naming) in docs/formats.md.

mod common;

use common::Scratch;

use gyrofix::time::{civil_from_days, days_from_civil, parse_iso, Micros, MICROS_PER_DAY};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const GYRO: &str = "NBP1406_gyr1-2014-08-01";
const SEAP: &str = "NBP1406_seap-2014-08-01";

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/nbp1406")
        .join(name)
}

impl Scratch {
    /// Writes `name` with each (time, sentence) of the NBP1406 file `from` through `f`.
    fn rewrite(&self, name: &str, from: &str, f: impl Fn(Micros, &str) -> String) -> PathBuf {
        let out: String = lines(from).iter().map(|(t, s)| f(*t, s)).collect();
        let p = self.path(name);
        std::fs::write(&p, out).unwrap();
        p
    }
}

/// The NBP1406 file's lines: time and sentence.
fn lines(name: &str) -> Vec<(Micros, String)> {
    std::fs::read_to_string(data(name))
        .unwrap()
        .lines()
        .map(|l| {
            let (stamp, sentence) = l.split_once(' ').unwrap();
            (parse_iso(stamp.as_bytes()).unwrap(), sentence.to_string())
        })
        .collect()
}

/// `14+213:00:00:00.183`: the USAP DAS stamp, from its description.
fn usap(t: Micros) -> String {
    let day = t.div_euclid(MICROS_PER_DAY);
    let (y, _, _) = civil_from_days(day);
    let doy = day - days_from_civil(y, 1, 1) + 1;
    let us = t.rem_euclid(MICROS_PER_DAY);
    let s = us / 1_000_000;
    format!(
        "{:02}+{doy:03}:{:02}:{:02}:{:02}.{:06}",
        y % 100,
        s / 3600,
        s / 60 % 60,
        s % 60,
        us % 1_000_000
    )
}

/// `08/01/2014,00:00:00.183000`: the SCS stamp.
fn scs(t: Micros) -> String {
    let (y, m, d) = civil_from_days(t.div_euclid(MICROS_PER_DAY));
    let us = t.rem_euclid(MICROS_PER_DAY);
    let s = us / 1_000_000;
    format!(
        "{m:02}/{d:02}/{y},{:02}:{:02}:{:02}.{:06}",
        s / 3600,
        s / 60 % 60,
        s % 60,
        us % 1_000_000
    )
}

/// UHDAS's decimal day of `t` in `year` (0.0 at 1 January 00:00), with 12 decimals: exact to
/// the microsecond (UHDAS itself writes 7).
fn dday(t: Micros, year: i64) -> String {
    let us = (t - days_from_civil(year, 1, 1) * MICROS_PER_DAY) as i128;
    let f = (us * 1_000_000_000_000 + MICROS_PER_DAY as i128 / 2) / MICROS_PER_DAY as i128;
    format!("{}.{:012}", f / 1_000_000_000_000, f % 1_000_000_000_000)
}

fn gyrofix(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(args)
        .output()
        .unwrap()
}

/// `gyrofix CMD --gyro G --attitude A [extra...]` (report: into the scratch's `report`).
fn run(cmd: &str, gyro: &Path, att: &Path, extra: &[&str], s: &Scratch) -> Output {
    let report = s.path("report");
    let mut a: Vec<&std::ffi::OsStr> = vec![
        cmd.as_ref(),
        "--gyro".as_ref(),
        gyro.as_os_str(),
        "--attitude".as_ref(),
        att.as_os_str(),
    ];
    if cmd == "report" {
        a.extend(["--out".as_ref(), report.as_os_str()]);
    }
    a.extend(extra.iter().map(std::ffi::OsStr::new));
    gyrofix(&a)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The replay's CSV of the ISO logs, and of `gyro` and `att` (with `extra`): the same, row for
/// row (the time column is the line's time as gyrofix writes it, which the ISO logs' stamps are).
fn assert_same_as_iso(gyro: &Path, att: &Path, extra: &[&str], s: &Scratch) {
    let want = run("replay", &data(GYRO), &data(SEAP), &[], s);
    let got = run("replay", gyro, att, extra, s);
    assert!(got.status.success(), "{}", stderr(&got));
    assert!(!stderr(&got).contains("warning"), "{}", stderr(&got));
    let (want, got) = (stdout(&want), stdout(&got));
    assert_eq!(got.lines().count(), 5001);
    assert!(
        got == want,
        "{:?}",
        got.lines().zip(want.lines()).find(|(g, w)| g != w)
    );
    // The summary too: every line read, none bad.
    let summary = |o: &Output| stderr(o).lines().last().unwrap().to_string();
    assert_eq!(
        summary(&run("replay", gyro, att, extra, s)),
        summary(&run("replay", &data(GYRO), &data(SEAP), &[], s))
    );
}

#[test]
fn usap_das_logs_give_the_rows_of_the_iso_logs() {
    let s = Scratch::new("usap");
    let g = s.rewrite("NBP1406_gyr1.dat", GYRO, |t, l| {
        format!("{} {l}\n", usap(t))
    });
    let a = s.rewrite("NBP1406_seap.dat", SEAP, |t, l| {
        format!("{} {l}\n", usap(t))
    });
    let first = std::fs::read_to_string(&g).unwrap();
    assert!(first.starts_with("14+213:00:00:00.183000 $HEHDT,218.53,T*12\n"));
    assert_same_as_iso(&g, &a, &[], &s);
    assert_same_as_iso(&g, &a, &["--time-format", "usap"], &s);
    // Milliseconds, as the DAS writes them.
    let g = s.rewrite("ms.dat", GYRO, |t, l| format!("{} {l}\n", &usap(t)[..19]));
    assert_same_as_iso(&g, &a, &[], &s);
}

#[test]
fn scs_logs_give_the_rows_of_the_iso_logs() {
    let s = Scratch::new("scs");
    let g = s.rewrite("gyro.Raw", GYRO, |t, l| format!("{},{l}\r\n", scs(t)));
    let a = s.rewrite("seapath.Raw", SEAP, |t, l| {
        format!("{},{l}\r\n", &scs(t)[..23])
    });
    assert!(std::fs::read_to_string(&a)
        .unwrap()
        .starts_with("08/01/2014,00:00:00.814,$GPZDA,000000.70,01,08,2014,,*6F\r\n"));
    assert_same_as_iso(&g, &a, &[], &s);
    assert_same_as_iso(&g, &a, &["--time-format", "scs"], &s);
}

#[test]
fn uhdas_raw_files_give_the_rows_of_the_iso_logs() {
    let s = Scratch::new("uhdas");
    // The UNIXD line before each sentence, as UHDAS writes them; the days since boot unused.
    let unixd = |t: Micros, l: &str| format!("$UNIXD,{},1.25\n{l}\n", dday(t, 2014));
    let g = s.rewrite("nbp2014_213_00000.hdg", GYRO, unixd);
    let a = s.rewrite("nbp2014_213_00000.sea", SEAP, unixd);
    assert!(std::fs::read_to_string(&g)
        .unwrap()
        .starts_with("$UNIXD,212.000002118056,1.25\n$HEHDT,218.53,T*12\n"));
    assert_same_as_iso(&g, &a, &[], &s);
    // A name without the year: an error asking for it, for replay, fit and report alike.
    let g2 = s.path("gyro.hdg");
    std::fs::copy(&g, &g2).unwrap();
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &g2, &a, &[], &s);
        assert_eq!(o.status.code(), Some(1), "{cmd}");
        let err = stderr(&o);
        assert!(
            err.contains("gyro.hdg: a UHDAS raw file whose name does not give the year"),
            "{err}"
        );
        assert!(err.contains("give --year"), "{err}");
    }
    assert_same_as_iso(&g2, &a, &["--year", "2014"], &s);
    // UHDAS's older clock sentence carries the year: no name or --year needed.
    let pyrtm = |t: Micros, l: &str| format!("$PYRTM,2014,{},1.25\n{l}\n", dday(t, 2014));
    let (gp, ap) = (
        s.rewrite("gyro.raw", GYRO, pyrtm),
        s.rewrite("sea.raw", SEAP, pyrtm),
    );
    assert_same_as_iso(&gp, &ap, &[], &s);
    // Seven decimals, as UHDAS writes: 8.64 ms steps, the same sentences read.
    let g3 = s.rewrite("nbp2014_213_00000.gyr", GYRO, |t, l| {
        format!("$UNIXD,{},1.25\n{l}\n", &dday(t, 2014)[..11])
    });
    let o = run("replay", &g3, &a, &[], &s);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(" gyro_lines=5000 "), "{}", stderr(&o));
}

#[test]
fn a_uhdas_decimal_day_runs_past_the_year_end() {
    let s = Scratch::new("uhdas-year");
    // The logs moved to 31 December 2014 23:59:30, their decimal day 364.999... then 365.0...
    let shift = days_from_civil(2014, 12, 31) * MICROS_PER_DAY + 86_370_000_000
        - parse_iso(b"2014-08-01T00:00:00Z").unwrap();
    let unixd = |t: Micros, l: &str| format!("$UNIXD,{},1.25\n{l}\n", dday(t + shift, 2014));
    let g = s.rewrite("nbp2014_364_86370.hdg", GYRO, unixd);
    let a = s.rewrite("nbp2014_364_86370.sea", SEAP, unixd);
    let o = run("replay", &g, &a, &[], &s);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let times: Vec<&str> = out.lines().skip(1).map(|l| &l[..27]).collect();
    assert_eq!(times.first(), Some(&"2014-12-31T23:59:30.183000Z"));
    assert!(
        times.iter().any(|t| t.starts_with("2015-01-01T00:00:0")),
        "{times:?}"
    );
    // The same rows but for the time, and but for what hangs on the Seapath's own latency: its
    // ZDA and GGA still say 00:00, so the moved logs look 30 s off the PC's clock, and the
    // latency is rightly not used there (the lead, the heading carried forward, and the σ's
    // timing follow it).
    let base = run("replay", &data(GYRO), &data(SEAP), &[], &s);
    let want = stdout(&base);
    assert!(
        stderr(&o).contains(" attitude_latency_s=nan "),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&base).contains(" attitude_latency_s=0.117 "),
        "{}",
        stderr(&base)
    );
    let tail = |t: &str| {
        t.lines()
            .skip(1)
            .map(|l| {
                let c: Vec<&str> = l[27..].split(',').collect();
                // gyro_heading, correction, source, speed_error, gyro
                [c[1], c[2], c[4], c[6], c[7]].join(",")
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(tail(&out), tail(&want));
}

#[test]
fn plain_sentences_are_timed_by_the_files_own_utc() {
    let s = Scratch::new("plain");
    // The Seapath's sentences alone (its ZDA and GGA time them). The gyro's, with the ZDAs of a
    // GPS on the same logger: a few headings before the first ZDA have no time.
    let a = s.rewrite("seapath.txt", SEAP, |_, l| format!("{l}\n"));
    let zda: Vec<(Micros, String)> = lines(SEAP)
        .into_iter()
        .filter(|(_, l)| l.starts_with("$GPZDA"))
        .collect();
    let mut merged: Vec<(Micros, String)> = lines(GYRO).into_iter().chain(zda).collect();
    merged.sort_by_key(|x| x.0);
    let g = s.path("gyro.txt");
    std::fs::write(
        &g,
        merged
            .iter()
            .map(|x| format!("{}\n", x.1))
            .collect::<String>(),
    )
    .unwrap();
    let untimed = merged
        .iter()
        .take_while(|x| !x.1.starts_with("$GPZDA"))
        .count();
    assert!(untimed > 0);
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &g, &a, &[], &s);
        let err = stderr(&o);
        assert!(o.status.success(), "{cmd}: {err}");
        let warned: Vec<&str> = err
            .lines()
            .filter(|l| l.contains("arrival times"))
            .collect();
        assert_eq!(warned.len(), 1, "{cmd}: once: {err}");
        assert!(warned[0].starts_with(&format!(
            "gyrofix: warning: {}, {}: sentences without timestamps",
            g.display(),
            a.display()
        )));
        assert!(warned[0].contains("the lag between the gyro and the GPS, are unknown"));
        let dropped = format!(
            "{}: {untimed} lines before the file's first ZDA",
            g.display()
        );
        assert!(err.contains(&dropped), "{cmd}: {err}");
    }
    let o = run("replay", &g, &a, &["--time-format", "plain"], &s);
    let rows: Vec<String> = stdout(&o).lines().skip(1).map(str::to_string).collect();
    assert!(rows.len() > 4000, "{}", stderr(&o));
    // Each row's time is the last ZDA's UTC: whole GPS seconds (its ZDA's fraction) .70.
    assert!(
        rows[0].starts_with("2014-08-01T00:00:00.700000Z,"),
        "{}",
        rows[0]
    );
}

#[test]
fn a_file_in_no_known_format_is_one_clear_error() {
    let s = Scratch::new("unknown");
    let g = s.path("gyro.csv");
    std::fs::write(&g, "time,heading\n1406851200.183,218.53\n").unwrap();
    for cmd in ["replay", "fit", "report"] {
        let o = run(cmd, &g, &data(SEAP), &[], &s);
        assert_eq!(o.status.code(), Some(1), "{cmd}");
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with(&format!(
            "gyrofix: {}: in no log format gyrofix knows: its first line is \"time,heading\"; gyrofix reads iso (",
            g.display()
        )), "{err}");
        for f in [
            "usap (14+213:",
            "uhdas ($UNIXD,",
            "scs (08/01/2014,",
            "plain (",
        ] {
            assert!(err.contains(f), "{f}: {err}");
        }
    }
    // Forced, it is read as that format: every line bad, and a warning, as for a gyrofix log.
    let o = run("replay", &g, &data(SEAP), &["--time-format", "iso"], &s);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("2 of 2 lines dropped"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn formats_mixed_in_a_file_are_read_line_by_line() {
    let s = Scratch::new("mixed");
    // The gyro's lines in turn ISO, USAP and SCS; the Seapath's USAP then ISO.
    let g = s.path("gyro.log");
    let text: String = lines(GYRO)
        .iter()
        .enumerate()
        .map(|(i, (t, l))| match i % 3 {
            0 => format!("{} {l}\n", gyrofix::time::iso_string(*t)),
            1 => format!("{} {l}\n", usap(*t)),
            _ => format!("{},{l}\n", scs(*t)),
        })
        .collect();
    std::fs::write(&g, text).unwrap();
    let a = s.rewrite("seap.log", SEAP, |t, l| {
        if t % 2 == 0 {
            format!("{} {l}\n", usap(t))
        } else {
            format!("{} {l}\n", gyrofix::time::iso_string(t))
        }
    });
    // ISO lines keep their text in the time column: `iso_string` writes the raw log's form.
    assert_same_as_iso(&g, &a, &[], &s);
}

#[test]
fn a_clock_step_back_in_usap_logs_is_replayed_as_in_iso_logs() {
    let s = Scratch::new("step");
    // The logging PC's clock an hour back from 00:10 on, in both files.
    let step = parse_iso(b"2014-08-01T00:10:00Z").unwrap();
    let back = |t: Micros| if t >= step { t - 3_600_000_000 } else { t };
    let iso = |t: Micros, l: &str| format!("{} {l}\n", gyrofix::time::iso_string(back(t)));
    let das = |t: Micros, l: &str| format!("{} {l}\n", usap(back(t)));
    let (gi, ai) = (s.rewrite("g.iso", GYRO, iso), s.rewrite("a.iso", SEAP, iso));
    let (gu, au) = (s.rewrite("g.das", GYRO, das), s.rewrite("a.das", SEAP, das));
    let want = run("replay", &gi, &ai, &[], &s);
    let got = run("replay", &gu, &au, &[], &s);
    assert!(got.status.success(), "{}", stderr(&got));
    assert!(stdout(&got).lines().count() > 4000);
    assert!(stdout(&got) == stdout(&want));
    assert_eq!(stderr(&got), stderr(&want));
}
