//! A small SVG writer: enough for line and point plots with axes, ticks, labels and a legend.
//! Coordinates are pixels; [`Axes`] maps data to pixels inside a plot box.

use crate::engine::model::ErrorModel;
use std::fmt::Write;

/// An SVG document being written.
pub struct Svg {
    buf: String,
    /// Prefix of the ids in this document: the page inlines several figures, so ids must differ.
    name: &'static str,
    clips: usize,
    /// A marks group is open ([`Axes::marks`]).
    open: bool,
}

/// Escapes text for XML.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(c),
        }
    }
    o
}

/// Two decimals are plenty for pixels and keep the files small.
fn f(v: f64) -> String {
    if v.is_finite() {
        let s = format!("{v:.1}");
        s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
    } else {
        "0".into()
    }
}

impl Svg {
    /// A document `width` × `height` pixels; `name` prefixes its ids (unique on a page).
    pub fn new(name: &'static str, width: f64, height: f64) -> Svg {
        let mut buf = String::with_capacity(1 << 14);
        let _ = write!(
            buf,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#,
            w = f(width),
            h = f(height)
        );
        let _ = write!(
            buf,
            r#"<rect x="0" y="0" width="{}" height="{}" fill="white"/>"#,
            f(width),
            f(height)
        );
        Svg {
            buf,
            name,
            clips: 0,
            open: false,
        }
    }

    /// Ends the marks group [`Axes::marks`] opened, if one is open.
    pub fn end_marks(&mut self) {
        if self.open {
            self.buf.push_str("</g>");
            self.open = false;
        }
    }

