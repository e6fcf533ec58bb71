//! The correction engine: pure and deterministic. Events `(timestamp, input, line)` go in; for
//! every accepted gyro sentence a corrected heading comes out. No clock, no port, no file: the
//! daemon, the replay, the simulator and the tests all drive this same state machine.

use crate::config::Config;
use crate::sentence::format::SentenceBuf;
use crate::sentence::{HeadingKind, Talker};
use crate::time::Micros;

/// Which input line an event came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Input {
    Gyro,
    Attitude,
}

/// Where the correction applied to a gyro sentence came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// Recent good GPS pairs.
    Gps,
    /// The paper's estimator: the last GPS correction blended with the model.
    Estimator,
    /// The error model alone (after a course change of 90° or more, or nominal parameters).
    Model,
    /// No correction exists yet: the gyro passes through.
    None,
}

impl Source {
    pub fn as_str(&self) -> &'static str {
        match self {
            Source::Gps => "gps",
            Source::Estimator => "estimator",
            Source::Model => "model",
            Source::None => "none",
        }
    }
}

/// The corrected heading for one gyro sentence.
#[derive(Clone, Copy, Debug)]
pub struct Corrected {
    pub t: Micros,
    /// The gyro's heading as received.
    pub gyro_heading: f64,
    /// a-ghdg applied, degrees (GPS − gyro sign).
    pub correction: f64,
    /// `gyro + correction`, in [0, 360).
    pub corrected_heading: f64,
    pub source: Source,
    /// One-sigma uncertainty of the correction, degrees.
    pub uncertainty: f64,
    /// Gyro speed error of paper eq. 1, degrees, when position and speed are known.
    pub speed_error: Option<f64>,
    /// The gyro sentence's type and talker, which outputs mirror by default.
    pub gyro_kind: HeadingKind,
    pub gyro_talker: Talker,
}

/// How one output writes the corrected heading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputFormat {
    /// `None`: the gyro's own sentence type.
    pub sentence: Option<SentenceChoice>,
    /// `None`: the gyro's own talker.
    pub talker: Option<Talker>,
    pub decimals: u8,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SentenceChoice {
    Hdt,
    Ths,
}

pub struct Engine {}

impl Engine {
    pub fn new(cfg: &Config) -> Engine {
        let _ = cfg;
        Engine {}
    }

    /// Feeds one line. Returns the corrected heading when the line is an accepted gyro sentence.
    pub fn handle(&mut self, t: Micros, input: Input, line: &[u8]) -> Option<Corrected> {
        let _ = (t, input, line);
        unimplemented!()
    }
}

impl Corrected {
    /// Formats the corrected sentence for one output.
    pub fn format(&self, fmt: &OutputFormat, out: &mut SentenceBuf) {
        let _ = (fmt, out);
        unimplemented!()
    }
}

/// What the engine has counted since it started.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    pub gyro_lines: u64,
    pub attitude_lines: u64,
    /// Gyro sentences accepted (one corrected heading each).
    pub gyro_accepted: u64,
    /// Attitude records with a usable heading (before pairing).
    pub attitude_records: u64,
    /// Attitude records paired with the interpolated gyro.
    pub pairs: u64,
    /// Pairs that passed every screen and feed the correction.
    pub accepted: u64,
    /// Lines or records dropped, by reason (`checksum`, `brms`, `outlier`, `turn rate`, ...).
    pub rejected: std::collections::BTreeMap<&'static str, u64>,
    pub ignored: u64,
}

/// A snapshot for the periodic status line and `gyrofix status`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Status {
    pub source: Source,
    pub correction: Option<f64>,
    pub uncertainty: Option<f64>,
    /// Age of the last good GPS pair at the last event, seconds.
    pub gps_age_s: Option<f64>,
    pub lag_s: f64,
    pub form: &'static str,
    pub theta_m: Option<f64>,
    pub theta_i: Option<f64>,
    /// Time of the last refit.
    pub fitted_at: Option<Micros>,
}

/// What survives a restart: saved by the daemon every minute, restored at start.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EngineState {
    pub version: u32,
    pub saved_at: Micros,
    /// Last committed step correction and the gyro heading it was observed at.
    pub correction: Option<f64>,
    pub correction_heading: Option<f64>,
    pub correction_source: Source,
    pub correction_time: Option<Micros>,
    pub uncertainty: f64,
    pub form: String,
    pub theta_m: Option<f64>,
    pub theta_i: Option<f64>,
    pub lag_s: f64,
}

impl Engine {
    pub fn stats(&self) -> &Stats {
        unimplemented!()
    }
    pub fn status(&self) -> Status {
        unimplemented!()
    }
    pub fn state(&self, now: Micros) -> EngineState {
        let _ = now;
        unimplemented!()
    }
    /// Restores a saved state; a state that does not fit (version, values out of range) is refused.
    pub fn restore(&mut self, state: &EngineState) -> Result<(), String> {
        let _ = state;
        unimplemented!()
    }
}
