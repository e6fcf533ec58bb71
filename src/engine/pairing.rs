//! The engine's attitude path: each attitude line screened and queued, each record paired with
//! the gyro at the lag once the gyro has passed its instant, and the records the lag estimator
//! can judge fed to it; every time tag on the line measures the receiver's latency
//! (`latency.rs`). Split from `core.rs`, which dispatches the lines and answers the gyro.

use super::core::{Engine, Welford};
use super::fifo::Fifo;
use super::lag::LagEstimator;
use super::latency::Latency;
use super::screen::{attitude_heading, screen};
use super::{Anchor, Input, Source};
use crate::angle::diff;
use crate::sentence::Sentence;
use crate::time::Micros;

/// Attitude records waiting for the gyro to reach their paired instant.
const PENDING_MAX: usize = 512;

/// Attitude records waiting for the gyro, and the lag they are paired at.
pub(super) struct Pairing {
    pub(super) pending: Fifo<(Micros, f64)>,
    /// The same records, for the lag estimator, which looks further ahead.
    pub(super) lag_pending: Fifo<(Micros, f64)>,
    pub(super) lag: LagEstimator,
    /// The configured lag, seconds, when it is not estimated.
    pub(super) fixed_lag: Option<f64>,
    /// `lag_s()` in whole microseconds, worked out again only when the estimate changes.
    pub(super) lag_us: (f64, Micros),
    /// The attitude receiver's own latency, from the time tags on its line.
    pub(super) latency: Latency,
}

impl Engine {
    pub(super) fn ignored_attitude(&mut self) {
        self.stats.ignored += 1;
        self.stats.attitude_ignored += 1;
    }

    pub(super) fn on_attitude(&mut self, t: Micros, s: &Sentence) {
        // Before any screening: a record flagged or out of format still tells when it was sent.
        self.pairing.latency.observe(t, s);
        match s {
            Sentence::Navigation(n) => {
                self.on_navigation(*n);
                return;
            }
            Sentence::SeapathQuality(q) => {
                self.gate.report(t, *q);
                self.ignored_attitude();
                return;
            }
            _ => {}
        }
        let Some((heading, family)) = attitude_heading(s) else {
            self.ignored_attitude();
            return;
        };
        if !family.allowed(self.params.attitude_format) {
            self.tally.reject_line(Input::Attitude, "other format");
            return;
        }
        if self.gate.superseded(t, family) {
            self.ignored_attitude();
            return;
        }
        let gate = self.gate.current(t);
        if self.gate.stale(gate, s) {
            self.tally.reject_line(Input::Attitude, "quality stale");
            return;
        }
        let reasons = screen(s, &self.params.screening, gate.as_ref());
        if !reasons.is_empty() {
            for n in reasons.names() {
                self.tally.reject_line(Input::Attitude, n);
            }
            return;
        }
        self.stats.attitude_records += 1;
        self.advance(t);
        self.lead_sample(t, heading);
        let p = &mut self.pairing;
        if p.pending.len() >= PENDING_MAX {
            p.pending.pop_front();
            self.tally.reject("no gyro");
        }
        p.pending.push_back((t, heading));
        if p.fixed_lag.is_none() {
            if p.lag_pending.len() >= PENDING_MAX {
                p.lag_pending.pop_front();
            }
            p.lag_pending.push_back((t, heading));
        }
        // With a negative lag the gyro may already be there.
        if let Some(newest) = self.gyro.newest() {
            self.process_pending(newest);
        }
    }

    /// A screened GPS heading, on arrival, for the lead (`lead.rs`): at its true instant and
    /// in the gyro's frame, while the GPS window has a correction to put it there.
    fn lead_sample(&mut self, t: Micros, heading: f64) {
        if !self.gps_fresh(t) {
            return;
        }
        let Some((c, _)) = self.window.correction() else {
            return;
        };
        let t_true = self.true_instant(t);
        let lag = self.lag_behind_real_time_s();
        let h = heading - self.applied_speed_term() - c;
        self.lead.gps(t, t_true, h, lag);
    }

