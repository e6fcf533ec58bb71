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

// ---- Marks inside their axes (issue 24, item 5) ----------------------------------------------

/// `gyrofix report` on `gyro` and `attitude` into `dir/name`.
fn report_of(dir: &Path, name: &str, gyro: &Path, attitude: &Path) -> PathBuf {
    let out = dir.join(name);
    let r = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("report")
        .arg("--gyro")
        .arg(gyro)
        .arg("--attitude")
        .arg(attitude)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    out
}

/// Two hours of the box from 23:39:49, as the daemon's own logs start: mid-minute, and across
/// midnight into the paper's day 334.
fn report_mid_minute(dir: &Path) -> PathBuf {
    let sim = dir.join("sim-mid");
    write_run(
        SimConfig {
            scenario: Scenario::Box,
            hours: 2.0,
            start: gyrofix::sim::PAPER_DAY_334 - (20 * 60 + 11) * 1_000_000,
            ..SimConfig::default()
        },
        &sim,
    )
    .unwrap();
    report_of(
        dir,
        "report-mid",
        &sim.join("gyro.log"),
        &sim.join("attitude.log"),
    )
}

/// The NBP1406 logs cut to start at 00:03:17 (an odd second), reported.
fn report_nbp1406_cut(dir: &Path) -> PathBuf {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nbp1406"));
    let cut = |name: &str| {
        let text = std::fs::read_to_string(src.join(name)).unwrap();
        let kept: String = text
            .lines()
            .filter(|l| l.get(..19).is_some_and(|t| t >= "2014-08-01T00:03:17"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(kept.starts_with("2014-08-01T00:03:17"), "{name}");
        let p = dir.join(name);
        std::fs::write(&p, kept).unwrap();
        p
    };
    let gyro = cut("NBP1406_gyr1-2014-08-01");
    let att = cut("NBP1406_s330-2014-08-01");
    report_of(dir, "report-nbp", &gyro, &att)
}

/// One element of an SVG: its tag, its attributes, and the `clip-path` of the nearest
/// enclosing `<g>` that has one.
#[derive(Debug)]
struct El {
    tag: String,
    attrs: Vec<(String, String)>,
    clip: Option<String>,
}

impl El {
    fn get(&self, k: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
    }
    fn num(&self, k: &str) -> f64 {
        self.get(k)
            .unwrap_or_else(|| panic!("{self:?} has no {k}"))
            .parse()
            .unwrap_or_else(|_| panic!("{self:?}: {k} is not a number"))
    }
    fn points(&self) -> Vec<(f64, f64)> {
        self.get("points")
            .unwrap_or_default()
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }
}

/// The elements of an SVG the report writes (no comments, CDATA or entities in attributes).
fn elements(svg: &str) -> Vec<El> {
    let mut out = Vec::new();
    let mut clips: Vec<Option<String>> = Vec::new();
    for chunk in svg.split('<').skip(1) {
        let body = chunk.split('>').next().unwrap_or_default();
        if let Some(tag) = body.strip_prefix('/') {
            if tag.trim() == "g" {
                clips.pop();
            }
            continue;
        }
        let tag: String = body
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '/')
            .collect();
        let mut attrs = Vec::new();
        let mut rest = &body[tag.len()..];
        while let Some(eq) = rest.find("=\"") {
            let name = rest[..eq].trim().to_string();
            let after = &rest[eq + 2..];
            let end = after.find('"').unwrap();
            attrs.push((name, after[..end].to_string()));
            rest = &after[end + 1..];
        }
        let self_closing = body.trim_end().ends_with('/');
        let inherited = clips.iter().rev().flatten().next().cloned();
        let el = El {
            tag: tag.clone(),
            attrs,
            clip: inherited,
        };
        if tag == "g" && !self_closing {
            clips.push(el.get("clip-path").map(str::to_string));
        }
        out.push(el);
    }
    out
}

#[derive(Clone, Copy, Debug)]
struct Box2 {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

/// Every mark (point, line, band) whose middle is level with a plot's frame lies inside that
/// frame, and is drawn under a clip path of exactly the frame's rectangle. Grid lines and ticks
/// (strokes #e4e4e4 and #444) are the axes, not marks; legends sit outside the frames' height.
fn marks_outside_their_axes(name: &str, svg: &str) -> Vec<String> {
    let els = elements(svg);
    let frames: Vec<Box2> = els
        .iter()
        .filter(|e| {
            e.tag == "rect" && e.get("fill") == Some("none") && e.get("stroke") == Some("#444")
        })
        .map(|e| Box2 {
            x0: e.num("x"),
            y0: e.num("y"),
            x1: e.num("x") + e.num("width"),
            y1: e.num("y") + e.num("height"),
        })
        .collect();
    assert!(!frames.is_empty(), "{name}: no plot frames");
    // clipPath id → its rectangle.
    let mut clip_rects = std::collections::HashMap::new();
    let mut current: Option<String> = None;
    for e in &els {
        if e.tag == "clipPath" {
            current = e.get("id").map(str::to_string);
        } else if e.tag == "rect" {
            if let Some(id) = current.take() {
                clip_rects.insert(
                    format!("url(#{id})"),
                    (e.num("x"), e.num("y"), e.num("width"), e.num("height")),
                );
            }
        }
    }
    let mut bad = Vec::new();
    let mut marks = 0;
    for e in &els {
        let b = match e.tag.as_str() {
            "circle" => {
                let (x, y) = (e.num("cx"), e.num("cy"));
                Box2 {
                    x0: x,
                    y0: y,
                    x1: x,
                    y1: y,
                }
            }
            "line" => {
                if matches!(e.get("stroke"), Some("#444") | Some("#e4e4e4")) {
                    continue;
                }
                let (a, b, c, d) = (e.num("x1"), e.num("y1"), e.num("x2"), e.num("y2"));
                Box2 {
                    x0: a.min(c),
                    y0: b.min(d),
                    x1: a.max(c),
                    y1: b.max(d),
                }
            }
            "polyline" | "polygon" => {
                let p = e.points();
                let fold = |f: fn(f64, f64) -> f64, init: f64, g: fn(&(f64, f64)) -> f64| {
                    p.iter().map(g).fold(init, f)
                };
                Box2 {
                    x0: fold(f64::min, f64::INFINITY, |q| q.0),
                    y0: fold(f64::min, f64::INFINITY, |q| q.1),
                    x1: fold(f64::max, f64::NEG_INFINITY, |q| q.0),
                    y1: fold(f64::max, f64::NEG_INFINITY, |q| q.1),
                }
            }
            _ => continue,
        };
        let mid = (b.y0 + b.y1) / 2.0;
        let Some(f) = frames
            .iter()
            .find(|f| mid >= f.y0 - 0.5 && mid <= f.y1 + 0.5)
        else {
            continue; // a legend
        };
        marks += 1;
        if b.x0 < f.x0 - 0.5 || b.x1 > f.x1 + 0.5 || b.y0 < f.y0 - 0.5 || b.y1 > f.y1 + 0.5 {
            bad.push(format!("{name}: {} {b:?} outside its frame {f:?}", e.tag));
        }
        let clipped = e
            .clip
            .as_ref()
            .and_then(|c| clip_rects.get(c))
            .is_some_and(|r| {
                (r.0 - f.x0).abs() < 0.01
                    && (r.1 - f.y0).abs() < 0.01
                    && (r.2 - (f.x1 - f.x0)).abs() < 0.01
                    && (r.3 - (f.y1 - f.y0)).abs() < 0.01
            });
        if !clipped {
            bad.push(format!(
                "{name}: {} {b:?} not clipped to its frame {f:?}",
                e.tag
            ));
        }
    }
    assert!(marks >= 3, "{name}: only {marks} marks found");
    bad
}

fn assert_marks_inside(out: &Path) {
    let mut bad = Vec::new();
    for f in [
        "fig4_correction_vs_heading.svg",
        "fig6_correction_vs_time.svg",
        "cross_track_error.svg",
        "timing.svg",
    ] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        bad.extend(marks_outside_their_axes(f, &svg));
    }
    // Marks off their axes first, then marks without the clip.
    bad.sort_by_key(|b| b.contains("not clipped"));
    let off = bad.iter().filter(|b| !b.contains("not clipped")).count();
    assert!(
        bad.is_empty(),
        "{off} marks off their axes, {} not clipped to them; the first:\n{}",
        bad.len() - off,
        bad[..bad.len().min(12)].join("\n")
    );
}

#[test]
fn marks_stay_inside_their_axes_for_logs_that_start_mid_minute() {
    let dir = Scratch::new("inside");
    assert_marks_inside(&report_mid_minute(&dir.0));
    assert_marks_inside(&report_nbp1406_cut(&dir.0));
}

/// The same check by the page's consumer: Chromium lays the page out, and a script measures each
/// mark with getBBox against its plot's frame and looks for the clip path over it.
const MEASURE: &str = r#"<script>
(function () {
  var bad = [], marks = 0, frames = 0;
  document.querySelectorAll('svg').forEach(function (svg, si) {
    var fr = Array.prototype.filter.call(svg.querySelectorAll('rect'), function (r) {
      return r.getAttribute('fill') === 'none' && r.getAttribute('stroke') === '#444';
    }).map(function (r) { return r.getBBox(); });
    frames += fr.length;
    svg.querySelectorAll('circle,line,polyline,polygon').forEach(function (el) {
      var s = el.getAttribute('stroke');
      if (el.tagName === 'line' && (s === '#444' || s === '#e4e4e4')) return;
      var b = el.getBBox(), x0 = b.x, x1 = b.x + b.width, y0 = b.y, y1 = b.y + b.height;
      if (el.tagName === 'circle') {
        x0 = x1 = el.cx.baseVal.value; y0 = y1 = el.cy.baseVal.value;
      }
      var mid = (y0 + y1) / 2;
      var f = fr.find(function (f) { return mid >= f.y - 0.5 && mid <= f.y + f.height + 0.5; });
      if (!f) return;
      marks++;
      if (x0 < f.x - 0.5 || x1 > f.x + f.width + 0.5 || y0 < f.y - 0.5 || y1 > f.y + f.height + 0.5)
        bad.push('svg ' + si + ' ' + el.tagName + ' x ' + x0.toFixed(1) + '..' + x1.toFixed(1) +
          ' y ' + y0.toFixed(1) + '..' + y1.toFixed(1) + ' frame x ' + f.x + '..' + (f.x + f.width));
      var g = el.closest('[clip-path]');
      var id = g && g.getAttribute('clip-path').replace(/^url\(#(.*)\)$/, '$1');
      var cr = id && svg.querySelector('clipPath[id="' + id + '"] rect');
      var cb = cr && cr.getBBox();
      if (!cb || Math.abs(cb.x - f.x) > 0.01 || Math.abs(cb.y - f.y) > 0.01 ||
          Math.abs(cb.width - f.width) > 0.01 || Math.abs(cb.height - f.height) > 0.01)
        bad.push('svg ' + si + ' ' + el.tagName + ' not clipped to its frame');
    });
  });
  bad.sort(function (a, b) { return a.indexOf('not clipped') - b.indexOf('not clipped'); });
  var pre = document.createElement('pre');
  pre.id = 'gyrofix-measure';
  pre.textContent = 'MEASURE frames=' + frames + ' marks=' + marks + ' bad=' + bad.length + '\n' +
    bad.slice(0, 12).join('\n') + '\nEND';
  document.body.appendChild(pre);
})();
</script>"#;

#[test]
fn chromium_finds_every_mark_inside_its_axes() {
    let browser = chromium();
    let dir = Scratch::new("chromium-inside");
    let out = report_mid_minute(&dir.0);
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    let probe = out.join("measure.html");
    std::fs::write(
        &probe,
        page.replace("</body>", &format!("{MEASURE}</body>")),
    )
    .unwrap();
    let profile = dir.0.join("profile");
    std::fs::create_dir_all(&profile).unwrap();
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
            "--run-all-compositor-stages-before-draw",
            "--virtual-time-budget=5000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}", probe.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&r.stdout);
    // The result the script appended (its own text holds the word too).
    let Some(start) = dom
        .find("id=\"gyrofix-measure\">")
        .and_then(|p| dom[p..].find("MEASURE ").map(|m| p + m))
    else {
        panic!(
            "the script did not report; chromium said: {}",
            String::from_utf8_lossy(&r.stderr)
        );
    };
    let result = &dom[start..dom[start..].find("END").map_or(dom.len(), |e| start + e)];
    let head = result.lines().next().unwrap();
    let field = |k: &str| -> usize {
        head.split_whitespace()
            .find_map(|w| w.strip_prefix(k))
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(field("frames="), 5, "{result}");
    assert!(field("marks=") > 50, "{result}");
    assert_eq!(field("bad="), 0, "{result}");
}

// ---- Figures named for what they are (issue 24, item 6) --------------------------------------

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
