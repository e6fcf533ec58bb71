//! The engine's state machine: parsing and screening each line, pairing attitude records with the
//! gyro, the real-time GPS correction, steps, the estimator in GPS gaps, refitting the model,
//! the lag estimate and the uncertainty. See `engine/mod.rs` for the contract.
//!
//! Real time, per gyro sentence (the paper post-processed; a daemon cannot wait for a step):
//! - GPS fresh (a good pair within `gps_timeout`): the mean a-ghdg of the good pairs of the last
//!   `gps_window`;
//! - GPS absent: the paper's estimator applied between the *anchor* (the last GPS correction, or
//!   the last step's estimate) and the current, lightly smoothed gyro heading, so a course change
//!   inside a gap moves the correction towards the model at once, not at the end of a step. At each
//!   step end inside a gap the estimate becomes the new anchor, which is the paper's recursion
//!   `correction(n) = datafrac·correction(n−1) + (1 − datafrac)·model(heading(n))`.

use super::estimator::{blend, datafrac_unit};
use super::fifo::Fifo;
use super::fit::{fit, fit_auto, Coverage, StepObs};
use super::gyro_track::GyroTrack;
use super::lag::LagEstimator;
use super::model::{ErrorModel, Form};
use super::params::{EstimatorKind, Lag, ModelForm, Params};
use super::robust::{robust_mean, RecentRing};
use super::screen::{attitude_heading, quality_gated, screen, Family};
use super::speed::speed_error;
use super::{
    Anchor, Corrected, EngineState, FitRecord, Input, Source, Stats, Status, STATE_VERSION,
};
use crate::angle::{diff, wrap360, CircularMean};
use crate::sentence::{
    self, HeadingKind, Navigation, ParseOptions, Reject, SeapathQuality, Sentence,
};
use crate::time::{day_of, Micros, MICROS_PER_SEC};
use std::collections::VecDeque;

/// The direction, in degrees in [0, 360), of a sum of unit vectors `(Σ sin, Σ cos)`.
fn heading_degrees((s, c): (f64, f64)) -> f64 {
    wrap360(s.atan2(c).to_degrees())
}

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

/// A gyro timestamp this far behind the last one is a clock step back, not jitter (the replay's
/// merge reads raw logs by the same threshold).
pub const CLOCK_BACK: Micros = MICROS_PER_SEC;
/// Candidates the outlier median needs before it can judge.
const OUTLIER_MIN: usize = 5;
/// How long every candidate may disagree with the accepted a-ghdg before their new level is
/// taken as real (another gyro switched in, its settings changed) rather than an ambiguity error
/// that claims to be good. Shorter runs are rejected whatever their length in records.
const OUTLIER_HOLD: Micros = 120 * MICROS_PER_SEC;
/// The accepted a-ghdg stop being the outlier reference this long after the last of them: after
/// a gap the ship may be on a heading where the curve differs by more than `outlier`.
const REFERENCE_AGE: Micros = 300 * MICROS_PER_SEC;
/// How long a higher-quality attitude family seen on the input suppresses lower ones.
const FAMILY_HOLD: Micros = 5 * MICROS_PER_SEC;
/// A step whose paired headings spread wider than this (mean resultant length below) does not
/// feed the fit: its mean heading does not say where on the curve it was.
const FIT_MIN_RESULTANT: f64 = 0.99;
/// Fit history kept in the state (one per UTC day).
const FIT_HISTORY: usize = 400;
/// Attitude records waiting for the gyro to reach their paired instant.
const PENDING_MAX: usize = 512;
/// Pairs held for a step's robust mean (a step of 15 min at 20 Hz fits).
const STEP_PAIRS_MAX: usize = 20_000;
/// Closed steps held for a caller that records them (`fit`, `report`).
const STEP_LOG_MAX: usize = 4096;
/// Uncertainty with no correction at all: a gyro is off by 2–3°.
const NO_CORRECTION_SD: f64 = 3.0;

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

struct StepAcc {
    index: i64,
    /// Where the step ends: a time before it is in the step (or jitter behind it).
    end: Micros,
    pairs: Vec<f64>,
    pair_heading: CircularMean,
    gyro_heading: CircularMean,
}

impl StepAcc {
    fn new(index: i64, len: Micros) -> Self {
        StepAcc {
            index,
            end: index.saturating_add(1).saturating_mul(len),
            pairs: Vec::new(),
            pair_heading: CircularMean::default(),
            gyro_heading: CircularMean::default(),
        }
    }
    fn reset(&mut self, index: i64, len: Micros) {
        self.index = index;
        self.end = index.saturating_add(1).saturating_mul(len);
        self.pairs.clear();
        self.pair_heading = CircularMean::default();
        self.gyro_heading = CircularMean::default();
    }
}

/// Good pairs of the trailing `gps_window`, with running sums. Each pair keeps the unit vector
/// of its heading so that dropping it off the back costs no trigonometry.
///
/// With a model, the window also sums each pair's residual from it, `a − model(h)`: through a
/// turn the plain mean lags the heading-dependent error by half the window (0.44° worst in a
/// 1°/s turn from 000° to 180° on day 334's curve), while the mean residual plus the model at
/// the gyro's heading now follows it.
struct GpsWindow {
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
}

