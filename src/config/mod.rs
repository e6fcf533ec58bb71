//! The TOML configuration shared by `gyrofix run`, `replay`, `fit` and `check-config`.
//!
//! Every key has a default (the same values as the commented `config/gyrofix.toml`), so a bare
//! log replays with no file at all. Unknown keys are errors, and every error names the file, the
//! line and the key, because the person reading it is at sea with no one to ask.

mod bounds;
mod duration;
mod locate;
mod settling;
mod sources;
mod units;
mod words;

pub use self::duration::Dur;
pub(crate) use self::locate::find_key_line;
pub use self::sources::{InputKeys, Source, UdpSource};
pub use self::units::NAME_MAX;
pub use crate::engine::params::{
    AttitudeFormat, EstimatorKind, Lag, LeadMode, ModelForm, Settling,
};

use self::locate::{key_at_line, line_of, unknown_field};
use serde::Deserialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// What the daemon emits before any correction exists.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StartupPolicy {
    /// Pass the gyro heading through uncorrected (THS mode E when emitting THS; source `none`).
    #[default]
    PassThrough,
    /// Emit nothing until a correction exists.
    Silent,
}

/// What goes out when no gyro is healthy (`[policy] backup`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BackupPolicy {
    /// Nothing: the output stops, as with one gyro and no backup.
    None,
    /// The first attitude receiver with a fresh screened record: its heading, aligned to the
    /// primary, as source `backup` (THS mode E). The default: an ADCP with a GPS heading
    /// loses nothing, an ADCP with no heading loses its currents (README, "Several gyros").
    #[default]
    Attitude,
}

