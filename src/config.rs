//! The TOML configuration shared by `gyrofix run`, `replay`, `fit` and `check-config`.
//!
//! Every key has a default (the same values as the commented `config/gyrofix.toml`), so a bare
//! log replays with no file at all. Unknown keys are errors, and every error names the file, the
//! line and the key, because the person reading it is at sea with no one to ask.

use serde::{Deserialize, Deserializer};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A duration written as a string (`"60s"`, `"15min"`, `"1h 30min"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Dur(pub Duration);

impl Dur {
    pub const fn secs(s: u64) -> Dur {
        Dur(Duration::from_secs(s))
    }
    pub const fn millis(ms: u64) -> Dur {
        Dur(Duration::from_millis(ms))
    }
    /// In microseconds, the engine's unit.
    pub fn micros(&self) -> i64 {
        self.0.as_micros().min(i64::MAX as u128) as i64
    }
    pub fn as_secs_f64(&self) -> f64 {
        self.0.as_secs_f64()
    }
}

impl<'de> Deserialize<'de> for Dur {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        // humantime reads `M` as months and `y` as years: "5M" for five minutes would be a
        // timeout of five months, accepted without a word. Nothing here is set in those.
        let long = s
            .split(|c: char| !c.is_ascii_alphabetic())
            .find(|u| matches!(*u, "M" | "month" | "months" | "y" | "year" | "years"));
        if let Some(u) = long {
            return Err(serde::de::Error::custom(format!(
                "`{s}`: `{u}` is months or years, longer than any gyrofix setting (minutes are \
                 \"min\" or \"m\"); write e.g. \"60s\" or \"15min\""
            )));
        }
        humantime::parse_duration(s.trim()).map(Dur).map_err(|e| {
            serde::de::Error::custom(format!(
                "`{s}` is not a duration ({e}); write e.g. \"60s\" or \"15min\""
            ))
        })
    }
}

impl fmt::Display for Dur {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", humantime::format_duration(self.0))
    }
}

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

/// Lag of the gyro behind the GPS attitude: estimated, or fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lag {
    Auto,
    Fixed(f64),
}

impl<'de> Deserialize<'de> for Lag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Num(f64),
            Str(String),
        }
        // serde's own words for a value of neither kind ("did not match any variant of
        // untagged enum Raw") would mean nothing to whoever edits the file.
        let raw = Raw::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "must be \"auto\", a duration like \"1.2s\" or \"-300ms\", or seconds as a number",
            )
        })?;
        match raw {
            Raw::Num(x) if x.is_finite() => Ok(Lag::Fixed(x)),
            Raw::Num(_) => Err(serde::de::Error::custom("lag must be finite")),
            Raw::Str(s) if s.trim() == "auto" => Ok(Lag::Auto),
            Raw::Str(s) => {
                let t = s.trim();
                let (neg, t) = t.strip_prefix('-').map_or((false, t), |r| (true, r));
                let d = humantime::parse_duration(t).map_err(|_| {
                    serde::de::Error::custom(format!(
                        "`{s}` is neither \"auto\" nor a duration like \"1.2s\" or \"-300ms\""
                    ))
                })?;
                let v = d.as_secs_f64();
                Ok(Lag::Fixed(if neg { -v } else { v }))
            }
        }
    }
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
    /// Serial device; prefer `/dev/serial/by-id/...` (ttyUSBn numbers move).
    pub port: Option<PathBuf>,
    pub baud: u32,
    pub allow_missing_checksum: bool,
    /// A line silent this long is reopened.
    pub timeout: Dur,
    /// Fail at start if the port does not exist (otherwise wait for it).
    pub required: bool,
}

impl Default for GyroConfig {
    fn default() -> Self {
        GyroConfig {
            port: None,
            baud: 4800,
            allow_missing_checksum: false,
            timeout: Dur::secs(5),
            required: false,
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeConfig {
    pub port: Option<PathBuf>,
    pub baud: u32,
    pub format: AttitudeFormat,
    pub allow_missing_checksum: bool,
    pub timeout: Dur,
    pub required: bool,
    /// Attitude lines arriving this long without one pair accepted: warned once, with why.
    pub unused_warning: Dur,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        AttitudeConfig {
            port: None,
            baud: 19200,
            format: AttitudeFormat::Auto,
            allow_missing_checksum: false,
            timeout: Dur::secs(30),
            required: false,
            unused_warning: Dur::secs(600),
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
            restart_gap: Dur::secs(300),
            change_threshold: 0.75,
            change_steps: 5,
            estimator: EstimatorKind::Paper,
            apply_speed_error: false,
            max_correction: 10.0,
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
}

impl Default for OutputPolicy {
    fn default() -> Self {
        OutputPolicy {
            stale_after: Dur::secs(2),
            startup: StartupPolicy::PassThrough,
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
#[derive(Clone, Debug, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub gyro: GyroConfig,
    pub attitude: AttitudeConfig,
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
            if message.is_empty() {
                message = "invalid".into();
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

    fn validate(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
        let err = |key: &str, message: String| ConfigError {
            file: path.to_owned(),
            line: find_key_line(text, key),
            key: Some(key.to_string()),
            message,
        };
        if !self.web.listen.is_empty() && self.web.listen.parse::<std::net::SocketAddr>().is_err() {
            return Err(err(
                "web.listen",
                format!(
                    "{:?} is not address:port (\"127.0.0.1:8080\", \"[::1]:8080\"; \"\" for no web page)",
                    self.web.listen
                ),
            ));
        }
        let c = &self.correction;
        if c.step.0 < Duration::from_secs(1) {
            return Err(err(
                "correction.step",
                format!("step {} is shorter than 1s", c.step),
            ));
        }
        if c.gap_step.0 < Duration::from_secs(1) {
            return Err(err(
                "correction.gap_step",
                format!("{} is shorter than 1s", c.gap_step),
            ));
        }
        if c.min_pairs == 0 {
            return Err(err("correction.min_pairs", "must be at least 1".into()));
        }
        for (k, v) in [
            ("correction.theta_m", c.theta_m),
            ("correction.theta_i", c.theta_i),
        ] {
            if let Some(v) = v {
                if !v.is_finite() || v.abs() > c.max_correction {
                    return Err(err(
                        k,
                        format!("{v} is outside ±max_correction ({})", c.max_correction),
                    ));
                }
            }
        }
        if !(c.max_correction > 0.0 && c.max_correction <= 45.0) {
            return Err(err(
                "correction.max_correction",
                "must be in (0, 45] degrees".into(),
            ));
        }
        if !(c.coverage > 0.0 && c.coverage <= 90.0) {
            return Err(err(
                "correction.coverage",
                "must be in (0, 90] degrees".into(),
            ));
        }
        if c.lag_max.0 > Duration::from_secs(30) {
            return Err(err("correction.lag_max", "at most 30s".into()));
        }
        if let Lag::Fixed(l) = c.lag {
            if l.abs() > c.lag_max.as_secs_f64() {
                return Err(err(
                    "correction.lag",
                    format!("{l}s is beyond lag_max ({})", c.lag_max),
                ));
            }
        }
        let s = &self.screening;
        for (k, v) in [
            ("screening.mrms_max", s.mrms_max),
            ("screening.brms_max", s.brms_max),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(err(
                    k,
                    format!("{v} must be a positive number (inf: not checked)"),
                ));
            }
        }
        for (k, v) in [
            ("screening.heading_sd_max", s.heading_sd_max),
            ("screening.pitch_max", s.pitch_max),
            ("screening.roll_max", s.roll_max),
            ("screening.outlier", s.outlier),
            ("screening.max_turn_rate", s.max_turn_rate),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(k, format!("{v} must be a positive number")));
            }
        }
        if s.outlier_window < 3 || s.outlier_window > 1001 {
            return Err(err(
                "screening.outlier_window",
                "must be between 3 and 1001".into(),
            ));
        }
        self.validate_bounds(text, path)?;
        for (i, o) in self.output.iter().enumerate() {
            let key = |k: &str| format!("output[{i}].{k}");
            let e = |k: &str, m: String| ConfigError {
                file: path.to_owned(),
                line: find_array_key_line(text, "output", i, k),
                key: Some(key(k)),
                message: m,
            };
            match o.kind {
                OutputKind::Serial if o.port.is_none() => {
                    return Err(e("port", "a serial output needs a port".into()))
                }
                OutputKind::Udp => match &o.addr {
                    None => {
                        return Err(e("addr", "a udp output needs addr = \"host:port\"".into()))
                    }
                    Some(a) => match a.parse::<std::net::SocketAddr>() {
                        Err(_) => {
                            return Err(e(
                                "addr",
                                format!("`{a}` is not an address like \"127.0.0.1:10110\""),
                            ))
                        }
                        // Every send to these fails (EINVAL), for as long as the daemon runs.
                        Ok(sa) if sa.ip().is_unspecified() || sa.port() == 0 => {
                            return Err(e(
                                "addr",
                                format!(
                                    "`{a}` cannot be sent to (an unspecified address or port 0): \
                                     name the receiving host and port, like \"127.0.0.1:10110\""
                                ),
                            ))
                        }
                        Ok(_) => {}
                    },
                },
                _ => {}
            }
            // The formatter's own rule: a talker it refuses would make the output silent.
            let emittable = match o.talker.as_bytes() {
                [a, b] => crate::sentence::Talker([*a, *b]).is_emittable(),
                _ => false,
            };
            if o.talker != "mirror" && !emittable {
                let why = if o.talker.starts_with('P') {
                    " (a talker starting with P makes the sentence proprietary: \
                     the output would send nothing)"
                } else {
                    ""
                };
                return Err(e(
                    "talker",
                    format!(
                        "`{}` is neither \"mirror\" nor two capital letters or digits \
                         not starting with P{why}",
                        o.talker
                    ),
                ));
            }
            if o.decimals > crate::sentence::format::MAX_DECIMALS {
                return Err(e(
                    "decimals",
                    format!("at most {}", crate::sentence::format::MAX_DECIMALS),
                ));
            }
            if o.queue == 0 {
                return Err(e("queue", "must be at least 1".into()));
            }
            if o.queue > QUEUE_MAX {
                return Err(e(
                    "queue",
                    format!(
                        "{} is more than {QUEUE_MAX}: a heading older than policy.stale_after \
                         (at most 1m) is dropped anyway, so a longer queue only takes memory \
                         (it is allocated at start)",
                        o.queue
                    ),
                ));
            }
            if o.kind == OutputKind::Serial {
                if !(BAUD_MIN..=BAUD_MAX).contains(&o.baud) {
                    return Err(e("baud", baud_message(o.baud)));
                }
                if o.port.as_ref().is_some_and(|p| p.as_os_str().is_empty()) {
                    return Err(e("port", EMPTY_PORT.into()));
                }
            }
        }
        Ok(())
    }
}

impl Config {
    /// Bounds on durations, counts and rates. Past them the daemon does something no one at sea
    /// wants (reopens a line in a loop or never, drops every sentence as stale, takes every gyro
    /// sentence as a power cut, never fits the model, labels an outage GPS) and says nothing
    /// about it. Each error names the key and states the bound.
    fn validate_bounds(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
        let err = |key: &str, message: String| ConfigError {
            file: path.to_owned(),
            line: find_key_line(text, key),
            key: Some(key.to_string()),
            message,
        };
        // A bound between two keys is reported against the first of them the file sets.
        let set_in_file = |keys: &[&'static str]| {
            keys.iter()
                .copied()
                .find(|k| key_line(text, k).is_some())
                .unwrap_or(keys[0])
        };
        let at_least = |key: &str, v: Dur, min: Duration, why: &str| {
            if v.0 < min {
                Err(err(key, format!("{v} is shorter than {}: {why}", Dur(min))))
            } else {
                Ok(())
            }
        };
        // Upper bounds: a value past them is a slip (10h for 10s) that makes the daemon quietly
        // wrong rather than refuse, found by a review feeding absurd values.
        let at_most = |key: &str, v: Dur, max: Duration, why: &str| {
            if v.0 > max {
                Err(err(key, format!("{v} is longer than {}: {why}", Dur(max))))
            } else {
                Ok(())
            }
        };
        let c = &self.correction;
        at_most(
            "correction.gps_timeout",
            c.gps_timeout,
            Duration::from_secs(600),
            "GPS counts as present this long after its last pair, so through a longer \
             outage the correction would go out labelled gps, with the GPS's uncertainty, \
             while the gyro drifts",
        )?;
        at_most(
            "correction.step",
            c.step,
            Duration::from_secs(3600),
            "the model is fitted to the mean a-ghdg of each step (the paper's steps are \
             minutes long), and a longer step averages across course changes",
        )?;
        at_most(
            "correction.gap_step",
            c.gap_step,
            Duration::from_secs(6 * 3600),
            "inside a GPS gap the estimate is carried forward once a gap step (the paper's \
             15 min), and a longer one reacts to a course change hours late",
        )?;
        // 100 Hz is faster than any attitude receiver sends.
        let most_pairs = c.step.0.as_secs_f64() * 100.0;
        if c.min_pairs as f64 > most_pairs {
            return Err(err(
                set_in_file(&["correction.min_pairs", "correction.step"]),
                format!(
                    "min_pairs {} is more than a step of {} can hold even at 100 Hz ({}): no \
                     step would be good and the model would never be fitted",
                    c.min_pairs, c.step, most_pairs as u64
                ),
            ));
        }
        let s = &self.screening;
        if s.max_turn_rate < 0.1 {
            return Err(err(
                "screening.max_turn_rate",
                format!(
                    "{} °/s is below 0.1: a ship at sea yaws faster than that, and no record \
                     would pair",
                    s.max_turn_rate
                ),
            ));
        }
        if s.outlier > 45.0 {
            return Err(err(
                "screening.outlier",
                format!("{}° is more than 45°: it would screen nothing", s.outlier),
            ));
        }
        if s.seapath_quality_max > 1 {
            return Err(err(
                "screening.seapath_quality_max",
                format!(
                    "{} accepts headings the Seapath itself reports as invalid ($PSXN,20 \
                     heading quality: 0 normal, 1 reduced, 2 invalid): at most 1",
                    s.seapath_quality_max
                ),
            ));
        }
        for (key, baud) in [
            ("gyro.baud", self.gyro.baud),
            ("attitude.baud", self.attitude.baud),
        ] {
            if !(BAUD_MIN..=BAUD_MAX).contains(&baud) {
                return Err(err(key, baud_message(baud)));
            }
        }
        for (key, port) in [
            ("gyro.port", &self.gyro.port),
            ("attitude.port", &self.attitude.port),
        ] {
            if port.as_ref().is_some_and(|p| p.as_os_str().is_empty()) {
                return Err(err(key, EMPTY_PORT.into()));
            }
        }

        for (key, v) in [
            ("gyro.timeout", self.gyro.timeout),
            ("attitude.timeout", self.attitude.timeout),
        ] {
            at_least(
                key,
                v,
                Duration::from_secs(1),
                "a line silent this long is closed and reopened, so it would be reopened \
                 between its own sentences, over and over",
            )?;
            at_most(
                key,
                v,
                Duration::from_secs(3600),
                "a line silent this long is reopened, and a port that stopped delivering \
                 (a stuck adapter) would go that long without",
            )?;
        }

        at_least(
            "screening.max_gyro_gap",
            s.max_gyro_gap,
            Duration::from_millis(100),
            "the gyro is not interpolated across a longer gap, so no GPS record would pair \
             with a gyro sending at 10 Hz or slower",
        )?;
        at_least(
            "screening.seapath_quality_age",
            s.seapath_quality_age,
            Duration::from_secs(1),
            "a Seapath quality record ($PSXN,20) gates the headings for this long and a \
             heading without a younger one is rejected (quality stale), so a receiver \
             reporting once a second would have its headings rejected between reports",
        )?;

        if c.restart_gap <= s.max_gyro_gap {
            return Err(err(
                set_in_file(&["correction.restart_gap", "screening.max_gyro_gap"]),
                format!(
                    "restart_gap {} must be longer than screening.max_gyro_gap ({}): every gyro \
                     gap the pairing interpolates across would be taken as a restart (a power \
                     cut) and the fit's steps thrown away",
                    c.restart_gap, s.max_gyro_gap
                ),
            ));
        }
        at_least(
            "correction.gps_window",
            c.gps_window,
            Duration::from_secs(1),
            "the GPS correction is the mean of the good pairs in this window, which would \
             then hold one record or none",
        )?;
        if c.lag == Lag::Auto {
            let grid = Duration::from_secs_f64(crate::engine::lag::GRID_S);
            at_least(
                "correction.lag_max",
                c.lag_max,
                // The lag search's grid: a `lag_max` below it searches 0 only.
                grid,
                &format!(
                    "with lag = \"auto\" the search steps in {} and would try a lag of 0 only; \
                     for no lag write lag = \"0s\"",
                    Dur(grid)
                ),
            )?;
        }
        // A GPS record is paired once the gyro has passed its time plus the lag, and GPS counts
        // as fresh while the newest pair's record is younger than gps_timeout: a timeout below
        // the lag calls GPS absent from its first pair on, and one below the lag plus the
        // records' interval calls it absent between pairs (GPS and model take turns).
        let (lag_key, lag_name, lag) = match c.lag {
            Lag::Auto => ("correction.lag_max", "lag_max", c.lag_max.0),
            // A negative lag (the gyro leads) pairs a record as soon as it arrives.
            Lag::Fixed(l) => (
                "correction.lag",
                "lag",
                Duration::try_from_secs_f64(l.max(0.0)).unwrap_or(Duration::MAX),
            ),
        };
        let need = lag.saturating_add(Duration::from_secs(1));
        if c.gps_timeout.0 < need {
            return Err(err(
                set_in_file(&["correction.gps_timeout", lag_key]),
                format!(
                    "gps_timeout {} is shorter than {lag_name} + 1s ({}): a GPS record is \
                     paired only once the gyro has passed its time plus the lag, so GPS at 1 Hz \
                     would count as absent between its pairs (below the lag, always)",
                    c.gps_timeout,
                    Dur(need)
                ),
            ));
        }
        if c.coverage_steps == 0 {
            return Err(err(
                "correction.coverage_steps",
                "must be at least 1 (0 would refit a parameter from no steps near its heading)"
                    .into(),
            ));
        }
        let need = c
            .step
            .0
            .saturating_mul(u32::try_from(c.coverage_steps).unwrap_or(u32::MAX));
        if c.fit_window.0 < need {
            return Err(err(
                set_in_file(&[
                    "correction.fit_window",
                    "correction.step",
                    "correction.coverage_steps",
                ]),
                format!(
                    "fit_window {} is shorter than coverage_steps × step ({} × {} = {}), the time \
                     the steps a refit needs take to collect: the model would seldom or never \
                     be fitted",
                    c.fit_window,
                    c.coverage_steps,
                    c.step,
                    Dur(need)
                ),
            ));
        }
        if c.change_steps == 0 {
            return Err(err(
                "correction.change_steps",
                "must be at least 1 (0 would declare a change of the gyro's curve on every \
                 good step)"
                    .into(),
            ));
        }
        if !(c.change_threshold.is_finite() && c.change_threshold > 0.0) {
            return Err(err(
                "correction.change_threshold",
                format!(
                    "{} must be a positive number of degrees (0 would count every good step \
                     towards a change of the gyro's curve)",
                    c.change_threshold
                ),
            ));
        }

        let u = &self.uncertainty;
        for (k, v) in [
            ("uncertainty.gps_sd", u.gps_sd),
            ("uncertainty.drift_per_hour", u.drift_per_hour),
            ("uncertainty.model_sd", u.model_sd),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(err(k, format!("{v} must be a finite number, 0 or more")));
            }
        }

        at_least(
            "policy.stale_after",
            self.policy.stale_after,
            Duration::from_millis(100),
            "a heading older than this is never sent, so every corrected heading would be \
             dropped as stale",
        )?;
        if self.policy.stale_after.0 > Duration::from_secs(60) {
            return Err(err(
                "policy.stale_after",
                format!(
                    "{} is longer than 1m: a heading that old is no heading for an ADCP",
                    self.policy.stale_after
                ),
            ));
        }
        at_least(
            "state.interval",
            self.state.interval,
            Duration::from_secs(1),
            "the daemon saves its state at most once a second",
        )?;
        Ok(())
    }
}

/// Output queue length at most: a minute of 50 Hz, more than `policy.stale_after` lets wait.
const QUEUE_MAX: usize = 10_000;
/// Serial rates accepted: from a 50-baud teleprinter line to 4 Mbaud USB adapters.
const BAUD_MIN: u32 = 50;
const BAUD_MAX: u32 = 4_000_000;
const EMPTY_PORT: &str = "is empty: name the device (/dev/serial/by-id/...), or leave the key out";

fn baud_message(baud: u32) -> String {
    format!(
        "{baud} is not a serial rate: between {BAUD_MIN} and {BAUD_MAX} (usually 4800 to 115200)"
    )
}

/// The dotted key set on 1-based `line` (`correction.step`, `output[1].queue`), from the table
/// headers above it; `None` when the line sets no key.
fn key_at_line(text: &str, line: usize) -> Option<String> {
    let mut table = String::new();
    let mut arrays: Vec<(String, usize)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let l = strip_comment(raw);
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let name = name.trim().to_string();
            let n = match arrays.iter_mut().find(|(a, _)| *a == name) {
                Some((_, n)) => {
                    *n += 1;
                    *n
                }
                None => {
                    arrays.push((name.clone(), 0));
                    0
                }
            };
            table = format!("{name}[{n}]");
        } else if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            table = name.trim().to_string();
        } else if i + 1 == line {
            let (k, _) = l.split_once('=')?;
            let k = k.trim().trim_matches('"');
            return Some(if table.is_empty() {
                k.to_string()
            } else {
                format!("{table}.{k}")
            });
        }
        if i + 1 >= line {
            return None;
        }
    }
    None
}

fn unknown_field(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    Some(rest[..rest.find('`')?].to_string())
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

fn strip_comment(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

/// Line of `table.key` in the text, for errors found after parsing; the table's line when the
/// key is not set (it has its default).
pub(crate) fn find_key_line(text: &str, dotted: &str) -> Option<usize> {
    let (key, table) = key_and_table_lines(text, dotted);
    key.or(table)
}

/// Line of `table.key` in the text, if the file sets it.
fn key_line(text: &str, dotted: &str) -> Option<usize> {
    key_and_table_lines(text, dotted).0
}

fn key_and_table_lines(text: &str, dotted: &str) -> (Option<usize>, Option<usize>) {
    let Some((table, key)) = dotted.rsplit_once('.') else {
        return (None, None);
    };
    let mut current = String::new();
    let mut table_line = None;
    for (i, raw) in text.lines().enumerate() {
        let l = strip_comment(raw);
        if l.starts_with('[') {
            current = l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if current == table {
                table_line = Some(i + 1);
            }
        } else if current == table && l.split('=').next().map(str::trim) == Some(key) {
            return (Some(i + 1), table_line);
        }
    }
    (None, table_line)
}

/// Line of `key` in the `index`-th `[[array]]` table.
fn find_array_key_line(text: &str, array: &str, index: usize, key: &str) -> Option<usize> {
    let header = format!("[[{array}]]");
    let mut seen: isize = -1;
    let mut header_line = None;
    for (i, raw) in text.lines().enumerate() {
        let l = strip_comment(raw);
        if l.starts_with('[') {
            if l.replace(' ', "") == header {
                seen += 1;
                if seen == index as isize {
                    header_line = Some(i + 1);
                }
            } else if seen == index as isize {
                break;
            }
        } else if seen == index as isize && l.split('=').next().map(str::trim) == Some(key) {
            return Some(i + 1);
        }
    }
    header_line
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Config, ConfigError> {
        Config::parse(s, Path::new("test.toml"))
    }

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(parse("").unwrap(), Config::default());
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let e = parse("[correction]\nstep = \"60s\"\nstpe = \"15min\"\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        assert_eq!(e.key.as_deref(), Some("correction.stpe"));
        let s = e.to_string();
        assert!(s.starts_with("test.toml:3: key `correction.stpe`"), "{s}");
    }

    #[test]
    fn bad_duration_names_the_key() {
        let e = parse("\n[correction]\nstep = \"soon\"\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        assert_eq!(e.key.as_deref(), Some("correction.step"));
        assert!(e.message.contains("not a duration"), "{}", e.message);
    }

    #[test]
    fn wrong_type_names_the_key() {
        let e = parse("[attitude]\nbaud = \"fast\"\n").unwrap_err();
        assert_eq!(e.line, Some(2));
        assert_eq!(e.key.as_deref(), Some("attitude.baud"));
    }

    #[test]
    fn semantic_errors_find_their_line() {
        let e = parse("[correction]\n# comment\nmin_pairs = 0\n").unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(3), Some("correction.min_pairs"))
        );
        let e = parse(
            "[[output]]\nkind = \"stdout\"\n[[output]]\nkind = \"udp\"\naddr = \"nowhere\"\n",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(5), Some("output[1].addr"))
        );
    }

    #[test]
    fn a_talker_the_formatter_refuses_is_a_config_error() {
        for bad in ["PA", "P1", "he", "H", "HEX", "H-", "É"] {
            let text = format!(
                "[[output]]\nkind = \"stdout\"\n[[output]]\nkind = \"stdout\"\n# x\ntalker = \"{bad}\"\n"
            );
            let e = parse(&text).unwrap_err();
            assert_eq!(
                (e.line, e.key.as_deref()),
                (Some(6), Some("output[1].talker")),
                "{bad}"
            );
            assert!(e.message.contains("not starting with P"), "{}", e.message);
            let s = e.to_string();
            assert!(s.starts_with("test.toml:6: key `output[1].talker`"), "{s}");
        }
        let e = parse("[[output]]\nkind = \"stdout\"\ntalker = \"PA\"\n").unwrap_err();
        assert!(e.message.contains("proprietary"), "{}", e.message);
        // What the formatter accepts, the configuration accepts: digits too.
        for good in ["mirror", "GP", "HC", "IN", "A1", "0A"] {
            let c = parse(&format!(
                "[[output]]\nkind = \"stdout\"\ntalker = \"{good}\"\n"
            ))
            .unwrap();
            assert_eq!(c.output[0].talker, good);
        }
    }

    /// Every printable two-character talker: the configuration accepts exactly those the
    /// formatter writes a sentence with.
    #[test]
    fn config_accepts_exactly_the_talkers_the_formatter_emits() {
        use crate::sentence::format::{format_heading, SentenceBuf};
        use crate::sentence::{HeadingKind, Talker};
        let printable = (b' '..=b'~').filter(|&b| b != b'"' && b != b'\\');
        for a in printable.clone() {
            for b in printable.clone() {
                let t = [a, b];
                let text = format!(
                    "[[output]]\nkind = \"stdout\"\ntalker = \"{}\"\n",
                    std::str::from_utf8(&t).unwrap()
                );
                let mut out = SentenceBuf::default();
                format_heading(&mut out, HeadingKind::Hdt, Talker(t), 12.0, 2);
                assert_eq!(parse(&text).is_ok(), !out.is_empty(), "{text}");
            }
        }
    }

    /// `text` is rejected, naming `key` on `line`, with `bound` in the message.
    #[track_caller]
    fn rejected(text: &str, line: usize, key: &str, bound: &str) {
        let e = parse(text).unwrap_err();
        assert_eq!((e.line, e.key.as_deref()), (Some(line), Some(key)), "{e}");
        assert!(e.message.contains(bound), "{e}");
        let s = e.to_string();
        assert!(
            s.starts_with(&format!("test.toml:{line}: key `{key}`")),
            "{s}"
        );
    }

    #[test]
    fn input_timeouts_are_at_least_1s() {
        rejected(
            "[gyro]\n# x\ntimeout = \"0s\"\n",
            3,
            "gyro.timeout",
            "shorter than 1s",
        );
        rejected(
            "[attitude]\ntimeout = \"500ms\"\n",
            2,
            "attitude.timeout",
            "500ms is shorter than 1s",
        );
        parse("[gyro]\ntimeout = \"1s\"\n[attitude]\ntimeout = \"1s\"\n").unwrap();
    }

    #[test]
    fn max_gyro_gap_is_at_least_100ms() {
        rejected(
            "[screening]\nmax_gyro_gap = \"0s\"\n",
            2,
            "screening.max_gyro_gap",
            "shorter than 100ms",
        );
        parse("[screening]\nmax_gyro_gap = \"100ms\"\n").unwrap();
    }

    #[test]
    fn seapath_quality_age_is_at_least_1s() {
        rejected(
            "[screening]\nseapath_quality_age = \"0s\"\n",
            2,
            "screening.seapath_quality_age",
            "shorter than 1s",
        );
    }

    #[test]
    fn restart_gap_is_longer_than_max_gyro_gap() {
        rejected(
            "[correction]\nstep = \"60s\"\nrestart_gap = \"0s\"\n",
            3,
            "correction.restart_gap",
            "longer than screening.max_gyro_gap (2s)",
        );
        rejected(
            "[correction]\nrestart_gap = \"2s\"\n",
            2,
            "correction.restart_gap",
            "longer than screening.max_gyro_gap (2s)",
        );
        // Only the gap is set: the error points at it.
        rejected(
            "[screening]\nmax_gyro_gap = \"10min\"\n",
            2,
            "screening.max_gyro_gap",
            "restart_gap 5m must be longer than screening.max_gyro_gap (10m)",
        );
        parse("[correction]\nrestart_gap = \"3s\"\n").unwrap();
    }

    #[test]
    fn gps_window_is_at_least_1s() {
        rejected(
            "[correction]\ngps_window = \"0s\"\n",
            2,
            "correction.gps_window",
            "shorter than 1s",
        );
    }

    #[test]
    fn gps_timeout_is_longer_than_the_lag() {
        rejected(
            "[correction]\ngps_timeout = \"0s\"\n",
            2,
            "correction.gps_timeout",
            "shorter than lag_max + 1s (4s)",
        );
        rejected(
            "[correction]\nlag = \"900ms\"\ngps_timeout = \"1800ms\"\n",
            3,
            "correction.gps_timeout",
            "shorter than lag + 1s (1s 900ms)",
        );
        // Only the lag search is set: the error points at it.
        rejected(
            "[correction]\nlag_max = \"20s\"\n",
            2,
            "correction.lag_max",
            "gps_timeout 10s is shorter than lag_max + 1s (21s)",
        );
        parse("[correction]\nlag = \"0s\"\ngps_timeout = \"1s\"\n").unwrap();
        parse("[correction]\nlag = \"900ms\"\ngps_timeout = \"1900ms\"\n").unwrap();
        // The gyro leads: a record is paired as soon as it arrives.
        parse("[correction]\nlag = \"-900ms\"\ngps_timeout = \"1s\"\n").unwrap();
    }

    #[test]
    fn lag_max_covers_one_grid_step_when_the_lag_is_estimated() {
        rejected(
            "[correction]\nlag_max = \"0s\"\n",
            2,
            "correction.lag_max",
            "shorter than 50ms",
        );
        parse("[correction]\nlag_max = \"0s\"\nlag = \"0s\"\n").unwrap();
        parse("[correction]\nlag_max = \"50ms\"\n").unwrap();
    }

    #[test]
    fn coverage_and_change_steps_are_at_least_1() {
        rejected(
            "[correction]\ncoverage_steps = 0\n",
            2,
            "correction.coverage_steps",
            "at least 1",
        );
        rejected(
            "[correction]\nchange_steps = 0\n",
            2,
            "correction.change_steps",
            "at least 1",
        );
    }

    #[test]
    fn change_threshold_is_positive() {
        for v in ["0.0", "-1.0", "nan", "inf"] {
            rejected(
                &format!("[correction]\nchange_threshold = {v}\n"),
                2,
                "correction.change_threshold",
                "positive number of degrees",
            );
        }
    }

    /// Found by a review: a number too large for its type is refused by the TOML reader before
    /// serde has a path, and the error named the line but no key.
    #[test]
    fn a_number_too_large_for_its_type_names_its_key() {
        rejected(
            "[[output]]\nkind = \"stdout\"\n[[output]]\nkind = \"stdout\"\nqueue = 18446744073709551616\n",
            5,
            "output[1].queue",
            "",
        );
        rejected(
            "# x\n[correction]\ncoverage_steps = 99999999999999999999\n",
            3,
            "correction.coverage_steps",
            "",
        );
    }

    /// Found by a review feeding slips and absurd values: each was accepted, and each made the
    /// daemon quietly wrong (`gps_timeout = "10h"` labelled 30 h of GPS outages `gps` with an
    /// uncertainty of 0.005° while the error was 0.78° RMS) or abort at start (a queue of 10^10
    /// entries is a 1.2 TB allocation).
    #[test]
    fn slips_and_absurd_values_are_refused_naming_the_key() {
        for (text, line, key, why) in [
            (
                "[correction]\ngps_timeout = \"10h\"\n",
                2,
                "correction.gps_timeout",
                "longer than 10m",
            ),
            (
                "[correction]\nstep = \"25h\"\n",
                2,
                "correction.step",
                "longer than 1h",
            ),
            (
                "[correction]\ngap_step = \"1day\"\n",
                2,
                "correction.gap_step",
                "longer than 6h",
            ),
            (
                "[gyro]\ntimeout = \"1000000000h\"\n",
                2,
                "gyro.timeout",
                "longer than 1h",
            ),
            (
                "[attitude]\ntimeout = \"2h\"\n",
                2,
                "attitude.timeout",
                "longer than 1h",
            ),
            (
                "[correction]\nmin_pairs = 4294967295\n",
                2,
                "correction.min_pairs",
                "never be fitted",
            ),
            (
                "[screening]\nmax_turn_rate = 1e-300\n",
                2,
                "screening.max_turn_rate",
                "below 0.1",
            ),
            (
                "[screening]\noutlier = 1e308\n",
                2,
                "screening.outlier",
                "screen nothing",
            ),
            (
                "[screening]\nseapath_quality_max = 2\n",
                2,
                "screening.seapath_quality_max",
                "invalid",
            ),
            ("[gyro]\nbaud = 0\n", 2, "gyro.baud", "not a serial rate"),
            (
                "[attitude]\nbaud = 4294967295\n",
                2,
                "attitude.baud",
                "not a serial rate",
            ),
            ("[gyro]\nport = \"\"\n", 2, "gyro.port", "is empty"),
            (
                "[[output]]\nkind = \"stdout\"\nqueue = 10000000000\n",
                3,
                "output[0].queue",
                "more than 10000",
            ),
            (
                "[[output]]\nkind = \"serial\"\nport = \"/dev/ttyS0\"\nbaud = 0\n",
                4,
                "output[0].baud",
                "not a serial rate",
            ),
            (
                "[[output]]\nkind = \"serial\"\nport = \"\"\n",
                3,
                "output[0].port",
                "is empty",
            ),
            (
                "[[output]]\nkind = \"udp\"\naddr = \"0.0.0.0:0\"\n",
                3,
                "output[0].addr",
                "cannot be sent to",
            ),
            (
                "[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:0\"\n",
                3,
                "output[0].addr",
                "cannot be sent to",
            ),
        ] {
            rejected(text, line, key, why);
        }
        // What a ship uses still passes.
        parse(
            "[gyro]\nbaud = 4800\ntimeout = \"1h\"\n[correction]\ngps_timeout = \"10min\"\n\
             step = \"15min\"\n[screening]\nseapath_quality_max = 1\n[[output]]\n\
             kind = \"udp\"\naddr = \"239.192.0.1:10110\"\nqueue = 10000\n",
        )
        .unwrap();
    }

    #[test]
    fn fit_window_holds_coverage_steps_steps() {
        rejected(
            "[correction]\nfit_window = \"0s\"\n",
            2,
            "correction.fit_window",
            "shorter than coverage_steps × step (3 × 1m = 3m)",
        );
        // The step is set, the fit window is not: the error points at the step.
        rejected(
            "[correction]\nstep = \"1h\"\ncoverage_steps = 7\n",
            2,
            "correction.step",
            "fit_window 6h is shorter than coverage_steps × step (7 × 1h = 7h)",
        );
        parse("[correction]\nfit_window = \"3min\"\n").unwrap();
    }

    #[test]
    fn uncertainties_are_finite_and_not_negative() {
        for k in ["gps_sd", "drift_per_hour", "model_sd"] {
            for v in ["-0.1", "nan", "inf"] {
                rejected(
                    &format!("[uncertainty]\n{k} = {v}\n"),
                    2,
                    &format!("uncertainty.{k}"),
                    "finite number, 0 or more",
                );
            }
            parse(&format!("[uncertainty]\n{k} = 0.0\n")).unwrap();
        }
    }

    #[test]
    fn stale_after_is_at_least_100ms() {
        rejected(
            "[policy]\nstale_after = \"0s\"\n",
            2,
            "policy.stale_after",
            "shorter than 100ms",
        );
        parse("[policy]\nstale_after = \"100ms\"\n").unwrap();
        rejected(
            "[policy]\nstale_after = \"2min\"\n",
            2,
            "policy.stale_after",
            "longer than 1m",
        );
    }

    #[test]
    fn a_lag_of_the_wrong_type_is_explained_in_words() {
        for v in ["true", "[1]"] {
            let e = parse(&format!("[correction]\nlag = {v}\n")).unwrap_err();
            assert_eq!(
                (e.line, e.key.as_deref()),
                (Some(2), Some("correction.lag")),
                "{e}"
            );
            assert!(e.message.contains("must be \"auto\", a duration"), "{e}");
            assert!(!e.message.contains("untagged"), "{e}");
        }
        assert_eq!(
            parse("[correction]\nlag = 0.5\n").unwrap().correction.lag,
            Lag::Fixed(0.5)
        );
    }

    /// humantime's `M` is a month: "5M" meant for minutes must not become a five-month timeout.
    #[test]
    fn months_and_years_are_refused_with_the_minute_spelled_out() {
        for v in ["5M", "1month", "2 months", "1y", "1year 2days"] {
            rejected(
                &format!("[gyro]\ntimeout = \"{v}\"\n"),
                2,
                "gyro.timeout",
                "months or years",
            );
        }
        assert_eq!(
            parse("[gyro]\ntimeout = \"5m\"\n").unwrap().gyro.timeout,
            Dur::secs(300)
        );
        parse("[state]\nmax_age = \"2weeks\"\n").unwrap();
    }

    #[test]
    fn rms_limits_may_be_infinite_but_not_zero() {
        let c = parse("[screening]\nmrms_max = inf\nbrms_max = inf\n").unwrap();
        assert!(c.screening.mrms_max.is_infinite() && c.screening.brms_max.is_infinite());
        rejected(
            "[screening]\nbrms_max = 0.0\n",
            2,
            "screening.brms_max",
            "inf: not checked",
        );
        rejected(
            "[screening]\nmrms_max = nan\n",
            2,
            "screening.mrms_max",
            "positive",
        );
    }

    #[test]
    fn state_interval_is_at_least_1s() {
        rejected(
            "[state]\ninterval = \"0s\"\n",
            2,
            "state.interval",
            "shorter than 1s",
        );
    }

    /// The audit's configuration: every zero duration it tried is now an error.
    #[test]
    fn zero_durations_are_rejected() {
        let text = "[policy]\nstale_after = \"0s\"\n[correction]\nrestart_gap = \"0s\"\n\
                    gps_window = \"0s\"\nfit_window = \"0s\"\n[gyro]\ntimeout = \"0s\"\n";
        assert!(parse(text).is_err());
    }

    #[test]
    fn lag_and_enums() {
        let c = parse(
            "[correction]\nlag = \"-300ms\"\nmodel = \"sin\"\n[attitude]\nformat = \"seapath\"\n",
        )
        .unwrap();
        assert_eq!(c.correction.lag, Lag::Fixed(-0.3));
        assert_eq!(c.correction.model, ModelForm::Sin);
        assert_eq!(c.attitude.format, AttitudeFormat::Seapath);
        let e = parse("[attitude]\nformat = \"garmin\"\n").unwrap_err();
        assert_eq!(e.key.as_deref(), Some("attitude.format"));
    }

    #[test]
    fn the_example_config_is_valid_and_is_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/gyrofix.toml");
        let c = Config::load(&path).unwrap();
        let mut expect = Config {
            output: c.output.clone(),
            ..Config::default()
        };
        expect.gyro.port = c.gyro.port.clone();
        expect.attitude.port = c.attitude.port.clone();
        assert_eq!(
            c, expect,
            "config/gyrofix.toml must show the built-in defaults"
        );
    }
}
