//! The hold-over estimate: the correction while GPS is absent. The paper's estimator is applied
//! between the *anchor* (the last GPS correction, or the last gap step's estimate) and the
//! current, lightly smoothed gyro heading, so a course change inside a gap moves the correction
//! towards the model at once, not at the end of a step. At each gap step the estimate becomes
//! the new anchor: the paper's recursion
//! `correction(n) = datafrac·correction(n−1) + (1 − datafrac)·model(heading(n))`.
//!
//! Its σ: the GPS correction's, plus growth terms (drift with the GPS's age, the model's error
//! as the data's weight falls, and the drift since the model's own data at the heading, which
//! on a box are hours older than the anchor: `steps::StandsAt`), each scaled by what the
//! estimate was seen to be off by each time the GPS came back ([`GapCalibration`]: the estimate just before the return against the GPS
//! correction `RETURN_CHECK` after it).
//!
//! A gyro seen to settle slowly after turns (`settling.rs`) is followed instead by the relaxed
//! model m: `correction = anchor + m(t) − m(t_anchor)`, so that a turn inside a gap moves the
//! correction at the rate the gyro settles, not at once.

use super::estimator::{blend, datafrac_unit};
use super::params::{EstimatorKind, Params};
use super::settling::Settling;
use super::sigma::{GapCalibration, GROWTH_TERMS};
use super::steps::ModelView;
use super::window::heading_degrees;
use super::{Anchor, Source};
use crate::angle::CircularMean;
use crate::time::Micros;

/// How long after the GPS returns its correction is compared with the estimate just before:
/// half the default GPS window, enough pairs for its mean to be a fair reference.
pub(super) const RETURN_CHECK: Micros = 30_000_000;

/// Time constant of the heading smoothing the real-time estimator uses: long enough that wave
/// yaw does not jitter the correction, short against any course change.
const HEADING_SMOOTHING_S: f64 = 10.0;

/// `1 − e^(−x)`, the weight of a new sample in the heading smoothing. Arrival stamps jitter, so
/// the interval is new nearly every sentence; at the usual x (under 0.05: 20 ms to 500 ms over
/// 10 s) five terms of the series are within 3e-11 of it, without a libm call.
#[inline]
fn smoothing_weight(x: f64) -> f64 {
    if (0.0..0.05).contains(&x) {
        x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0)))))
    } else {
        1.0 - (-x).exp()
    }
}

/// The correction for one gyro heading, and what it rests on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Estimate {
    /// Degrees, without the speed-error term.
    pub(super) correction: f64,
    pub(super) source: Source,
    /// Weight left on the GPS data (1 at GPS, 0 for the model alone).
    pub(super) data_weight: f64,
    /// One-sigma uncertainty, degrees.
    pub(super) sigma: f64,
    /// The variances of its growth terms before the calibration's scales
    /// (`sigma::GROWTH_TERMS`; 0 for GPS rows).
    pub(super) growth: [f64; GROWTH_TERMS],
}

/// What the estimate at a gap's end is made from: the anchor, its heading's unit vector and the
/// relaxed weights when it was set (a slowly settling gyro moves the correction on from there).
#[derive(Clone, Copy, Debug, PartialEq)]
struct GapEnd {
    anchor: Anchor,
    unit: (f64, f64),
    anchor_m: Option<[f64; 2]>,
}

pub(super) struct Holdover {
    /// The correction the estimator carries on from.
    anchor: Option<Anchor>,
    /// The unit vector of the anchor's heading, set with it (see [`Holdover::set_anchor`]).
    anchor_unit: (f64, f64),
    /// The window's heading sums the anchor's heading in degrees is still to be worked out
    /// from (see [`Holdover::anchor`]), when the GPS set it.
    anchor_heading_sums: Option<(f64, f64)>,
    /// When the current gap step began, and the mean gyro heading over it.
    gap_start: Option<Micros>,
    gap_heading: CircularMean,
    /// Gap step length.
    gap_step_len: Micros,
    /// The smoothed heading's (sin, cos), when it was last updated, and the last smoothing
    /// weight with the interval it is for.
    smooth: Option<(f64, f64)>,
    smooth_t: Micros,
    smooth_alpha: (Micros, f64),
    /// In a gap: the anchor at the last gyro sentence, and its time; the estimate just before
    /// the GPS returns is made from them.
    in_gap: Option<(GapEnd, Micros)>,
    /// The GPS has returned: that estimate's inputs, the return's time, until [`RETURN_CHECK`].
    returned: Option<(GapEnd, Micros)>,
    /// The last return checked: its time, and how far the estimate was off the GPS correction.
    last_return: Option<(Micros, f64)>,
    /// The anchor goes back to a saved state, not to this run's GPS: the hold-over since then
    /// crossed a time the engine did not see (the daemon was down), so its return says nothing
    /// about the estimator's own hold-over and does not calibrate it.
    restored: bool,
    /// The scale of the growth terms, from the returns seen.
    calibration: GapCalibration,
    /// The gyro's settling after turns, and the relaxed model when it settles slowly.
    settling: Settling,
    /// The relaxed weights when the anchor was set (`None` while the gyro settles at once).
    anchor_m: Option<[f64; 2]>,
    /// What the model rested on at its last change: whether there was a usable one, and the
    /// settling's τ in use (see [`Holdover::watch_shape`]); `None` before the first sentence.
    shape: Option<(bool, f64)>,
}

