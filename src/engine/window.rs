//! The GPS window: the good pairs of the trailing `gps_window`, whose mean a-ghdg is the
//! correction while GPS is fresh. Running sums keep that mean, and the mean gyro heading the
//! hold-over estimate anchors to, cheap to update on every pair. The sums of squares give the
//! scatter of the a-ghdg, which the GPS rows' σ is made from (`engine::sigma::gps_row`).

use super::model::ErrorModel;
use super::sigma;
use crate::angle::wrap360;
use crate::time::Micros;
use std::collections::VecDeque;

/// The direction, in degrees in [0, 360), of a sum of unit vectors `(Σ sin, Σ cos)`.
pub(super) fn heading_degrees((s, c): (f64, f64)) -> f64 {
    wrap360(s.atan2(c).to_degrees())
}

/// Good pairs of the trailing `gps_window`, with running sums. Each pair keeps the unit vector
/// of its heading so that dropping it off the back costs no trigonometry.
///
/// With a model, the window also sums each pair's residual from it, `a − model(h)`: through a
/// turn the plain mean lags the heading-dependent error by up to half the window, while the
/// mean residual plus the model at the gyro's heading now follows it.
pub(super) struct GpsWindow {
    /// Time, a-ghdg, and the sine and cosine of the gyro heading.
    pairs: VecDeque<(Micros, f64, f64, f64)>,
    /// 1/√n for the n pairs held: the GPS correction's sigma is gps_sd/√n on every sentence.
    inv_sqrt_n: f64,
    sum: f64,
    /// Σ a², for the scatter.
    sum2: f64,
    heading: (f64, f64),
    span: Micros,
    /// The model the residuals are taken from, their sum and the sum of their squares.
    model: Option<ErrorModel>,
    resid: f64,
    resid2: f64,
    /// Time of the newest good pair: how old the GPS is.
    pub(super) last_pair: Option<Micros>,
    /// The long-run variance of a new pair about the correction the window gave for it (less
    /// its share of the mean's own error): the a-ghdg's row-to-row scatter, averaged over
    /// [`ROW_VAR_PAIRS`] pairs so that subtracting the GPS's noise from it leaves a figure, not
    /// noise.
    row_var: Option<(f64, u64)>,
    /// The smallest step seen between two gyro headings, degrees: the gyro's resolution.
    resolution: f64,
    last_gyro: f64,
}

/// Pairs the row-to-row scatter is averaged over (an exponential mean): ten minutes at 1 Hz.
/// Until it has seen as many, the window's own scatter stands in (the first minutes are paired
/// at a lag still being found, and would weigh on the mean for as long again).
const ROW_VAR_PAIRS: f64 = 600.0;
/// Pairs the window must hold before a new pair's deviation from it counts.
const ROW_VAR_MIN_N: usize = 5;

impl GpsWindow {
    /// An empty window of `span`.
    pub(super) fn new(span: Micros) -> Self {
        GpsWindow {
            pairs: VecDeque::new(),
            inv_sqrt_n: 0.0,
            sum: 0.0,
            sum2: 0.0,
            heading: (0.0, 0.0),
            span,
            model: None,
            resid: 0.0,
            resid2: 0.0,
            last_pair: None,
            row_var: None,
            resolution: f64::INFINITY,
            last_gyro: f64::NAN,
        }
    }

    /// Notes a gyro heading, degrees, for the gyro's resolution: the smallest non-zero step
    /// between two in a row (a 0.1° gyro steps by 0.1°, 0.2°, ...; a wrap is no step).
    pub(super) fn note_gyro(&mut self, heading: f64) {
        let d = (heading - self.last_gyro).abs();
        if d > 1e-6 && d < self.resolution {
            self.resolution = d;
        }
        self.last_gyro = heading;
    }

