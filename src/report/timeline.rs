//! Fig. 6 of the paper, correction against time: the GPS observations (good steps' means), the
//! engine's correction coloured by where it came from (GPS, estimator, model, none), and the gyro
//! heading in a panel below; and the cross-track velocity error of the raw gyro over time.

use super::series::{Bucket, SOURCES};
use super::svg::{labelled, legend, nice_ticks, padded, Axes, Svg};
use super::{source_colour, Collected};
use crate::time::{iso_string, Micros};

/// Time ticks: round minutes, hours or days across `[t0, t1]`, labelled `HH:MM` (or the date).
pub fn time_ticks(t0: Micros, t1: Micros) -> Vec<(f64, String)> {
    let span_min = (t1 - t0) as f64 / 6e7;
    let step_min: i64 = [
        1, 2, 5, 10, 15, 30, 60, 120, 180, 240, 360, 720, 1440, 2880, 5760, 10080,
    ]
    .into_iter()
    .find(|s| span_min / *s as f64 <= 10.0)
    .unwrap_or(20160);
    let step_h = step_min / 60;
    let step = step_min * 60_000_000;
    let mut t = t0 - t0.rem_euclid(step);
    if t < t0 {
        t += step;
    }
    let mut out = Vec::new();
    while t <= t1 && out.len() < 40 {
        let s = iso_string(t);
        let label = if step_h >= 24 || t.rem_euclid(86_400_000_000) == 0 {
            s[5..10].to_string() + if step_h < 24 { " 00:00" } else { "" }
        } else {
            s[11..16].to_string()
        };
        out.push((t as f64, label));
        t += step;
    }
    out
}

fn span(c: &Collected) -> Option<(Micros, Micros)> {
    let (a, b) = (c.first?, c.last?);
    Some((a, b.max(a + 60_000_000)))
}

/// Where a bucket starting at `t` is drawn: the middle of the part of it inside `[t0, t1]`. The
/// buckets start on whole minutes (or multiples), the axis at the first row: a log that starts
/// mid-minute has a first bucket that begins before the axis, and its middle may lie left of it.
fn bucket_x(t: Micros, width: Micros, t0: Micros, t1: Micros) -> f64 {
    let a = t.max(t0).min(t1);
    let b = (t + width).max(t0).min(t1);
    (a as f64 + b as f64) / 2.0
}

fn time_label(c: &Collected) -> String {
    match span(c) {
        Some((a, b)) => format!(
            "UTC, {} to {} (one point per {} min)",
            &iso_string(a)[..16],
            &iso_string(b)[..16],
            c.series.width() / 60_000_000
        ),
        None => "UTC".into(),
    }
}

/// Segments of the engine's correction, each bucket coloured by its main source; a bucket with
/// no rows breaks the line.
fn correction_line(svg: &mut Svg, ax: &Axes, c: &Collected, (t0, t1): (Micros, Micros)) {
    let mut prev: Option<(f64, f64)> = None;
    let w = c.series.width();
    for (t, b) in c.series.iter() {
        match b.mean_corr() {
            Some(m) => {
                let p = (ax.px(bucket_x(t, w, t0, t1)), ax.py_clamped(m));
                let colour = source_colour(b.main_source());
                match prev {
                    Some(q) => svg.line(q.0, q.1, p.0, p.1, colour, 2.0),
                    None => svg.circle(p.0, p.1, 1.5, colour),
                }
                prev = Some(p);
            }
            None => prev = None,
        }
    }
}

pub fn correction_figure(c: &Collected) -> String {
    let (w, h) = (900.0, 560.0);
    let mut svg = Svg::new("fig6", w, h);
    svg.text(w / 2.0, 22.0, "Correction against time (paper Fig. 6): GPS observations, the correction applied and its source, and the gyro heading", 13.0, "middle");
    let Some((t0, t1)) = span(c) else {
        svg.text(
            w / 2.0,
            h / 2.0,
            "no gyro sentences in these logs",
            14.0,
            "middle",
        );
        return svg.finish();
    };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, b) in c.series.iter() {
        for v in [b.mean_corr(), b.mean_obs()].into_iter().flatten() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let (ymin, ymax) = padded(lo, hi, 0.1, 0.5);
    let top = Axes {
        x: 80.0,
        y: 40.0,
        w: w - 140.0,
        h: 290.0,
        xmin: t0 as f64,
        xmax: t1 as f64,
        ymin,
        ymax,
    };
    let xt = time_ticks(t0, t1);
    let no_labels: Vec<(f64, String)> = xt.iter().map(|(v, _)| (*v, String::new())).collect();
    top.frame(
        &mut svg,
        &no_labels,
        &labelled(&nice_ticks(ymin, ymax, 6)),
        "",
        "correction GPS − gyro (°)",
    );
    // GPS observations first, the applied correction over them.
    let bw = c.series.width();
    top.marks(&mut svg);
    for (t, b) in c.series.iter() {
        if let Some(o) = b.mean_obs() {
            let x = top.px(bucket_x(t, bw, t0, t1));
            svg.circle(x, top.py_clamped(o), 2.2, "#000000");
        }
    }
    correction_line(&mut svg, &top, c, (t0, t1));
    svg.end_marks();
    let mut items: Vec<(&str, String, bool)> = vec![("#000000", "GPS step mean".into(), true)];
    for s in SOURCES {
        let share = super::share(c, s);
        if share > 0.0 {
            items.push((
                source_colour(s),
                format!("{} ({share:.0} %)", s.as_str()),
                false,
            ));
        }
    }
    let row: Vec<(&str, &str, bool)> = items.iter().map(|(c, l, d)| (*c, l.as_str(), *d)).collect();
    legend(&mut svg, top.x, top.y + top.h + 18.0, &row);

    let bottom = Axes {
        x: 80.0,
        y: top.y + top.h + 40.0,
        w: top.w,
        h: 130.0,
        xmin: t0 as f64,
        xmax: t1 as f64,
        ymin: 0.0,
        ymax: 360.0,
    };
    let yt: Vec<(f64, String)> = (0..=4)
        .map(|k| (k as f64 * 90.0, format!("{}°", k * 90)))
        .collect();
    bottom.frame(&mut svg, &xt, &yt, &time_label(c), "gyro heading");
    bottom.marks(&mut svg);
    for (t, b) in c.series.iter() {
        if let Some(g) = b.gyro_heading() {
            let x = bottom.px(bucket_x(t, bw, t0, t1));
            svg.circle(x, bottom.py_clamped(g), 1.3, "#1f4e9c");
        }
    }
    svg.finish()
}