    pub fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, stroke: &str, width: f64) {
        let _ = write!(
            self.buf,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{stroke}" stroke-width="{}"/>"#,
            f(x1),
            f(y1),
            f(x2),
            f(y2),
            f(width)
        );
    }

    pub fn dashed(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, stroke: &str) {
        let _ = write!(
            self.buf,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{stroke}" stroke-width="1" stroke-dasharray="3,3"/>"#,
            f(x1),
            f(y1),
            f(x2),
            f(y2)
        );
    }

    /// A polyline; `dash` like `"6,3"` or empty.
    pub fn polyline(&mut self, pts: &[(f64, f64)], stroke: &str, width: f64, dash: &str) {
        if pts.len() < 2 {
            return;
        }
        let _ = write!(
            self.buf,
            r#"<polyline fill="none" stroke="{stroke}" stroke-width="{}""#,
            f(width)
        );
        if !dash.is_empty() {
            let _ = write!(self.buf, r#" stroke-dasharray="{dash}""#);
        }
        self.buf.push_str(r#" points=""#);
        for (x, y) in pts {
            let _ = write!(self.buf, "{},{} ", f(*x), f(*y));
        }
        self.buf.push_str(r#""/>"#);
    }

    /// A filled polygon (a band), with opacity.
    pub fn polygon(&mut self, pts: &[(f64, f64)], fill: &str, opacity: f64) {
        if pts.len() < 3 {
            return;
        }
        let _ = write!(
            self.buf,
            r#"<polygon fill="{fill}" fill-opacity="{opacity}" stroke="none" points=""#
        );
        for (x, y) in pts {
            let _ = write!(self.buf, "{},{} ", f(*x), f(*y));
        }
        self.buf.push_str(r#""/>"#);
    }

    pub fn circle(&mut self, x: f64, y: f64, r: f64, fill: &str) {
        let _ = write!(
            self.buf,
            r#"<circle cx="{}" cy="{}" r="{}" fill="{fill}"/>"#,
            f(x),
            f(y),
            f(r)
        );
    }

    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str, stroke: &str) {
        let _ = write!(
            self.buf,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{fill}" stroke="{stroke}"/>"#,
            f(x),
            f(y),
            f(w.max(0.0)),
            f(h.max(0.0))
        );
    }

    /// Text; `anchor` is start, middle or end.
    pub fn text(&mut self, x: f64, y: f64, s: &str, size: f64, anchor: &str) {
        let _ = write!(
            self.buf,
            r##"<text x="{}" y="{}" font-size="{}" text-anchor="{anchor}" fill="#222">{}</text>"##,
            f(x),
            f(y),
            f(size),
            esc(s)
        );
    }

    /// Text turned 90° anticlockwise about its position (a y-axis label).
    pub fn vtext(&mut self, x: f64, y: f64, s: &str, size: f64) {
        let _ = write!(
            self.buf,
            r##"<text x="{x}" y="{y}" font-size="{}" text-anchor="middle" fill="#222" transform="rotate(-90 {x} {y})">{}</text>"##,
            f(size),
            esc(s),
            x = f(x),
            y = f(y)
        );
    }

    pub fn finish(mut self) -> String {
        self.end_marks();
        self.buf.push_str("</svg>\n");
        self.buf
    }
}

/// A plot box in pixels and the data ranges it shows.
#[derive(Clone, Copy, Debug)]
pub struct Axes {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
    pub xmin: f64,
    pub xmax: f64,
    pub ymin: f64,
    pub ymax: f64,
}

impl Axes {
    pub fn px(&self, v: f64) -> f64 {
        let span = if self.xmax > self.xmin {
            self.xmax - self.xmin
        } else {
            1.0
        };
        self.x + (v - self.xmin) / span * self.w
    }

    pub fn py(&self, v: f64) -> f64 {
        let span = if self.ymax > self.ymin {
            self.ymax - self.ymin
        } else {
            1.0
        };
        self.y + self.h - (v - self.ymin) / span * self.h
    }

    /// Clamps an x pixel into the box.
    pub fn clamp_x(&self, x: f64) -> f64 {
        x.clamp(self.x, self.x + self.w)
    }

    /// Opens the group the data is drawn in, clipped to the box: nothing of a mark shows outside
    /// its plot, whatever its coordinates. Ends at [`Svg::end_marks`] (or the next `marks`, or
    /// [`Svg::finish`]).
    pub fn marks(&self, svg: &mut Svg) {
        svg.end_marks();
        svg.clips += 1;
        let id = format!("{}-plot{}", svg.name, svg.clips);
        let _ = write!(
            svg.buf,
            r#"<clipPath id="{id}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath><g clip-path="url(#{id})">"#,
            f(self.x),
            f(self.y),
            f(self.w),
            f(self.h)
        );
        svg.open = true;
    }

    /// Clamps a y value into the box (points off scale are drawn at its edge).
    pub fn py_clamped(&self, v: f64) -> f64 {
        self.py(v.clamp(self.ymin, self.ymax))
    }

    /// Frame, grid, ticks with labels, axis labels.
    pub fn frame(
        &self,
        svg: &mut Svg,
        xticks: &[(f64, String)],
        yticks: &[(f64, String)],
        xlabel: &str,
        ylabel: &str,
    ) {
        for (v, label) in xticks {
            let x = self.px(*v);
            svg.line(x, self.y, x, self.y + self.h, "#e4e4e4", 1.0);
            svg.line(x, self.y + self.h, x, self.y + self.h + 4.0, "#444", 1.0);
            svg.text(x, self.y + self.h + 17.0, label, 11.0, "middle");
        }
        for (v, label) in yticks {
            let y = self.py(*v);
            svg.line(self.x, y, self.x + self.w, y, "#e4e4e4", 1.0);
            svg.line(self.x - 4.0, y, self.x, y, "#444", 1.0);
            svg.text(self.x - 7.0, y + 4.0, label, 11.0, "end");
        }
        svg.rect(self.x, self.y, self.w, self.h, "none", "#444");
        if !xlabel.is_empty() {
            svg.text(
                self.x + self.w / 2.0,
                self.y + self.h + 34.0,
                xlabel,
                12.0,
                "middle",
            );
        }
        if !ylabel.is_empty() {
            svg.vtext(self.x - 46.0, self.y + self.h / 2.0, ylabel, 12.0);
        }
    }

    /// Right-hand ticks for a second quantity sharing the box (`map` from its value to ours).
    pub fn right_ticks(&self, svg: &mut Svg, ticks: &[(f64, String)], label: &str) {
        for (v, l) in ticks {
            let y = self.py(*v);
            svg.line(self.x + self.w, y, self.x + self.w + 4.0, y, "#444", 1.0);
            svg.text(self.x + self.w + 7.0, y + 4.0, l, 11.0, "start");
        }
        if !label.is_empty() {
            svg.vtext(self.x + self.w + 46.0, self.y + self.h / 2.0, label, 12.0);
        }
    }
}

/// Round tick values covering `[min, max]`, about `n` of them.
pub fn nice_ticks(min: f64, max: f64, n: usize) -> Vec<f64> {
    if !(min.is_finite() && max.is_finite()) || max <= min {
        return vec![min];
    }
    let raw = (max - min) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut v = (min / step).ceil() * step;
    let mut out = Vec::new();
    while v <= max + step * 1e-9 && out.len() < 50 {
        out.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        v += step;
    }
    out
}

/// Ticks with labels of as many decimals as the step needs.
pub fn labelled(ticks: &[f64]) -> Vec<(f64, String)> {
    let step = if ticks.len() > 1 {
        ticks[1] - ticks[0]
    } else {
        1.0
    };
    // As many decimals as the step needs: 0.25 needs two, 0.5 one, 5 none.
    let dec = (0..6)
        .find(|d| {
            let k = step * 10f64.powi(*d as i32);
            (k - k.round()).abs() < 1e-6
        })
        .unwrap_or(6);
    ticks.iter().map(|v| (*v, format!("{v:.dec$}"))).collect()
}

/// The compass every 30°, labelled: a heading axis's ticks.
pub fn compass_ticks() -> Vec<(f64, String)> {
    (0..=12)
        .map(|k| (k as f64 * 30.0, format!("{}°", k * 30)))
        .collect()
}

/// `model` over the compass every `step` degrees: `(gyro heading, correction)`.
pub fn compass_curve(model: &ErrorModel, step: u32) -> impl Iterator<Item = (f64, f64)> + '_ {
    (0..=360 / step.max(1)).map(move |k| {
        let h = (k * step.max(1)) as f64;
        (h, model.value(h))
    })
}

/// `(lo, hi)` widened to hold `model`'s curve.
pub fn with_curve((lo, hi): (f64, f64), model: &ErrorModel) -> (f64, f64) {
    compass_curve(model, 5).fold((lo, hi), |(lo, hi), (_, v)| (lo.min(v), hi.max(v)))
}

/// A range padded by a fraction of its span (a flat range gets ±`min_half`).
pub fn padded(lo: f64, hi: f64, frac: f64, min_half: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return (-min_half, min_half);
    }
    let mid = (lo + hi) / 2.0;
    let half = ((hi - lo) / 2.0 * (1.0 + frac)).max(min_half);
    (mid - half, mid + half)
}

