//! The real logs of R/V N.B. Palmer (OpenRVDAS NBP1406, 2014-08-01): a 5 Hz Meridian gyro
//! replayed against a Seapath 330 and a Seapath 200. Every gyro line must be accepted, and the
//! mean correction must equal an independent calculation — plain GPS minus the linearly
//! interpolated gyro over the same lines — within 0.02°. Pairing at the estimated lag must
//! roughly halve the scatter of a-ghdg.

mod common;

use gyrofix::config::{Config, Lag};
use gyrofix::engine::Engine;
use gyrofix::replay::{replay, summary_line, ReplayCounts};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nbp1406")).join(name)
}

const GYRO: &str = "NBP1406_gyr1-2014-08-01";
const S330: &str = "NBP1406_s330-2014-08-01";
const SEAP: &str = "NBP1406_seap-2014-08-01";

fn run(cfg: &Config, attitude: &str) -> (Engine, ReplayCounts, String) {
    let mut e = Engine::new(&cfg.engine_params());
    let mut out = Vec::new();
    let counts = replay(&mut e, &[data(GYRO)], &[data(attitude)], &mut out).unwrap();
    (e, counts, String::from_utf8(out).unwrap())
}

/// Seconds since midnight of a `2014-08-01T00:00:00.183000Z` stamp, parsed here by hand.
fn secs(ts: &str) -> f64 {
    let h: f64 = ts[11..13].parse().unwrap();
    let m: f64 = ts[14..16].parse().unwrap();
    let s: f64 = ts[17..ts.len() - 1].parse().unwrap();
    h * 3600.0 + m * 60.0 + s
}

/// Mean and sd of GPS − gyro, the gyro interpolated linearly (angle-aware) `lag` seconds after
/// each attitude heading. Written from the log text alone, sharing no code with the engine.
fn independent(attitude: &str, lag: f64) -> (f64, f64, usize) {
    let gyro: Vec<(f64, f64)> = std::fs::read_to_string(data(GYRO))
        .unwrap()
        .lines()
        .map(|l| {
            let (ts, s) = l.split_once(' ').unwrap();
            (secs(ts), s.split(',').nth(1).unwrap().parse().unwrap())
        })
        .collect();
    let wrap = |x: f64| (x + 180.0).rem_euclid(360.0) - 180.0;
    let mut d = Vec::new();
    for l in std::fs::read_to_string(data(attitude)).unwrap().lines() {
        let (ts, s) = l.split_once(' ').unwrap();
        // The Seapath's heading: $PSXN,23 field 4 (its plain HDT carries the same value).
        if !s.starts_with("$PSXN,23,") {
            continue;
        }
        let h: f64 = s
            .split('*')
            .next()
            .unwrap()
            .split(',')
            .nth(4)
            .unwrap()
            .parse()
            .unwrap();
        let t = secs(ts) + lag;
        let i = gyro.partition_point(|g| g.0 < t);
        if i == 0 || i >= gyro.len() {
            continue;
        }
        let ((t0, h0), (t1, h1)) = (gyro[i - 1], gyro[i]);
        let g = h0 + wrap(h1 - h0) * (t - t0) / (t1 - t0);
        d.push(wrap(h - g));
    }
    let n = d.len() as f64;
    let mean = d.iter().sum::<f64>() / n;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean, sd, d.len())
}

fn check(attitude: &str) {
    let (e, counts, csv) = run(&Config::default(), attitude);
    let s = e.stats();
    eprintln!("{}: {}", attitude, summary_line(&e, &counts));
    assert_eq!(s.gyro_lines, 5000);
    assert_eq!(
        s.gyro_accepted, 5000,
        "every gyro line accepted: {:?}",
        s.rejected
    );
    assert_eq!(counts.bad_log_lines, 0);
    // One row per gyro line, `time` exactly as in the log.
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 5000);
    let gyro_text = std::fs::read_to_string(data(GYRO)).unwrap();
    for (row, line) in rows.iter().zip(gyro_text.lines()) {
        assert_eq!(row.split(',').next(), line.split(' ').next());
        let corrected: f64 = row.split(',').nth(3).unwrap().parse().unwrap();
        assert!((0.0..360.0).contains(&corrected), "{row}");
    }
    // The mean correction against the independent calculation over the same lines, paired at the
    // lag the engine found.
    let lag = e.lag_s();
    let (mean, _, n) = independent(attitude, lag);
    let (ours, sd) = e.accepted_mean_sd().unwrap();
    assert!(
        n > 600 && s.pairs_accepted as f64 > 0.9 * n as f64,
        "accepted {} of {n}",
        s.pairs_accepted
    );
    assert!(
        (ours - mean).abs() < 0.02,
        "{attitude}: engine {ours:.4} vs independent {mean:.4}"
    );
    // The engine's own scatter agrees with the independent one at that lag.
    let (_, sd_indep, _) = independent(attitude, lag);
    assert!((sd - sd_indep).abs() < 0.03, "sd {sd} vs {sd_indep}");
    // The correction the engine applies on a steady course is that mean.
    let gps_rows: Vec<f64> = rows
        .iter()
        .filter(|r| r.split(',').nth(4) == Some("gps"))
        .map(|r| r.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert!(gps_rows.len() > 2500, "{} rows from gps", gps_rows.len());
    let applied = gps_rows.iter().sum::<f64>() / gps_rows.len() as f64;
    assert!((applied - mean).abs() < 0.03, "applied {applied} vs {mean}");
}

#[test]
fn gyr1_against_the_seapath_330() {
    check(S330);
}

#[test]
fn gyr1_against_the_seapath_200() {
    check(SEAP);
}

#[test]
fn the_seapath_leads_the_gyro_by_about_a_second_and_the_lag_halves_the_scatter() {
    for att in [S330, SEAP] {
        let (auto, _, _) = run(&Config::default(), att);
        let lag = auto.lag_s();
        assert!((0.8..1.6).contains(&lag), "{att}: lag {lag}");
        let mut zero = Config::default();
        zero.correction.lag = Lag::Fixed(0.0);
        let (fixed, _, _) = run(&zero, att);
        let (_, sd_lag) = auto.accepted_mean_sd().unwrap();
        let (_, sd_zero) = fixed.accepted_mean_sd().unwrap();
        eprintln!("{att}: lag {lag:.3} s, sd {sd_lag:.4} at the lag vs {sd_zero:.4} at zero");
        assert!(
            sd_lag < 0.6 * sd_zero,
            "{att}: sd {sd_lag} at lag vs {sd_zero} at 0"
        );
    }
}

#[test]
fn files_of_one_input_are_merged_in_time_order() {
    // The gyro log cut in two, given in the wrong order: the replay must be the same as over the
    // whole file.
    let dir = common::Scratch::new("merge");
    let text = std::fs::read_to_string(data(GYRO)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let (a, b) = lines.split_at(2345);
    let (pa, pb) = (dir.join("early.log"), dir.join("late.log"));
    std::fs::write(&pa, a.join("\n") + "\n").unwrap();
    std::fs::write(&pb, b.join("\n") + "\n").unwrap();
    let cfg = Config::default();
    let mut whole = Vec::new();
    replay(
        &mut Engine::new(&cfg.engine_params()),
        &[data(GYRO)],
        &[data(S330)],
        &mut whole,
    )
    .unwrap();
    let mut split = Vec::new();
    replay(
        &mut Engine::new(&cfg.engine_params()),
        &[pb, pa],
        &[data(S330)],
        &mut split,
    )
    .unwrap();
    assert!(whole == split, "split replay differs");
}
