//! The GPS window: the good pairs of the trailing `gps_window`, whose mean a-ghdg is the
//! correction while GPS is fresh. Running sums keep that mean, and the mean gyro heading the
//! hold-over estimate anchors to, cheap to update on every pair.

use super::model::ErrorModel;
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
    heading: (f64, f64),
    span: Micros,
    /// The model the residuals are taken from, and their sum.
    model: Option<ErrorModel>,
    resid: f64,
    /// Time of the newest good pair: how old the GPS is.
    pub(super) last_pair: Option<Micros>,
}

impl GpsWindow {
    /// An empty window of `span`.
    pub(super) fn new(span: Micros) -> Self {
        GpsWindow {
            pairs: VecDeque::new(),
            inv_sqrt_n: 0.0,
            sum: 0.0,
            heading: (0.0, 0.0),
            span,
            model: None,
            resid: 0.0,
            last_pair: None,
        }
    }

    /// Adds a pair: its a-ghdg and the unit vector of its gyro heading.
    pub(super) fn push(&mut self, t: Micros, a: f64, (s, c): (f64, f64)) {
        self.pairs.push_back((t, a, s, c));
        self.sum += a;
        self.heading.0 += s;
        self.heading.1 += c;
        if let Some(m) = self.model {
            self.resid += a - m.value_unit(c);
        }
        while let Some(&(t0, a0, s0, c0)) = self.pairs.front() {
            if t - t0 <= self.span {
                break;
            }
            self.pairs.pop_front();
            self.sum -= a0;
            self.heading.0 -= s0;
            self.heading.1 -= c0;
            if let Some(m) = self.model {
                self.resid -= a0 - m.value_unit(c0);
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
        self.resid = match model {
            Some(m) => self.pairs.iter().map(|p| p.1 - m.value_unit(p.3)).sum(),
            None => 0.0,
        };
    }

    /// Forgets every pair (the clock stepped: their times no longer compare with new ones).
    pub(super) fn clear(&mut self) {
        self.pairs.clear();
        self.sum = 0.0;
        self.heading = (0.0, 0.0);
        self.resid = 0.0;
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