/// A legend: coloured swatches and labels in a row from (x, y).
pub fn legend(svg: &mut Svg, x: f64, y: f64, items: &[(&str, &str, bool)]) {
    let mut cx = x;
    for (colour, label, dot) in items {
        if *dot {
            svg.circle(cx + 6.0, y - 4.0, 3.5, colour);
        } else {
            svg.line(cx, y - 4.0, cx + 14.0, y - 4.0, colour, 2.5);
        }
        svg.text(cx + 19.0, y, label, 11.0, "start");
        cx += 26.0 + 6.5 * label.chars().count() as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(nice_ticks(0.0, 360.0, 6), vec![0.0, 100.0, 200.0, 300.0]);
        let t = nice_ticks(-3.2, -0.9, 5);
        assert_eq!(t.first().copied(), Some(-3.0));
        assert!(t.iter().all(|v| (-3.2..=-0.9).contains(v)));
        assert_eq!(labelled(&[0.5, 1.0])[0].1, "0.5");
        assert_eq!(labelled(&[-2.25, -2.0])[0].1, "-2.25");
        assert_eq!(labelled(&[0.0, 90.0])[1].1, "90");
    }

    #[test]
    fn text_is_escaped_and_the_document_closed() {
        let mut s = Svg::new("t", 100.0, 50.0);
        s.text(1.0, 2.0, "a<b & c", 10.0, "start");
        let out = s.finish();
        assert!(out.contains("a&lt;b &amp; c"));
        assert!(out.starts_with("<svg ") && out.trim_end().ends_with("</svg>"));
    }
}
