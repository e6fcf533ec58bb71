//! The lead (issue 28): the corrected heading is the ship's at the instant it is sent, not the
//! gyro's view of a second before. Scored as the issue scores it: the corrected heading minus
//! the GPS heading at the same true instant, the GPS's time taken as its receipt less the
//! receiver's own latency, both worked out here from the raw log text alone (the latency from
//! the ZDA's UTC tags), sharing no code with the engine.

use gyrofix::config::{Config, LeadMode};
use gyrofix::engine::Engine;
use gyrofix::replay::replay;
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nbp1406")).join(name)
}

const GYRO: &str = "NBP1406_gyr1-2014-08-01";
const S330: &str = "NBP1406_s330-2014-08-01";
const SEAP: &str = "NBP1406_seap-2014-08-01";

/// Seconds since midnight of a `2014-08-01T00:00:00.183000Z` stamp.
fn secs(ts: &str) -> f64 {
    let h: f64 = ts[11..13].parse().unwrap();
    let m: f64 = ts[14..16].parse().unwrap();
    let s: f64 = ts[17..ts.len() - 1].parse().unwrap();
    h * 3600.0 + m * 60.0 + s
}

fn wrap(x: f64) -> f64 {
    (x + 180.0).rem_euclid(360.0) - 180.0
}

/// The Seapath's headings (`$PSXN,23` field 4) at their true instants: receipt less the median
/// of receipt − UTC tag over its `$--ZDA` lines.
fn gps_at_true_instants(attitude: &str) -> (f64, Vec<(f64, f64)>) {
    let text = std::fs::read_to_string(data(attitude)).unwrap();
    let mut latency = Vec::new();
    let mut headings = Vec::new();
    for l in text.lines() {
        let (ts, s) = l.split_once(' ').unwrap();
        let f: Vec<&str> = s.split('*').next().unwrap().split(',').collect();
        if f[0].ends_with("ZDA") {
            let tag = f[1];
            let t: f64 = tag[0..2].parse::<f64>().unwrap() * 3600.0
                + tag[2..4].parse::<f64>().unwrap() * 60.0
                + tag[4..].parse::<f64>().unwrap();
            latency.push(secs(ts) - t);
        }
        if f[0] == "$PSXN" && f[1] == "23" {
            headings.push((secs(ts), f[4].parse::<f64>().unwrap()));
        }
    }
    latency.sort_by(f64::total_cmp);
    let lat = latency[latency.len() / 2];
    (
        lat,
        headings.into_iter().map(|(t, h)| (t - lat, h)).collect(),
    )
}

/// RMS of corrected heading − GPS heading at the same true instant over the rows from GPS,
/// the GPS linearly interpolated between records at most 1.5 s apart; and the number of rows.
fn rms_at_true_instants(cfg: &Config, attitude: &str) -> (f64, usize) {
    let (_, gps) = gps_at_true_instants(attitude);
    let mut e = Engine::new(&cfg.engine_params());
    let mut out = Vec::new();
    replay(&mut e, &[data(GYRO)], &[data(attitude)], &mut out).unwrap();
    let csv = String::from_utf8(out).unwrap();
    let (mut sum, mut n) = (0.0, 0);
    for row in csv.lines().skip(1) {
        let c: Vec<&str> = row.split(',').collect();
        if c[4] != "gps" {
            continue;
        }
        let t = secs(c[0]);
        let i = gps.partition_point(|g| g.0 < t);
        if i == 0 || i >= gps.len() || gps[i].0 - gps[i - 1].0 > 1.5 {
            continue;
        }
        let ((t0, h0), (t1, h1)) = (gps[i - 1], gps[i]);
        let g = h0 + wrap(h1 - h0) * (t - t0) / (t1 - t0);
        let d = wrap(c[3].parse::<f64>().unwrap() - g);
        sum += d * d;
        n += 1;
    }
    ((sum / n as f64).sqrt(), n)
}

#[test]
fn the_seapaths_report_about_a_tenth_of_a_second_late() {
    for att in [S330, SEAP] {
        let (lat, _) = gps_at_true_instants(att);
        assert!((0.10..0.13).contains(&lat), "{att}: {lat}");
    }
}

/// Issue 28, figure 1: NBP1406, both Seapaths, at most 0.22° (from 0.32° and 0.34°).
#[test]
fn nbp1406_corrected_heading_is_the_ships_at_the_same_instant() {
    for att in [S330, SEAP] {
        let mut off = Config::default();
        off.correction.lead = LeadMode::Off;
        let (unled, n) = rms_at_true_instants(&off, att);
        let (led, m) = rms_at_true_instants(&Config::default(), att);
        eprintln!("{att}: {led:.3}° with the lead, {unled:.3}° without, {n} rows");
        assert_eq!(n, m);
        assert!(n > 2500, "{att}: {n} rows");
        assert!(unled > 0.30, "{att}: without the lead {unled}");
        assert!(led <= 0.22, "{att}: with the lead {led}");
    }
}
