//! The timing figure: the lag the engine found (the cross-correlation of GPS and gyro heading
//! changes against the candidate lag, its peak marked), the attitude receiver's own latency, and
//! the heading's error against the GPS at the same true instant with the lead and without it.
//! Taken from the primary pair's engine at the end of the logs, as `gyrofix status` would show.

use super::svg::{labelled, legend, nice_ticks, Axes, Svg};
use crate::engine::Engine;

/// What the figure shows, read from an engine.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timing {
    /// `(lag s, correlation)` over the candidates.
    pub curve: Vec<(f64, f64)>,
    /// The lag of the gyro behind the attitude in use, seconds.
    pub lag_s: Option<f64>,
    /// The attitude receiver's latency from its time tags, seconds.
    pub latency_s: Option<f64>,
    /// RMS error against the GPS at the true instant, degrees: with the lead, without it.
    pub scores: Option<(f64, f64)>,
    /// Whether the lead was applied at the end.
    pub lead_on: bool,
}

impl Timing {
    pub fn of(e: &Engine) -> Timing {
        Timing {
            curve: e.lag_curve(),
            lag_s: e.known_lag_s(),
            latency_s: e.attitude_latency_s(),
            scores: e.lead_scores(),
            lead_on: e.lead_on(),
        }
    }

    /// The gyro's lag behind real time, seconds.
    pub fn behind_real_time_s(&self) -> Option<f64> {
        Some(self.lag_s? + self.latency_s.unwrap_or(0.0))
    }

    /// The figure's lines of text, also the summary's.
    pub fn lines(&self) -> Vec<String> {
        let s = |v: Option<f64>, what: &str| {
            v.map_or_else(|| format!("{what} unknown"), |v| format!("{what} {v:.3} s"))
        };
        let mut l = vec![
            s(self.lag_s, "gyro behind the GPS"),
            match self.latency_s {
                Some(v) => format!(
                    "GPS latency {v:.3} s (from its time tags; assumes the PC's clock is kept by NTP or PTP)"
                ),
                None => "GPS latency unknown (no usable time tags): taken as 0".into(),
            },
            s(self.behind_real_time_s(), "gyro behind real time"),
        ];
        l.push(match self.scores {
            Some((led, unled)) => format!(
                "heading − GPS at the same instant: {led:.3}° RMS with the lead, {unled:.3}° without; the lead is {}",
                if self.lead_on { "on" } else { "off" }
            ),
            None => "heading − GPS at the same instant: not scored (too few GPS records)".into(),
        });
        l
    }
}

pub fn figure(t: &Timing) -> String {
    let (w, h) = (900.0, 420.0);
    let mut svg = Svg::new("timing", w, h);
    svg.text(
        w / 2.0,
        22.0,
        "Timing: cross-correlation of GPS and gyro heading changes against the lag, and the lead",
        13.0,
        "middle",
    );
    let (xmin, xmax) = t
        .curve
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (xmin, xmax) = if xmin < xmax {
        (xmin, xmax)
    } else {
        (-3.0, 3.0)
    };
    let ax = Axes {
        x: 80.0,
        y: 40.0,
        w: w - 120.0,
        h: h - 170.0,
        xmin,
        xmax,
        ymin: -1.0,
        ymax: 1.0,
    };
    let xt: Vec<(f64, String)> = nice_ticks(xmin, xmax, 12)
        .into_iter()
        .map(|v| (v, format!("{v:.1}")))
        .collect();
    ax.frame(
        &mut svg,
        &xt,
        &labelled(&nice_ticks(-1.0, 1.0, 4)),
        "lag of the gyro behind the GPS (s); positive: the gyro is late",
        "correlation",
    );
    if t.curve.is_empty() {
        svg.text(
            ax.x + ax.w / 2.0,
            ax.y + ax.h / 2.0,
            "the ship did not turn enough to tell the lag",
            14.0,
            "middle",
        );
    } else {
        ax.marks(&mut svg);
        let pts: Vec<(f64, f64)> = t
            .curve
            .iter()
            .map(|&(l, r)| (ax.px(l), ax.py_clamped(r)))
            .collect();
        svg.polyline(&pts, "#1f77b4", 2.0, "");
        if let Some(l) = t.lag_s {
            svg.dashed(ax.px(l), ax.y, ax.px(l), ax.y + ax.h, "#d62728");
        }
        if let Some(l) = t.behind_real_time_s() {
            svg.dashed(ax.px(l), ax.y, ax.px(l), ax.y + ax.h, "#2ca02c");
        }
        svg.end_marks();
    }
    legend(
        &mut svg,
        ax.x,
        ax.y + ax.h + 52.0,
        &[
            ("#1f77b4", "correlation", false),
            ("#d62728", "lag found", false),
            ("#2ca02c", "lag behind real time (+ GPS latency)", false),
        ],
    );
    let mut y = ax.y + ax.h + 76.0;
    for line in t.lines() {
        svg.text(ax.x, y, &line, 12.0, "start");
        y += 17.0;
    }
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn says_what_it_does_not_know() {
        let t = Timing::default();
        let l = t.lines().join("\n");
        assert!(l.contains("gyro behind the GPS unknown"), "{l}");
        assert!(l.contains("GPS latency unknown"), "{l}");
        assert!(l.contains("not scored"), "{l}");
        assert!(figure(&t).contains("did not turn enough"));
    }

    #[test]
    fn adds_the_latency_to_the_lag() {
        let t = Timing {
            curve: vec![(-1.0, 0.1), (1.0, 0.9), (2.0, 0.5)],
            lag_s: Some(1.033),
            latency_s: Some(0.115),
            scores: Some((0.2, 0.32)),
            lead_on: true,
        };
        let l = t.lines().join("\n");
        assert!(l.contains("gyro behind real time 1.148 s"), "{l}");
        assert!(l.contains("0.200° RMS with the lead, 0.320° without; the lead is on"));
        assert!(figure(&t).contains("<polyline"));
    }
}