    /// Pairs the records the gyro has now passed (at `gyro_newest`), and feeds the lag
    /// estimator those it can judge.
    pub(super) fn process_pending(&mut self, gyro_newest: Micros) {
        let lag_s = self.lag_s();
        if lag_s.to_bits() != self.pairing.lag_us.0.to_bits() {
            self.pairing.lag_us = (lag_s, (lag_s * 1e6).round() as Micros);
        }
        let lag_us = self.pairing.lag_us.1;
        while let Some(&(ta, g)) = self.pairing.pending.front() {
            if ta + lag_us > gyro_newest {
                break;
            }
            self.pairing.pending.pop_front();
            self.pair(ta, ta + lag_us, g);
        }
        let reach = self.pairing.lag.reach();
        let max_gap = self.params.screening.max_gyro_gap;
        while let Some(&(ta, g)) = self.pairing.lag_pending.front() {
            if ta + reach > gyro_newest {
                break;
            }
            self.pairing.lag_pending.pop_front();
            if self.pairing.lag.wants(ta) && self.lag_plausible(ta, g) {
                self.pairing.lag.update(ta, g, &self.gyro, max_gap);
            }
        }
    }

    /// Pairs the GPS heading of `t_att` with the gyro at `t_gyro`; a pair that passes the
    /// screens feeds the outlier reference, the step and the GPS window, and sets the anchor.
    pub(super) fn pair(&mut self, t_att: Micros, t_gyro: Micros, gps: f64) {
        let s = &self.params.screening;
        let gyro_h = match self.gyro.at(t_gyro, s.max_gyro_gap) {
            Ok(h) => h,
            Err(m) => return self.tally.reject(m.as_str()),
        };
        if self
            .gyro
            .rate(t_gyro)
            .is_some_and(|r| r.abs() > s.max_turn_rate)
        {
            return self.tally.reject("turn rate");
        }
        self.stats.pairs += 1;
        let Some(a) = self.a_ghdg(gps, gyro_h) else {
            return self.tally.reject("too large");
        };
        let last_pair = self.window.last_pair;
        let limit = self.params.screening.outlier;
        if !self
            .outliers
            .judge(t_att, a, last_pair, limit, &mut self.tally)
        {
            return;
        }
        self.stats.pairs_accepted += 1;
        let Welford(n, mean, m2) = &mut self.welford;
        *n += 1;
        let d = a - *mean;
        *mean += d / *n as f64;
        *m2 += d * (a - *mean);
        // Once for the step's mean heading and the window's.
        let unit = gyro_h.to_radians().sin_cos();
        if let Some(acc) = self.steps.open.as_mut() {
            acc.add_pair(a, unit);
        }
        self.window.set_model(self.curve.usable());
        self.window.push(t_att, a, unit);
        if let Some((c, _)) = self.window.correction() {
            let (sums, unit) = self.window.heading();
            // The σ of the plain mean the anchor holds: the hold-over's starts from it
            // (`engine::sigma`), with a late gyro's row part as the gap's own lead leaves it.
            let measured = self.measured_row_var(self.lag_behind_real_time_s(), true);
            let sigma = self
                .window
                .sigma(None, self.params.uncertainty.gps_sd, measured);
            self.holdover.set_gps_anchor(
                Anchor {
                    correction: c,
                    heading: f64::NAN, // from `sums` when asked for: `Holdover::anchor`
                    source: Source::Gps,
                    gps_time: t_att,
                    data_weight: 1.0,
                    gps_sigma: sigma,
                },
                unit,
                sums,
            );
        }
    }

    /// a-ghdg of a GPS heading against the gyro's, less the applied speed error; `None` when it
    /// is beyond `max_correction` (or NaN): no gyro is off by that much.
    pub(super) fn a_ghdg(&self, gps: f64, gyro: f64) -> Option<f64> {
        let a = diff(gps, gyro) - self.applied_speed_term();
        (a.abs() <= self.params.correction.max_correction).then_some(a)
    }

    /// Whether the attitude record `(t, gps)` may feed the lag estimator: its a-ghdg at the
    /// current lag passes the screens that pairing applies, widened by what a wrong lag makes
    /// of the gyro's turning (the lag is what is being found). One record tens of degrees off
    /// would otherwise dominate the correlation's sums for their whole decay time.
    pub(super) fn lag_plausible(&self, t: Micros, gps: f64) -> bool {
        let at = t + self.pairing.lag_us.1;
        let Ok(h) = self.gyro.at(at, self.params.screening.max_gyro_gap) else {
            return true; // the estimator sees the gap itself
        };
        let Some(a) = self.a_ghdg(gps, h) else {
            return false;
        };
        let slack = self.gyro.rate(at).map_or(0.0, f64::abs) * self.params.correction.lag_max_s;
        self.outliers
            .median_at(t, self.window.last_pair)
            .is_none_or(|m| (a - m).abs() <= self.params.screening.outlier + slack)
    }
}
