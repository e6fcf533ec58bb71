//! The page's plots, drawn on the server with the report's own SVG writer
//! ([`crate::report::svg`]): no charting script in the browser, and the same look as
//! `gyrofix report`. Each is drawn at most once per new point and window, and served from a
//! cache to every client (see `mod.rs`).

use super::series::{Point, Step};
use crate::engine::model::{ErrorModel, Form};
use crate::engine::Source;
use crate::report::source_colour;
use crate::report::svg::{
    compass_curve, compass_ticks, labelled, legend, nice_ticks, padded, with_curve, Axes, Svg,
};
use crate::report::timeline::time_ticks;

/// The plots, by the name in `/plot/NAME.svg`.
pub const NAMES: [&str; 4] = ["heading", "correction", "fig4", "rates"];

const W: f64 = 900.0;
const H: f64 = 300.0;
const GAP_FILL: &str = "#fdd9b5";
const NO_HEADING_FILL: &str = "#e0e0e0";

/// Everything one drawing needs.
pub struct Input<'a> {
    /// The window's points, merged into columns (`Series::columns`) `step_s` seconds wide.
    pub points: &'a [Point],
    pub step_s: f64,
    pub steps: &'a [Step],
    /// The window, Unix seconds.
    pub t0: f64,
    pub t1: f64,
    /// The engine's model now (form, Θm, Θi), if it has one.
    pub model: Option<ErrorModel>,
}

/// The model the snapshot names, when both parameters are known.
pub fn model(form: &str, theta_m: Option<f64>, theta_i: Option<f64>) -> Option<ErrorModel> {
    let form = match form {
        "cos" => Form::Cos,
        "sin" => Form::Sin,
        _ => return None,
    };
    Some(ErrorModel {
        form,
        theta_m: theta_m?,
        theta_i: theta_i?,
    })
}

pub fn draw(name: &str, i: &Input) -> Option<String> {
    Some(match name {
        "heading" => heading(i),
        "correction" => correction(i),
        "fig4" => fig4(i),
        "rates" => rates(i),
        _ => return None,
    })
}

fn time_axes(i: &Input, ymin: f64, ymax: f64) -> Axes {
    Axes {
        x: 70.0,
        y: 34.0,
        w: W - 110.0,
        h: H - 90.0,
        xmin: i.t0 * 1e6,
        xmax: i.t1 * 1e6,
        ymin,
        ymax,
    }
}

fn hours(i: &Input) -> String {
    let span = crate::cli::status::duration((i.t1 - i.t0).round());
    let step = crate::cli::status::duration(i.step_s.round());
    format!("UTC, the last {span}, one point per {step}")
}

/// Runs of consecutive points with a value, broken where a point has none or the value jumps
/// by more than `wrap` (a heading across north).
fn runs(
    pts: &[Point],
    step_s: f64,
    ax: &Axes,
    v: impl Fn(&Point) -> Option<f64>,
    wrap: f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut last: Option<(f64, f64)> = None;
    for p in pts {
        let Some(y) = v(p) else {
            out.push(std::mem::take(&mut cur));
            last = None;
            continue;
        };
        // A gap in time (the daemon restarted, the clock stepped) breaks the line too.
        let broken =
            last.is_some_and(|(t, ly)| (y - ly).abs() > wrap || p.t - t > 2.5 * step_s || p.t < t);
        if broken {
            out.push(std::mem::take(&mut cur));
        }
        cur.push((ax.px(p.t * 1e6), ax.py_clamped(y)));
        last = Some((p.t, y));
    }
    out.push(cur);
    out.retain(|r| !r.is_empty());
    out
}

/// Shades the buckets with no GPS in the correction (and, greyer, those with no heading).
fn shade_gaps(svg: &mut Svg, ax: &Axes, pts: &[Point], step_s: f64) {
    let wpx = ax.px(step_s * 1e6) - ax.px(0.0);
    for p in pts {
        let fill = if p.n == 0 {
            NO_HEADING_FILL
        } else if p.gps_share < 0.5 {
            GAP_FILL
        } else {
            continue;
        };
        let x = ax.px(p.t * 1e6);
        svg.rect(x - wpx, ax.y, wpx, ax.h, fill, "none");
    }
}

fn empty(svg: &mut Svg, ax: &Axes, what: &str) {
    svg.text(ax.x + ax.w / 2.0, ax.y + ax.h / 2.0, what, 14.0, "middle");
}

