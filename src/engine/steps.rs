//! Steps and fits: the pairs of each step (a fixed stretch of time, a minute by default) reduced
//! to one observation of the correction at one heading, and the error model refitted over the
//! good steps of the fit window. A run of steps far from the model is a change of the gyro's
//! curve, after which the fit starts again from the run alone.

use super::fit::{fit, fit_auto, Coverage, StepObs};
use super::model::{ErrorModel, Form};
use super::params::{Correction, ModelForm};
use super::robust::robust_mean;
use super::tally::Tally;
use super::{Anchor, FitRecord, Source};
use crate::angle::CircularMean;
use crate::time::{day_of, Micros};
use std::collections::VecDeque;

/// A step whose paired headings spread wider than this (mean resultant length below) does not
/// feed the fit: its mean heading does not say where on the curve it was.
const FIT_MIN_RESULTANT: f64 = 0.99;
/// Fit history kept in the state (one per UTC day).
pub(super) const FIT_HISTORY: usize = 400;
/// Pairs held for a step's robust mean (a step of 15 min at 20 Hz fits).
const STEP_PAIRS_MAX: usize = 20_000;
/// Closed steps held for a caller that records them (`fit`, `report`).
const STEP_LOG_MAX: usize = 4096;

/// A closed step, for `gyrofix fit` and reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    pub start: Micros,
    pub end: Micros,
    /// Circular mean of the gyro over the step.
    pub gyro_heading: Option<f64>,
    /// Circular mean of the gyro at the good pairs.
    pub pair_heading: Option<f64>,
    pub pairs: usize,
    /// The robust mean a-ghdg when the step is good.
    pub observed: Option<f64>,
    /// Whether it fed the model fit.
    pub fitted: bool,
    /// What the engine carries at the step's end.
    pub correction: Option<f64>,
    pub source: Source,
    pub latitude: Option<f64>,
}

/// When the model stands at each heading, for the hold-over's σ: the error model's fit is a
/// linear function of the steps' corrections, so the same fit of their times is the time the
/// model at a heading is as of. A drift since then is in the model's share of an estimate,
/// not only in the GPS anchor's (on a box the steps at 090° can be hours older than the last
/// GPS value at 000°). The fit's time origin and the fit of the times (hours from it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct StandsAt(Option<(Micros, ErrorModel)>);

impl StandsAt {
    /// How old at `t`, hours, the model's data are at the heading whose cosine is `cos_h`.
    pub(super) fn age_h(&self, t: Micros, cos_h: f64) -> Option<f64> {
        let (t0, m) = self.0?;
        Some(((t - t0) as f64 / 3.6e9 - m.value_unit(cos_h)).max(0.0))
    }
}

/// What the hold-over leans on of the curve, read afresh at each sentence: the usable model,
/// its error where it stands in for data, and when it stands at each heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ModelView {
    pub(super) model: Option<ErrorModel>,
    pub(super) sd: f64,
    pub(super) stands_at: StandsAt,
}

/// The step open now: its pairs and mean headings so far.
pub(super) struct StepAcc {
    index: i64,
    /// Where the step ends: a time before it is in the step (or jitter behind it).
    pub(super) end: Micros,
    pairs: Vec<f64>,
    pair_heading: CircularMean,
    pub(super) gyro_heading: CircularMean,
}

impl StepAcc {
    /// The step of length `len` that `index` counts from the epoch.
    pub(super) fn new(index: i64, len: Micros) -> Self {
        StepAcc {
            index,
            end: index.saturating_add(1).saturating_mul(len),
            pairs: Vec::new(),
            pair_heading: CircularMean::default(),
            gyro_heading: CircularMean::default(),
        }
    }

    /// Starts the step `index` in place, keeping the pairs' allocation.
    pub(super) fn reset(&mut self, index: i64, len: Micros) {
        self.index = index;
        self.end = index.saturating_add(1).saturating_mul(len);
        self.pairs.clear();
        self.pair_heading = CircularMean::default();
        self.gyro_heading = CircularMean::default();
    }

    /// Adds an accepted pair's a-ghdg and the unit vector of its gyro heading.
    pub(super) fn add_pair(&mut self, a: f64, unit: (f64, f64)) {
        if self.pairs.len() < STEP_PAIRS_MAX {
            self.pairs.push(a);
            self.pair_heading.add_unit(unit);
        }
    }

    /// The step's robust mean a-ghdg when it has `min_pairs`, and its observation for the fit
    /// when its headings are also close enough together to say where on the curve it was.
    pub(super) fn observe(&self, len: Micros, min_pairs: u32) -> (Option<f64>, Option<StepObs>) {
        if self.pairs.len() < min_pairs as usize {
            return (None, None);
        }
        let mut v = self.pairs.clone();
        match (robust_mean(&mut v, 0.2), self.pair_heading.mean()) {
            (Some((mean, _, _)), Some(h)) => {
                let obs = (self.pair_heading.resultant() >= FIT_MIN_RESULTANT).then_some(StepObs {
                    t: self.index * len + len / 2,
                    heading: h,
                    correction: mean,
                });
                (Some(mean), obs)
            }
            _ => (None, None),
        }
    }
}

