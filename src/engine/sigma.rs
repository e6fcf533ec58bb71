//! The correction's one-sigma uncertainty: what a row's σ is made of, in one place, and how
//! well it covers the error ([`Coverage`], which the simulator's scorer and the held-back
//! scoring of real logs both fill). See docs/method.md, "The uncertainty".
//!
//! - GPS rows ([`gps_row`]): the scatter of the accepted a-ghdg in the window, less the GPS's own
//!   noise, is what varies from one gyro row to the next (the gyro's noise and quantisation, the
//!   pairing's timing); the window mean's standard error is what the correction itself is off by.
//! - Estimator and model rows: that, plus the hold-over's growth terms, scaled by what the
//!   estimate's error was seen to be each time GPS came back after a gap ([`GapCalibration`]).
//! - Any further independent term (the prediction of the heading by the gyro's lag) is added in
//!   quadrature by [`total`], the one place rows are summed.

/// The row's σ from the correction's own σ and a further independent term (0 for none), in
/// quadrature.
#[inline]
pub fn total(sigma_correction: f64, extra: f64) -> f64 {
    sigma_correction.hypot(extra)
}

/// σ of a GPS row. `row2`: the variance of one accepted a-ghdg about the correction (long-run);
/// less the GPS's own `gps_sd²` (never below zero: a GPS better than configured leaves the
/// gyro's part only, not less), it is what varies from one gyro row to the next (the gyro's noise
/// and quantisation as the pairs see them, the pairing's timing). `window2` over `n`: the
/// window mean's standard error (at least the GPS's own). `resolution`: the gyro's step; its
/// quantisation, uniform over a step (variance `resolution²/12`), is in every row whole but
/// only two thirds of it in a pair, which interpolates between two readings (`f² + (1 − f)²`,
/// averaged over the instant `f`), so the last third is added. Before the window holds two
/// pairs there is no scatter: `gps_sd` alone, as one GPS heading would have.
pub fn gps_row(row2: f64, window2: f64, n: usize, gps_sd: f64, resolution: f64) -> f64 {
    if n < 2 || !(row2.is_finite() && window2.is_finite()) {
        return gps_sd;
    }
    let g2 = gps_sd * gps_sd;
    let quantisation = resolution * resolution / 36.0;
    ((row2 - g2).max(0.0) + quantisation + window2.max(g2) / n as f64).sqrt()
}

/// How many of a source's rows lie within 1σ and 2σ of the truth (or of a held-back GPS
/// heading).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coverage {
    pub n: u64,
    pub within_1: u64,
    pub within_2: u64,
}

impl Coverage {
    /// One row whose error is `err` and whose σ is `sigma`.
    pub fn add(&mut self, err: f64, sigma: f64) {
        self.n += 1;
        let e = err.abs();
        if e <= sigma {
            self.within_1 += 1;
        }
        if e <= 2.0 * sigma {
            self.within_2 += 1;
        }
    }

    /// Share within 1σ, or `None` without rows.
    pub fn share_1(&self) -> Option<f64> {
        (self.n > 0).then(|| self.within_1 as f64 / self.n as f64)
    }

    /// Share within 2σ.
    pub fn share_2(&self) -> Option<f64> {
        (self.n > 0).then(|| self.within_2 as f64 / self.n as f64)
    }
}

/// A share as a percentage for the tables (`-` without rows).
pub fn percent(share: Option<f64>) -> String {
    share.map_or("-".into(), |s| format!("{:.0} %", 100.0 * s))
}

/// Pseudo-gaps of the prior (each scale 1): a single gap moves the scales by at most a
/// fraction of what it saw.
const PRIOR_GAPS: f64 = 4.0;
/// One gap's squared error counts at most this many times its predicted variance (a 3σ miss):
/// a wild one cannot swing the scales either.
const Z2_MAX: f64 = 9.0;
/// The scales stay within these.
const SCALE_BOUNDS: (f64, f64) = (0.5, 4.0);

/// The scales of the hold-over's two growth terms (the drift with the GPS's age, and the model's
/// error as the data's weight falls), learnt each time the GPS returns after a gap: the
/// estimate just before the return is off the GPS correction just after by `d`, whose variance
/// is the fixed part (the GPS rows' σ², both sides) plus `a·D + b·M`, D and M the growth
/// terms' variances as configured, `a` and `b` the squared scales. Each gap is one equation
/// `d² − fixed = a·D + b·M`, divided by its predicted variance so that every gap counts alike
/// and with `d²` clamped at [`Z2_MAX`] times it; `a` and `b` are their least squares with a
/// prior of [`PRIOR_GAPS`] gaps at 1 each. Deterministic: it changes only when a gap is closed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapCalibration {
    /// The normal equations' sums: Σ D², Σ D·M, Σ M², Σ D·y, Σ M·y (normalised), prior in.
    dd: f64,
    dm: f64,
    mm: f64,
    dy: f64,
    my: f64,
    gaps: u64,
}

impl Default for GapCalibration {
    fn default() -> Self {
        GapCalibration {
            dd: PRIOR_GAPS,
            dm: 0.0,
            mm: PRIOR_GAPS,
            dy: PRIOR_GAPS,
            my: PRIOR_GAPS,
            gaps: 0,
        }
    }
}