impl GpsWindow {
    /// Adds a pair: its a-ghdg and the unit vector of its gyro heading.
    fn push(&mut self, t: Micros, a: f64, (s, c): (f64, f64)) {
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
    }
    /// Takes the residuals from `model` from now on (summed again when it changed: once a fit).
    fn set_model(&mut self, model: Option<ErrorModel>) {
        if model == self.model {
            return;
        }
        self.model = model;
        self.resid = match model {
            Some(m) => self.pairs.iter().map(|p| p.1 - m.value_unit(p.3)).sum(),
            None => 0.0,
        };
    }
    fn clear(&mut self) {
        self.pairs.clear();
        self.sum = 0.0;
        self.heading = (0.0, 0.0);
        self.resid = 0.0;
    }
    /// Mean a-ghdg and 1/√n for the n pairs behind it.
    fn correction(&self) -> Option<(f64, f64)> {
        let n = self.pairs.len();
        (n > 0).then(|| (self.sum / n as f64, self.inv_sqrt_n))
    }
    /// The correction at the gyro heading whose cosine is `cos_h`: the mean residual plus the
    /// model there while the residuals are from `model`, else the mean a-ghdg; and 1/√n.
    fn correction_at(&self, cos_h: f64, model: Option<ErrorModel>) -> Option<(f64, f64)> {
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
    /// ([`heading_degrees`]) is only wanted when the state is saved, and an arctangent on
    /// every record paired was 3 % of the engine thread's instructions in a replay.
    fn heading(&self) -> ((f64, f64), (f64, f64)) {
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

/// Rejections by reason. The reasons are `&'static str` names from a small fixed set, found by
/// address before by text: on a replay with many screened records the string comparisons of a
/// map lookup per rejection were a tenth of the engine's time. [`Engine::stats`] turns this
/// into the maps of [`Stats`].
#[derive(Clone, Default)]
struct Tally {
    slots: Vec<TallySlot>,
    /// The slot found last: a receiver that is off says so record after record, with the same
    /// reasons, so this is the usual answer.
    last: usize,
}

#[derive(Clone, Copy)]
struct TallySlot {
    why: &'static str,
    total: u64,
    gyro: u64,
    attitude: u64,
}

impl Tally {
    fn slot(&mut self, why: &'static str) -> &mut TallySlot {
        if self
            .slots
            .get(self.last)
            .is_some_and(|s| std::ptr::eq(s.why, why))
        {
            return &mut self.slots[self.last];
        }
        let i = match self.slots.iter().position(|s| std::ptr::eq(s.why, why)) {
            Some(i) => i,
            None => match self.slots.iter().position(|s| s.why == why) {
                Some(i) => i,
                None => {
                    self.slots.push(TallySlot {
                        why,
                        total: 0,
                        gyro: 0,
                        attitude: 0,
                    });
                    self.slots.len() - 1
                }
            },
        };
        self.last = i;
        &mut self.slots[i]
    }
}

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

pub struct Engine {
    params: Params,
    gyro_opts: ParseOptions,
    att_opts: ParseOptions,
    step_len: Micros,
    gap_step_len: Micros,
    max_gap: Micros,
    gps_timeout: Micros,
    restart_gap: Micros,
    quality_age: Micros,
    coverage: Coverage,
    fixed_lag: Option<f64>,

    stats: Stats,
    gyro: GyroTrack,
    last_gyro_t: Option<Micros>,
    /// When the restored state was saved, until the first gyro line: the daemon was down since,
    /// and so, as far as the engine can tell, was the gyro.
    restored_at: Option<Micros>,
    smooth: Option<(f64, f64)>,
    smooth_t: Micros,
    smooth_alpha: (Micros, f64),
    unit: UnitCache,
    /// The unit vector of the anchor's heading, set with it (see `set_anchor`).
    anchor_unit: (f64, f64),
    /// The window's heading sums the anchor's heading in degrees is still to be worked out
    /// from (see [`Engine::anchor`]), when the GPS set it.
    anchor_heading_sums: Option<(f64, f64)>,
    rejected: Tally,
    /// `lag_s()` in whole microseconds, worked out again only when the estimate changes.
    lag_us: (f64, Micros),
    pending: Fifo<(Micros, f64)>,
    lag_pending: Fifo<(Micros, f64)>,
    lag: LagEstimator,
    /// Every a-ghdg that reached the outlier test: the reference until enough are accepted.
    candidates: RecentRing,
    /// The accepted a-ghdg: the outlier reference. Not the candidates: a run of ambiguity errors
    /// longer than half their window would otherwise become the median and be accepted.
    reference: RecentRing,
    /// When the current run of outliers began.
    outlier_since: Option<Micros>,
    window: GpsWindow,
    last_pair_t: Option<Micros>,
    anchor: Option<Anchor>,
    model: Option<ErrorModel>,
    /// Whether Θm and Θi have each been set by the data or the configuration. Until both have,
    /// the model is not used to predict: a flat stand-in for a parameter nobody has seen would
    /// be worse than holding the last GPS value.
    known: (bool, bool),
    model_rms: Option<f64>,
    form: Form,
    fits: VecDeque<FitRecord>,
    fitted_at: Option<Micros>,
    steps: VecDeque<StepObs>,
    change_run: Vec<StepObs>,
    acc: Option<StepAcc>,
    gap_start: Option<Micros>,
    gap_heading: CircularMean,
    gate: Option<(Micros, SeapathQuality)>,
    /// Whether the attitude input has reported its quality (`$PSXN,20`) since the start.
    gate_seen: bool,
    family_seen: [Option<Micros>; 4],
    nav: Navigation,
    /// `speed_error` of `nav`.
    speed: Option<f64>,
    last_t: Micros,
    welford: (u64, f64, f64),
    step_log: Option<Vec<StepRecord>>,
    last_source: Source,
    last_correction: Option<f64>,
    last_uncertainty: Option<f64>,
}

impl Engine {
    pub fn new(params: &Params) -> Engine {
        let c = &params.correction;
        let lag_max = c.lag_max_s;
        let form = match c.model {
            ModelForm::Sin => Form::Sin,
            ModelForm::Cos | ModelForm::Auto => Form::Cos,
        };
        let model = match (c.theta_m, c.theta_i) {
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
        Engine {
            gyro_opts: ParseOptions {
                allow_missing_checksum: params.gyro_allow_missing_checksum,
            },
            att_opts: ParseOptions {
                allow_missing_checksum: params.attitude_allow_missing_checksum,
            },
            step_len: c.step.max(MICROS_PER_SEC),
            gap_step_len: c.gap_step.max(MICROS_PER_SEC),
            max_gap: params.screening.max_gyro_gap,
            gps_timeout: c.gps_timeout,
            restart_gap: c.restart_gap,
            quality_age: params.screening.seapath_quality_age,
            coverage: Coverage {
                within: c.coverage,
                steps: c.coverage_steps,
            },
            fixed_lag: match c.lag {
                Lag::Fixed(l) => Some(l),
                Lag::Auto => None,
            },
            stats: Stats::default(),
            gyro: GyroTrack::new(((2.0 * lag_max + 6.0) * 1e6) as Micros),
            last_gyro_t: None,
            restored_at: None,
            smooth: None,
            smooth_t: 0,
            smooth_alpha: (0, 1.0),
            unit: UnitCache {
                deg: f64::NAN,
                sc: (0.0, 1.0),
            },
            lag_us: (0.0, 0),
            anchor_unit: (0.0, 1.0),
            anchor_heading_sums: None,
            rejected: Tally::default(),
            pending: Fifo::with_capacity(64),
            lag_pending: Fifo::with_capacity(64),
            lag: LagEstimator::new(lag_max, 3600.0),
            candidates: RecentRing::new(params.screening.outlier_window),
            reference: RecentRing::new(params.screening.outlier_window),
            outlier_since: None,
            window: GpsWindow {
                pairs: VecDeque::new(),
                inv_sqrt_n: 0.0,
                sum: 0.0,
                heading: (0.0, 0.0),
                span: c.gps_window,
                model: None,
                resid: 0.0,
            },
            last_pair_t: None,
            anchor: None,
            // One parameter given makes a flat stand-in for the other, a prior for the fit, but
            // no model to predict with until the data have set the other.
            known: (c.theta_m.is_some(), c.theta_i.is_some()),
            model,
            model_rms: None,
            form,
            fits: VecDeque::new(),
            fitted_at: None,
            steps: VecDeque::new(),
            change_run: Vec::new(),
            acc: None,
            gap_start: None,
            gap_heading: CircularMean::default(),
            gate: None,
            gate_seen: false,
            family_seen: [None; 4],
            nav: Navigation::default(),
            speed: None,
            last_t: i64::MIN,
            welford: (0, 0.0, 0.0),
            step_log: None,
            last_source: Source::None,
            last_correction: None,
            last_uncertainty: None,
            params: params.clone(),
        }
    }

    fn reject(&mut self, why: &'static str) {
        self.rejected.slot(why).total += 1;
    }

    /// A rejection about the line itself, also counted for its input.
    fn reject_line(&mut self, input: Input, why: &'static str) {
        let slot = self.rejected.slot(why);
        slot.total += 1;
        match input {
            Input::Gyro => slot.gyro += 1,
            Input::Attitude => slot.attitude += 1,
        }
    }

    /// Keeps closed steps for [`Engine::take_steps`] (off by default: the daemon has no use).
    pub fn record_steps(&mut self, on: bool) {
        self.step_log = on.then(Vec::new);
    }

    /// The steps closed since the last call.
    pub fn take_steps(&mut self) -> Vec<StepRecord> {
        self.step_log
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Lag in use for pairing, seconds.
    pub fn lag_s(&self) -> f64 {
        self.fixed_lag.or(self.lag.estimate()).unwrap_or(0.0)
    }

    /// Mean and standard deviation of the accepted a-ghdg so far.
    pub fn accepted_mean_sd(&self) -> Option<(f64, f64)> {
        let (n, mean, m2) = self.welford;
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

    /// The model in force: both parameters known from the data or the configuration.
    pub fn model(&self) -> Option<ErrorModel> {
        self.usable_model()
    }

    /// The latest position and motion seen on either input.
    pub fn navigation(&self) -> Navigation {
        self.nav
    }

    /// How lines of `input` are parsed (the replay parses on other threads, the same way).
    pub fn parse_options(&self, input: Input) -> ParseOptions {
        match input {
            Input::Gyro => self.gyro_opts,
            Input::Attitude => self.att_opts,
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
                        Err(r) => self.reject_line(Input::Gyro, r.as_str()),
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
                            self.gate = Some((t, SeapathQuality::UNREADABLE));
                            self.gate_seen = true;
                        }
                        self.reject_line(Input::Attitude, r.as_str())
                    }
                }
                None
            }
        }
    }

    fn on_navigation(&mut self, n: Navigation) {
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
        self.speed = (|| speed_error(nav.speed_kn?, nav.course?, nav.latitude?))();
    }

    /// Paper eq. 1 for the latest navigation, worked out when that changes (once a second)
    /// rather than on every gyro sentence.
    fn speed_term(&self) -> Option<f64> {
        self.speed
    }

    fn applied_speed_term(&self) -> f64 {
        if self.params.correction.apply_speed_error {
            self.speed_term().unwrap_or(0.0)
        } else {
            0.0
        }
    }

    fn ignored_attitude(&mut self) {
        self.stats.ignored += 1;
        self.stats.attitude_ignored += 1;
    }

    fn on_attitude(&mut self, t: Micros, s: &Sentence) {
        match s {
            Sentence::Navigation(n) => {
                self.on_navigation(*n);
                return;
            }
            Sentence::SeapathQuality(q) => {
                self.gate = Some((t, *q));
                self.gate_seen = true;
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
            self.reject_line(Input::Attitude, "other format");
            return;
        }
        self.family_seen[family as usize] = Some(t);
        let superseded = self.family_seen.iter().enumerate().any(|(i, seen)| {
            let other = [Family::Hdt, Family::Seapath, Family::Ashtech, Family::PosMv][i];
            other.priority() > family.priority()
                && seen.is_some_and(|st| t - st <= FAMILY_HOLD && t >= st)
        });
        if superseded {
            self.ignored_attitude();
            return;
        }
        let gate = self
            .gate
            .filter(|(gt, _)| t - *gt <= self.quality_age && t >= *gt)
            .map(|g| g.1);
        // A receiver that reports its heading quality and has stopped (or whose last report is
        // from before a clock step) is one whose quality is no longer known: its last word may
        // have been "invalid". Without any report, as from a plain GPS compass, there is only
        // the screening.
        if gate.is_none() && self.gate_seen && quality_gated(s) {
            self.reject_line(Input::Attitude, "quality stale");
            return;
        }
        let reasons = screen(s, &self.params.screening, gate.as_ref());
        if !reasons.is_empty() {
            for n in reasons.names() {
                self.reject_line(Input::Attitude, n);
            }
            return;
        }
        self.stats.attitude_records += 1;
        self.advance(t);
        if self.pending.len() >= PENDING_MAX {
            self.pending.pop_front();
            self.reject("no gyro");
        }
        self.pending.push_back((t, heading));
        if self.fixed_lag.is_none() {
            if self.lag_pending.len() >= PENDING_MAX {
                self.lag_pending.pop_front();
            }
            self.lag_pending.push_back((t, heading));
        }
        // With a negative lag the gyro may already be there.
        if let Some(newest) = self.gyro.newest() {
            self.process_pending(newest);
        }
    }

    /// Feeds one gyro heading sentence already parsed: exactly `handle_parsed(t, Input::Gyro,
    /// Ok(Sentence::Hdt { talker, heading }))` (or `Sentence::Ths` with its mode). The replay
    /// calls this for two lines in three; building a whole `Sentence` for it only for the engine
    /// to take it apart again costs a store-to-load stall on every gyro line.
    pub fn handle_gyro_heading(
        &mut self,
        t: Micros,
        heading: f64,
        kind: HeadingKind,
        talker: sentence::Talker,
    ) -> Option<Corrected> {
        self.stats.gyro_lines += 1;
        if let Some(last) = self.last_gyro_t {
            if t < last - CLOCK_BACK {
                self.clock_stepped(t);
            } else if t - last >= self.restart_gap {
                self.gyro_restarted(t);
            }
        } else if let Some(saved) = self.restored_at.take() {
            // A ship-wide power cut takes the logging PC down with the gyro: the daemon's
            // downtime is a silence like any other, and the restored curve may be void.
            if t - saved >= self.restart_gap {
                self.gyro_restarted(t);
            }
        }
        self.last_gyro_t = Some(t);
        self.stats.gyro_accepted += 1;
        self.advance(t);
        self.gyro.push(t, heading);
        let unit = self.unit.get(heading);
        if let Some(acc) = self.acc.as_mut() {
            acc.gyro_heading.add_unit(unit);
        }
        self.smooth_heading(t, unit);
        self.process_pending(t);
        self.gap_step(t, unit);
        Some(self.correct(t, heading, kind, talker))
    }

    fn smooth_heading(&mut self, t: Micros, (s, c): (f64, f64)) {
        const RESTART_US: Micros = (HEADING_SMOOTHING_S * 3.0 * 1e6) as Micros;
        let dt_us = (t - self.smooth_t).max(0);
        // A gyro sends at a fixed rate: the weight is worked out once per interval length.
        // The new weight is used from the register it was worked out in: reading it back from
        // `self` right after storing it stalled every gyro line whose interval was new.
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
    fn smoothed(&self, fallback: (f64, f64)) -> (f64, f64) {
        match self.smooth {
            Some((s, c)) if s * s + c * c > 1e-12 => {
                let k = 1.0 / (s * s + c * c).sqrt();
                (s * k, c * k)
            }
            _ => fallback,
        }
    }

    /// The clock stepped: back, as the gyro's stamps show, or forward, as the daemon marked in
    /// the raw log (`sentence::marker`: a step forward looks like a silence and would otherwise
    /// be taken as a gyro restart). Pairing state and steps no longer line up in time. The
    /// correction and the model carry on, and so do the steps of the fit window; only what
    /// relates instants to each other is dropped.
    fn clock_stepped(&mut self, t: Micros) {
        self.reject("clock step");
        self.gyro.clear();
        self.pending.clear();
        self.lag_pending.clear();
        self.lag.reset_interval();
        self.window.clear();
        self.last_pair_t = None;
        self.outlier_since = None;
        self.gate = None;
        self.family_seen = [None; 4];
        self.acc = None;
        self.gap_start = None;
        let before = self.last_t;
        self.last_t = t;
        if let Some(a) = self.anchor.as_mut() {
            // Keep the age of the GPS behind it as it was, measured from the new clock: it
            // says how far the correction may have drifted since.
            let age = if before == i64::MIN {
                0
            } else {
                before.saturating_sub(a.gps_time).max(0)
            };
            a.gps_time = t.saturating_sub(age);
        }
    }

    /// The daemon marked a step of the clock by `seconds` just before `t`. The gyro did not fall
    /// silent, whatever its stamps say, so its next line is no restart; the fit window's steps
    /// keep their true age (a step of a day would otherwise age them all out of the window).
    fn clock_step_marked(&mut self, t: Micros, seconds: f64) {
        self.clock_stepped(t);
        self.last_gyro_t = None;
        if seconds.is_finite() {
            let d = (seconds * 1e6).round() as Micros;
            for s in self.steps.iter_mut().chain(self.change_run.iter_mut()) {
                s.t = s.t.saturating_add(d);
            }
        }
    }

    /// A long gyro silence: taken as a restart (power cut), after which the error curve may be a
    /// new one. Fit only from steps after it; the old values stay as the prior of that fit, but
    /// predict nothing until it: in a GPS gap after the cut the correction holds the last GPS
    /// value, as after a detected change of curve. (Predicting from the void curve made the
    /// powerfail scenario's gaps worse than holding on seed 2: 0.738° against 0.516°; now
    /// 0.478°.) What the configuration fixes stays known. The cost, where the silence was a
    /// cable pulled for longer than `restart_gap` and the curve did not change: the gaps until
    /// the refit are held rather than modelled.
    fn gyro_restarted(&mut self, _t: Micros) {
        self.reject("gyro restart");
        // The step open at the cut is the old curve's: closed now (logged, and fitted with the
        // old steps), or the first fit after the restart would start from it.
        if let Some(acc) = self.acc.take() {
            self.close_step(&acc);
        }
        self.steps.clear();
        self.change_run.clear();
        let c = &self.params.correction;
        self.known = (c.theta_m.is_some(), c.theta_i.is_some());
        self.gyro.clear();
        self.smooth = None;
        // The new curve may sit anywhere: the a-ghdg seen before the cut judge nothing after it.
        self.candidates.clear();
        self.reference.clear();
        self.outlier_since = None;
    }

    /// Closes the step when `t` has moved past it.
    fn advance(&mut self, t: Micros) {
        if t > self.last_t {
            self.last_t = t;
        }
        // Compared with the step's end first: the division is only needed at a new step.
        match self.acc.as_ref() {
            Some(a) if t < a.end => {}
            None => self.acc = Some(StepAcc::new(t.div_euclid(self.step_len), self.step_len)),
            Some(_) => {
                let mut acc = self.acc.take().expect("present");
                self.close_step(&acc);
                acc.reset(t.div_euclid(self.step_len), self.step_len);
                self.acc = Some(acc);
            }
        }
    }

    fn process_pending(&mut self, gyro_newest: Micros) {
        let lag_s = self.lag_s();
        if lag_s.to_bits() != self.lag_us.0.to_bits() {
            self.lag_us = (lag_s, (lag_s * 1e6).round() as Micros);
        }
        let lag_us = self.lag_us.1;
        while let Some(&(ta, g)) = self.pending.front() {
            if ta + lag_us > gyro_newest {
                break;
            }
            self.pending.pop_front();
            self.pair(ta, ta + lag_us, g);
        }
        let reach = self.lag.reach();
        while let Some(&(ta, g)) = self.lag_pending.front() {
            if ta + reach > gyro_newest {
                break;
            }
            self.lag_pending.pop_front();
            if self.lag.wants(ta) && self.lag_plausible(ta, g) {
                self.lag.update(ta, g, &self.gyro, self.max_gap);
            }
        }
    }

    fn pair(&mut self, t_att: Micros, t_gyro: Micros, gps: f64) {
        let gyro_h = match self.gyro.at(t_gyro, self.max_gap) {
            Ok(h) => h,
            Err(m) => return self.reject(m.as_str()),
        };
        if self
            .gyro
            .rate(t_gyro)
            .is_some_and(|r| r.abs() > self.params.screening.max_turn_rate)
        {
            return self.reject("turn rate");
        }
        self.stats.pairs += 1;
        let Some(a) = self.a_ghdg(gps, gyro_h) else {
            return self.reject("too large");
        };
        self.candidates.push(a);
        if self.candidates.len() < self.outlier_min() {
            return self.reject("warming up");
        }
        let med = self.outlier_reference(t_att).unwrap_or(a);
        if (a - med).abs() > self.params.screening.outlier {
            let since = *self.outlier_since.get_or_insert(t_att);
            if t_att - since < OUTLIER_HOLD {
                return self.reject("outlier");
            }
            // Disagreeing for that long is a new level: judged against the candidates again.
            self.reject("a-ghdg level change");
            self.reference.clear();
            self.outlier_since = None;
            let med = self.candidates.median().unwrap_or(a);
            if (a - med).abs() > self.params.screening.outlier {
                return self.reject("outlier");
            }
        }
        self.outlier_since = None;
        self.reference.push(a);
        self.stats.accepted += 1;
        let (n, mean, m2) = &mut self.welford;
        *n += 1;
        let d = a - *mean;
        *mean += d / *n as f64;
        *m2 += d * (a - *mean);
        // Once for the step's mean heading and the window's.
        let unit = gyro_h.to_radians().sin_cos();
        if let Some(acc) = self.acc.as_mut() {
            if acc.pairs.len() < STEP_PAIRS_MAX {
                acc.pairs.push(a);
                acc.pair_heading.add_unit(unit);
            }
        }
        self.window.set_model(self.usable_model());
        self.window.push(t_att, a, unit);
        self.last_pair_t = Some(t_att);
        if let Some((c, inv_sqrt_n)) = self.window.correction() {
            let (sums, unit) = self.window.heading();
            let sigma = self.params.uncertainty.gps_sd * inv_sqrt_n;
            self.set_anchor(
                Anchor {
                    correction: c,
                    heading: f64::NAN, // from `sums` when asked for: `Engine::anchor`
                    source: Source::Gps,
                    gps_time: t_att,
                    data_weight: 1.0,
                    gps_sigma: sigma,
                },
                unit,
            );
            self.anchor_heading_sums = Some(sums);
        }
    }

    /// a-ghdg of a GPS heading against the gyro's, less the applied speed error; `None` when it
    /// is beyond `max_correction` (or NaN): no gyro is off by that much.
    fn a_ghdg(&self, gps: f64, gyro: f64) -> Option<f64> {
        let a = diff(gps, gyro) - self.applied_speed_term();
        (a.abs() <= self.params.correction.max_correction).then_some(a)
    }

    fn outlier_min(&self) -> usize {
        OUTLIER_MIN.min(self.params.screening.outlier_window)
    }

    /// The median an a-ghdg at `t` is judged against: of the accepted ones while they are
    /// recent and enough, else of all candidates (at the start, after a gap or a new level).
    fn outlier_reference(&self, t: Micros) -> Option<f64> {
        let recent = self
            .last_pair_t
            .is_some_and(|lp| t - lp <= REFERENCE_AGE && t >= lp);
        if recent && self.reference.len() >= self.outlier_min() {
            self.reference.median()
        } else {
            self.candidates.median()
        }
    }

    /// Whether the attitude record `(t, gps)` may feed the lag estimator: its a-ghdg at the
    /// current lag passes the screens that pairing applies, widened by what a wrong lag makes
    /// of the gyro's turning (the lag is what is being found). One record tens of degrees off
    /// would otherwise dominate the correlation's sums for their whole decay time.
    fn lag_plausible(&self, t: Micros, gps: f64) -> bool {
        let at = t + self.lag_us.1;
        let Ok(h) = self.gyro.at(at, self.max_gap) else {
            return true; // the estimator sees the gap itself
        };
        let Some(a) = self.a_ghdg(gps, h) else {
            return false;
        };
        let slack = self.gyro.rate(at).map_or(0.0, f64::abs) * self.params.correction.lag_max_s;
        self.outlier_reference(t)
            .is_none_or(|m| (a - m).abs() <= self.params.screening.outlier + slack)
    }

    fn gps_fresh(&self, t: Micros) -> bool {
        self.last_pair_t
            .is_some_and(|lp| t - lp <= self.gps_timeout)
            && !self.window.pairs.is_empty()
    }

    fn model_sd(&self) -> f64 {
        self.model_rms
            .unwrap_or(self.params.uncertainty.model_sd)
            .max(0.05)
    }

    /// Sets the anchor with the unit vector of its heading, which the estimator works with.
    fn set_anchor(&mut self, a: Anchor, unit: (f64, f64)) {
        self.anchor = Some(a);
        self.anchor_unit = unit;
        self.anchor_heading_sums = None;
    }

    /// The anchor, with its heading in degrees (worked out here if the GPS window set it).
    fn anchor(&self) -> Option<Anchor> {
        let mut a = self.anchor?;
        if let Some(sums) = self.anchor_heading_sums {
            a.heading = heading_degrees(sums);
        }
        Some(a)
    }

    /// `datafrac` of the change from the anchor's heading to the heading `(sh, ch)`.
    fn datafrac_from(&self, (sh, ch): (f64, f64)) -> f64 {
        let (sa, ca) = self.anchor_unit;
        datafrac_unit(sh * ca - ch * sa, ch * ca + sh * sa)
    }

    /// The correction at `t` for the gyro heading with unit vector `h` (sin, cos): value,
    /// source, weight left on GPS data. Unit vectors, not degrees: in a gap this runs on every
    /// gyro sentence, and the paper's formulas need only the sine and cosine.
    fn estimate(&self, t: Micros, h: (f64, f64)) -> Option<(f64, Source, f64, f64)> {
        if self.gps_fresh(t) {
            let (c, inv_sqrt_n) = self.window.correction_at(h.1, self.usable_model())?;
            let sigma = self.params.uncertainty.gps_sd * inv_sqrt_n;
            return Some((c, Source::Gps, 1.0, sigma));
        }
        let u = &self.params.uncertainty;
        let drift =
            |a: &Anchor| u.drift_per_hour * ((t - a.gps_time).max(0) as f64 * (1.0 / 3.6e9));
        match (self.anchor, self.usable_model()) {
            (Some(a), Some(m)) => {
                let f = self.datafrac_from(h);
                let w = a.data_weight * f;
                let here = m.value_unit(h.1);
                let c = match self.params.correction.estimator {
                    EstimatorKind::Paper => blend(f, a.correction, here),
                    EstimatorKind::Offset => {
                        a.correction + (1.0 - f) * (here - m.value_unit(self.anchor_unit.1))
                    }
                };
                let src = if f == 0.0 {
                    Source::Model
                } else {
                    Source::Estimator
                };
                let sd = (a.gps_sigma.powi(2)
                    + drift(&a).powi(2)
                    + ((1.0 - w) * self.model_sd()).powi(2))
                .sqrt();
                Some((c, src, w, sd))
            }
            (Some(a), None) => {
                // No model yet: hold the last GPS value; a course change makes it less certain.
                let w = a.data_weight * self.datafrac_from(h);
                let sd =
                    (a.gps_sigma.powi(2) + drift(&a).powi(2) + ((1.0 - w) * u.model_sd).powi(2))
                        .sqrt();
                Some((a.correction, Source::Estimator, w, sd))
            }
            (None, Some(m)) => Some((
                m.value_unit(h.1),
                Source::Model,
                0.0,
                (self.model_sd().powi(2) + 0.5f64.powi(2)).sqrt(),
            )),
            (None, None) => None,
        }
    }

    /// Inside a GPS gap, every `gap_step` the estimate at the gap step's mean heading becomes the
    /// anchor: the paper's recursion `c(n) = datafrac·c(n−1) + (1 − datafrac)·model(h(n))`, at
    /// the paper's time scale. (Recursing every minute instead would make every small wander of
    /// heading count as a step and forget the GPS value fifteen times faster.)
    fn gap_step(&mut self, t: Micros, unit: (f64, f64)) {
        if self.gps_fresh(t) || self.anchor.is_none() {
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
            if let Some((c, source, w, _)) = self.estimate(t, unit) {
                self.set_anchor(
                    Anchor {
                        correction: c,
                        heading: h,
                        source,
                        data_weight: w,
                        ..a
                    },
                    unit,
                );
            }
        }
        self.gap_start = Some(t);
        self.gap_heading = CircularMean::default();
    }

    /// The model, once both its parameters are known.
    fn usable_model(&self) -> Option<ErrorModel> {
        self.model.filter(|_| self.known.0 && self.known.1)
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
            self.smoothed(unit)
        };
        let speed = self.speed_term();
        let (correction, source, uncertainty) = match self.estimate(t, h) {
            Some((c, src, _, sd)) => {
                let bound = self.params.correction.max_correction;
                (
                    (c + self.applied_speed_term()).clamp(-bound, bound),
                    src,
                    sd,
                )
            }
            None => (0.0, Source::None, NO_CORRECTION_SD),
        };
        self.last_source = source;
        self.last_correction = (source != Source::None).then_some(correction);
        self.last_uncertainty = Some(uncertainty);
        Corrected {
            t,
            gyro_heading: gyro,
            correction,
            corrected_heading: wrap360(gyro + correction),
            source,
            uncertainty,
            speed_error: speed,
            gyro_kind: kind,
            gyro_talker: talker,
        }
    }

    fn close_step(&mut self, acc: &StepAcc) {
        let start = acc.index * self.step_len;
        let end = start + self.step_len;
        let mid = start + self.step_len / 2;
        let mut observed = None;
        let mut fitted = false;
        if acc.pairs.len() >= self.params.correction.min_pairs as usize {
            let mut v = acc.pairs.clone();
            if let (Some((mean, _, _)), Some(h)) =
                (robust_mean(&mut v, 0.2), acc.pair_heading.mean())
            {
                observed = Some(mean);
                if acc.pair_heading.resultant() >= FIT_MIN_RESULTANT {
                    fitted = true;
                    self.good_step(StepObs {
                        t: mid,
                        heading: h,
                        correction: mean,
                    });
                }
            }
        }
        if let Some(log) = self.step_log.as_mut() {
            let rec = StepRecord {
                start,
                end,
                gyro_heading: acc.gyro_heading.mean(),
                pair_heading: acc.pair_heading.mean(),
                pairs: acc.pairs.len(),
                observed,
                fitted,
                correction: self.anchor.map(|a| a.correction),
                source: self.anchor.map_or(Source::None, |a| a.source),
                latitude: self.nav.latitude,
            };
            if log.len() >= STEP_LOG_MAX {
                log.remove(0);
            }
            log.push(rec);
        }
    }

    fn good_step(&mut self, obs: StepObs) {
        // A run of steps far from the model is a change of the gyro's curve (the paper's power
        // failure, day 334 → 335): fit from the run alone from then on.
        if let Some(m) = self.usable_model() {
            if (obs.correction - m.value(obs.heading)).abs()
                > self.params.correction.change_threshold
            {
                self.change_run.push(obs);
            } else {
                self.change_run.clear();
            }
            if self.change_run.len() >= self.params.correction.change_steps {
                // A new curve: what the old one said about headings not sailed since is void,
                // so hold the data there until the new steps cover them.
                self.reject("curve change");
                self.known = (false, false);
                self.steps.clear();
                self.steps.extend(self.change_run.drain(..));
            } else {
                self.steps.push_back(obs);
            }
        } else {
            self.steps.push_back(obs);
        }
        let horizon = obs.t - self.params.correction.fit_window;
        while self.steps.front().is_some_and(|s| s.t < horizon) {
            self.steps.pop_front();
        }
        self.refit(obs.t);
    }

    fn refit(&mut self, t: Micros) {
        if self.steps.len() < self.coverage.steps {
            return;
        }
        let steps = self.steps.make_contiguous();
        let result = match self.params.correction.model {
            ModelForm::Auto => fit_auto(steps, self.form, self.model, self.coverage),
            ModelForm::Cos => fit(steps, Form::Cos, self.model, self.coverage),
            ModelForm::Sin => fit(steps, Form::Sin, self.model, self.coverage),
        };
        let Some(f) = result else { return };
        let bound = self.params.correction.max_correction;
        if !(f.model.theta_m.abs() <= bound && f.model.theta_i.abs() <= bound) {
            return self.reject("fit out of bounds");
        }
        self.form = f.model.form;
        self.model = Some(f.model);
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

    /// Closes the open step: the end of the input (a replay's last line).
    pub fn finish(&mut self) {
        if let Some(acc) = self.acc.take() {
            self.close_step(&acc);
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> Stats {
        let mut s = self.stats.clone();
        for t in &self.rejected.slots {
            s.rejected.insert(t.why, t.total);
            if t.gyro > 0 {
                s.gyro_rejected.insert(t.why, t.gyro);
            }
            if t.attitude > 0 {
                s.attitude_rejected.insert(t.why, t.attitude);
            }
        }
        s
    }

    pub fn status(&self) -> Status {
        Status {
            source: self.last_source,
            correction: self.last_correction,
            uncertainty: self.last_uncertainty,
            gps_age_s: self
                .last_pair_t
                .map(|lp| (self.last_t - lp).max(0) as f64 * 1e-6),
            lag_s: self.lag_s(),
            form: self.model.map_or(self.form.as_str(), |m| m.form.as_str()),
            theta_m: self.model.map(|m| m.theta_m),
            theta_i: self.model.map(|m| m.theta_i),
            fitted_at: self.fitted_at,
        }
    }

    /// The fit history, newest last.
    pub fn fits(&self) -> impl Iterator<Item = &FitRecord> {
        self.fits.iter()
    }

    pub fn state(&self, now: Micros) -> EngineState {
        EngineState {
            version: STATE_VERSION,
            saved_at: now,
            anchor: self.anchor(),
            model: self.usable_model(),
            lag_s: self
                .fixed_lag
                .is_none()
                .then(|| self.lag.estimate())
                .flatten(),
            fits: self.fits.iter().cloned().collect(),
        }
    }

    /// Restores a saved state; a state that does not fit (version, values out of range) is refused.
    pub fn restore(&mut self, state: &EngineState) -> Result<(), String> {
        if state.version != STATE_VERSION {
            return Err(format!(
                "state version {} (this gyrofix writes {STATE_VERSION})",
                state.version
            ));
        }
        let bound = self.params.correction.max_correction;
        let ok = |v: f64| v.is_finite() && v.abs() <= bound;
        if let Some(a) = &state.anchor {
            if !(ok(a.correction)
                && a.heading.is_finite()
                && (0.0..=1.0).contains(&a.data_weight)
                && a.gps_sigma.is_finite())
            {
                return Err("anchor correction out of range".into());
            }
        }
        if let Some(m) = &state.model {
            if !(ok(m.theta_m) && ok(m.theta_i)) {
                return Err("model parameters out of range".into());
            }
        }
        if let Some(l) = state.lag_s {
            if !(l.is_finite() && l.abs() <= self.params.correction.lag_max_s) {
                return Err("lag out of range".into());
            }
        }
        self.anchor = None;
        if let Some(a) = state.anchor {
            let heading = wrap360(a.heading);
            self.set_anchor(Anchor { heading, ..a }, heading.to_radians().sin_cos());
        }
        if let Some(m) = state.model {
            // A form fixed by the configuration wins over a saved one.
            let form = match self.params.correction.model {
                ModelForm::Cos => Form::Cos,
                ModelForm::Sin => Form::Sin,
                ModelForm::Auto => m.form,
            };
            self.model = Some(ErrorModel { form, ..m });
            self.known = (true, true);
            self.form = form;
        }
        if let Some(l) = state.lag_s {
            if self.fixed_lag.is_none() {
                self.lag.seed(l);
            }
        }
        self.fits = state
            .fits
            .iter()
            .rev()
            .take(FIT_HISTORY)
            .rev()
            .cloned()
            .collect();
        self.fitted_at = self.fits.back().map(|f| f.at);
        // Only a start from the state: an engine that has seen the gyro measures its own gaps.
        self.restored_at = self.last_gyro_t.is_none().then_some(state.saved_at);
        Ok(())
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

#[cfg(test)]
mod screening_and_state_tests {
    use super::*;

    const S: Micros = MICROS_PER_SEC;
    const T0: Micros = 722_995_200 * S; // 1992-11-29, a multiple of 60 s

    fn nmea(body: &str) -> String {
        let x = crate::sentence::checksum::xor(body.as_bytes());
        format!("${body}*{x:02X}")
    }
    fn hdt(h: f64) -> String {
        nmea(&format!("HEHDT,{:.2},T", wrap360(h)))
    }
    fn att(h: f64) -> String {
        nmea(&format!(
            "PASHR,ATT,100000.0,{:.4},0.5000,-1.2000,0.0020,0.0150,0",
            wrap360(h)
        ))
    }
    fn fixed() -> Params {
        let mut c = Params::default();
        c.correction.lag = Lag::Fixed(0.0);
        c
    }
    /// 10 Hz gyro reading `truth(s) - corr`, 2 Hz GPS reading `gps(s)` (None = no record).
    fn run(
        e: &mut Engine,
        t0: Micros,
        secs: i64,
        gyro: &dyn Fn(f64) -> f64,
        gps: &dyn Fn(f64) -> Option<f64>,
        out: &mut Vec<Corrected>,
    ) -> Micros {
        for i in 0..secs * 10 {
            let s = i as f64 / 10.0;
            let t = t0 + i * S / 10;
            if let Some(c) = e.handle(t, Input::Gyro, hdt(gyro(s)).as_bytes()) {
                out.push(c);
            }
            if i % 5 == 2 {
                if let Some(g) = gps(s) {
                    e.handle(t + 30_000, Input::Attitude, att(g).as_bytes());
                }
            }
        }
        t0 + secs * S
    }

    /// A ship-wide power cut (gyro and GPS both silent past `restart_gap`): the fit must start
    /// again from steps after the cut only.
    #[test]
    fn no_pre_cut_step_survives_a_gyro_restart() {
        let mut e = Engine::new(&fixed());
        let mut out = Vec::new();
        // 200 s on 000°, gyro 1.11° low: steps [0,60) [60,120) [120,180) close, [180,240) open.
        let t = run(&mut e, T0, 200, &|_| 360.0 - 1.11, &|_| Some(0.0), &mut out);
        let cut = t + 360 * S; // six minutes of silence: a restart
        e.handle(cut, Input::Gyro, hdt(10.0).as_bytes());
        assert_eq!(e.stats().rejected.get("gyro restart").copied(), Some(1));
        let old: Vec<_> = e.steps.iter().filter(|s| s.t < cut).collect();
        assert!(
            old.is_empty(),
            "pre-cut steps in the post-restart fit: {old:?}"
        );
    }

    /// `clock_stepped` promises to keep the age of the GPS behind the anchor.
    #[test]
    fn clock_step_back_keeps_the_gps_age() {
        let mut e = Engine::new(&fixed());
        let mut out = Vec::new();
        let t = run(&mut e, T0, 120, &|_| 88.5, &|_| Some(90.0), &mut out);
        // Two hours of gyro only (2 Hz is enough here).
        let mut t = t;
        for _ in 0..(2 * 3600 * 2) {
            t += S / 2;
            out.push(e.handle(t, Input::Gyro, hdt(88.5).as_bytes()).unwrap());
        }
        let before = out.last().unwrap().uncertainty;
        // The PC's clock steps back an hour.
        let after = e
            .handle(t - 3600 * S, Input::Gyro, hdt(88.5).as_bytes())
            .unwrap()
            .uncertainty;
        assert!(
            after > 0.9 * before,
            "uncertainty {before:.3}° two hours into a gap, {after:.3}° after a clock step"
        );
    }

    /// Ambiguity errors that the a-ghdg screens reject must not reach the lag estimator either:
    /// one record a minute 40° off put the lag at −2.1 s (correlation 0.93) when they did.
    #[test]
    fn ambiguity_errors_do_not_stop_the_lag_estimate() {
        let yaw = |s: f64| 250.0 + 2.0 * (s * 0.7).sin() + 0.8 * (s * 1.9).sin();
        let mut lags = Vec::new();
        for spikes in [false, true] {
            let mut e = Engine::new(&Params::default());
            let mut out = Vec::new();
            run(
                &mut e,
                T0,
                1800,
                &|s| ((yaw(s - 0.9) + 1.2) * 100.0).round() / 100.0,
                // One record a minute 40° off, flagged good (rejected as "too large").
                &|s| {
                    let k = (s * 2.0).round() as i64;
                    Some(yaw(s) + if spikes && k % 120 == 8 { 40.0 } else { 0.0 })
                },
                &mut out,
            );
            let tail = &out[out.len() - 12_000..];
            let rms = (tail
                .iter()
                .map(|c| (c.correction + 1.2).powi(2))
                .sum::<f64>()
                / tail.len() as f64)
                .sqrt();
            lags.push((e.lag_s(), e.accepted_mean_sd().unwrap().1, rms));
        }
        assert!((lags[0].0 - 0.9).abs() < 0.05, "{lags:?}");
        assert!(
            (lags[1].0 - 0.9).abs() < 0.05,
            "(lag s, sd of accepted a-ghdg °, rms correction error last 20 min °): clean {:?}, one bad record a minute {:?}",
            lags[0], lags[1]
        );
    }

    /// A sustained ambiguity error (6° off for a minute, flagged good) against a steady 1.5°.
    #[test]
    fn a_minute_of_wrong_ambiguity_does_not_move_the_correction() {
        let mut e = Engine::new(&fixed());
        let mut out = Vec::new();
        let t = run(&mut e, T0, 300, &|_| 198.5, &|_| Some(200.0), &mut out);
        let n = out.len();
        let t = run(&mut e, t, 60, &|_| 198.5, &|_| Some(206.0), &mut out);
        run(&mut e, t, 60, &|_| 198.5, &|_| Some(200.0), &mut out);
        let worst = out[n..]
            .iter()
            .map(|c| (c.correction - 1.5).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 0.5,
            "correction off by up to {worst:.2}° (outlier limit 3°)"
        );
    }

    /// With GPS present through a turn and a model known (day 334's, as yesterday's fit would
    /// give it), the correction follows the heading-dependent error: the plain 60-s mean of
    /// a-ghdg lagged it by up to 0.44° (RMS 0.22°) over a 1°/s turn from 000° to 180°.
    #[test]
    fn gps_present_through_a_turn_follows_the_curve() {
        let m = ErrorModel {
            form: Form::Cos,
            theta_m: -1.11,
            theta_i: -2.89,
        };
        let mut c = fixed();
        c.correction.theta_m = Some(m.theta_m);
        c.correction.theta_i = Some(m.theta_i);
        let course = |s: f64| {
            if s < 300.0 {
                0.0
            } else {
                (s - 300.0).min(180.0)
            }
        };
        let errors = |cfg: &Params| {
            let mut e = Engine::new(cfg);
            let mut out = Vec::new();
            let gyro = |s: f64| course(s) - m.value(course(s));
            run(&mut e, T0, 600, &gyro, &|s| Some(course(s)), &mut out);
            let errs: Vec<f64> = out
                .iter()
                .enumerate()
                .filter(|(i, c)| *i >= 3000 && c.source == Source::Gps)
                .map(|(i, c)| diff(c.corrected_heading, course(i as f64 / 10.0)))
                .collect();
            let worst = errs.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            let rms = (errs.iter().map(|x| x * x).sum::<f64>() / errs.len() as f64).sqrt();
            (errs.len(), worst, rms)
        };
        let (n, worst, rms) = errors(&c);
        assert!(n > 2500, "{n}");
        // What is left is the test's own skew: the GPS line comes 30 ms after the gyro's, and
        // 30 ms of a 1°/s turn is 0.03°.
        assert!(
            worst < 0.08 && rms < 0.04,
            "worst {worst:.3}°, rms {rms:.3}°"
        );
        // No model: the plain mean, which lags (what the window did before, for every case).
        let (_, worst, _) = errors(&fixed());
        assert!(worst > 0.3, "worst {worst:.3}° without a model");
    }

    /// A new a-ghdg level that lasts (another gyro switched in, 4° apart) is rejected for
    /// `OUTLIER_HOLD`, then taken as real: the correction follows it, not the old level.
    #[test]
    fn a_new_level_that_lasts_is_adopted_after_the_hold() {
        let mut e = Engine::new(&fixed());
        let mut out = Vec::new();
        let t = run(&mut e, T0, 300, &|_| 198.5, &|_| Some(200.0), &mut out);
        let n = out.len();
        run(&mut e, t, 400, &|_| 194.5, &|_| Some(200.0), &mut out);
        let at = |s: i64| out[n + s as usize * 10].correction;
        assert!(
            (at(100) - 1.5).abs() < 0.01,
            "held the old level at 100 s: {}",
            at(100)
        );
        assert!(
            (at(399) - 5.5).abs() < 0.01,
            "new level by the end: {}",
            at(399)
        );
        let first_new = (0..400).find(|&s| (at(s) - 5.5).abs() < 0.5).unwrap();
        assert!(
            (120..=190).contains(&first_new),
            "followed at {first_new} s"
        );
        assert_eq!(
            e.stats().rejected.get("a-ghdg level change").copied(),
            Some(1)
        );
    }

    /// `known`: "Until both have [been set], the model is not used to predict".
    #[test]
    fn one_configured_theta_is_not_a_model() {
        let mut c = fixed();
        c.correction.theta_m = Some(-1.11);
        let e = Engine::new(&c);
        assert_eq!(
            e.model(),
            None,
            "Θi was never given, yet the model is {:?}",
            e.model()
        );
    }
}
