//! Durations as the file writes them (`"60s"`, `"15min"`, `"1h 30min"`); the gyro's lag,
//! which is a duration that may be negative, `"auto"`, or a plain number of seconds; and the
//! lead, `"auto"`, `"off"` or a duration.

use super::{Lag, LeadMode};
use serde::{Deserialize, Deserializer};
use std::fmt;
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
        d.deserialize_str(DurVisitor)
    }
}

/// What a duration key takes, in the words a type error quotes (see `super::words`).
pub(super) const A_DURATION: &str = "a duration";

struct DurVisitor;

impl serde::de::Visitor<'_> for DurVisitor {
    type Value = Dur;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(A_DURATION)
    }

    fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Dur, E> {
        parse(s).map_err(E::custom)
    }
}

/// A duration as the file writes it: each number joined to its unit (`"10s"`, `"1h30m"`),
/// the parts of one duration optionally spaced (`"1h 30min"`).
pub(super) fn parse(s: &str) -> Result<Dur, String> {
    // humantime reads `M` as months and `y` as years: "5M" for five minutes would be a
    // timeout of five months, accepted without a word. Nothing here is set in those.
    let long = s
        .split(|c: char| !c.is_ascii_alphabetic())
        .find(|u| matches!(*u, "M" | "month" | "months" | "y" | "year" | "years"));
    if let Some(u) = long {
        return Err(format!(
            "`{s}`: `{u}` is months or years, longer than any gyrofix setting (minutes are \
             \"min\" or \"m\"); write e.g. \"60s\" or \"15min\""
        ));
    }
    // humantime joins what spaces part: "1 0s" would be ten seconds, "10 s" too. A number
    // without its unit is a slip of the keyboard, not a way of writing a duration.
    let parts = s.split_whitespace().count();
    let bare = s.split_whitespace().any(|part| {
        !part.starts_with(|c: char| c.is_ascii_digit())
            || !part.ends_with(|c: char| c.is_ascii_alphabetic())
    });
    if bare && parts > 1 {
        return Err(format!(
            "`{s}` is not one duration: write each number joined to its unit, like \"10s\", \
             \"2min\" or \"1h30m\" (spaces may part the units: \"1h 30min\")"
        ));
    }
    humantime::parse_duration(s.trim())
        .map(Dur)
        .map_err(|e| format!("`{s}` is not a duration ({e}); write e.g. \"60s\" or \"15min\""))
}

impl fmt::Display for Dur {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", humantime::format_duration(self.0))
    }
}

/// Lag is the engine's type; how the file spells it is the configuration's.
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
                let d = parse(t).map(|d| d.0).map_err(|_| {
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

/// The lead is the engine's type too; the file writes `"auto"`, `"off"` or a duration.
impl<'de> Deserialize<'de> for LeadMode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        const WORDS: &str = "must be \"auto\", \"off\" or a duration like \"1.2s\"";
        let s = String::deserialize(d).map_err(|_| serde::de::Error::custom(WORDS))?;
        match s.trim() {
            "auto" => Ok(LeadMode::Auto),
            "off" => Ok(LeadMode::Off),
            t => {
                let d = parse(t).map_err(|_| {
                    serde::de::Error::custom(format!(
                        "`{s}` is not \"auto\", \"off\" or a duration like \"1.2s\""
                    ))
                })?;
                Ok(LeadMode::Fixed(d.0.as_secs_f64()))
            }
        }
    }
}