impl Holdover {
    /// No anchor yet; gap steps of `gap_step_len`.
    pub(super) fn new(gap_step_len: Micros) -> Self {
        Holdover {
            anchor: None,
            anchor_unit: (0.0, 1.0),
            anchor_heading_sums: None,
            gap_start: None,
            gap_heading: CircularMean::default(),
            gap_step_len,
            smooth: None,
            smooth_t: 0,
            smooth_alpha: (0, 1.0),
            in_gap: None,
            returned: None,
            last_return: None,
            restored: false,
            calibration: GapCalibration::default(),
            settling: Settling::default(),
            anchor_m: None,
            shape: None,
        }
    }

    /// The factors the σ's growth terms are multiplied by, and the GPS returns behind them.
    pub(super) fn sigma_scales(&self) -> ([f64; GROWTH_TERMS], u64) {
        (self.calibration.scales(), self.calibration.gaps())
    }

    /// The last GPS return checked: when, and how far the estimate was off the GPS.
    pub(super) fn last_return(&self) -> Option<(Micros, f64)> {
        self.last_return
    }

    /// The calibration of the growth terms, to save.
    pub(super) fn calibration(&self) -> &GapCalibration {
        &self.calibration
    }

    /// A saved calibration, restored.
    pub(super) fn set_calibration(&mut self, c: GapCalibration) {
        self.calibration = c;
    }

    /// The σ from the GPS correction's `gps_sigma` and the growth terms' variances
    /// (`sigma::GROWTH_TERMS`), scaled by the calibration.
    fn sigma(&self, gps_sigma: f64, growth: [f64; GROWTH_TERMS]) -> f64 {
        let k = self.calibration.scales();
        let grown: f64 = (0..GROWTH_TERMS).map(|i| k[i] * k[i] * growth[i]).sum();
        (gps_sigma * gps_sigma + grown).sqrt()
    }

    /// Sets the anchor with the unit vector of its heading, which the estimator works with.
    pub(super) fn set_anchor(&mut self, a: Anchor, unit: (f64, f64)) {
        self.anchor = Some(a);
        self.anchor_unit = unit;
        self.anchor_heading_sums = None;
        self.anchor_m = self.settling.weights();
    }

    /// Sets the anchor from the GPS window: its heading in degrees is left as the window's
    /// heading `sums` until someone asks ([`Holdover::anchor`]), since only a saved state does.
    pub(super) fn set_gps_anchor(&mut self, a: Anchor, unit: (f64, f64), sums: (f64, f64)) {
        self.set_anchor(a, unit);
        self.anchor_heading_sums = Some(sums);
        self.restored = false;
    }

    /// Sets the anchor a saved state holds (see [`Holdover::restored`]).
    pub(super) fn restore_anchor(&mut self, a: Anchor, unit: (f64, f64)) {
        self.set_anchor(a, unit);
        self.restored = true;
    }

    /// Drops the anchor (before a restored one is set).
    pub(super) fn clear_anchor(&mut self) {
        self.anchor = None;
        self.anchor_m = None;
        self.restored = false;
    }

    /// The gyro's settling as learnt so far.
    pub(super) fn settling(&self) -> &Settling {
        &self.settling
    }

    /// The gyro's settling, to restore or feed closed steps to.
    pub(super) fn settling_mut(&mut self) -> &mut Settling {
        &mut self.settling
    }

