//! The correction engine: pure and deterministic. Events `(timestamp, input, line)` go in; for
//! every accepted gyro sentence a corrected heading comes out. No clock, no port, no file: the
//! daemon, the replay, the simulator and the tests all drive this same state machine.

mod core;
#[cfg(test)]
mod engine_tests;
pub mod estimator;
mod fifo;
pub mod fit;
pub mod fleet;
#[cfg(test)]
mod fleet_tests;
mod gap_calibration;
mod gate;
pub mod gyro_track;
mod holdover;
pub mod lag;
pub mod latency;
pub mod lead;
mod lead_fit;
pub mod model;
mod normal;
mod outlier;
mod pairing;
pub mod params;
pub mod robust;
mod saved;
pub mod screen;
pub mod settling;
pub mod sigma;
pub mod speed;
mod steps;
mod tally;
mod window;

pub use self::core::{Engine, CLOCK_BACK};
pub use self::fleet::{Fleet, FleetOut, FleetParams};
pub use self::params::Params;
pub use self::steps::StepRecord;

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
    /// No gyro is healthy: the heading is an attitude receiver's, aligned to the primary
    /// (`[policy] backup = "attitude"`), not a corrected gyro's.
    Backup,
}

impl Source {
    pub fn as_str(&self) -> &'static str {
        match self {
            Source::Gps => "gps",
            Source::Estimator => "estimator",
            Source::Model => "model",
            Source::None => "none",
            Source::Backup => "backup",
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
    /// `gyro + correction + lead`, in [0, 360).
    pub corrected_heading: f64,
    pub source: Source,
    /// One-sigma uncertainty of the correction, degrees.
    pub uncertainty: f64,
    /// Gyro speed error of paper eq. 1, degrees, when position and speed are known.
    pub speed_error: Option<f64>,
    /// What the heading was carried forward by, degrees: the gyro's lag behind real time
    /// predicted away (`lead.rs`); 0 without one.
    pub lead: f64,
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
    /// Pairs that passed every screen and feed the correction (`accepted` in the status and
    /// the replay summary, which keep their names).
    #[serde(rename = "accepted")]
    pub pairs_accepted: u64,
    /// Lines or records dropped, by reason (`checksum`, `brms`, `outlier`, `turn rate`, ...).
    pub rejected: std::collections::BTreeMap<&'static str, u64>,
    /// The part of `rejected` that is about one gyro line itself (a bad checksum, a malformed
    /// sentence), by reason.
    pub gyro_rejected: std::collections::BTreeMap<&'static str, u64>,
    /// The part of `rejected` that is about one attitude line or record itself (malformed, another
    /// format, failed a quality screen), by reason. Pair rejections (outlier, turn rate, ...) are
    /// counted in `rejected` only.
    pub attitude_rejected: std::collections::BTreeMap<&'static str, u64>,
    pub ignored: u64,
    /// The part of `ignored` that came on the attitude input (a gyro that also sends ROT or HRC
    /// has its own on the gyro input).
    pub attitude_ignored: u64,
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
    /// The attitude receiver's own latency in use, seconds: how long after their own time tags
    /// its records reach the PC, which assumes the PC's clock is disciplined (NTP or PTP).
    /// `None` while unknown, or not trusted ([`Status::clock_warning`]).
    pub attitude_latency_s: Option<f64>,
    /// What it was measured from, with it.
    pub attitude_latency_from: Option<latency::TagSource>,
    /// The latency measured is negative or too long for any receiver: the PC's clock looks off,
    /// and the latency is not used.
    pub clock_warning: Option<latency::ClockWarning>,
    /// The gyro's lag behind real time, seconds (its lag plus the latency), when known.
    pub behind_real_time_s: Option<f64>,
    /// The heading is carried forward now ([`lead`]).
    pub lead_on: bool,
    /// How the lead is set.
    pub lead_mode: lead::LeadMode,
    /// RMS of the heading against the GPS at the same instant, with the lead and without,
    /// degrees, out of sample, once scored.
    pub lead_scores: Option<(f64, f64)>,
}

/// What survives a restart: saved by the daemon every minute, restored at start.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EngineState {
    /// [`STATE_VERSION`]; a state of another version is refused.
    pub version: u32,
    /// Written as ISO 8601 UTC (`2026-12-13T09:17:54.123456Z`); read as that or as the integer
    /// microseconds since the epoch of earlier versions' files.
    #[serde(with = "saved::iso_micros")]
    pub saved_at: Micros,
    /// The correction the estimator carries on from.
    pub anchor: Option<Anchor>,
    /// The tuned error model.
    pub model: Option<model::ErrorModel>,
    /// Estimated lag of the gyro behind the GPS, seconds.
    pub lag_s: Option<f64>,
    /// The last fit of each UTC day, newest last.
    #[serde(default)]
    pub fits: Vec<FitRecord>,
    /// The gyro's settling time constant learnt with `settling = "auto"`, seconds, when it
    /// settles slowly (absent when at once).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_s: Option<f64>,
    /// The hold-over σ's calibration from the GPS's returns after gaps (absent before the
    /// first), so that a restart keeps what months of gaps have taught it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_calibration: Option<sigma::GapCalibration>,
}

pub const STATE_VERSION: u32 = 1;

/// The correction the estimator carries on from when GPS is absent.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Anchor {
    /// Correction, degrees (without the speed-error term when that is applied).
    pub correction: f64,
    /// The gyro heading it holds at.
    pub heading: f64,
    pub source: Source,
    /// Time of the last good GPS pair behind it.
    pub gps_time: Micros,
    /// Weight still on the GPS data (1 at GPS, the product of datafracs since).
    pub data_weight: f64,
    /// One-sigma uncertainty of the GPS correction itself.
    pub gps_sigma: f64,
}

/// A refit of the model, kept as fit history.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitRecord {
    pub at: Micros,
    pub fit: fit::Fit,
}

impl Corrected {
    /// Formats the corrected sentence for one output. THS carries mode A only when the
    /// correction comes from GPS and the gyro itself did not say "estimated"; otherwise E.
    pub fn format(&self, fmt: &OutputFormat, out: &mut SentenceBuf) {
        use crate::sentence::ThsMode;
        let gyro_estimated = self.gyro_kind == HeadingKind::Ths(ThsMode::Estimated);
        let mode = if self.source == Source::Gps && !gyro_estimated {
            ThsMode::Autonomous
        } else {
            ThsMode::Estimated
        };
        let kind = match fmt.sentence {
            None => match self.gyro_kind {
                HeadingKind::Hdt => HeadingKind::Hdt,
                HeadingKind::Ths(_) => HeadingKind::Ths(mode),
            },
            Some(SentenceChoice::Hdt) => HeadingKind::Hdt,
            Some(SentenceChoice::Ths) => HeadingKind::Ths(mode),
        };
        // The configuration only allows talkers that can be emitted; a mirrored one is whatever
        // the gyro sent, and the parser takes a lowercase one ("he"): uppercased, it is what the
        // gyro meant, and anything still unusable becomes HE, a gyro's own. An output never goes
        // silent over the gyro's spelling.
        let talker = fmt.talker.unwrap_or_else(|| {
            let t = Talker(self.gyro_talker.0.map(|b| b.to_ascii_uppercase()));
            if t.is_emittable() {
                t
            } else {
                Talker::HE
            }
        });
        crate::sentence::format::format_heading(
            out,
            kind,
            talker,
            self.corrected_heading,
            fmt.decimals,
        );
    }
}

impl Default for OutputFormat {
    fn default() -> Self {
        OutputFormat {
            sentence: None,
            talker: None,
            decimals: 2,
        }
    }
}
