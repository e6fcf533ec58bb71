//! The engine's dispatch: each line parsed and routed (attitude records to `pairing.rs`, which
//! pairs them with the gyro at the lag and feeds the GPS window and the open step), and each
//! gyro sentence answered with a corrected heading. The sub-states it drives each have their own
//! file; see `engine/mod.rs` for the contract.
//!
//! Real time, per gyro sentence (the paper post-processed; a daemon cannot wait for a step):
//! - GPS fresh (a good pair within `gps_timeout`): the mean a-ghdg of the good pairs of the last
//!   `gps_window` ([`GpsWindow`]);
//! - GPS absent: the paper's estimator from the last GPS correction towards the model
//!   ([`Holdover`]).

use super::fifo::Fifo;
use super::gate::QualityGate;
use super::gyro_track::GyroTrack;
use super::holdover::{Estimate, Holdover};
use super::lag::LagEstimator;
use super::lead::Lead;
use super::model::ErrorModel;
use super::outlier::OutlierRef;
use super::pairing::Pairing;
use super::params::{Lag, Params};
use super::speed::speed_error;
use super::steps::{Curve, ModelView, StepAcc, StepRecord, Steps};
use super::tally::Tally;
use super::window::GpsWindow;
use super::{Corrected, FitRecord, Input, Source, Stats, Status};
use crate::angle::wrap360;
use crate::sentence::{
    self, HeadingKind, Navigation, ParseOptions, Reject, SeapathQuality, Sentence,
};
use crate::time::{Micros, MICROS_PER_SEC};

/// A gyro timestamp this far behind the last one is a clock step back, not jitter (the replay's
/// merge reads raw logs by the same threshold).
pub const CLOCK_BACK: Micros = MICROS_PER_SEC;
/// Uncertainty with no correction at all: a gyro is off by 2–3°.
const NO_CORRECTION_SD: f64 = 3.0;

/// The sine and cosine of the last gyro heading: a gyro repeats its value sentence after
/// sentence (0.1° resolution at 20 Hz), and three consumers want its unit vector.
#[derive(Clone, Copy)]
struct UnitCache {
    deg: f64,
    sc: (f64, f64),
}

impl UnitCache {
    fn get(&mut self, deg: f64) -> (f64, f64) {
        if deg.to_bits() != self.deg.to_bits() {
            self.deg = deg;
            self.sc = deg.to_radians().sin_cos();
        }
        self.sc
    }
}

/// The times the engine has seen: how it tells a gyro restart and a clock step from jitter.
pub(super) struct Clock {
    pub(super) last_gyro_t: Option<Micros>,
    /// When the restored state was saved, until the first gyro line: the daemon was down since,
    /// and so, as far as the engine can tell, was the gyro.
    pub(super) restored_at: Option<Micros>,
    /// The latest time of any event.
    last_t: Micros,
}

/// Mean and variance of every accepted a-ghdg (Welford's running sums: count, mean, M2).
#[derive(Default)]
pub(super) struct Welford(pub(super) u64, pub(super) f64, pub(super) f64);

/// What the last gyro sentence was given, for [`Engine::status`].
struct LastCorrection {
    source: Source,
    correction: Option<f64>,
    uncertainty: Option<f64>,
}

/// The correction engine: one per gyro, fed every line of both inputs in time order.
pub struct Engine {
    pub(super) params: Params,
    pub(super) stats: Stats,
    pub(super) tally: Tally,
    pub(super) gyro: GyroTrack,
    unit: UnitCache,
    pub(super) clock: Clock,
    pub(super) pairing: Pairing,
    pub(super) outliers: OutlierRef,
    pub(super) window: GpsWindow,
    pub(super) gate: QualityGate,
    pub(super) steps: Steps,
    pub(super) curve: Curve,
    pub(super) holdover: Holdover,
    pub(super) lead: Lead,
    pub(super) nav: Navigation,
    /// `speed_error` of `nav`.
    pub(super) speed: Option<f64>,
    pub(super) welford: Welford,
    last: LastCorrection,
}