    /// The anchor as stored: its heading may not be worked out yet (NaN; see
    /// [`Holdover::anchor`]).
    pub(super) fn raw_anchor(&self) -> Option<Anchor> {
        self.anchor
    }

    /// The anchor, with its heading in degrees (worked out here if the GPS window set it).
    pub(super) fn anchor(&self) -> Option<Anchor> {
        let mut a = self.anchor?;
        if let Some(sums) = self.anchor_heading_sums {
            a.heading = heading_degrees(sums);
        }
        Some(a)
    }

    /// The clock stepped to `t` from `before`: the gap step restarts, and the GPS behind the
    /// anchor keeps its age, measured from the new clock, since that says how far the
    /// correction may have drifted since; so does the engine's youth.
    pub(super) fn clock_stepped(&mut self, t: Micros, before: Micros) {
        self.gap_start = None;
        // `i64::MIN`: no sentence before, so no age to keep.
        let before = (before != i64::MIN).then_some(before);
        if let Some(a) = self.anchor.as_mut() {
            let age = before.map_or(0, |b| b.saturating_sub(a.gps_time).max(0));
            a.gps_time = t.saturating_sub(age);
        }
        if let Some(b) = before {
            self.calibration.clock_stepped(t.saturating_sub(b));
        }
    }

    /// Forgets the smoothed heading (the gyro restarted).
    pub(super) fn forget_heading(&mut self) {
        self.smooth = None;
    }

    /// `datafrac` of the change from the anchor's heading `(sa, ca)` to the heading `(sh, ch)`.
    fn datafrac_from((sa, ca): (f64, f64), (sh, ch): (f64, f64)) -> f64 {
        datafrac_unit(sh * ca - ch * sa, ch * ca + sh * sa)
    }

    /// The anchor as the estimate is made from it.
    fn gap_end(&self) -> Option<GapEnd> {
        self.anchor.map(|anchor| GapEnd {
            anchor,
            unit: self.anchor_unit,
            anchor_m: self.anchor_m,
        })
    }

    /// The correction at `t`, GPS being absent, for the gyro heading with unit vector `h`
    /// (sin, cos), from the anchor and the curve's `view` (its usable model, that model's error,
    /// when it stands at each heading). Unit vectors, not degrees: in a gap this runs on every
    /// gyro sentence, and the paper's formulas need only the sine and cosine.
    pub(super) fn estimate(
        &self,
        t: Micros,
        h: (f64, f64),
        view: ModelView,
        p: &Params,
    ) -> Option<Estimate> {
        self.estimate_from(self.gap_end(), t, h, view, p)
    }

    /// [`Holdover::estimate`] from the anchor `from` (the current one, or a gap's last).
    fn estimate_from(
        &self,
        from: Option<GapEnd>,
        t: Micros,
        h: (f64, f64),
        view: ModelView,
        p: &Params,
    ) -> Option<Estimate> {
        let ModelView {
            model,
            sd: model_sd,
            stands_at,
        } = view;
        let u = &p.uncertainty;
        let age_h = |a: &Anchor| (t - a.gps_time).max(0) as f64 * (1.0 / 3.6e9);
        // The drift's variance, growing linearly, as a random walk and as a bounded swing
        // (`sigma::GROWTH_TERMS`).
        let drift = |a: &Anchor| {
            let (r, h) = (u.drift_per_hour, age_h(a));
            [(r * h).powi(2), r * r * h, (r * h.min(1.0)).powi(2)]
        };
        match (from, model) {
            (Some(end), Some(m)) => {
                let a = end.anchor;
                let f = Self::datafrac_from(end.unit, h);
                let w = a.data_weight * f;
                let here = m.value_unit(h.1);
                let moved = end.anchor_m.and_then(|w| self.settling.moved_since(w, &m));
                let c = match moved {
                    // A slowly settling gyro: the anchor moved by as much as it has settled since.
                    Some(d) => a.correction + d,
                    None => match p.correction.estimator {
                        EstimatorKind::Paper => blend(f, a.correction, here),
                        EstimatorKind::Offset => {
                            a.correction + (1.0 - f) * (here - m.value_unit(end.unit.1))
                        }
                    },
                };
                let source = if f == 0.0 {
                    Source::Model
                } else {
                    Source::Estimator
                };
                let [lin, walk, swing] = drift(&a);
                let model = ((1.0 - w) * model_sd).powi(2);
                // The model's share is as old as its data at this heading, which the GPS anchor
                // is not: the drift over the hours between them.
                let ga = age_h(&a);
                let older = stands_at.age_h(t, h.1).map_or(0.0, |m| (m - ga).max(0.0));
                let stale = ((1.0 - w) * u.drift_per_hour * older).powi(2);
                let growth = [lin, walk, swing, model, stale];
                Some(Estimate {
                    correction: c,
                    source,
                    data_weight: w,
                    sigma: self.sigma(a.gps_sigma, growth),
                    growth,
                })
            }
            (
                Some(GapEnd {
                    anchor: a, unit, ..
                }),
                None,
            ) => {
                // No model yet: hold the last GPS value; a course change makes it less certain.
                let w = a.data_weight * Self::datafrac_from(unit, h);
                let [lin, walk, swing] = drift(&a);
                let model = ((1.0 - w) * u.model_sd).powi(2);
                let growth = [lin, walk, swing, model, 0.0];
                Some(Estimate {
                    correction: a.correction,
                    source: Source::Estimator,
                    data_weight: w,
                    sigma: self.sigma(a.gps_sigma, growth),
                    growth,
                })
            }
            (None, Some(m)) => {
                let growth = [0.0, 0.0, 0.0, model_sd.powi(2) + 0.5f64.powi(2), 0.0];
                Some(Estimate {
                    correction: self.settling.value().unwrap_or_else(|| m.value_unit(h.1)),
                    source: Source::Model,
                    data_weight: 0.0,
                    sigma: self.sigma(0.0, growth),
                    growth,
                })
            }
            (None, None) => None,
        }
    }

