//! The engine's parameters: what the screening, the correction and the uncertainty are told,
//! in the engine's own units (durations in [`Micros`] or seconds, converted once when the
//! parameters are made rather than on every event). `config` composes them from the TOML file;
//! the engine knows nothing of files, ports or outputs.
//!
//! The enums derive `Deserialize` so that the configuration can name them directly: the
//! spelling in the file and the value the engine acts on are the same type.

pub use super::lead::LeadMode;
use crate::time::{Micros, MICROS_PER_SEC};
use serde::Deserialize;

/// Which GPS attitude format the attitude input carries.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum AttitudeFormat {
    /// Whatever arrives; when several families arrive the one with quality figures wins.
    #[default]
    Auto,
    Ashtech,
    Posmv,
    Seapath,
    Hdt,
}

/// Form of the heading-dependent error model (paper eq. 2).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum ModelForm {
    /// `(Θm − Θi)·|cos(h/2)| + Θi`, cusp at 180°.
    Cos,
    /// `(Θi − Θm)·|sin(h/2)| + Θm`, cusp at 0° (after the paper's power failure).
    Sin,
    /// Picks the form that fits the recent good steps better.
    #[default]
    Auto,
}

/// Lag of the gyro behind the GPS attitude: estimated, or fixed (seconds). Its `Deserialize`
/// is the configuration's, which reads durations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lag {
    Auto,
    Fixed(f64),
}

/// How the estimator fills a GPS gap after a change of heading.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// The paper's: `datafrac·previous + (1 − datafrac)·model(h)`, so after a large turn the
    /// absolute model value replaces the data.
    #[default]
    Paper,
    /// The paper's weights applied to the model's *change* of heading only:
    /// `previous + (1 − datafrac)·(model(h) − model(h_previous))`, which keeps the offset the GPS
    /// last saw (drift with time, latitude and temperature, which the model does not know) across
    /// a turn. Identical to `paper` while the model matches the data.
    Offset,
}

/// How the hold-over correction follows the gyro's settling after a course change
/// (`engine::settling`). Its `Deserialize` is the configuration's, which reads durations.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Settling {
    /// Learnt from the turns made with GPS present; at once until a slower settling is clearly
    /// seen.
    #[default]
    Auto,
    /// At once: the correction moves to the model's value at the new heading.
    Off,
    /// A time constant, seconds (0: at once).
    Fixed(f64),
}

/// Everything the engine is told at its start.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    /// Gyro lines without a checksum are taken.
    pub gyro_allow_missing_checksum: bool,
    /// Attitude lines without a checksum are taken.
    pub attitude_allow_missing_checksum: bool,
    /// The attitude families the attitude input takes.
    pub attitude_format: AttitudeFormat,
    pub screening: Screening,
    pub correction: Correction,
    pub uncertainty: Uncertainty,
}

/// Limits a GPS attitude record must meet to be paired with the gyro.
#[derive(Clone, Debug, PartialEq)]
pub struct Screening {
    /// Ashtech measurement RMS, metres.
    pub mrms_max: f64,
    /// Ashtech baseline RMS, metres.
    pub brms_max: f64,
    /// POS MV heading standard deviation, degrees.
    pub heading_sd_max: f64,
    /// POS MV aiding status at least this (0 = do not check).
    pub aiding_min: u8,
    /// POS MV IMU status must be one of these (empty = do not check).
    pub imu_ok: Vec<u8>,
    /// Seapath `$PSXN,20` heading quality at most this (0 normal, 1 reduced, 2 invalid).
    pub seapath_quality_max: u8,
    /// How long a Seapath quality record gates the headings.
    pub seapath_quality_age: Micros,
    pub pitch_max: f64,
    pub roll_max: f64,
    /// Reject a-ghdg further than this from the recent median, degrees.
    pub outlier: f64,
    /// How many recent a-ghdg values the median is taken over.
    pub outlier_window: usize,
    /// Do not pair while the gyro turns faster than this, degrees per second.
    pub max_turn_rate: f64,
    /// Do not interpolate the gyro across a gap longer than this.
    pub max_gyro_gap: Micros,
}