impl Engine {
    pub fn new(params: &Params) -> Engine {
        let c = &params.correction;
        Engine {
            stats: Stats::default(),
            tally: Tally::default(),
            gyro: GyroTrack::new(((2.0 * c.lag_max_s + 6.0) * 1e6) as Micros),
            unit: UnitCache {
                deg: f64::NAN,
                sc: (0.0, 1.0),
            },
            clock: Clock {
                last_gyro_t: None,
                restored_at: None,
                last_t: i64::MIN,
            },
            pairing: Pairing {
                pending: Fifo::with_capacity(64),
                lag_pending: Fifo::with_capacity(64),
                lag: LagEstimator::new(c.lag_max_s, 3600.0),
                fixed_lag: match c.lag {
                    Lag::Fixed(l) => Some(l),
                    Lag::Auto => None,
                },
                lag_us: (0.0, 0),
                latency: super::latency::Latency::new(),
            },
            outliers: OutlierRef::new(params.screening.outlier_window),
            window: GpsWindow::new(c.gps_window),
            gate: QualityGate::new(params.screening.seapath_quality_age),
            steps: Steps {
                open: None,
                len: c.step.max(MICROS_PER_SEC),
                log: None,
            },
            curve: Curve::new(c),
            holdover: Holdover::new(c.gap_step.max(MICROS_PER_SEC)),
            // No lead beyond what the gyro turns, at the rate pairs are allowed, in the
            // longest lag searched.
            lead: Lead::new(c.lead, c.lag_max_s * params.screening.max_turn_rate),
            nav: Navigation::default(),
            speed: None,
            welford: Welford::default(),
            last: LastCorrection {
                source: Source::None,
                correction: None,
                uncertainty: None,
            },
            params: params.clone(),
        }
    }

    /// Keeps closed steps for [`Engine::take_steps`] (off by default: the daemon has no use).
    pub fn record_steps(&mut self, on: bool) {
        self.steps.log = on.then(Vec::new);
    }