fn heading(i: &Input) -> String {
    let mut svg = Svg::new("heading", W, H);
    svg.text(
        W / 2.0,
        20.0,
        "Heading: the gyro's and the corrected heading sent to the ADCP",
        13.0,
        "middle",
    );
    let ax = time_axes(i, 0.0, 360.0);
    let yt: Vec<(f64, String)> = (0..=4)
        .map(|k| (k as f64 * 90.0, format!("{}°", k * 90)))
        .collect();
    ax.frame(
        &mut svg,
        &time_ticks((i.t0 * 1e6) as i64, (i.t1 * 1e6) as i64),
        &yt,
        &hours(i),
        "heading (° true)",
    );
    ax.marks(&mut svg);
    shade_gaps(&mut svg, &ax, i.points, i.step_s);
    for r in runs(i.points, i.step_s, &ax, |p| p.gyro, 180.0) {
        svg.polyline(&r, "#999999", 1.5, "");
    }
    for r in runs(i.points, i.step_s, &ax, |p| p.corrected, 180.0) {
        svg.polyline(&r, "#1f77b4", 1.5, "");
    }
    svg.end_marks();
    if i.points.iter().all(|p| p.n == 0) {
        empty(&mut svg, &ax, "no heading in this window yet");
    }
    legend(
        &mut svg,
        ax.x,
        H - 8.0,
        &[
            ("#999999", "gyro", false),
            ("#1f77b4", "corrected", false),
            (GAP_FILL, "no GPS in the correction", true),
            (NO_HEADING_FILL, "no heading sent", true),
        ],
    );
    svg.finish()
}