    /// Inside a GPS gap (`fresh` false), every gap step the estimate at the gap step's mean
    /// heading becomes the anchor: the paper's recursion
    /// `c(n) = datafrac·c(n−1) + (1 − datafrac)·model(h(n))`, at the paper's time scale
    /// (recursing more often would count every small wander of heading as a step, and forget
    /// the GPS value that much faster).
    pub(super) fn gap_step(
        &mut self,
        t: Micros,
        unit: (f64, f64),
        fresh: bool,
        view: ModelView,
        p: &Params,
    ) {
        self.watch_returns(t, fresh, view, p);
        // Every gyro sentence passes here: the relaxed model follows the gyro's heading, and an
        // anchor set before it existed (restored, or the settling just learnt) starts from it.
        self.settling.follow(t, unit.1, view.model, p);
        self.watch_shape(t, view.model.is_some(), p);
        match self.settling.weights() {
            None => self.anchor_m = None,
            Some(w) if self.anchor_m.is_none() && self.anchor.is_some() => self.anchor_m = Some(w),
            Some(_) => {}
        }
        if fresh || self.anchor.is_none() {
            self.gap_start = None;
            self.gap_heading = CircularMean::default();
            return;
        }
        let start = *self.gap_start.get_or_insert(t);
        self.gap_heading.add_unit(unit);
        if t - start < self.gap_step_len {
            return;
        }
        if let (Some(a), Some(h)) = (self.anchor, self.gap_heading.mean()) {
            let unit = h.to_radians().sin_cos();
            if let Some(e) = self.estimate(t, unit, view, p) {
                self.set_anchor(
                    Anchor {
                        correction: e.correction,
                        heading: h,
                        source: e.source,
                        data_weight: e.data_weight,
                        ..a
                    },
                    unit,
                );
            }
        }
        self.gap_start = Some(t);
        self.gap_heading = CircularMean::default();
    }

    /// The engine grows young again when what its model rests on changes: a usable model found
    /// or lost, a slow settling taken up or given up, or its τ changed twofold (each step in
    /// the fit window is then one taken otherwise). A nudge of τ is not a change.
    fn watch_shape(&mut self, t: Micros, usable: bool, p: &Params) {
        let tau = self.settling.tau_s(p);
        let changed = match self.shape {
            None => true,
            Some((u, tau0)) => {
                u != usable
                    || (tau0 > 0.0) != (tau > 0.0)
                    || (tau0 > 0.0 && !(0.5 * tau0..=2.0 * tau0).contains(&tau))
            }
        };
        if changed {
            // Young for half the fit window once there is a model (most of the steps then
            // taken as they now are); without one, until there is.
            let youth = if usable {
                p.correction.fit_window / 2
            } else {
                Micros::MAX
            };
            let first = self.shape.is_none();
            self.shape = Some((usable, tau));
            self.calibration.changed(t, youth, first);
        }
    }