    /// The steps closed since the last call.
    pub fn take_steps(&mut self) -> Vec<StepRecord> {
        self.steps
            .log
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Lag in use for pairing, seconds.
    pub fn lag_s(&self) -> f64 {
        self.pairing
            .fixed_lag
            .or(self.pairing.lag.estimate())
            .unwrap_or(0.0)
    }

    /// The gyro's lag behind real time, seconds: its lag behind the attitude plus the attitude's
    /// own latency (0 where its time tags do not tell); `None` while the lag is not known.
    pub fn lag_behind_real_time_s(&self) -> Option<f64> {
        Some(self.known_lag_s()? + self.attitude_latency_s().unwrap_or(0.0))
    }

    /// The attitude receiver's own latency in use, seconds (`engine/latency.rs`): `None` while
    /// unknown, or when the PC's clock looks off ([`Status::clock_warning`]).
    pub fn attitude_latency_s(&self) -> Option<f64> {
        self.pairing.latency.in_use_s()
    }

    /// The instant an attitude record received at `t` describes: its receipt less the
    /// receiver's latency in use (none where it is unknown or not trusted).
    pub fn true_instant(&self, t: Micros) -> Micros {
        t - (self.attitude_latency_s().unwrap_or(0.0) * 1e6).round() as Micros
    }

    /// The lag in use when it is known: fixed by the configuration, or estimated; `None` while
    /// `lag = "auto"` has no estimate yet ([`Engine::lag_s`] then reads 0).
    pub fn known_lag_s(&self) -> Option<f64> {
        self.pairing.fixed_lag.or(self.pairing.lag.estimate())
    }

    /// The lag estimator's cross-correlation curve, `(lag s, r)` ([`LagEstimator::curve`]).
    pub fn lag_curve(&self) -> Vec<(f64, f64)> {
        self.pairing.lag.curve()
    }

    /// The lead's out-of-sample RMS error against the GPS at the true instant, degrees, with
    /// the lead and without it (`lead.rs`), once it has scored enough records.
    pub fn lead_scores(&self) -> Option<(f64, f64)> {
        Some((self.lead.error_rms()?, self.lead.unled_rms()?))
    }

    /// Whether the corrected heading is carried forward now (`lead.rs`).
    pub fn lead_on(&self) -> bool {
        self.lead.applies(self.lag_behind_real_time_s())
    }

    /// The source a gyro sentence at `t` would have, as far as the GPS's freshness goes: the
    /// last sentence's, except that a `gps` one is no longer true once the GPS has been absent
    /// for `gps_timeout` (the next would come from the estimator, or the model, or nothing).
    pub fn source_at(&self, t: Micros) -> Source {
        if self.last.source != Source::Gps || self.gps_fresh(t) {
            return self.last.source;
        }
        if self.holdover.anchor().is_some() {
            Source::Estimator
        } else if self.curve.usable().is_some() {
            Source::Model
        } else {
            Source::None
        }
    }

    /// Mean and standard deviation of the accepted a-ghdg so far.
    pub fn accepted_mean_sd(&self) -> Option<(f64, f64)> {
        let Welford(n, mean, m2) = self.welford;
        (n > 0).then(|| {
            (
                mean,
                if n > 1 {
                    (m2 / (n - 1) as f64).sqrt()
                } else {
                    0.0
                },
            )
        })
    }

    /// The model the engine predicts with: both parameters known from the data or the
    /// configuration. (The status shows the latest model, which may have one still unknown.)
    pub fn usable_model(&self) -> Option<ErrorModel> {
        self.curve.usable()
    }

    /// The latest position and motion seen on either input.
    pub fn navigation(&self) -> Navigation {
        self.nav
    }

    /// How lines of `input` are parsed (the replay parses on other threads, the same way).
    pub fn parse_options(&self, input: Input) -> ParseOptions {
        ParseOptions {
            allow_missing_checksum: match input {
                Input::Gyro => self.params.gyro_allow_missing_checksum,
                Input::Attitude => self.params.attitude_allow_missing_checksum,
            },
        }
    }

    /// Feeds one line. Returns the corrected heading when the line is an accepted gyro sentence.
    pub fn handle(&mut self, t: Micros, input: Input, line: &[u8]) -> Option<Corrected> {
        let parsed = sentence::parse(line, self.parse_options(input));
        self.handle_parsed(t, input, parsed)
    }

    /// Feeds one line already parsed with [`Engine::parse_options`]: `handle` is exactly
    /// `handle_parsed(t, input, sentence::parse(line, self.parse_options(input)))`.
    pub fn handle_parsed(
        &mut self,
        t: Micros,
        input: Input,
        parsed: Result<Sentence, Reject>,
    ) -> Option<Corrected> {
        if let Ok(Sentence::ClockStep { seconds }) = parsed {
            // The daemon's marker, not a line either instrument sent.
            self.clock_step_marked(t, seconds);
            return None;
        }
        match input {
            Input::Gyro => match parsed {
                Ok(Sentence::Hdt { talker, heading }) => {
                    self.handle_gyro_heading(t, heading, HeadingKind::Hdt, talker)
                }
                Ok(Sentence::Ths {
                    talker,
                    heading,
                    mode,
                }) => self.handle_gyro_heading(t, heading, HeadingKind::Ths(mode), talker),
                other => {
                    self.stats.gyro_lines += 1;
                    match other {
                        Ok(Sentence::Navigation(n)) => self.on_navigation(n),
                        Ok(_) => self.stats.ignored += 1,
                        Err(r) => self.tally.reject_line(Input::Gyro, r.as_str()),
                    }
                    None
                }
            },
            Input::Attitude => {
                self.stats.attitude_lines += 1;
                match parsed {
                    Ok(s) => self.on_attitude(t, &s),
                    Err(r) => {
                        if r == Reject::BadQuality {
                            // A quality the receiver reported and nobody can read: the headings
                            // it gates are not trusted until a readable one (`seapath.rs`).
                            self.gate.report(t, SeapathQuality::UNREADABLE);
                        }
                        self.tally.reject_line(Input::Attitude, r.as_str())
                    }
                }
                None
            }
        }
    }

    pub(super) fn on_navigation(&mut self, n: Navigation) {
        if n.latitude.is_some() {
            self.nav.latitude = n.latitude;
            self.nav.longitude = n.longitude;
        }
        if n.speed_kn.is_some() {
            self.nav.speed_kn = n.speed_kn;
        }
        if n.course.is_some() {
            self.nav.course = n.course;
        }
        let nav = self.nav;
        // Paper eq. 1 for the latest navigation, worked out when that changes (once a second)
        // rather than on every gyro sentence.
        self.speed = (|| speed_error(nav.speed_kn?, nav.course?, nav.latitude?))();
    }

    /// The speed error the correction includes: paper eq. 1 when configured and known, else 0.
    pub(super) fn applied_speed_term(&self) -> f64 {
        if self.params.correction.apply_speed_error {
            self.speed.unwrap_or(0.0)
        } else {
            0.0
        }
    }

    /// Feeds one gyro heading sentence already parsed: exactly `handle_parsed(t, Input::Gyro,
    /// Ok(Sentence::Hdt { talker, heading }))` (or `Sentence::Ths` with its mode). The replay
    /// calls this for most lines, and building a whole `Sentence` only for the engine to take
    /// it apart again costs time on every gyro line.
    pub fn handle_gyro_heading(
        &mut self,
        t: Micros,
        heading: f64,
        kind: HeadingKind,
        talker: sentence::Talker,
    ) -> Option<Corrected> {
        self.stats.gyro_lines += 1;
        let restart_gap = self.params.correction.restart_gap;
        if let Some(last) = self.clock.last_gyro_t {
            if t < last - CLOCK_BACK {
                self.clock_stepped(t);
            } else if t - last >= restart_gap {
                self.gyro_restarted();
            }
        } else if let Some(saved) = self.clock.restored_at.take() {
            // A ship-wide power cut takes the logging PC down with the gyro: the daemon's
            // downtime is a silence like any other, and the restored curve may be void.
            if t - saved >= restart_gap {
                self.gyro_restarted();
            }
        }
        self.clock.last_gyro_t = Some(t);
        self.stats.gyro_accepted += 1;
        // The gyro's resolution, for the GPS rows' σ (`engine::sigma::gps_row`).
        self.window.note_gyro(heading);
        self.advance(t);
        self.gyro.push(t, heading);
        self.lead
            .gyro(t, heading, self.params.screening.max_gyro_gap);
        let unit = self.unit.get(heading);
        if let Some(acc) = self.steps.open.as_mut() {
            acc.gyro_heading.add_unit(unit);
        }
        self.holdover.smooth_heading(t, unit);
        self.process_pending(t);
        let fresh = self.gps_fresh(t);
        let view = self.model_view();
        self.holdover.gap_step(t, unit, fresh, view, &self.params);
        Some(self.correct(t, heading, kind, talker))
    }

    /// The clock stepped: back, as the gyro's stamps show, or forward, as the daemon marked in
    /// the raw log (`sentence::marker`: a step forward looks like a silence and would otherwise
    /// be taken as a gyro restart). Pairing state and steps no longer line up in time. The
    /// correction and the model carry on, and so do the steps of the fit window; only what
    /// relates instants to each other is dropped.
    fn clock_stepped(&mut self, t: Micros) {
        self.tally.reject("clock step");
        self.gyro.clear();
        self.lead.clear_history();
        self.pairing.pending.clear();
        self.pairing.lag_pending.clear();
        self.pairing.lag.reset_interval();
        self.pairing.latency.clear();
        self.window.clear();
        self.outliers.end_run();
        self.gate.clear();
        self.steps.open = None;
        let before = self.clock.last_t;
        self.clock.last_t = t;
        self.holdover.clock_stepped(t, before);
    }

    /// The daemon marked a step of the clock by `seconds` just before `t`. The gyro did not fall
    /// silent, whatever its stamps say, so its next line is no restart; the fit window's steps
    /// keep their true age (a step of a day would otherwise age them all out of the window).
    fn clock_step_marked(&mut self, t: Micros, seconds: f64) {
        self.clock_stepped(t);
        self.clock.last_gyro_t = None;
        if seconds.is_finite() {
            self.curve.shift_steps((seconds * 1e6).round() as Micros);
        }
    }

    /// A long gyro silence: taken as a restart (power cut), after which the error curve may be a
    /// new one. Fit only from steps after it; the old values stay as the prior of that fit, but
    /// predict nothing until it: in a GPS gap after the cut the correction holds the last GPS
    /// value, as after a detected change of curve (predicting from a void curve is worse than
    /// holding). What the configuration fixes stays known. The cost, where the silence was a
    /// cable pulled for longer than `restart_gap` and the curve did not change: the gaps until
    /// the refit are held rather than modelled.
    fn gyro_restarted(&mut self) {
        self.tally.reject("gyro restart");
        // The step open at the cut is the old curve's: closed now (logged, and fitted with the
        // old steps), or the first fit after the restart would start from it.
        if let Some(acc) = self.steps.open.take() {
            self.close_step(&acc);
        }
        self.curve.restart(&self.params.correction);
        self.gyro.clear();
        self.lead.clear_history();
        self.holdover.forget_heading();
        self.outliers.clear();
    }

    /// Closes the step when `t` has moved past it.
    pub(super) fn advance(&mut self, t: Micros) {
        if t > self.clock.last_t {
            self.clock.last_t = t;
        }
        let len = self.steps.len;
        // Compared with the step's end first: the division is only needed at a new step.
        match self.steps.open.as_ref() {
            Some(a) if t < a.end => {}
            None => self.steps.open = Some(StepAcc::new(t.div_euclid(len), len)),
            Some(_) => {
                let mut acc = self.steps.open.take().expect("present");
                self.close_step(&acc);
                acc.reset(t.div_euclid(len), len);
                self.steps.open = Some(acc);
            }
        }
    }

    /// A step has ended: its observation goes to the fit when good, and to the log.
    fn close_step(&mut self, acc: &StepAcc) {
        let c = &self.params.correction;
        let (observed, obs) = acc.observe(self.steps.len, c.min_pairs);
        // Every step, good or not, shows the gyro's settling; while it settles slowly the fit
        // takes a good step as the gyro would have shown it settled (`settling.rs`).
        let model = self.curve.usable();
        let settled = self.holdover.settling_mut().step(
            acc.end,
            acc.gyro_heading.mean(),
            obs,
            model,
            &self.params,
        );
        if let Some(obs) = settled.fit {
            self.curve
                .good_step(obs, settled.if_favoured, c, &mut self.tally);
        }
        let anchor = self.holdover.raw_anchor();
        self.steps
            .log(acc, observed, obs.is_some(), anchor, self.nav.latitude);
    }

    pub(super) fn gps_fresh(&self, t: Micros) -> bool {
        self.window.fresh(t, self.params.correction.gps_timeout)
    }

    fn model_view(&self) -> ModelView {
        self.curve.view(self.params.uncertainty.model_sd)
    }

    /// The correction at `t` for the gyro heading with unit vector `h` (sin, cos): from the GPS
    /// window while GPS is fresh, else the hold-over estimate; the gyro `lag` behind real time
    /// for the GPS rows' σ.
    fn estimate(&self, t: Micros, h: (f64, f64), lag: Option<f64>) -> Option<Estimate> {
        if self.gps_fresh(t) {
            let model = self.curve.usable();
            let (c, _) = self.window.correction_at(h.1, model)?;
            return Some(Estimate {
                correction: c,
                source: Source::Gps,
                data_weight: 1.0,
                sigma: self.window.sigma(
                    model,
                    self.params.uncertainty.gps_sd,
                    self.measured_row_var(lag, false),
                ),
                growth: [0.0; super::sigma::GROWTH_TERMS],
            });
        }
        self.holdover
            .estimate(t, h, self.model_view(), &self.params)
    }

    /// For a gyro late enough for its timing to matter ([`super::lead::late`]), the heading's
    /// own mean square error as it is handed on, measured by the lead's score (with the lead
    /// as it is applied now, or without), for the rows' σ ([`super::sigma::RowPart::Measured`]):
    /// the pairs, aligned at the lag, do not see it. `gap`: for rows in a GPS gap, whose lead is
    /// the gyro's predictor alone. On time, `None`: the pairs' scatter is the row's part, and the
    /// difference of two estimates of the same small variance would be noise. `lag`: the gyro's
    /// lag behind real time ([`Engine::lag_behind_real_time_s`]).
    pub(super) fn measured_row_var(&self, lag: Option<f64>, gap: bool) -> Option<f64> {
        if !super::lead::late(lag) {
            return None;
        }
        self.lead
            .error_var(self.lead.applies(lag), gap, self.params.uncertainty.gps_sd)
    }

    fn correct(
        &mut self,
        t: Micros,
        gyro: f64,
        kind: HeadingKind,
        talker: sentence::Talker,
    ) -> Corrected {
        // The smoothed heading only matters away from GPS.
        let unit = self.unit.get(gyro);
        let h = if self.gps_fresh(t) {
            unit
        } else {
            self.holdover.smoothed(unit)
        };
        let lag = self.lag_behind_real_time_s();
        let (correction, source, uncertainty) = match self.estimate(t, h, lag) {
            Some(e) => {
                let bound = self.params.correction.max_correction;
                (
                    (e.correction + self.applied_speed_term()).clamp(-bound, bound),
                    e.source,
                    e.sigma,
                )
            }
            None => (0.0, Source::None, NO_CORRECTION_SD),
        };
        // An uncorrected gyro is passed through as it is.
        let applied = source != Source::None && self.lead.applies(lag);
        let lead = if applied { self.lead.offset() } else { 0.0 };
        self.last = LastCorrection {
            source,
            correction: (source != Source::None).then_some(correction),
            uncertainty: Some(uncertainty),
        };
        Corrected {
            t,
            gyro_heading: gyro,
            correction,
            corrected_heading: wrap360(gyro + correction + lead),
            source,
            uncertainty,
            speed_error: self.speed,
            lead,
            gyro_kind: kind,
            gyro_talker: talker,
        }
    }

    /// Closes the open step: the end of the input (a replay's last line).
    pub fn finish(&mut self) {
        if let Some(acc) = self.steps.open.take() {
            self.close_step(&acc);
        }
    }

    /// The counters so far.
    /// Attitude records that passed screening so far (what [`Stats::attitude_records`] says,
    /// without building the whole [`Stats`]).
    pub fn attitude_records(&self) -> u64 {
        self.stats.attitude_records
    }

    pub fn stats(&self) -> Stats {
        let mut s = self.stats.clone();
        self.tally.fill(&mut s);
        s
    }

    pub fn status(&self) -> Status {
        let latest = self.curve.latest;
        Status {
            source: self.last.source,
            correction: self.last.correction,
            uncertainty: self.last.uncertainty,
            gps_age_s: self
                .window
                .last_pair
                .map(|lp| (self.clock.last_t - lp).max(0) as f64 * 1e-6),
            lag_s: self.lag_s(),
            form: latest.map_or(self.curve.form.as_str(), |m| m.form.as_str()),
            theta_m: latest.map(|m| m.theta_m),
            theta_i: latest.map(|m| m.theta_i),
            fitted_at: self.curve.fitted_at,
            attitude_latency_s: self.pairing.latency.in_use_s(),
            attitude_latency_from: self.pairing.latency.in_use_from(),
            clock_warning: self.pairing.latency.clock_warning(),
            behind_real_time_s: self.lag_behind_real_time_s(),
            lead_on: self.lead_on(),
            lead_mode: self.lead.mode(),
            lead_scores: self.lead_scores(),
        }
    }

    /// The fit history, newest last.
    pub fn fits(&self) -> impl Iterator<Item = &FitRecord> {
        self.curve.fits.iter()
    }
}