/// The cross-track velocity error the raw gyro would have made, when speed was logged.
pub fn xtrack_figure(c: &Collected) -> Option<String> {
    if c.rows_with_speed == 0 {
        return None;
    }
    let (t0, t1) = span(c)?;
    let (w, h) = (900.0, 340.0);
    let mut svg = Svg::new("xtrack", w, h);
    svg.text(w / 2.0, 22.0, "Cross-track velocity error of the raw gyro: ship speed × sin(correction), what gyrofix takes out of ADCP currents", 13.0, "middle");
    let vals = |b: &Bucket| {
        (b.n_speed > 0).then(|| (b.min_xtrack, b.mean_xtrack().unwrap_or(0.0), b.max_xtrack))
    };
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for (_, b) in c.series.iter() {
        if let Some((a, _, z)) = vals(b) {
            lo = lo.min(a);
            hi = hi.max(z);
        }
    }
    let (ymin, ymax) = padded(lo, hi, 0.1, 1.0);
    let ax = Axes {
        x: 80.0,
        y: 40.0,
        w: w - 140.0,
        h: 220.0,
        xmin: t0 as f64,
        xmax: t1 as f64,
        ymin,
        ymax,
    };
    ax.frame(
        &mut svg,
        &time_ticks(t0, t1),
        &labelled(&nice_ticks(ymin, ymax, 6)),
        &time_label(c),
        "cm/s",
    );
    ax.marks(&mut svg);
    svg.line(ax.x, ax.py(0.0), ax.x + ax.w, ax.py(0.0), "#888", 1.0);
    let bw = c.series.width();
    // The band from the smallest to the largest in each bucket, then the mean; gaps break both.
    let mut runs: Vec<Vec<(f64, f64, f64, f64)>> = vec![Vec::new()];
    for (t, b) in c.series.iter() {
        match vals(b) {
            Some((a, m, z)) => runs.last_mut().expect("one").push((
                ax.px(bucket_x(t, bw, t0, t1)),
                ax.py_clamped(a),
                ax.py_clamped(m),
                ax.py_clamped(z),
            )),
            None => runs.push(Vec::new()),
        }
    }
    for r in runs.iter().filter(|r| !r.is_empty()) {
        let mut band: Vec<(f64, f64)> = r.iter().map(|p| (p.0, p.3)).collect();
        band.extend(r.iter().rev().map(|p| (p.0, p.1)));
        if r.len() == 1 {
            svg.line(r[0].0, r[0].1, r[0].0, r[0].3, "#d62728", 1.0);
        }
        svg.polygon(&band, "#d62728", 0.2);
        let line: Vec<(f64, f64)> = r.iter().map(|p| (p.0, p.2)).collect();
        svg.polyline(&line, "#b2182b", 1.5, "");
    }
    svg.end_marks();
    legend(
        &mut svg,
        ax.x,
        ax.y + ax.h + 58.0,
        &[
            ("#b2182b", "mean", false),
            (
                "#f4a3a3",
                "smallest to largest in each point's interval",
                false,
            ),
        ],
    );
    Some(svg.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_ticks_suit_the_span() {
        let day = 723_000_000_000_000 - 723_000_000_000_000 % 86_400_000_000;
        let m = |k: i64| day + k * 60_000_000;
        let t = time_ticks(m(0), m(16));
        assert_eq!(t.len(), 9, "{t:?}");
        assert_eq!(t[1].1, "00:02");
        let t = time_ticks(m(0), m(24 * 60));
        assert_eq!(t[1].1, "03:00");
        let t = time_ticks(m(0), m(30 * 24 * 60));
        assert!(t.len() <= 10 && t[0].1.contains('-'), "{t:?}");
    }

    #[test]
    fn buckets_are_drawn_inside_a_log_that_starts_mid_minute() {
        let m = 60_000_000;
        let (t0, t1) = (10 * m + 49_000_000, 70 * m + 12_000_000);
        // The first bucket began 49 s before the log: drawn in the middle of its last 11 s.
        assert_eq!(bucket_x(10 * m, m, t0, t1), (t0 + 11 * m) as f64 / 2.0);
        assert_eq!(bucket_x(30 * m, m, t0, t1), (30 * m + m / 2) as f64);
        // The last ends 48 s after it: the middle of its first 12 s.
        assert_eq!(bucket_x(70 * m, m, t0, t1), (70 * m + t1) as f64 / 2.0);
        for k in 10..=70 {
            let x = bucket_x(k * m, m, t0, t1);
            assert!((t0 as f64..=t1 as f64).contains(&x), "{k}");
        }
    }
}
