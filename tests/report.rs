//! `gyrofix report` through the real binary on simulated logs: it writes its files, the page is
//! self-contained, and headless Chromium renders it to a screenshot that is the right size and
//! not blank. Without Chromium the rendering test fails, naming the package (.ci/run installs
//! it).

mod common;

use common::Scratch;
use gyrofix::cli::simulate::write_run;
use gyrofix::sim::{Scenario, SimConfig};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Six hours of the box (two legs and a turn, GPS gaps) as raw logs, reported into `out`.
fn report(dir: &Path) -> PathBuf {
    let sim = dir.join("sim");
    write_run(
        SimConfig {
            scenario: Scenario::Box,
            hours: 6.0,
            gyro_lag_s: 0.0,
            ..SimConfig::default()
        },
        &sim,
    )
    .unwrap();
    let out = dir.join("report");
    let r = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("report")
        .arg("--gyro")
        .arg(sim.join("gyro.log"))
        .arg("--attitude")
        .arg(sim.join("attitude.log"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    out
}

#[test]
fn report_writes_its_files_and_a_self_contained_page() {
    let dir = Scratch::new("files");
    let out = report(&dir.0);
    for f in [
        "index.html",
        "fig4_correction_vs_heading.svg",
        "fig6_correction_vs_time.svg",
        "cross_track_error.svg",
        "table2_daily_fits.html",
    ] {
        let p = out.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 500, "{} missing or tiny ({len} bytes)", p.display());
    }
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert_eq!(page.matches("<svg ").count(), 3, "three figures inline");
    assert!(page.contains("Daily fits (Table 2)") && page.contains("<td>334</td>"));
    // Nothing fetched from anywhere: the only URL is the SVG namespace.
    let urls = page.matches("http").count();
    let ns = page.matches("http://www.w3.org/2000/svg").count();
    assert_eq!(urls, ns, "external references in index.html");
    assert!(!page.contains("src=") && !page.contains("<link"));
    for f in [
        "fig4_correction_vs_heading.svg",
        "fig6_correction_vs_time.svg",
    ] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(
            svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"),
            "{f}"
        );
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{f}");
    }
}

/// Chromium under any of its names, or the test fails naming Debian's package.
fn chromium() -> PathBuf {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find_map(common::find_tool)
        .unwrap_or_else(|| common::require_tool("chromium", "chromium"))
}

#[test]
fn chromium_renders_the_page() {
    let browser = chromium();
    let dir = Scratch::new("chromium");
    let out = report(&dir.0);
    let profile = dir.0.join("profile");
    std::fs::create_dir_all(&profile).unwrap();
    let shot = dir.0.join("out.png");
    let r = Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1280,2000")
        .arg(format!("file://{}", out.join("index.html").display()))
        .output()
        .unwrap();
    assert!(
        shot.exists(),
        "no screenshot; chromium said: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let decoder = png::Decoder::new(std::fs::File::open(&shot).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1280, 2000));
    let channels = info.color_type.samples();
    assert!(channels >= 3, "{:?}", info.color_type);
    let px = &buf[..info.buffer_size()];
    let mut colours = std::collections::HashSet::new();
    let mut non_white = 0usize;
    for p in px.chunks(channels) {
        colours.insert((p[0], p[1], p[2]));
        if p[0] < 240 || p[1] < 240 || p[2] < 240 {
            non_white += 1;
        }
    }
    let total = (info.width * info.height) as usize;
    // Text, axes, and the source colours of the figures: many colours, a fair share inked.
    assert!(colours.len() > 50, "only {} colours", colours.len());
    assert!(
        non_white * 50 > total,
        "only {non_white} of {total} pixels not white"
    );
    // The green of GPS and the orange of the estimator are drawn.
    let near = |c: (u8, u8, u8)| {
        colours.iter().any(|k| {
            (k.0 as i32 - c.0 as i32).abs() < 12
                && (k.1 as i32 - c.1 as i32).abs() < 12
                && (k.2 as i32 - c.2 as i32).abs() < 12
        })
    };
    assert!(near((0x1a, 0x98, 0x50)), "no GPS green in the screenshot");
    assert!(
        near((0xf4, 0x6d, 0x43)),
        "no estimator orange in the screenshot"
    );
    if let Ok(keep) = std::env::var("GYROFIX_KEEP_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }
}
