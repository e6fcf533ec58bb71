//! Fig. 4 of the paper: the correction (GPS − gyro) of good GPS steps against gyro heading, in
//! 30° bins centred on 0°, 30°, … (the bin at 0° is drawn at 0°; 360° is the same heading) with
//! their mean ± 1 sd, and the model curve fitted to each day's steps (Table 2's row; not the
//! engine's real-time model, which the summary shows).

use super::svg::{
    compass_curve, compass_ticks, labelled, legend, nice_ticks, padded, with_curve, Axes, Svg,
};
use super::{Collected, BIN_DEG};
use crate::cli::fit::DayFit;
use crate::time::{date_string, day_of_year, MICROS_PER_DAY};

/// Colours of the days, oldest first.
pub const DAY_COLOURS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
];

pub fn figure(c: &Collected, days: &[DayFit]) -> String {
    let (w, h) = (900.0, 440.0);
    let mut svg = Svg::new("fig4", w, h);
    svg.text(w / 2.0, 22.0, "Correction against gyro heading (paper Fig. 4): good GPS steps in 30° bins, mean ± 1 sd, and each day's fit (Table 2)", 13.0, "middle");
    // The y range: bins ± sd and the curves.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for bins in c.bins.values() {
        for b in bins {
            if let Some(m) = b.mean() {
                let sd = b.sd().unwrap_or(0.0).min(2.0);
                lo = lo.min(m - sd);
                hi = hi.max(m + sd);
            }
        }
    }
    let fitted: Vec<&DayFit> = c
        .bins
        .keys()
        .filter_map(|d| days.iter().find(|r| r.day == *d))
        .collect();
    for f in fitted.iter().filter_map(|r| r.fit.as_ref()) {
        (lo, hi) = with_curve((lo, hi), &f.model);
    }
    let (ymin, ymax) = padded(lo, hi, 0.15, 0.5);
    let ax = Axes {
        x: 80.0,
        y: 40.0,
        w: w - 120.0,
        h: h - 130.0,
        xmin: 0.0,
        xmax: 360.0,
        ymin,
        ymax,
    };
    ax.frame(
        &mut svg,
        &compass_ticks(),
        &labelled(&nice_ticks(ymin, ymax, 6)),
        "gyro heading (degrees true)",
        "correction GPS − gyro (°)",
    );
    if c.bins.is_empty() {
        svg.text(
            ax.x + ax.w / 2.0,
            ax.y + ax.h / 2.0,
            "no good GPS steps in these logs",
            14.0,
            "middle",
        );
        return svg.finish();
    }
    ax.marks(&mut svg);
    let ndays = c.bins.len().max(1) as f64;
    let mut items: Vec<(String, &str, bool)> = Vec::new();
    for (i, (day, bins)) in c.bins.iter().enumerate() {
        let colour = DAY_COLOURS[i % DAY_COLOURS.len()];
        // Days side by side inside each bin.
        let off = (i as f64 - (ndays - 1.0) / 2.0) * (BIN_DEG * 0.6 / ndays);
        let n: u32 = bins.iter().map(|b| b.n).sum();
        for (k, b) in bins.iter().enumerate() {
            let Some(m) = b.mean() else { continue };
            let centres: &[f64] = if k == 0 {
                &[0.0, 360.0]
            } else {
                &[k as f64 * BIN_DEG]
            };
            for centre in centres {
                let x = ax.px((centre + off).clamp(0.0, 360.0));
                if let Some(sd) = b.sd() {
                    let (y1, y2) = (ax.py_clamped(m - sd), ax.py_clamped(m + sd));
                    svg.line(x, y1, x, y2, colour, 1.5);
                    // Caps, cut at the frame for the bins drawn on it (0° and 360°).
                    let (c1, c2) = (ax.clamp_x(x - 4.0), ax.clamp_x(x + 4.0));
                    svg.line(c1, y1, c2, y1, colour, 1.5);
                    svg.line(c1, y2, c2, y2, colour, 1.5);
                }
                svg.circle(x, ax.py_clamped(m), 4.0, colour);
            }
        }
        let label = format!(
            "day {} ({}): {n} steps",
            day_of_year(day * MICROS_PER_DAY),
            date_string(*day)
        );
        items.push((label, colour, true));
        if let Some(r) = days.iter().find(|r| r.day == *day) {
            if let Some(f) = &r.fit {
                let pts: Vec<(f64, f64)> = compass_curve(&f.model, 1)
                    .map(|(h, v)| (ax.px(h), ax.py_clamped(v)))
                    .collect();
                svg.polyline(&pts, colour, 2.0, "");
                items.push((
                    format!(
                        "Table 2 fit: {} Θm {:.2}° Θi {:.2}°",
                        f.model.form.as_str(),
                        f.model.theta_m,
                        f.model.theta_i
                    ),
                    colour,
                    false,
                ));
            }
        }
    }
    svg.end_marks();
    // Legend under the plot, two entries a line.
    let mut y = ax.y + ax.h + 56.0;
    for pair in items.chunks(2) {
        let row: Vec<(&str, &str, bool)> = pair
            .iter()
            .map(|(l, col, dot)| (*col, l.as_str(), *dot))
            .collect();
        legend(&mut svg, ax.x, y, &row);
        y += 16.0;
    }
    svg.finish()
}