    /// The GPS's return after a gap, for the calibration: at the first fresh sentence the
    /// gap's last anchor is kept; [`RETURN_CHECK`] later, the estimate it gave at the return
    /// (at the heading the GPS correction now stands at) is compared with that correction.
    /// A gap that starts again before the check says nothing.
    fn watch_returns(&mut self, t: Micros, fresh: bool, view: ModelView, p: &Params) {
        if !fresh {
            self.returned = None;
            if let Some(end) = self.gap_end().filter(|_| !self.restored) {
                self.in_gap = Some((end, t));
            }
            return;
        }
        if let Some(g) = self.in_gap.take() {
            self.returned = Some(g);
        }
        let Some((end, t_ret)) = self.returned else {
            return;
        };
        if t - t_ret < RETURN_CHECK {
            return;
        }
        self.returned = None;
        let Some(now) = self.anchor.filter(|n| n.source == Source::Gps) else {
            return;
        };
        // The estimate the gap's end gave at the return (at the heading the GPS correction now
        // stands at), its relaxed weights with it: else a turn between the last gap step and
        // the return would be left out of the settling moved since.
        if let Some(e) = self.estimate_from(Some(end), t_ret, self.anchor_unit, view, p) {
            let fixed2 = end.anchor.gps_sigma.powi(2) + now.gps_sigma.powi(2);
            let miss = e.correction - now.correction;
            self.last_return = Some((t_ret, miss));
            let span = (end.anchor.gps_time, t_ret);
            self.calibration.gap_over(span, miss, fixed2, e.growth);
        }
    }

    /// Takes the gyro heading with unit vector `(s, c)` at `t` into the smoothed heading.
    pub(super) fn smooth_heading(&mut self, t: Micros, (s, c): (f64, f64)) {
        const RESTART_US: Micros = (HEADING_SMOOTHING_S * 3.0 * 1e6) as Micros;
        let dt_us = (t - self.smooth_t).max(0);
        // A gyro sends at a fixed rate: the weight is worked out once per interval length,
        // and used from where it was just worked out rather than read back from `self`.
        let a = if self.smooth_alpha.0 == dt_us {
            self.smooth_alpha.1
        } else {
            let w = smoothing_weight(dt_us as f64 * (1e-6 / HEADING_SMOOTHING_S));
            self.smooth_alpha = (dt_us, w);
            w
        };
        self.smooth = Some(match self.smooth {
            Some((ps, pc)) if dt_us < RESTART_US => (ps + a * (s - ps), pc + a * (c - pc)),
            _ => (s, c),
        });
        self.smooth_t = t;
    }

    /// The smoothed heading as a unit vector, or `fallback` before there is one.
    pub(super) fn smoothed(&self, fallback: (f64, f64)) -> (f64, f64) {
        match self.smooth {
            Some((s, c)) if s * s + c * c > 1e-12 => {
                let k = 1.0 / (s * s + c * c).sqrt();
                (s * k, c * k)
            }
            _ => fallback,
        }
    }
}

impl super::Engine {
    /// The factors the hold-over σ's growth terms (`engine::sigma::GROWTH_TERMS`: linear,
    /// random-walk and bounded drift, model) are multiplied by, learnt from the GPS's returns after
    /// gaps, and how many returns they rest on (`engine::sigma::GapCalibration`).
    pub fn sigma_scales(&self) -> ([f64; super::sigma::GROWTH_TERMS], u64) {
        self.holdover.sigma_scales()
    }

    /// The last return of the GPS after a gap that calibrated them: the time the GPS came back,
    /// and how far the hold-over estimate was then off the GPS correction `RETURN_CHECK`
    /// later, degrees (estimate − GPS).
    pub fn last_return(&self) -> Option<(Micros, f64)> {
        self.holdover.last_return()
    }
}

#[cfg(test)]
mod tests {
    use super::smoothing_weight;

    #[test]
    fn smoothing_weight_is_one_minus_exp() {
        for k in 0..=2000 {
            let x = k as f64 * 1e-4; // 0 to 0.2, both sides of the series' range
            let want = -(-x).exp_m1();
            let got = smoothing_weight(x);
            assert!((got - want).abs() <= 3e-11, "{x}: {got} {want}");
        }
        assert_eq!(smoothing_weight(0.0), 0.0);
        assert!((smoothing_weight(30.0) - 1.0).abs() < 1e-12);
    }
}
