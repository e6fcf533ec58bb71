//! The gyro's settling after a turn: how slowly its heading-dependent error reaches the model's
//! value at a new heading, learnt from the turns made with GPS present, and the relaxed model
//! the hold-over correction follows inside GPS gaps.
//!
//! A gyrocompass's error after a course change takes minutes to reach its new value; the
//! paper's estimator carries that memory in its 15-min steps, while a real-time estimate that
//! moves to `model(h)` at once is wrong by the unsettled part until the gyro catches up. With a
//! time constant τ the error's curve term follows
//!
//! `m' = (model(h) − m) / τ`
//!
//! solved exactly for a target held between updates. Inside a gap the correction is then
//! `anchor + m(t) − m(t_anchor)` (`holdover.rs`): the last GPS value moved by as much as the
//! gyro has settled since, not by the whole change of the model.
//!
//! The relaxation is linear, so it is run on the model's weights rather than its value: with
//! `model(h) = Θi + (Θm − Θi)·w(h)`, m is the model at the relaxed weight w̃. A refit of Θm and
//! Θi then needs no new history, and each candidate τ can be scored without a model at all.
//!
//! Learning τ (`settling = "auto"`): a bank of candidates ([`CANDIDATES_S`], 0 to 40 min) each
//! relaxes the weight of both forms over the closed steps (every step, at its mean gyro
//! heading, so that a turn inside a gap counts too). Over the good steps of the fit window,
//! the changes of each candidate's relaxed weight over 5, 15 and 30 steps are fitted to the
//! changes of the observed correction by least squares (the slope is Θm − Θi), in the form of
//! the engine's model; its score is the sum of squared residuals. Changes, as a gap uses the
//! model, and because a slow candidate's smooth weights fitted to values took up the drift of
//! an on-time gyro and were chosen for it. τ = 0 stays in use until another candidate halves
//! its score, with two hours of good steps in the window, so a gyro that settles at once is
//! corrected as before. A τ in use moves to a neighbouring candidate that scores 20 % better
//! (refined by a parabola through its neighbours' scores in log τ), and to any other, τ = 0
//! included, only when that one halves its score (`Settling::choose`). While a
//! slower τ is in use, each good step goes to the model's fit as the gyro would have shown it
//! settled (`observed + model(h) − m`), so that the turns' transients do not bend the curve
//! nor look like a change of it; before one is chosen, the change check also takes the step as
//! the slow candidate the scores favour would have shown it (`Stepped::if_favoured`). Pure and
//! deterministic: driven by the step and sentence times.

use super::fit::StepObs;
use super::model::{ErrorModel, Form};
use super::params::{Params, Settling as Mode};
use crate::time::Micros;
use std::collections::VecDeque;

/// The candidate time constants, seconds: at once, then 1 to 40 minutes.
pub const CANDIDATES_S: [f64; 7] = [0.0, 60.0, 120.0, 300.0, 600.0, 1200.0, 2400.0];
const N: usize = CANDIDATES_S.len();
/// Good steps in the window before anything but τ = 0 may be chosen.
const MIN_ROWS: usize = 120;
/// A candidate must bring the score of τ = 0 down by this factor to be chosen.
const CLEAR: f64 = 0.5;
/// A neighbour of the τ in use must bring its score down by this factor to move it.
const NUDGE: f64 = 0.8;
/// Good steps held for scoring, at most (the fit window's, at one a minute for 12 h).
const ROWS_MAX: usize = 720;

/// The weight of Θm at the heading whose cosine is `cos_h`, for the cos and the sin form.
#[inline]
fn weights_unit(cos_h: f64) -> [f64; 2] {
    let half = |x: f64| (0.5 * x).max(0.0).sqrt();
    [half(1.0 + cos_h), 1.0 - half(1.0 - cos_h)]
}

fn weights(h: f64) -> [f64; 2] {
    [Form::Cos.weights(h).0, Form::Sin.weights(h).0]
}

fn form_index(f: Form) -> usize {
    match f {
        Form::Cos => 0,
        Form::Sin => 1,
    }
}

/// `model` at the weight `w` of Θm.
fn at_weight(model: &ErrorModel, w: f64) -> f64 {
    model.theta_i + (model.theta_m - model.theta_i) * w
}

