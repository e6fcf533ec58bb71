//! The report's plots keep every mark inside its axes: the SVG's geometry read back from the
//! page (each mark against the plot box its clip path names), for logs that start mid-minute and
//! across midnight and for the NBP1406 logs cut to an odd second; and the same measured by
//! headless Chromium as it lays the page out.

mod common;
mod report_support;
mod web_support;

use common::Scratch;
use report_support::{chromium, headless, report_mid_minute, report_nbp1406_cut};
use std::path::Path;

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
    let r = headless(&browser, &dir.0.join("profile"))
        .args([
            "--run-all-compositor-stages-before-draw",
            "--virtual-time-budget=5000",
            "--dump-dom",
        ])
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