/// The open step and, for a caller that asks, the closed ones.
pub(super) struct Steps {
    pub(super) open: Option<StepAcc>,
    /// Step length.
    pub(super) len: Micros,
    /// Closed steps, kept only when [`Engine::record_steps`](super::Engine::record_steps) asked.
    pub(super) log: Option<Vec<StepRecord>>,
}

impl Steps {
    /// Logs the closed step `acc` (when steps are recorded), with what it observed, whether it
    /// fed the fit, the anchor at its end and the latest latitude.
    pub(super) fn log(
        &mut self,
        acc: &StepAcc,
        observed: Option<f64>,
        fitted: bool,
        anchor: Option<Anchor>,
        latitude: Option<f64>,
    ) {
        let Some(log) = self.log.as_mut() else {
            return;
        };
        let start = acc.index * self.len;
        let rec = StepRecord {
            start,
            end: start + self.len,
            gyro_heading: acc.gyro_heading.mean(),
            pair_heading: acc.pair_heading.mean(),
            pairs: acc.pairs.len(),
            observed,
            fitted,
            correction: anchor.map(|a| a.correction),
            source: anchor.map_or(Source::None, |a| a.source),
            latitude,
        };
        if log.len() >= STEP_LOG_MAX {
            log.remove(0);
        }
        log.push(rec);
    }
}

/// The error model and the good steps it is fitted to.
pub(super) struct Curve {
    /// The latest model, fitted or configured; see [`Curve::usable`] for whether it predicts.
    pub(super) latest: Option<ErrorModel>,
    /// Whether Θm and Θi have each been set by the data or the configuration. Until both have,
    /// the model is not used to predict: a flat stand-in for a parameter nobody has seen would
    /// be worse than holding the last GPS value.
    pub(super) known: (bool, bool),
    /// RMS of the last fit once it had steps enough to say.
    model_rms: Option<f64>,
    pub(super) form: Form,
    pub(super) fits: VecDeque<FitRecord>,
    pub(super) fitted_at: Option<Micros>,
    /// The good steps of the fit window.
    pub(super) steps: VecDeque<StepObs>,
    /// The current run of good steps far from the model.
    pub(super) change_run: Vec<StepObs>,
    /// When the model stands at each heading: the last fit applied to its steps' times.
    pub(super) stands_at: StandsAt,
    coverage: Coverage,
}

impl Curve {
    /// The curve the configuration gives: a form, and Θm and Θi where set.
    pub(super) fn new(c: &Correction) -> Self {
        let form = match c.model {
            ModelForm::Sin => Form::Sin,
            ModelForm::Cos | ModelForm::Auto => Form::Cos,
        };
        let latest = match (c.theta_m, c.theta_i) {
            (Some(m), Some(i)) => Some(ErrorModel {
                form,
                theta_m: m,
                theta_i: i,
            }),
            (Some(v), None) | (None, Some(v)) => Some(ErrorModel {
                form,
                theta_m: v,
                theta_i: v,
            }),
            (None, None) => None,
        };
        Curve {
            latest,
            // One parameter given makes a flat stand-in for the other, a prior for the fit, but
            // no model to predict with until the data have set the other.
            known: (c.theta_m.is_some(), c.theta_i.is_some()),
            model_rms: None,
            form,
            fits: VecDeque::new(),
            fitted_at: None,
            steps: VecDeque::new(),
            change_run: Vec::new(),
            stands_at: StandsAt::default(),
            coverage: Coverage {
                within: c.coverage,
                steps: c.coverage_steps,
            },
        }
    }

    /// The model to predict with: the latest, once both its parameters are known.
    pub(super) fn usable(&self) -> Option<ErrorModel> {
        self.latest.filter(|_| self.known.0 && self.known.1)
    }

    /// The model's error where it stands in for data: the fit's RMS once known, else
    /// `configured`; never below 0.05°.
    fn model_sd(&self, configured: f64) -> f64 {
        self.model_rms.unwrap_or(configured).max(0.05)
    }

    /// What the hold-over leans on now; `configured_sd`, the model's error before a fit says.
    pub(super) fn view(&self, configured_sd: f64) -> ModelView {
        ModelView {
            model: self.usable(),
            sd: self.model_sd(configured_sd),
            stands_at: self.stands_at,
        }
    }

    /// After a gyro restart: fit only from steps after it; what the configuration fixes stays
    /// known.
    pub(super) fn restart(&mut self, c: &Correction) {
        self.steps.clear();
        self.change_run.clear();
        self.known = (c.theta_m.is_some(), c.theta_i.is_some());
    }

    /// Moves the steps' times by `d` (the clock was stepped by `d`), so that they keep their
    /// true age in the fit window.
    pub(super) fn shift_steps(&mut self, d: Micros) {
        for s in self.steps.iter_mut().chain(self.change_run.iter_mut()) {
            s.t = s.t.saturating_add(d);
        }
        if let Some((t0, _)) = self.stands_at.0.as_mut() {
            *t0 = t0.saturating_add(d);
        }
    }