/// One good step: its time, observed correction, and each candidate's mean relaxed weights.
#[derive(Clone, Debug, PartialEq)]
struct Row {
    end: Micros,
    observed: f64,
    w: [[f64; 2]; N],
}

/// The learnt settling and the relaxed model followed on every gyro sentence.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Settling {
    /// Each candidate's relaxed weights (cos, sin) at the last step's end.
    bank: [Option<[f64; 2]>; N],
    /// The relaxed weights at the last step's end for the τ in use, when it is not 0.
    in_use: Option<[f64; 2]>,
    rows: VecDeque<Row>,
    /// End of the last step the bank ran over.
    last_step: Option<Micros>,
    /// The candidates' scores at the last choice.
    scores: [f64; N],
    /// The τ learnt, seconds (0: at once).
    learnt_s: f64,
    /// The τ the relaxed weights follow now, seconds.
    tau_s: f64,
    /// The relaxed weights at `w_t`, and the model now at them, while `tau_s` > 0.
    w: Option<[f64; 2]>,
    w_t: Micros,
    m: Option<f64>,
    /// `e^(−dt/τ)` for the last interval and τ: a gyro sends at a fixed rate.
    decay: (Micros, f64, f64),
}

/// `e^(−dt/τ)`, 0 for τ = 0 (settled at once).
fn decay(dt_s: f64, tau_s: f64) -> f64 {
    if tau_s > 0.0 {
        (-dt_s / tau_s).exp()
    } else {
        0.0
    }
}

/// Relaxes `w0` over a step of `len` seconds towards `target` with `tau`: the mean over the
/// step and the value at its end (`None`: settled, the target).
fn relax_step(w0: Option<[f64; 2]>, target: [f64; 2], len: f64, tau: f64) -> ([f64; 2], [f64; 2]) {
    match w0 {
        Some(w0) if tau > 0.0 => {
            let a = decay(len, tau);
            let f = tau / len * (1.0 - a);
            let mut mean = target;
            let mut end = target;
            for i in 0..2 {
                mean[i] += (w0[i] - target[i]) * f;
                end[i] += (w0[i] - target[i]) * a;
            }
            (mean, end)
        }
        _ => (target, target),
    }
}

/// The observed correction of `o` as the gyro would have shown it settled, its error's curve
/// term having been at the relaxed weights `mean` over the step instead of at `o`'s heading.
fn settled_at(o: &StepObs, m: &ErrorModel, mean: [f64; 2]) -> f64 {
    let i = form_index(m.form);
    o.correction + (m.theta_m - m.theta_i) * (weights(o.heading)[i] - mean[i])
}

/// A closed step, for the model's fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Stepped {
    /// The good step's observation for the fit: as observed, or, while a slower τ is in use
    /// and the model is known, as the gyro would have shown it settled.
    pub fit: Option<StepObs>,
    /// While τ = 0 is in use: the observed correction as the slow candidate the scores favour
    /// would have shown it settled. A turn's transient, before τ is clear enough to be chosen,
    /// is then not taken for a change of the gyro's curve (`steps.rs`).
    pub if_favoured: Option<f64>,
}

impl Stepped {
    fn as_observed(fit: Option<StepObs>) -> Self {
        Stepped {
            fit,
            if_favoured: None,
        }
    }
}

/// Lags, in good steps, over which the candidates' predicted changes are scored.
const LAGS: [usize; 3] = [5, 15, 30];