/// The sentence type of an output.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum OutputSentence {
    /// The same type as the gyro's sentence.
    #[default]
    Mirror,
    Hdt,
    Ths,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum OutputKind {
    Serial,
    Udp,
    Stdout,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GyroConfig {
    /// Names its raw log files (`<name>-YYYY-MM-DD.log`), status and journal lines: 1 to 32
    /// letters, digits, `-` or `_`. Unset: `gyro` for the first, `gyro2`, `gyro3`... after.
    #[serde(default, deserialize_with = "units::name")]
    pub name: String,
    /// Serial device; prefer `/dev/serial/by-id/...` (ttyUSBn numbers move).
    pub port: Option<PathBuf>,
    pub baud: u32,
    pub allow_missing_checksum: bool,
    /// A line silent this long is reopened.
    pub timeout: Dur,
    /// Fail at start if the port does not exist (otherwise wait for it).
    pub required: bool,
    /// `ADDR:PORT` to listen on for NMEA datagrams, instead of `port` (docs/network-inputs.md).
    pub udp: Option<String>,
    /// Multicast group a `udp` input joins.
    pub group: Option<String>,
    /// Local interface address the group is joined on (default: the kernel's choice).
    pub interface: Option<String>,
    /// Source addresses a `udp` input accepts (empty: any).
    pub allow: Vec<String>,
    /// `HOST:PORT` of an NMEA server to connect to, instead of `port`.
    pub tcp: Option<String>,
    /// Written as one of `[[gyro]]`: messages name it `gyro[i]`, not `gyro`.
    #[serde(skip)]
    pub(crate) listed: bool,
}

impl Default for GyroConfig {
    fn default() -> Self {
        GyroConfig {
            name: "gyro".into(),
            port: None,
            baud: 4800,
            allow_missing_checksum: false,
            timeout: Dur::secs(5),
            required: false,
            udp: None,
            group: None,
            interface: None,
            allow: Vec::new(),
            tcp: None,
            listed: false,
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeConfig {
    /// As for `[gyro]`; unset: `attitude`, `attitude2`...
    #[serde(default, deserialize_with = "units::name")]
    pub name: String,
    pub port: Option<PathBuf>,
    pub baud: u32,
    pub format: AttitudeFormat,
    pub allow_missing_checksum: bool,
    pub timeout: Dur,
    pub required: bool,
    /// Attitude lines arriving this long without one pair accepted: warned once, with why.
    pub unused_warning: Dur,
    /// The network sources, as for `[gyro]`.
    pub udp: Option<String>,
    pub group: Option<String>,
    pub interface: Option<String>,
    pub allow: Vec<String>,
    pub tcp: Option<String>,
    /// Written as one of `[[attitude]]`.
    #[serde(skip)]
    pub(crate) listed: bool,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        AttitudeConfig {
            name: "attitude".into(),
            port: None,
            baud: 19200,
            format: AttitudeFormat::Auto,
            allow_missing_checksum: false,
            timeout: Dur::secs(30),
            required: false,
            unused_warning: Dur::secs(600),
            udp: None,
            group: None,
            interface: None,
            allow: Vec::new(),
            tcp: None,
            listed: false,
        }
    }
}

/// Limits a GPS attitude record must meet to be paired with the gyro.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ScreeningConfig {
    /// Ashtech measurement RMS, metres (UHDAS: 0.015).
    pub mrms_max: f64,
    /// Ashtech baseline RMS, metres (UHDAS: 0.2).
    pub brms_max: f64,
    /// POS MV heading standard deviation, degrees (UHDAS: 0.018–0.02).
    pub heading_sd_max: f64,
    /// POS MV aiding status at least this (0 = do not check).
    pub aiding_min: u8,
    /// POS MV IMU status must be one of these (empty = do not check). Vendors number it
    /// differently: a POS MV sends 1 with a good IMU.
    pub imu_ok: Vec<u8>,
    /// Seapath `$PSXN,20` heading quality at most this (0 normal, 1 reduced, 2 invalid).
    pub seapath_quality_max: u8,
    /// A Seapath quality record gates the headings for this long; once the input has reported
    /// its quality, a heading without a report this recent is rejected ("quality stale").
    pub seapath_quality_age: Dur,
    pub pitch_max: f64,
    pub roll_max: f64,
    /// Reject a-ghdg further than this from the recent median, degrees.
    pub outlier: f64,
    /// How many recent a-ghdg values the median is taken over.
    pub outlier_window: usize,
    /// Do not pair while the gyro turns faster than this, degrees per second.
    pub max_turn_rate: f64,
    /// Do not interpolate the gyro across a gap longer than this.
    pub max_gyro_gap: Dur,
}

impl Default for ScreeningConfig {
    fn default() -> Self {
        ScreeningConfig {
            mrms_max: 0.015,
            brms_max: 0.2,
            heading_sd_max: 0.02,
            aiding_min: 0,
            imu_ok: Vec::new(),
            seapath_quality_max: 0,
            seapath_quality_age: Dur::secs(5),
            pitch_max: 20.0,
            roll_max: 30.0,
            outlier: 3.0,
            outlier_window: 31,
            max_turn_rate: 3.0,
            max_gyro_gap: Dur::secs(2),
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CorrectionConfig {
    /// Step length (the paper: 15 min; real time wants about a minute).
    pub step: Dur,
    /// Good pairs a step needs to be a good step.
    pub min_pairs: u32,
    pub model: ModelForm,
    /// Nominal Θm (correction at heading 0°), degrees, until the data say otherwise.
    pub theta_m: Option<f64>,
    /// Nominal Θi (correction at heading 180°), degrees.
    pub theta_i: Option<f64>,
    /// Rolling window of good steps the model is refitted over.
    pub fit_window: Dur,
    /// A parameter is constrained only by steps within this many degrees of its heading.
    pub coverage: f64,
    /// ... and only by at least this many such steps.
    pub coverage_steps: usize,
    /// Step of the estimator's recursion inside a GPS gap (the paper's 15 min, for which its
    /// time constants hold).
    pub gap_step: Dur,
    /// Real-time GPS correction: mean of the good pairs in this trailing window.
    pub gps_window: Dur,
    /// GPS counts as absent when no good pair is younger than this.
    pub gps_timeout: Dur,
    /// Lag of the gyro behind the attitude receiver: "auto" or a duration ("0.8s", "-200ms").
    pub lag: Lag,
    /// Largest lag the estimate searches.
    pub lag_max: Dur,
    /// The corrected heading carried forward by the gyro's lag behind real time: "auto"
    /// (learnt against the GPS, applied where it helps), "off", or a duration ("1.2s").
    pub lead: LeadMode,
    /// A gyro silence this long is taken as a restart: the model is refitted from new steps only.
    pub restart_gap: Dur,
    /// A new good step further than this from the model (degrees) counts towards a curve change.
    pub change_threshold: f64,
    /// ... and this many in a row declare one.
    pub change_steps: usize,
    /// How gaps are filled after a change of heading: "offset" (default) or "paper".
    pub estimator: EstimatorKind,
    /// Add the gyro speed error of paper eq. 1 (only when the gyro's own compensation is off).
    pub apply_speed_error: bool,
    /// Never emit a correction larger than this, degrees.
    pub max_correction: f64,
    /// How a gap's correction follows the gyro's settling after a turn: "auto" (learnt from
    /// the turns with GPS), "off" (at once) or a time constant ("10min").
    pub settling: Settling,
}

impl Default for CorrectionConfig {
    fn default() -> Self {
        CorrectionConfig {
            step: Dur::secs(60),
            min_pairs: 10,
            model: ModelForm::Auto,
            theta_m: None,
            theta_i: None,
            fit_window: Dur::secs(6 * 3600),
            coverage: 45.0,
            coverage_steps: 3,
            gap_step: Dur::secs(900),
            gps_window: Dur::secs(60),
            gps_timeout: Dur::secs(10),
            lag: Lag::Auto,
            lag_max: Dur::secs(3),
            lead: LeadMode::Auto,
            restart_gap: Dur::secs(300),
            change_threshold: 0.75,
            change_steps: 5,
            estimator: EstimatorKind::Paper,
            apply_speed_error: false,
            max_correction: 10.0,
            settling: Settling::Auto,
        }
    }
}

/// Growth of the correction's uncertainty away from good GPS.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct UncertaintyConfig {
    /// Standard deviation of one GPS heading, degrees.
    pub gps_sd: f64,
    /// Drift of the gyro error with time, degrees per hour (Fig. 2: ~0.8° over days).
    pub drift_per_hour: f64,
    /// Error of the model where it stands in for data, degrees (used until a fit gives its RMS).
    pub model_sd: f64,
}

impl Default for UncertaintyConfig {
    fn default() -> Self {
        UncertaintyConfig {
            gps_sd: 0.05,
            drift_per_hour: 0.2,
            model_sd: 0.3,
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    pub kind: OutputKind,
    pub port: Option<PathBuf>,
    #[serde(default = "default_out_baud")]
    pub baud: u32,
    /// `host:port` (unicast or multicast) for `udp`.
    pub addr: Option<String>,
    #[serde(default)]
    pub sentence: OutputSentence,
    /// Two-character talker (capital letters or digits, not starting with `P`: the formatter's
    /// rule, [`crate::sentence::Talker::is_emittable`]), or "mirror" (the gyro's).
    #[serde(default = "default_talker")]
    pub talker: String,
    #[serde(default = "default_decimals")]
    pub decimals: u8,
    /// Sentences held for a slow output before the oldest is dropped.
    #[serde(default = "default_queue")]
    pub queue: usize,
}

fn default_out_baud() -> u32 {
    4800
}
fn default_talker() -> String {
    "mirror".into()
}
fn default_decimals() -> u8 {
    2
}
fn default_queue() -> usize {
    64
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputPolicy {
    /// No gyro sentence for this long: emit nothing (never repeat a stale heading).
    pub stale_after: Dur,
    pub startup: StartupPolicy,
    /// A preferred gyro (earlier in the file) must be healthy this long before the output
    /// returns to it, so that a flapping line does not flap the output.
    pub hold: Dur,
    pub backup: BackupPolicy,
}

impl Default for OutputPolicy {
    fn default() -> Self {
        OutputPolicy {
            stale_after: Dur::secs(2),
            startup: StartupPolicy::PassThrough,
            hold: Dur::secs(60),
            backup: BackupPolicy::default(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    pub dir: PathBuf,
    /// Warn when the raw-log disk has less than this much logging left at the current rate
    /// (0 never warns).
    pub low_space_warning: Dur,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            dir: PathBuf::from("/var/log/gyrofix"),
            low_space_warning: Dur::secs(7 * 86_400),
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StateConfig {
    pub path: PathBuf,
    /// A saved state older than this is not restored.
    pub max_age: Dur,
    pub interval: Dur,
}

impl Default for StateConfig {
    fn default() -> Self {
        StateConfig {
            path: PathBuf::from("/var/lib/gyrofix/state.toml"),
            max_age: Dur::secs(7 * 24 * 3600),
            interval: Dur::secs(60),
        }
    }
}

/// `[status]`: the local socket `gyrofix status` asks.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StatusConfig {
    /// Unix socket the daemon answers `gyrofix status` on (a read-only snapshot; nothing sent
    /// there can change the daemon). Created mode 0660: readable by the service's group only.
    /// Its directory must exist (systemd's `RuntimeDirectory=gyrofix` makes /run/gyrofix). An
    /// empty string: no socket.
    pub socket: PathBuf,
}

impl Default for StatusConfig {
    fn default() -> Self {
        StatusConfig {
            socket: PathBuf::from("/run/gyrofix/status.sock"),
        }
    }
}

/// `[web]`: the read-only web page for the lab screens (src/web, docs/web.md).
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WebConfig {
    /// `address:port` the page and its API are served on, e.g. "127.0.0.1:8080", or
    /// "192.168.1.20:8080" for the lab's network. Empty (the default): no web server. Off by
    /// default because it is the daemon's only TCP listener: opening one is the operator's
    /// choice of address, never the package's.
    pub listen: String,
}

/// The whole file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[gyro]`, or several `[[gyro]]` in priority order (the output follows the first
    /// healthy one); never empty.
    #[serde(deserialize_with = "units::one_or_many")]
    pub gyro: Vec<GyroConfig>,
    /// `[attitude]`, or several `[[attitude]]` in priority order; never empty.
    #[serde(deserialize_with = "units::one_or_many")]
    pub attitude: Vec<AttitudeConfig>,
    pub screening: ScreeningConfig,
    pub correction: CorrectionConfig,
    pub uncertainty: UncertaintyConfig,
    pub output: Vec<OutputConfig>,
    pub policy: OutputPolicy,
    pub log: LogConfig,
    pub state: StateConfig,
    pub status: StatusConfig,
    pub web: WebConfig,
}

impl Default for Config {
    /// One gyro and one attitude receiver, each with its defaults: a file without `[gyro]`.
    fn default() -> Self {
        Config {
            gyro: vec![GyroConfig::default()],
            attitude: vec![AttitudeConfig::default()],
            screening: ScreeningConfig::default(),
            correction: CorrectionConfig::default(),
            uncertainty: UncertaintyConfig::default(),
            output: Vec::new(),
            policy: OutputPolicy::default(),
            log: LogConfig::default(),
            state: StateConfig::default(),
            status: StatusConfig::default(),
            web: WebConfig::default(),
        }
    }
}

/// A configuration error that names where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": key `{k}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

impl Config {
    /// The engine's parameters, in its units: what `Engine::new` takes, for the primary pair
    /// (the first gyro and the first attitude receiver); [`Config::fleet_params`] has them all.
    pub fn engine_params(&self) -> crate::engine::Params {
        use crate::engine::params::{Correction, Params, Screening, Uncertainty};
        let (s, c, u) = (&self.screening, &self.correction, &self.uncertainty);
        let (g, a) = (&self.gyro[0], &self.attitude[0]);
        Params {
            gyro_allow_missing_checksum: g.allow_missing_checksum,
            attitude_allow_missing_checksum: a.allow_missing_checksum,
            attitude_format: a.format,
            screening: Screening {
                mrms_max: s.mrms_max,
                brms_max: s.brms_max,
                heading_sd_max: s.heading_sd_max,
                aiding_min: s.aiding_min,
                imu_ok: s.imu_ok.clone(),
                seapath_quality_max: s.seapath_quality_max,
                seapath_quality_age: s.seapath_quality_age.micros(),
                pitch_max: s.pitch_max,
                roll_max: s.roll_max,
                outlier: s.outlier,
                outlier_window: s.outlier_window,
                max_turn_rate: s.max_turn_rate,
                max_gyro_gap: s.max_gyro_gap.micros(),
            },
            correction: Correction {
                step: c.step.micros(),
                min_pairs: c.min_pairs,
                model: c.model,
                theta_m: c.theta_m,
                theta_i: c.theta_i,
                fit_window: c.fit_window.micros(),
                coverage: c.coverage,
                coverage_steps: c.coverage_steps,
                gap_step: c.gap_step.micros(),
                gps_window: c.gps_window.micros(),
                gps_timeout: c.gps_timeout.micros(),
                lag: c.lag,
                lag_max_s: c.lag_max.as_secs_f64(),
                lead: c.lead,
                restart_gap: c.restart_gap.micros(),
                change_threshold: c.change_threshold,
                change_steps: c.change_steps,
                estimator: c.estimator,
                apply_speed_error: c.apply_speed_error,
                max_correction: c.max_correction,
                settling: c.settling,
            },
            uncertainty: Uncertainty {
                gps_sd: u.gps_sd,
                drift_per_hour: u.drift_per_hour,
                model_sd: u.model_sd,
            },
        }
    }

    /// Reads and validates a file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: path.to_owned(),
            line: None,
            key: None,
            message: format!("cannot read: {e}"),
        })?;
        Config::parse(&text, path)
    }

    /// Parses and validates `text`, reporting errors against `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Config, ConfigError> {
        let de = toml::Deserializer::new(text);
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            let line = inner.span().map(|s| line_of(text, s.start));
            let mut message = inner.message().to_string();
            // The path already ends at an unknown field; at the top level serde names it only
            // in the message.
            let key = match key.as_str() {
                // A value the TOML reader itself refuses (a number too large for its type)
                // comes without a path: the key is the one on its line.
                "." | "" => {
                    unknown_field(&message).or_else(|| line.and_then(|l| key_at_line(text, l)))
                }
                k => Some(k.to_string()),
            };
            // An error the reader gives no span for (one raised past its own call): the line
            // of the key, or of its table.
            let line = line.or_else(|| key.as_deref().and_then(|k| find_key_line(text, k)));
            if message.is_empty() {
                message = "invalid".into();
            }
            if let Some(k) = &key {
                let value = line
                    .and_then(|l| text.lines().nth(l - 1))
                    .and_then(|l| l.split_once('='))
                    .map(|(_, v)| v.split('#').next().unwrap_or(v));
                message = words::in_words(&message, k, value);
            }
            ConfigError {
                file: path.to_owned(),
                line,
                key,
                message,
            }
        })?;
        cfg.validate(text, path)?;
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod units_tests;