fn correction(i: &Input) -> String {
    let mut svg = Svg::new("correction", W, H);
    svg.text(
        W / 2.0,
        20.0,
        "Correction applied (GPS − gyro) ± 1 σ, coloured by its source; GPS gaps shaded",
        13.0,
        "middle",
    );
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in i.points {
        if let (Some(a), Some(b)) = (p.correction_min, p.correction_max) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    let (ymin, ymax) = padded(lo, hi, 0.2, 0.5);
    let ax = time_axes(i, ymin, ymax);
    ax.frame(
        &mut svg,
        &time_ticks((i.t0 * 1e6) as i64, (i.t1 * 1e6) as i64),
        &labelled(&nice_ticks(ymin, ymax, 6)),
        &hours(i),
        "correction (°)",
    );
    ax.marks(&mut svg);
    shade_gaps(&mut svg, &ax, i.points, i.step_s);
    // The ±1 σ band, one polygon per run.
    let band = |p: &Point| p.correction.zip(p.uncertainty);
    let mut run: Vec<&Point> = Vec::new();
    let flush = |svg: &mut Svg, run: &mut Vec<&Point>| {
        let up: Vec<(f64, f64)> = run
            .iter()
            .filter_map(|p| band(p).map(|(c, u)| (ax.px(p.t * 1e6), ax.py_clamped(c + u))))
            .collect();
        let down = run
            .iter()
            .rev()
            .filter_map(|p| band(p).map(|(c, u)| (ax.px(p.t * 1e6), ax.py_clamped(c - u))));
        let pts: Vec<(f64, f64)> = up.into_iter().chain(down).collect();
        svg.polygon(&pts, "#1f77b4", 0.15);
        run.clear();
    };
    for p in i.points {
        if band(p).is_none()
            || run
                .last()
                .is_some_and(|q| p.t - q.t > 2.5 * i.step_s || p.t < q.t)
        {
            flush(&mut svg, &mut run);
        }
        if band(p).is_some() {
            run.push(p);
        }
    }
    flush(&mut svg, &mut run);
    for src in [Source::Gps, Source::Estimator, Source::Model, Source::None] {
        let name = src.as_str();
        for r in runs(
            i.points,
            i.step_s,
            &ax,
            |p| p.correction.filter(|_| p.source == name),
            f64::INFINITY,
        ) {
            if r.len() == 1 {
                svg.circle(r[0].0, r[0].1, 2.0, source_colour(src));
            } else {
                svg.polyline(&r, source_colour(src), 2.0, "");
            }
        }
    }
    svg.end_marks();
    if i.points.iter().all(|p| p.correction.is_none()) {
        empty(&mut svg, &ax, "no correction in this window yet");
    }
    legend(
        &mut svg,
        ax.x,
        H - 8.0,
        &[
            (source_colour(Source::Gps), "gps", false),
            (source_colour(Source::Estimator), "estimator", false),
            (source_colour(Source::Model), "model", false),
            (source_colour(Source::None), "none", false),
            (GAP_FILL, "no GPS", true),
            (NO_HEADING_FILL, "no heading", true),
        ],
    );
    svg.finish()
}

fn fig4(i: &Input) -> String {
    let (w, h) = (W, 360.0);
    let mut svg = Svg::new("fig4", w, h);
    svg.text(w / 2.0, 20.0, "Correction against gyro heading (live Fig. 4): GPS steps of this window, and the engine's model now", 13.0, "middle");
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in i.steps {
        lo = lo.min(s.correction);
        hi = hi.max(s.correction);
    }
    if let Some(m) = &i.model {
        (lo, hi) = with_curve((lo, hi), m);
    }
    let (ymin, ymax) = padded(lo, hi, 0.15, 0.5);
    let ax = Axes {
        x: 70.0,
        y: 34.0,
        w: w - 110.0,
        h: h - 90.0,
        xmin: 0.0,
        xmax: 360.0,
        ymin,
        ymax,
    };
    ax.frame(
        &mut svg,
        &compass_ticks(),
        &labelled(&nice_ticks(ymin, ymax, 6)),
        "gyro heading (° true)",
        "correction GPS − gyro (°)",
    );
    ax.marks(&mut svg);
    // Older steps paler: the last hour full colour.
    for s in i.steps {
        let colour = if i.t1 - s.t < 3600.0 {
            "#1a9850"
        } else {
            "#a6d96a"
        };
        svg.circle(ax.px(s.heading), ax.py_clamped(s.correction), 3.0, colour);
    }
    if let Some(m) = &i.model {
        let pts: Vec<(f64, f64)> = compass_curve(m, 1)
            .map(|(h, v)| (ax.px(h), ax.py_clamped(v)))
            .collect();
        svg.polyline(&pts, "#7b3294", 2.0, "");
    }
    svg.end_marks();
    if i.steps.is_empty() {
        empty(&mut svg, &ax, "no GPS steps in this window yet");
    }
    let model = match &i.model {
        Some(m) => format!(
            "model {} Θm {:+.2}° Θi {:+.2}°",
            m.form.as_str(),
            m.theta_m,
            m.theta_i
        ),
        None => "no model yet".to_string(),
    };
    let n = format!("{} steps (last hour darker)", i.steps.len());
    legend(
        &mut svg,
        ax.x,
        h - 8.0,
        &[("#1a9850", &n, true), ("#7b3294", &model, false)],
    );
    svg.finish()
}

fn rates(i: &Input) -> String {
    let mut svg = Svg::new("rates", W, H);
    svg.text(
        W / 2.0,
        20.0,
        "Lines a second read on each input",
        13.0,
        "middle",
    );
    let hi = i
        .points
        .iter()
        .flat_map(|p| [p.gyro_rate, p.attitude_rate])
        .flatten()
        .fold(0.0f64, f64::max);
    let (ymin, ymax) = (0.0, (hi * 1.2).max(1.0));
    let ax = time_axes(i, ymin, ymax);
    ax.frame(
        &mut svg,
        &time_ticks((i.t0 * 1e6) as i64, (i.t1 * 1e6) as i64),
        &labelled(&nice_ticks(ymin, ymax, 5)),
        &hours(i),
        "lines / s",
    );
    ax.marks(&mut svg);
    for (colour, v) in [("#1f77b4", 0usize), ("#d62728", 1)] {
        for r in runs(
            i.points,
            i.step_s,
            &ax,
            |p| if v == 0 { p.gyro_rate } else { p.attitude_rate },
            f64::INFINITY,
        ) {
            svg.polyline(&r, colour, 1.5, "");
        }
    }
    svg.end_marks();
    legend(
        &mut svg,
        ax.x,
        H - 8.0,
        &[("#1f77b4", "gyro", false), ("#d62728", "attitude", false)],
    );
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_plot_draws_with_data_and_without() {
        let pts: Vec<Point> = (0..360)
            .map(|k| Point {
                t: 1000.0 + 10.0 * k as f64,
                n: if k % 50 == 7 { 0 } else { 200 },
                gyro: Some((355.0 + k as f64 * 0.1) % 360.0),
                corrected: Some((356.5 + k as f64 * 0.1) % 360.0),
                correction: Some(1.5),
                correction_min: Some(1.4),
                correction_max: Some(1.6),
                uncertainty: Some(0.05),
                source: if k > 200 { "model" } else { "gps" },
                gps_share: if k > 200 { 0.0 } else { 1.0 },
                gyro_rate: Some(20.0),
                attitude_rate: Some(10.0),
                ..Point::default()
            })
            .collect();
        let steps = [Step {
            t: 4000.0,
            heading: 10.0,
            correction: 1.4,
        }];
        let m = model("cos", Some(1.0), Some(2.0));
        for (p, s, m) in [(&pts[..], &steps[..], m), (&[][..], &[][..], None)] {
            let i = Input {
                points: p,
                step_s: 10.0,
                steps: s,
                t0: 1000.0,
                t1: 4600.0,
                model: m,
            };
            for n in NAMES {
                let svg = draw(n, &i).unwrap();
                assert!(
                    svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"),
                    "{n}"
                );
            }
        }
        assert!(draw(
            "../etc/passwd",
            &Input {
                points: &[],
                step_s: 10.0,
                steps: &[],
                t0: 0.0,
                t1: 1.0,
                model: None
            }
        )
        .is_none());
    }
}