/// A candidate's score: the sum of squared residuals of the observed correction's changes
/// over [`LAGS`] fitted to the changes of its relaxed weight and to a drift whose rate moves
/// linearly over the window (the same two drift columns for every candidate). Changes, not
/// values, because that is what a gap asks of it (the last GPS value moved by the model's
/// change since), and because a slow drift of the gyro's error, which a slow candidate's
/// smooth weights can mimic over hours, barely moves in half an hour. The drift columns take
/// what it does move: on long legs without turns a slow candidate's tail would otherwise fit
/// the diurnal term's rise, and τ creep up.
fn change_sse(rows: &VecDeque<Row>, k: usize, form: usize, step: Micros) -> f64 {
    // Normal equations of [dw, dt, dt·mid] against the change of correction; hours from the
    // newest row, for conditioning.
    let t_ref = rows.back().map_or(0, |r| r.end);
    let hours = |t: Micros| (t - t_ref) as f64 / 3.6e9;
    let mut xx = [[0.0; 3]; 3];
    let mut xy = [0.0; 3];
    let mut syy = 0.0;
    for lag in LAGS {
        let span = 2 * step * lag as Micros;
        for (a, b) in rows.iter().zip(rows.iter().skip(lag)) {
            if b.end - a.end > span {
                continue;
            }
            let dt = hours(b.end) - hours(a.end);
            let mid = 0.5 * (hours(b.end) + hours(a.end));
            let x = [b.w[k][form] - a.w[k][form], dt, dt * mid];
            let dy = b.observed - a.observed;
            for i in 0..3 {
                xy[i] += x[i] * dy;
                for j in 0..3 {
                    xx[i][j] += x[i] * x[j];
                }
            }
            syy += dy * dy;
        }
    }
    (syy - explained(xx, xy)).max(0.0)
}

/// `b·β` for the least-squares `β` of the normal equations `A β = b`: the sum of squares the
/// fit explains. A column with nothing in it (a candidate's weight that never moved) is left
/// out; a singular system explains nothing.
fn explained(a: [[f64; 3]; 3], b: [f64; 3]) -> f64 {
    let keep = std::array::from_fn(|i| a[i][i] > 1e-12);
    super::normal::solve(&a, &b, keep)
        .map_or(0.0, |beta| beta.iter().zip(&b).map(|(x, y)| x * y).sum())
}

impl Settling {
    /// The τ in use, seconds: the configured one, or the learnt one with `auto`.
    pub(super) fn tau_s(&self, p: &Params) -> f64 {
        match p.correction.settling {
            Mode::Auto => self.learnt_s,
            Mode::Off => 0.0,
            Mode::Fixed(s) => s.max(0.0),
        }
    }

    /// The τ learnt so far, seconds (0 until a slower settling is clearly seen).
    pub(super) fn learnt_s(&self) -> f64 {
        self.learnt_s
    }

    /// Starts from a saved τ (a restart): in use until the bank has seen enough to choose.
    pub(super) fn seed(&mut self, tau_s: f64) {
        self.learnt_s = tau_s;
    }

    /// The relaxed model now, while the gyro is taken to settle slowly (`None` at once).
    pub(super) fn value(&self) -> Option<f64> {
        self.m
    }

    /// The relaxed weights now (cos, sin form), while the gyro is taken to settle slowly.
    pub(super) fn weights(&self) -> Option<[f64; 2]> {
        self.m.and(self.w)
    }

    /// How far `model` has moved between the relaxed weights `then` and now: the model's
    /// settling since, with the model as it is now (a refit in between changes both ends).
    pub(super) fn moved_since(&self, then: [f64; 2], model: &ErrorModel) -> Option<f64> {
        let now = self.weights()?;
        let i = form_index(model.form);
        Some((model.theta_m - model.theta_i) * (now[i] - then[i]))
    }

    /// One gyro sentence at `t` at the heading whose cosine is `cos_h`: the relaxed weights
    /// move towards those of that heading, and the model is taken at them. Nothing to do while
    /// the gyro settles at once.
    pub(super) fn follow(&mut self, t: Micros, cos_h: f64, model: Option<ErrorModel>, p: &Params) {
        let tau = self.tau_s(p);
        let Some(model) = model.filter(|_| tau > 0.0) else {
            self.m = None;
            self.tau_s = 0.0;
            return;
        };
        let target = weights_unit(cos_h);
        if tau != self.tau_s {
            // A new τ: start from the candidate nearest it, which has run over the steps (up to
            // a step ago).
            self.tau_s = tau;
            self.w = self.in_use.or(self.bank[self.nearest(tau)]).or(self.w);
            self.w_t = t;
        }
        let dt = t - self.w_t;
        self.w_t = t;
        let w = match self.w {
            // A silence as long as a gyro restart, or the clock stepped back: settled afresh.
            Some(w) if dt >= 0 && dt < p.correction.restart_gap => {
                let a = if self.decay.0 == dt && self.decay.1 == tau {
                    self.decay.2
                } else {
                    let a = decay(dt as f64 * 1e-6, tau);
                    self.decay = (dt, tau, a);
                    a
                };
                [
                    target[0] + (w[0] - target[0]) * a,
                    target[1] + (w[1] - target[1]) * a,
                ]
            }
            _ => target,
        };
        self.w = Some(w);
        self.m = Some(at_weight(&model, w[form_index(model.form)]));
    }

