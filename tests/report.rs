//! `gyrofix report` through the real binary on simulated logs: it writes its files, the page is
//! self-contained, and headless Chromium renders it to a screenshot that is the right size and
//! not blank. Without Chromium the rendering test fails, naming the package (.ci/run installs
//! it).

mod common;
mod report_support;
mod web_support;

use common::Scratch;
use report_support::{chromium, headless, report, report_mid_minute};
use std::path::Path;
use std::process::Command;

#[test]
fn report_writes_its_files_and_a_self_contained_page() {
    let dir = Scratch::new("files");
    let out = report(&dir.0);
    for f in [
        "index.html",
        "fig4_correction_vs_heading.svg",
        "fig6_correction_vs_time.svg",
        "cross_track_error.svg",
        "timing.svg",
        "table2_daily_fits.html",
    ] {
        let p = out.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 500, "{} missing or tiny ({len} bytes)", p.display());
    }
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert_eq!(page.matches("<svg ").count(), 4, "four figures inline");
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

#[test]
fn chromium_renders_the_page() {
    let browser = chromium();
    let dir = Scratch::new("chromium");
    let out = report(&dir.0);
    let shot = dir.0.join("out.png");
    let r = headless(&browser, &dir.0.join("profile"))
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

// ---- Marks inside their axes (issue 24, item 5) ----------------------------------------------

/// `gyrofix replay`'s summary line for the logs, as key → value.
fn replay_summary(gyro: &Path, attitude: &Path) -> std::collections::HashMap<String, String> {
    let r = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("replay")
        .arg("--gyro")
        .arg(gyro)
        .arg("--attitude")
        .arg(attitude)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let err = String::from_utf8_lossy(&r.stderr);
    let line = err
        .lines()
        .rev()
        .find(|l| l.starts_with("summary:"))
        .expect("a summary line");
    line.split_whitespace()
        .skip(1)
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// The text of the page without its tags (nor the style and the figures), whitespace collapsed.
fn page_text(page: &str) -> String {
    let mut out = String::new();
    let mut rest = page;
    while let Some(a) = rest.find("<svg ").or_else(|| rest.find("<style>")) {
        let a = rest[..a].find("<style>").unwrap_or(a);
        out.push_str(&rest[..a]);
        rest = &rest[a..];
        let end = if rest.starts_with("<style>") {
            "</style>"
        } else {
            "</svg>"
        };
        rest = &rest[rest.find(end).map_or(rest.len(), |e| e + end.len())..];
    }
    out.push_str(rest);
    let mut text = String::new();
    let mut in_tag = false;
    for ch in out.chars() {
        match ch {
            '<' => in_tag = true,
            '>' => {
                in_tag = false;
                text.push(' ');
            }
            _ if !in_tag => text.push(ch),
            _ => {}
        }
    }
    text.replace("&nbsp;", " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn the_summary_is_a_table_of_labelled_figures_not_the_raw_line() {
    let dir = Scratch::new("summary");
    let sim = dir.0.join("sim-mid");
    let out = report_mid_minute(&dir.0);
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        !page.contains("summary:"),
        "the raw summary line is on the page"
    );
    for key in [
        "mean_pair_a_ghdg",
        "mean_csv_correction",
        "gyro_lines=",
        "attitude_records",
        "lag_s",
    ] {
        assert!(!page.contains(key), "{key} on the page");
    }
    let s = replay_summary(&sim.join("gyro.log"), &sim.join("attitude.log"));
    let text = page_text(&page);
    let num = |k: &str| -> f64 { s[k].parse().unwrap() };
    let want = [
        format!("gyro lines read {}", s["gyro_lines"]),
        format!("attitude lines read {}", s["attitude_lines"]),
        format!("GPS headings paired with the gyro {}", s["pairs"]),
        format!("pairs accepted (passed every screen) {}", s["accepted"]),
        format!(
            "mean of the accepted GPS − gyro pairs {:.3}°",
            num("mean_pair_a_ghdg")
        ),
        format!(
            "standard deviation of the accepted GPS − gyro pairs {:.3}°",
            num("sd_pair_a_ghdg")
        ),
        format!("gyro lag behind the GPS {:.2} s", num("lag_s")),
    ];
    for w in &want {
        assert!(text.contains(w.as_str()), "no «{w}» in the page:\n{text}");
    }
}

#[test]
fn the_header_gives_the_span_and_the_days_in_good_english() {
    let dir = Scratch::new("header");
    let page = std::fs::read_to_string(report(&dir.0).join("index.html")).unwrap();
    let text = page_text(&page);
    assert!(!text.contains("1 days"), "{text}");
    assert!(
        text.contains("1992-11-29T00:00:00 to 1992-11-29T05:59:59 UTC (6.0 h, on 1 UTC day)"),
        "{}",
        &text[..text.len().min(400)]
    );
    let page = std::fs::read_to_string(report_mid_minute(&dir.0).join("index.html")).unwrap();
    let text = page_text(&page);
    assert!(
        text.contains("1992-11-28T23:39:49 to 1992-11-29T01:39:48 UTC (2.0 h, across 2 UTC days)"),
        "{}",
        &text[..text.len().min(400)]
    );
}

/// `gyrofix fit --csv` on the logs: the Table 2 rows, as fields.
fn fit_rows(gyro: &Path, attitude: &Path) -> Vec<Vec<String>> {
    let r = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("fit")
        .arg("--csv")
        .arg("--gyro")
        .arg(gyro)
        .arg("--attitude")
        .arg(attitude)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    String::from_utf8(r.stdout)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.splitn(9, ',').map(str::to_string).collect())
        .collect()
}

/// Six hours of the box fit a flat Table 2 row (no courses near 0°), so the engine, which waits
/// for both Θm and Θi, has no model at the end: the page must say which is which, not put
/// "none" beside a fitted curve.
#[test]
fn the_page_says_which_model_is_the_engines_and_which_the_fit_of_the_steps() {
    let dir = Scratch::new("models");
    let out = report(&dir.0);
    let sim = dir.0.join("sim");
    let rows = fit_rows(&sim.join("gyro.log"), &sim.join("attitude.log"));
    let last = rows.last().expect("a Table 2 row");
    let (date, m, i, form, comment) = (&last[1], &last[3], &last[4], &last[5], &last[8]);
    assert!(!m.is_empty(), "the last day has a fit: {last:?}");
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    let text = page_text(&page);
    assert!(!text.contains("model at the end none"), "{text}");
    let fitted = format!(
        "fit of the steps of {date} (Table 2) {form} form, Θm {m}°, Θi {i}° ({})",
        comment.trim_matches('"')
    );
    assert!(text.contains(&fitted), "no «{fitted}» in:\n{text}");
    assert!(
        text.contains("real-time model at the end of the log none in use:"),
        "{text}"
    );
    assert!(
        text.contains("until both Θm and Θi are constrained"),
        "{text}"
    );
    let fig4 = std::fs::read_to_string(out.join("fig4_correction_vs_heading.svg")).unwrap();
    assert!(
        fig4.contains(&format!("Table 2 fit: {form} Θm {m}° Θi {i}°")),
        "Fig. 4's legend does not name its curve as Table 2's fit"
    );
}