/// How the correction is worked out: steps, the model and its fit, the GPS window, the lag.
#[derive(Clone, Debug, PartialEq)]
pub struct Correction {
    /// Step length.
    pub step: Micros,
    /// Good pairs a step needs to be a good step.
    pub min_pairs: u32,
    pub model: ModelForm,
    /// Nominal Θm (correction at heading 0°), degrees, until the data say otherwise.
    pub theta_m: Option<f64>,
    /// Nominal Θi (correction at heading 180°), degrees.
    pub theta_i: Option<f64>,
    /// Rolling window of good steps the model is refitted over.
    pub fit_window: Micros,
    /// A parameter is constrained only by steps within this many degrees of its heading.
    pub coverage: f64,
    /// ... and only by at least this many such steps.
    pub coverage_steps: usize,
    /// Step of the estimator's recursion inside a GPS gap.
    pub gap_step: Micros,
    /// Real-time GPS correction: mean of the good pairs in this trailing window.
    pub gps_window: Micros,
    /// GPS counts as absent when no good pair is younger than this.
    pub gps_timeout: Micros,
    pub lag: Lag,
    /// Largest lag the estimate searches, seconds.
    pub lag_max_s: f64,
    /// The corrected heading carried forward to the instant it is sent (`lead.rs`).
    pub lead: LeadMode,
    /// A gyro silence this long is taken as a restart.
    pub restart_gap: Micros,
    /// A new good step further than this from the model (degrees) counts towards a curve change.
    pub change_threshold: f64,
    /// ... and this many in a row declare one.
    pub change_steps: usize,
    pub estimator: EstimatorKind,
    /// Add the gyro speed error of paper eq. 1.
    pub apply_speed_error: bool,
    /// Never emit a correction larger than this, degrees.
    pub max_correction: f64,
    /// How the correction inside a GPS gap follows the gyro's settling after a turn.
    pub settling: Settling,
}

/// Growth of the correction's uncertainty away from good GPS.
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertainty {
    /// Standard deviation of one GPS heading, degrees.
    pub gps_sd: f64,
    /// Drift of the gyro error with time, degrees per hour.
    pub drift_per_hour: f64,
    /// Error of the model where it stands in for data, degrees (until a fit gives its RMS).
    pub model_sd: f64,
}

/// The configuration's defaults (`config` checks that its own compose to these), so that a
/// test can start an engine without a file.
impl Default for Screening {
    fn default() -> Self {
        Screening {
            mrms_max: 0.015,
            brms_max: 0.2,
            heading_sd_max: 0.02,
            aiding_min: 0,
            imu_ok: Vec::new(),
            seapath_quality_max: 0,
            seapath_quality_age: 5 * MICROS_PER_SEC,
            pitch_max: 20.0,
            roll_max: 30.0,
            outlier: 3.0,
            outlier_window: 31,
            max_turn_rate: 3.0,
            max_gyro_gap: 2 * MICROS_PER_SEC,
        }
    }
}

impl Default for Correction {
    fn default() -> Self {
        Correction {
            step: 60 * MICROS_PER_SEC,
            min_pairs: 10,
            model: ModelForm::Auto,
            theta_m: None,
            theta_i: None,
            fit_window: 6 * 3600 * MICROS_PER_SEC,
            coverage: 45.0,
            coverage_steps: 3,
            gap_step: 900 * MICROS_PER_SEC,
            gps_window: 60 * MICROS_PER_SEC,
            gps_timeout: 10 * MICROS_PER_SEC,
            lag: Lag::Auto,
            lag_max_s: 3.0,
            lead: LeadMode::Auto,
            restart_gap: 300 * MICROS_PER_SEC,
            change_threshold: 0.75,
            change_steps: 5,
            estimator: EstimatorKind::Paper,
            apply_speed_error: false,
            max_correction: 10.0,
            settling: Settling::Auto,
        }
    }
}

impl Default for Uncertainty {
    fn default() -> Self {
        Uncertainty {
            gps_sd: 0.05,
            drift_per_hour: 0.2,
            model_sd: 0.3,
        }
    }
}