impl GapCalibration {
    /// One gap closed: the estimate was off by `d` against the GPS just after; the fixed part
    /// of its variance `fixed2`, the growth terms' (unscaled) `drift2` and `model2`.
    pub fn gap(&mut self, d: f64, fixed2: f64, drift2: f64, model2: f64) {
        let v = fixed2.max(0.0) + drift2.max(0.0) + model2.max(0.0);
        if !(d.is_finite() && v.is_finite() && drift2 + model2 > 0.0) {
            return;
        }
        let (x1, x2) = (drift2.max(0.0) / v, model2.max(0.0) / v);
        let y = (d * d / v).min(Z2_MAX) - fixed2.max(0.0) / v;
        self.dd += x1 * x1;
        self.dm += x1 * x2;
        self.mm += x2 * x2;
        self.dy += x1 * y;
        self.my += x2 * y;
        self.gaps += 1;
    }

    /// The factors the drift and the model terms are multiplied by.
    pub fn scales(&self) -> (f64, f64) {
        let det = self.dd * self.mm - self.dm * self.dm;
        let (a, b) = if det > 1e-12 {
            (
                (self.dy * self.mm - self.my * self.dm) / det,
                (self.my * self.dd - self.dy * self.dm) / det,
            )
        } else {
            (1.0, 1.0)
        };
        let k = |x: f64| x.max(0.0).sqrt().clamp(SCALE_BOUNDS.0, SCALE_BOUNDS.1);
        (k(a), k(b))
    }

    /// Gaps that have calibrated it.
    pub fn gaps(&self) -> u64 {
        self.gaps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gps_row_is_the_scatter_less_the_gps_plus_the_standard_error() {
        // Scatter 0.062° (0.05° GPS, 0.0367° of gyro), 60 pairs, a gyro of 0.01° steps:
        // √(0.0367² + 0.01²/36 + 0.062²/60).
        let s = gps_row(0.062 * 0.062, 0.062 * 0.062, 60, 0.05, 0.01);
        let want = (0.062f64.powi(2) - 0.0025 + 1e-4 / 36.0 + 0.062f64.powi(2) / 60.0).sqrt();
        assert!((s - want).abs() < 1e-12 && (s - 0.0378).abs() < 5e-4, "{s}");
        // The simulator's 0.1° gyro: a third of its quantisation, 0.1/√36 = 0.0167°, on top.
        let q = gps_row(0.0025, 0.0025, 60, 0.05, 0.1);
        assert!(
            (q - (0.01f64 / 36.0 + 0.0025 / 60.0).sqrt()).abs() < 1e-12,
            "{q}"
        );
        // A GPS quieter than configured: only the standard error is left, at the GPS's own.
        assert!((gps_row(0.0004, 0.0004, 25, 0.05, 0.0) - 0.01).abs() < 1e-12);
        assert_eq!(gps_row(0.0, 0.0, 1, 0.05, 0.1), 0.05);
        assert!((total(0.03, 0.04) - 0.05).abs() < 1e-15);
        assert_eq!(total(0.03, 0.0), 0.03);
    }

    #[test]
    fn coverage_counts_within_one_and_two_sigma() {
        let mut c = Coverage::default();
        for e in [0.5, -1.0, 1.5, -2.5] {
            c.add(e, 1.0);
        }
        assert_eq!((c.n, c.within_1, c.within_2), (4, 2, 3));
        assert_eq!(c.share_1(), Some(0.5));
        assert_eq!(percent(c.share_2()), "75 %");
        assert_eq!(Coverage::default().share_1(), None);
    }

    #[test]
    fn the_gap_scales_move_with_the_gaps_but_no_single_one_swings_them() {
        let mut g = GapCalibration::default();
        assert_eq!(g.scales(), (1.0, 1.0));
        // One wild gap, all drift: d² clamped at 9 times its variance; with the prior of four
        // gaps at 1: a = (4 + 9) / (4 + 1).
        g.gap(50.0, 0.0, 1.0, 0.0);
        let (kd, km) = g.scales();
        assert!(
            (kd - (13.0f64 / 5.0).sqrt()).abs() < 1e-12 && km == 1.0,
            "{kd} {km}"
        );
        // Many gaps whose drift is twice what the figure says and whose model is right: the
        // drift's scale towards 2, the model's stays at 1 (each gap d² at its expected value).
        let mut g = GapCalibration::default();
        for i in 0..400 {
            let (drift2, model2, fixed2): (f64, f64, f64) = if i % 2 == 0 {
                (0.01, 0.0, 0.001)
            } else {
                (0.0, 0.02, 0.001)
            };
            let d2 = fixed2 + 4.0 * drift2 + model2;
            g.gap(d2.sqrt(), fixed2, drift2, model2);
        }
        let (kd, km) = g.scales();
        assert!(
            (kd - 2.0).abs() < 0.02 && (km - 1.0).abs() < 0.02,
            "{kd} {km}"
        );
        assert_eq!(g.gaps(), 400);
        // Errors no larger than the fixed part: down to the bound.
        let mut g = GapCalibration::default();
        for _ in 0..400 {
            g.gap(0.01, 0.01, 0.01, 0.01);
        }
        assert_eq!(g.scales(), (0.5, 0.5));
    }
}