    /// Adds a pair: its a-ghdg and the unit vector of its gyro heading.
    pub(super) fn push(&mut self, t: Micros, a: f64, (s, c): (f64, f64)) {
        let n = self.pairs.len();
        if n >= ROW_VAR_MIN_N {
            if let Some((before, _)) = self.correction_at(c, self.model) {
                let e2 = (a - before).powi(2) * n as f64 / (n + 1) as f64;
                self.row_var = Some(match self.row_var {
                    Some((v, k)) => (v + (e2 - v) / ROW_VAR_PAIRS, k + 1),
                    None => (e2, 1),
                });
            }
        }
        self.pairs.push_back((t, a, s, c));
        self.sum += a;
        self.sum2 += a * a;
        self.heading.0 += s;
        self.heading.1 += c;
        if let Some(m) = self.model {
            let r = a - m.value_unit(c);
            self.resid += r;
            self.resid2 += r * r;
        }
        while let Some(&(t0, a0, s0, c0)) = self.pairs.front() {
            if t - t0 <= self.span {
                break;
            }
            self.pairs.pop_front();
            self.sum -= a0;
            self.sum2 -= a0 * a0;
            self.heading.0 -= s0;
            self.heading.1 -= c0;
            if let Some(m) = self.model {
                let r = a0 - m.value_unit(c0);
                self.resid -= r;
                self.resid2 -= r * r;
            }
        }
        self.inv_sqrt_n = 1.0 / (self.pairs.len() as f64).sqrt();
        self.last_pair = Some(t);
    }

    /// Takes the residuals from `model` from now on (summed again when it changed: once a fit).
    pub(super) fn set_model(&mut self, model: Option<ErrorModel>) {
        if model == self.model {
            return;
        }
        self.model = model;
        (self.resid, self.resid2) = match model {
            Some(m) => self.pairs.iter().fold((0.0, 0.0), |(s, s2), p| {
                let r = p.1 - m.value_unit(p.3);
                (s + r, s2 + r * r)
            }),
            None => (0.0, 0.0),
        };
    }

    /// Forgets every pair (the clock stepped: their times no longer compare with new ones).
    pub(super) fn clear(&mut self) {
        self.pairs.clear();
        self.sum = 0.0;
        self.sum2 = 0.0;
        self.heading = (0.0, 0.0);
        self.resid = 0.0;
        self.resid2 = 0.0;
        self.last_pair = None;
    }

    /// Whether GPS is fresh at `t`: a good pair within `timeout`, and pairs to average.
    pub(super) fn fresh(&self, t: Micros, timeout: Micros) -> bool {
        self.last_pair.is_some_and(|lp| t - lp <= timeout) && !self.pairs.is_empty()
    }

    /// Mean a-ghdg and 1/√n for the n pairs behind it.
    pub(super) fn correction(&self) -> Option<(f64, f64)> {
        let n = self.pairs.len();
        (n > 0).then(|| (self.sum / n as f64, self.inv_sqrt_n))
    }

    /// The correction at the gyro heading whose cosine is `cos_h`: the mean residual plus the
    /// model there while the residuals are from `model`, else the mean a-ghdg; and 1/√n.
    pub(super) fn correction_at(
        &self,
        cos_h: f64,
        model: Option<ErrorModel>,
    ) -> Option<(f64, f64)> {
        let (mean, inv_sqrt_n) = self.correction()?;
        let c = match (self.model, model) {
            (Some(w), Some(m)) if w == m => {
                self.resid / self.pairs.len() as f64 + m.value_unit(cos_h)
            }
            _ => mean,
        };
        Some((c, inv_sqrt_n))
    }

    /// The 1σ of a GPS row whose correction is [`GpsWindow::correction_at`] for `model`, the
    /// GPS's own noise being `gps_sd`, by [`sigma::gps_row`]: the window's own scatter about the
    /// mean the correction is (the mean residual from the model while that is followed, else
    /// the plain mean) for its standard error, and for the row's own part the long-run
    /// row-to-row scatter and the gyro's resolution, or `measured` where the heading's error
    /// has been measured as it is handed on ([`sigma::RowPart::Measured`], a late gyro).
    pub(super) fn sigma(
        &self,
        model: Option<ErrorModel>,
        gps_sd: f64,
        measured: Option<f64>,
    ) -> f64 {
        let n = self.pairs.len();
        if n < 2 {
            return gps_sd;
        }
        let (s, s2) = match (self.model, model) {
            (Some(w), Some(m)) if w == m => (self.resid, self.resid2),
            _ => (self.sum, self.sum2),
        };
        let nf = n as f64;
        let window2 = (s2 - s * s / nf) / (nf - 1.0);
        let resolution = if self.resolution.is_finite() {
            self.resolution
        } else {
            0.0
        };
        let part = match measured {
            Some(v) => sigma::RowPart::Measured { v, resolution },
            None => sigma::RowPart::Pairs {
                row2: match self.row_var {
                    Some((v, k)) if k as f64 >= ROW_VAR_PAIRS => v,
                    _ => window2,
                },
                resolution,
            },
        };
        sigma::gps_row(part, window2, n, gps_sd)
    }