    fn nearest(&self, tau: f64) -> usize {
        let d = |i: usize| (CANDIDATES_S[i].max(1.0).ln() - tau.max(1.0).ln()).abs();
        (0..N).min_by(|&a, &b| d(a).total_cmp(&d(b))).unwrap_or(0)
    }

    /// A step has closed at `end`: each candidate (and the τ in use) relaxes over it towards
    /// the weights of the step's mean gyro heading; a good step is held for scoring, and τ is
    /// chosen again with `auto`. Returns the observation for the model's fit ([`Stepped`]).
    pub(super) fn step(
        &mut self,
        end: Micros,
        gyro_heading: Option<f64>,
        obs: Option<StepObs>,
        model: Option<ErrorModel>,
        p: &Params,
    ) -> Stepped {
        let c = &p.correction;
        let len = (c.step as f64 * 1e-6).max(1e-3);
        let contiguous = self
            .last_step
            .is_some_and(|l| end > l && end - l < c.restart_gap);
        self.last_step = Some(end);
        if !contiguous {
            self.bank = [None; N];
            self.in_use = None;
        }
        let Some(h) = gyro_heading else {
            return Stepped::as_observed(obs);
        };
        let target = weights(h);
        let tau_in_use = self.tau_s(p);
        let mut settled = obs;
        if tau_in_use > 0.0 {
            let (mean, end_w) = relax_step(self.in_use, target, len, tau_in_use);
            self.in_use = Some(end_w);
            if let (Some(o), Some(m)) = (settled.as_mut(), model) {
                o.correction = settled_at(o, &m, mean);
            }
        } else {
            self.in_use = None;
        }
        if c.settling != Mode::Auto {
            return Stepped::as_observed(settled);
        }
        let mut w = [[0.0; 2]; N];
        for (k, (state, &tau)) in self.bank.iter_mut().zip(&CANDIDATES_S).enumerate() {
            let (mean, end_w) = relax_step(*state, target, len, tau);
            *state = Some(end_w);
            w[k] = mean;
        }
        if let Some(o) = obs {
            if self.rows.capacity() == 0 {
                // The fit window's steps at once: a deque that doubles as the window fills
                // would grow the engine's heap on the day it first holds a whole window.
                let window = (c.fit_window / c.step.max(1)).max(0) as usize + 2;
                self.rows.reserve_exact(window.min(ROWS_MAX + 1));
            }
            self.rows.push_back(Row {
                end,
                observed: o.correction,
                w,
            });
        }
        let horizon = end - c.fit_window;
        while self
            .rows
            .front()
            .is_some_and(|r| r.end < horizon || self.rows.len() > ROWS_MAX)
        {
            self.rows.pop_front();
        }
        // Until the window holds enough, the τ in use is the saved one, or 0.
        if obs.is_some() && self.rows.len() >= MIN_ROWS {
            let form = form_index(model.map_or(Form::Cos, |m| m.form));
            for k in 0..N {
                self.scores[k] = change_sse(&self.rows, k, form, c.step);
            }
            self.learnt_s = self.choose();
        }
        // While τ = 0 is in use, the slow candidate the scores favour so far (not yet clearly
        // enough to be chosen) may still explain a turn's transient.
        let favoured = self.best();
        let if_favoured = match (settled, model) {
            (Some(o), Some(m)) if tau_in_use == 0.0 && favoured > 0 => {
                Some(settled_at(&o, &m, w[favoured]))
            }
            _ => None,
        };
        Stepped {
            fit: settled,
            if_favoured,
        }
    }

    /// The candidate whose score is least at the last choice (the first of equals: τ = 0 before
    /// any).
    fn best(&self) -> usize {
        let s = &self.scores;
        (0..N).fold(0, |b, i| if s[i] < s[b] { i } else { b })
    }

