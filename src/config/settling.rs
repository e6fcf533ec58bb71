//! `[correction] settling`: how the correction inside a GPS gap follows the gyro's settling
//! after a turn, spelt `"auto"`, `"off"` or a time constant (`"10min"`); the engine's type
//! ([`Settling`]), read the way the file writes it.

use super::duration::parse;
use crate::engine::params::Settling;
use serde::{Deserialize, Deserializer};

/// Longest time constant the file may fix: beyond it a gap's correction would hardly move.
const SETTLING_MAX_S: f64 = 2.0 * 3600.0;

impl<'de> Deserialize<'de> for Settling {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let words = "must be \"auto\", \"off\" or a time constant like \"10min\"";
        let s = String::deserialize(d).map_err(|_| D::Error::custom(words))?;
        match s.trim() {
            "auto" => Ok(Settling::Auto),
            "off" => Ok(Settling::Off),
            t => {
                let v = parse(t)
                    .map_err(|_| D::Error::custom(format!("`{s}`: {words}")))?
                    .as_secs_f64();
                if v > SETTLING_MAX_S {
                    return Err(D::Error::custom(format!(
                        "`{s}` is longer than 2h: a correction settling that slowly would hardly \
                         move inside a gap"
                    )));
                }
                Ok(Settling::Fixed(v))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::config::Config;
    use crate::engine::params::Settling;
    use std::path::Path;

    fn parse(s: &str) -> Result<Config, crate::config::ConfigError> {
        Config::parse(s, Path::new("test.toml"))
    }

    #[test]
    fn settling_reads_auto_off_and_a_time_constant() {
        let read = |v: &str| {
            parse(&format!("[correction]\nsettling = {v}\n"))
                .unwrap()
                .engine_params()
                .correction
                .settling
        };
        assert_eq!(read("\"auto\""), Settling::Auto);
        assert_eq!(read("\"off\""), Settling::Off);
        assert_eq!(read("\"10min\""), Settling::Fixed(600.0));
        assert_eq!(read("\"0s\""), Settling::Fixed(0.0));
        assert_eq!(parse("").unwrap().correction.settling, Settling::Auto);
    }

    #[test]
    fn a_bad_settling_names_file_line_and_key() {
        for (v, says) in [
            ("\"soon\"", "must be \"auto\", \"off\" or a time constant"),
            ("10", "must be \"auto\", \"off\" or a time constant"),
            ("\"3h\"", "longer than 2h"),
        ] {
            let e = parse(&format!("[correction]\nstep = \"60s\"\nsettling = {v}\n")).unwrap_err();
            assert_eq!(
                (e.line, e.key.as_deref()),
                (Some(3), Some("correction.settling")),
                "{e}"
            );
            assert!(e.message.contains(says), "{v}: {e}");
            assert!(
                e.to_string()
                    .starts_with("test.toml:3: key `correction.settling`"),
                "{e}"
            );
        }
    }
}