    /// Circular mean of the gyro headings of the pairs: the sums it is the direction of, and
    /// its unit vector. The estimator works with the unit vector; the heading in degrees
    /// ([`heading_degrees`]) is only wanted when the state is saved, so the arctangent is left
    /// until then.
    pub(super) fn heading(&self) -> ((f64, f64), (f64, f64)) {
        let (s, c) = self.heading;
        let r = (s * s + c * c).sqrt();
        let unit = if r > 1e-9 {
            (s / r, c / r)
        } else {
            heading_degrees(self.heading).to_radians().sin_cos()
        };
        (self.heading, unit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::Form;

    /// a-ghdg 1.2° plus a saw-tooth of ±0.1° in steps of 0.02° (variance 0.02²·10 = 0.004),
    /// a second apart, for `n` pairs, the heading turning `rate` degrees a second.
    fn saw(w: &mut GpsWindow, n: i64, model: Option<ErrorModel>, rate: f64) {
        for i in 0..n {
            let h = (i as f64 * rate).to_radians();
            let base = model.map_or(1.2, |m| m.value_unit(h.cos()));
            w.push(
                i * 1_000_000,
                base + 0.02 * ((i % 11) as f64 - 5.0),
                h.sin_cos(),
            );
        }
    }

    #[test]
    fn the_gps_rows_sigma_is_the_scatter_less_the_gps_plus_the_standard_error() {
        let mut w = GpsWindow::new(60_000_000);
        assert_eq!(w.sigma(None, 0.05, None), 0.05);
        saw(&mut w, 3000, None, 0.5);
        // √(0.004 − 0.05² + 0.004/61), within the few per cent the 61 pairs' window makes of a
        // saw-tooth of period 11.
        let want = (0.004f64 - 0.0025 + 0.004 / 61.0).sqrt();
        let got = w.sigma(None, 0.05, None);
        assert!((got / want - 1.0).abs() < 0.03, "{got} {want}");
        // A quieter GPS figure: more of the scatter is the gyro's.
        let got = w.sigma(None, 0.01, None);
        let want = (0.004f64 - 0.0001 + 0.004 / 61.0).sqrt();
        assert!((got / want - 1.0).abs() < 0.03, "{got} {want}");
        // A gyro of 0.1° steps: a third of its quantisation, 0.1²/36, on top.
        let before = w.sigma(None, 0.05, None);
        for h in [100.0, 100.1, 100.1, 100.3, 359.9, 0.0] {
            w.note_gyro(h);
        }
        let q = w.sigma(None, 0.05, None);
        assert!(
            (q * q - before * before - 0.01 / 36.0).abs() < 1e-9,
            "{q} {before}"
        );
    }

    #[test]
    fn following_the_model_through_a_turn_its_residuals_make_the_sigma() {
        let m = ErrorModel {
            form: Form::Cos,
            theta_m: 2.0,
            theta_i: 0.0,
        };
        let mut w = GpsWindow::new(60_000_000);
        w.set_model(Some(m));
        // The same saw-tooth about a correction that follows the model as the heading turns
        // 3° a second: the residuals' scatter is the saw-tooth's.
        saw(&mut w, 3000, Some(m), 3.0);
        let want = (0.004f64 - 0.0025 + 0.004 / 61.0).sqrt();
        let got = w.sigma(Some(m), 0.05, None);
        assert!((got / want - 1.0).abs() < 0.03, "{got} {want}");
        // The plain mean's holds the turn's change of correction over the window: wider.
        assert!(
            w.sigma(None, 0.05, None) > 2.0 * got,
            "{}",
            w.sigma(None, 0.05, None)
        );
    }
}