    /// The τ to use from the scores, given the one in use: the best candidate, refined in log τ
    /// by a parabola through its neighbours, when it is the in-use τ's nearest candidate, or one
    /// of that candidate's neighbours scoring [`NUDGE`] of it (the estimate sharpening as turns
    /// accumulate); any other candidate,
    /// τ = 0 included, only when it halves the in-use τ's score. A gyro that settles at once
    /// is thus left at once until the evidence is clear, and a learnt τ is not given up when a
    /// window without turns with GPS present says little either way.
    fn choose(&self) -> f64 {
        let s = &self.scores;
        let best = self.best();
        let current = if self.learnt_s > 0.0 {
            self.nearest(self.learnt_s)
        } else {
            0
        };
        let near =
            current > 0 && best > 0 && best.abs_diff(current) <= 1 && s[best] < NUDGE * s[current];
        if !(best == current || near || s[best] < CLEAR * s[current]) {
            return self.learnt_s;
        }
        if best == 0 {
            return 0.0;
        }
        if best == 1 || best + 1 == N {
            return CANDIDATES_S[best];
        }
        let x = |i: usize| CANDIDATES_S[i].ln();
        let (xa, xb, xc) = (x(best - 1), x(best), x(best + 1));
        let (sa, sb, sc) = (s[best - 1], s[best], s[best + 1]);
        let num = (xb - xa).powi(2) * (sb - sc) - (xb - xc).powi(2) * (sb - sa);
        let den = (xb - xa) * (sb - sc) - (xb - xc) * (sb - sa);
        if den.abs() < 1e-300 {
            return CANDIDATES_S[best];
        }
        (xb - 0.5 * num / den).clamp(xa, xc).exp()
    }
}