    /// Takes a good step into the fit window and refits. `if_settling`: its correction as a
    /// slow settling not yet chosen would have shown it (`Settling::step`).
    pub(super) fn good_step(
        &mut self,
        obs: StepObs,
        if_settling: Option<f64>,
        c: &Correction,
        tally: &mut Tally,
    ) {
        // A run of steps far from the model is a change of the gyro's curve (the paper's power
        // failure, day 334 → 335): fit from the run alone from then on. A step the settling
        // explains is not far from it.
        if let Some(m) = self.usable() {
            let model = m.value(obs.heading);
            let off = (obs.correction - model).abs();
            let off = if_settling.map_or(off, |y| off.min((y - model).abs()));
            if off > c.change_threshold {
                self.change_run.push(obs);
            } else {
                self.change_run.clear();
            }
            if self.change_run.len() >= c.change_steps {
                // A new curve: what the old one said about headings not sailed since is void,
                // so hold the data there until the new steps cover them.
                tally.reject("curve change");
                self.known = (false, false);
                self.steps.clear();
                self.steps.extend(self.change_run.drain(..));
            } else {
                self.steps.push_back(obs);
            }
        } else {
            self.steps.push_back(obs);
        }
        let horizon = obs.t - c.fit_window;
        while self.steps.front().is_some_and(|s| s.t < horizon) {
            self.steps.pop_front();
        }
        self.refit(obs.t, c, tally);
    }

    fn refit(&mut self, t: Micros, c: &Correction, tally: &mut Tally) {
        if self.steps.len() < self.coverage.steps {
            return;
        }
        let steps = self.steps.make_contiguous();
        let result = match c.model {
            ModelForm::Auto => fit_auto(steps, self.form, self.latest, self.coverage),
            ModelForm::Cos => fit(steps, Form::Cos, self.latest, self.coverage),
            ModelForm::Sin => fit(steps, Form::Sin, self.latest, self.coverage),
        };
        let Some(f) = result else { return };
        let bound = c.max_correction;
        if !(f.model.theta_m.abs() <= bound && f.model.theta_i.abs() <= bound) {
            return tally.reject("fit out of bounds");
        }
        self.form = f.model.form;
        self.latest = Some(f.model);
        // The same fit of the steps' times (hours before the last) says when the model stands.
        let times: Vec<StepObs> = steps
            .iter()
            .map(|s| StepObs {
                correction: (s.t - t) as f64 / 3.6e9,
                ..*s
            })
            .collect();
        self.stands_at =
            StandsAt(fit(&times, f.model.form, None, self.coverage).map(|ft| (t, ft.model)));
        self.known.0 |= f.m_fitted;
        self.known.1 |= f.i_fitted;
        self.model_rms = (f.steps >= 2 * self.coverage.steps).then_some(f.rms);
        self.fitted_at = Some(t);
        let rec = FitRecord { at: t, fit: f };
        match self.fits.back_mut() {
            Some(last) if day_of(last.at) == day_of(t) => *last = rec,
            _ => {
                if self.fits.len() >= FIT_HISTORY {
                    self.fits.pop_front();
                }
                self.fits.push_back(rec);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: Micros = 3_600_000_000;

    #[test]
    fn the_model_stands_at_its_steps_times_fitted_as_the_corrections_are() {
        // Two hours of steps at 000°, then two at 180°, a minute apart: Θm comes from the first
        // leg and Θi from the second, so at 5 h the model at 000° is as of the first leg's
        // middle, 4 h old, at 180° as of the second's, 2 h old, and at 090° (a cosine form's
        // |cos 45°| = 0.71 of Θm) in between.
        let c = Correction::default();
        let mut curve = Curve::new(&c);
        let mut tally = Tally::default();
        for i in 0..240 {
            let t = i * 60_000_000;
            let heading = if i < 120 { 0.0 } else { 180.0 };
            curve.good_step(
                StepObs {
                    t,
                    heading,
                    correction: -1.0,
                },
                None,
                &c,
                &mut tally,
            );
        }
        let at = |h: f64| curve.stands_at.age_h(5 * H, h.to_radians().cos()).unwrap();
        assert!((at(0.0) - 4.0).abs() < 0.02, "{}", at(0.0));
        assert!((at(180.0) - 2.0).abs() < 0.02, "{}", at(180.0));
        let w = 0.5f64.sqrt();
        let want = w * 4.0 + (1.0 - w) * 2.0;
        assert!((at(90.0) - want).abs() < 0.02, "{} {want}", at(90.0));
        // The clock stepped forward an hour: the same steps, the same ages on the new clock.
        curve.shift_steps(H);
        let moved = curve.stands_at.age_h(6 * H, 1.0).unwrap();
        assert!((moved - 4.0).abs() < 0.02, "{moved}");
        assert_eq!(StandsAt::default().age_h(H, 1.0), None);
    }
}
