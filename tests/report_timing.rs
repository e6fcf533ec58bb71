//! The report's timing figure (issue 28) on the real NBP1406 logs: the lag it shows is the one
//! `gyrofix replay` reports, the drawn cross-correlation peaks where the lag is marked, and the
//! heading's error against the GPS at the same instant is smaller with the lead than without.

mod common;

use common::Scratch;
use std::path::Path;
use std::process::Command;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nbp1406")).join(name)
}

fn gyrofix(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let r = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(args)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    r
}

/// The value of attribute `name` in an SVG element's text.
fn attr<'a>(el: &'a str, name: &str) -> Option<&'a str> {
    let i = el.find(&format!(" {name}=\""))? + name.len() + 3;
    Some(&el[i..i + el[i..].find('"')?])
}

#[test]
fn the_timing_figure_shows_the_lag_found_and_the_lead_at_work() {
    let dir = Scratch::new("timing");
    let (g, a) = (
        data("NBP1406_gyr1-2014-08-01"),
        data("NBP1406_s330-2014-08-01"),
    );
    let out = dir.0.join("report");
    gyrofix(&[
        "report".as_ref(),
        "--gyro".as_ref(),
        g.as_os_str(),
        "--attitude".as_ref(),
        a.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(out.join("timing.svg")).unwrap();
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.contains(&svg), "the page embeds the figure");

    // The lag in words is the replay's.
    let r = gyrofix(&[
        "replay".as_ref(),
        "--gyro".as_ref(),
        g.as_os_str(),
        "--attitude".as_ref(),
        a.as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    let lag: f64 = err
        .split_whitespace()
        .find_map(|kv| kv.strip_prefix("lag_s="))
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        svg.contains(&format!("gyro behind the GPS {lag:.3} s")),
        "lag {lag}"
    );

    // The curve's highest point is where the lag is marked, within one 0.05-s step.
    let poly = svg.split("<polyline").nth(1).expect("the curve");
    let pts: Vec<(f64, f64)> = attr(poly, "points")
        .unwrap()
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    assert!(pts.len() > 50, "{} points", pts.len());
    let peak = pts.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0;
    let step = (pts[1].0 - pts[0].0).abs();
    let marked: f64 = svg
        .split("<line")
        .find(|l| l.contains("#d62728") && l.contains("stroke-dasharray"))
        .and_then(|l| attr(l, "x1"))
        .expect("the lag's mark")
        .parse()
        .unwrap();
    assert!(
        (peak - marked).abs() <= step,
        "peak at {peak}, marked at {marked}"
    );

    // With the lead and without, against the GPS at the same instant.
    let line = svg
        .split("heading − GPS at the same instant: ")
        .nth(1)
        .expect("the scores");
    let nums: Vec<f64> = line
        .split('°')
        .take(2)
        .map(|p| p.rsplit(' ').next().unwrap().parse().unwrap())
        .collect();
    assert!(
        nums[0] < 0.8 * nums[1],
        "with {} without {}",
        nums[0],
        nums[1]
    );
    assert!(line.contains("the lead is on"), "{line}");
    // The replay's summary says the same.
    let key = |k: &str| -> String {
        err.split_whitespace()
            .find_map(|kv| kv.strip_prefix(&format!("{k}=")))
            .unwrap_or_else(|| panic!("{k} in {err}"))
            .to_string()
    };
    assert_eq!(key("lead"), "on");
    let led: f64 = key("lead_rms").parse().unwrap();
    let unled: f64 = key("unled_rms").parse().unwrap();
    assert!(
        (led - nums[0]).abs() < 6e-4 && (unled - nums[1]).abs() < 6e-4,
        "{led} {unled} {nums:?}"
    );
    let latency: f64 = key("attitude_latency_s").parse().unwrap();
    assert!((0.10..0.13).contains(&latency), "{latency}");
}