impl super::Engine {
    /// The settling time constant the hold-over correction follows, seconds: the configured
    /// one, or with `settling = "auto"` the one learnt from the turns so far (0: at once).
    pub fn settle_s(&self) -> f64 {
        self.holdover.settling().tau_s(&self.params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::Form;
    use crate::time::MICROS_PER_SEC;

    /// The paper's day 334 (Table 2).
    const DAY_334: ErrorModel = ErrorModel {
        form: Form::Cos,
        theta_m: -1.11,
        theta_i: -2.89,
    };

    fn params(mode: Mode) -> Params {
        let mut p = Params::default();
        p.correction.settling = mode;
        p
    }

    /// A box of legs at 180°, 090°, 000°, 090° (each `leg_min` long) observed every minute by a
    /// gyro whose error settles with `tau_s`, plus a slow 0.2° drift over the day; the bank
    /// sees every step.
    fn learn(tau_s: f64, leg_min: usize, hours: usize) -> Settling {
        let p = params(Mode::Auto);
        let mut s = Settling::default();
        let legs = [180.0, 90.0, 0.0, 90.0];
        let mut m = DAY_334.value(180.0);
        for k in 0..hours * 60 {
            let h = legs[(k / leg_min) % 4];
            let target = DAY_334.value(h);
            // The true curve term over the minute: its mean, exactly, then its value at the end.
            let a = if tau_s > 0.0 {
                (-60.0 / tau_s).exp()
            } else {
                0.0
            };
            let mean = if tau_s > 0.0 {
                target + (m - target) * tau_s / 60.0 * (1.0 - a)
            } else {
                target
            };
            m = target + (m - target) * a;
            let drift = 0.2 * (k as f64 / 1440.0 * std::f64::consts::TAU).sin();
            let end = (k as i64 + 1) * 60 * MICROS_PER_SEC;
            let obs = StepObs {
                t: end - 30 * MICROS_PER_SEC,
                heading: h,
                correction: mean + drift,
            };
            s.step(end, Some(h), Some(obs), Some(DAY_334), &p);
        }
        s
    }

    #[test]
    fn a_gyro_that_settles_at_once_is_left_at_once() {
        let s = learn(0.0, 50, 24);
        assert_eq!(s.learnt_s(), 0.0);
        // The others' scores are all worse: τ = 0 is no mere default.
        assert!(
            s.scores[1..].iter().all(|&k| k > s.scores[0]),
            "{:?}",
            s.scores
        );
    }

    #[test]
    fn the_settling_time_of_a_box_is_learnt() {
        for tau in [300.0, 600.0, 1200.0, 900.0] {
            let s = learn(tau, 50, 12);
            let got = s.learnt_s();
            assert!(
                (got / tau - 1.0).abs() < 0.2,
                "τ {tau} s: learnt {got} s, scores {:?}",
                s.scores
            );
        }
    }

    #[test]
    fn a_turn_s_transient_is_explained_by_the_favoured_settling_before_it_is_chosen() {
        // A box of a gyro settling in 10 min, its τ then set back to 0 as if not yet chosen;
        // an hour at 180°, then the first minute at 000°.
        let p = params(Mode::Auto);
        let mut s = learn(600.0, 50, 12);
        let step = |s: &mut Settling, k: i64, h: f64, correction: f64| {
            s.learnt_s = 0.0;
            let end = (12 * 60 + k + 1) * 60 * MICROS_PER_SEC;
            let obs = StepObs {
                t: end - 30 * MICROS_PER_SEC,
                heading: h,
                correction,
            };
            s.step(end, Some(h), Some(obs), Some(DAY_334), &p)
        };
        for k in 0..60 {
            step(&mut s, k, 180.0, DAY_334.value(180.0));
        }
        // The gyro's error over that minute, still near 180°'s: 1.69° off the model at 000°.
        let (at_0, at_180) = (DAY_334.value(0.0), DAY_334.value(180.0));
        let seen = at_0 + (at_180 - at_0) * 10.0 * (1.0 - (-0.1f64).exp());
        let out = step(&mut s, 60, 0.0, seen);
        assert!((out.fit.unwrap().correction - at_0).abs() > 1.6);
        let settled = out.if_favoured.expect("a slow candidate favoured");
        assert!((settled - at_0).abs() < 0.1, "{settled} {at_0}");
        // With that τ in use the fit's step is settled instead, and nothing more is offered.
        let mut chosen = learn(600.0, 50, 12);
        let end = (12 * 60 + 1) * 60 * MICROS_PER_SEC;
        let obs = StepObs {
            t: end - 30 * MICROS_PER_SEC,
            heading: 0.0,
            correction: seen,
        };
        assert!(chosen.learnt_s() > 0.0);
        let out = chosen.step(end, Some(0.0), Some(obs), Some(DAY_334), &p);
        assert_eq!(out.if_favoured, None);
    }

    #[test]
    fn nothing_is_learnt_before_two_hours_of_good_steps_nor_without_turns() {
        // An hour of half-hour legs: two turns, but not two hours of evidence yet.
        assert_eq!(learn(600.0, 30, 1).learnt_s(), 0.0);
        // A straight course for a day: every candidate is the same, and τ stays 0.
        assert_eq!(learn(600.0, 24 * 60, 24).learnt_s(), 0.0);
    }

    #[test]
    fn the_relaxed_model_reaches_63_percent_of_a_turn_in_one_time_constant() {
        let p = params(Mode::Fixed(600.0));
        let mut s = Settling::default();
        let (c0, c180) = (0.0f64.to_radians().cos(), 180.0f64.to_radians().cos());
        let at = |k: i64| k * 200_000;
        for k in 0..5 * 3600 {
            s.follow(at(k), c0, Some(DAY_334), &p);
        }
        assert!((s.value().unwrap() + 1.11).abs() < 1e-9);
        let turn = 5 * 3600;
        for k in turn..turn + 5 * 600 {
            s.follow(at(k), c180, Some(DAY_334), &p);
        }
        // 3000 intervals of 0.2 s since the last sentence at 000°: exactly τ.
        let frac = (s.value().unwrap() + 1.11) / (-2.89 + 1.11);
        assert!((frac - (1.0 - (-1.0f64).exp())).abs() < 1e-3, "{frac}");
        // Off, or at once: no relaxed model.
        for mode in [Mode::Off, Mode::Fixed(0.0), Mode::Auto] {
            let mut s = Settling::default();
            s.follow(0, c0, Some(DAY_334), &params(mode));
            assert_eq!(s.value(), None, "{mode:?}");
        }
    }
}
