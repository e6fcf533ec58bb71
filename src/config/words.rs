//! Errors in the words of whoever edits the file: what a key was given and what it accepts,
//! in place of serde's (`invalid type: string "19200", expected u32`); and the names the
//! configuration spells its choices with, for messages that quote them back.

use super::duration::A_DURATION;
use super::{AttitudeFormat, EstimatorKind, ModelForm};
use std::fmt;

/// `message` from serde about `key` (dotted: `gyro.baud`, `output[0].kind`), `value` the text
/// after its `=` on its line, in words; a message it does not know is returned as it was.
pub(super) fn in_words(message: &str, key: &str, value: Option<&str>) -> String {
    let name = key.rsplit('.').next().unwrap_or(key);
    if message == "wanted string or table" {
        let offered = || choices(key);
        // An enum given a number, a true/false or a list.
        let given = value.map_or("this".to_string(), given_raw);
        let words = offered().map_or(String::new(), |w| {
            format!(
                ": one of {}",
                w.iter()
                    .map(|w| format!("\"{w}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        });
        let e = offered().map_or(String::new(), |w| format!(", e.g. {name} = \"{}\"", w[0]));
        return format!("{given}; give a word in quotes{words}{e}");
    }
    let (range, rest) = if let Some(r) = message.strip_prefix("invalid type: ") {
        (false, r)
    } else if let Some(r) = message.strip_prefix("invalid value: ") {
        (true, r)
    } else {
        return message.to_string();
    };
    let Some((unexpected, expected)) = rest.rsplit_once(", expected ") else {
        return message.to_string();
    };
    let Some(given) = Given::of(unexpected) else {
        return message.to_string();
    };
    let Some(wanted) = Wanted::of(expected) else {
        return message.to_string();
    };
    if range {
        if let (Given::Number(n), Wanted::Whole(lo, hi)) = (&given, &wanted) {
            return format!("{n} is out of range: give a whole number from {lo} to {hi}");
        }
        return message.to_string();
    }
    let e = wanted.example(name, &given);
    let e = if e.is_empty() {
        e
    } else {
        format!(", e.g. {e}")
    };
    format!("{}; give {}{e}", given.said(), wanted.said())
}

/// What a key was given, as serde's "unexpected" names it.
enum Given {
    Text(String),
    Number(String),
    Bool(String),
    List,
    Table,
}

impl Given {
    fn of(s: &str) -> Option<Given> {
        let quoted = |p: &str| {
            s.strip_prefix(p)
                .and_then(|r| r.strip_prefix('`'))
                .and_then(|r| r.strip_suffix('`'))
                .map(str::to_string)
        };
        if let Some(t) = s.strip_prefix("string ") {
            // serde quotes it with Rust's escapes: `string "19200"`.
            let t = t.strip_prefix('"').and_then(|t| t.strip_suffix('"'))?;
            return Some(Given::Text(t.to_string()));
        }
        quoted("integer ")
            .or_else(|| quoted("floating point "))
            .map(Given::Number)
            .or_else(|| quoted("boolean ").map(Given::Bool))
            .or(match s {
                "sequence" => Some(Given::List),
                "map" => Some(Given::Table),
                _ => None,
            })
    }

    fn said(&self) -> String {
        match self {
            Given::Text(t) => format!("\"{t}\" is text"),
            Given::Number(n) => format!("{n} is a number"),
            Given::Bool(b) => format!("{b} is a true/false"),
            Given::List => "a list [...] was given".into(),
            Given::Table => "a table was given".into(),
        }
    }
}

/// What a key accepts, as serde's "expected" names it.
enum Wanted {
    /// A whole number from .. to.
    Whole(i128, u128),
    Number,
    Bool,
    Text,
    Path,
    Duration,
    List,
    Table(String),
}

impl Wanted {
    fn of(s: &str) -> Option<Wanted> {
        Some(match s {
            "u8" => Wanted::Whole(0, u8::MAX as u128),
            "u16" => Wanted::Whole(0, u16::MAX as u128),
            "u32" => Wanted::Whole(0, u32::MAX as u128),
            "u64" | "usize" => Wanted::Whole(0, u64::MAX as u128),
            "i32" => Wanted::Whole(i32::MIN as i128, i32::MAX as u128),
            "i64" | "isize" => Wanted::Whole(i64::MIN as i128, i64::MAX as u128),
            "f32" | "f64" => Wanted::Number,
            "a boolean" => Wanted::Bool,
            "a string" => Wanted::Text,
            "path string" => Wanted::Path,
            A_DURATION => Wanted::Duration,
            "a sequence" => Wanted::List,
            _ => {
                // `[gyro]` and `[attitude]` are one table or an array of them
                // (`config/units.rs`): said as the one table.
                if let Some(one) = s.strip_prefix("a table [") {
                    return Some(Wanted::Table(one.split(']').next()?.to_string()));
                }
                let table = s.strip_prefix("struct ")?;
                Wanted::Table(table.trim_end_matches("Config").to_lowercase())
            }
        })
    }

    fn said(&self) -> &'static str {
        match self {
            Wanted::Whole(..) => "a whole number without quotes",
            Wanted::Number => "a number without quotes",
            Wanted::Bool => "true or false without quotes",
            Wanted::Text => "text in quotes",
            Wanted::Path => "a path in quotes",
            Wanted::Duration => {
                "a duration in quotes, a number joined to its unit: \"10s\", \"2min\", \"1h30m\""
            }
            Wanted::List => "a list in brackets",
            Wanted::Table(_) => "a table: a [name] line, its keys on the lines below",
        }
    }

    /// `name = ...` written as it takes it, from what was given where that shows it; empty where
    /// it does not.
    fn example(&self, name: &str, given: &Given) -> String {
        match (self, given) {
            (Wanted::Whole(..), Given::Text(t)) if t.trim().parse::<i128>().is_ok() => {
                format!("{name} = {}", t.trim())
            }
            (Wanted::Number, Given::Text(t)) if t.trim().parse::<f64>().is_ok() => {
                format!("{name} = {}", t.trim())
            }
            (Wanted::Bool, Given::Text(t)) if matches!(t.trim(), "true" | "false") => {
                format!("{name} = {}", t.trim())
            }
            (Wanted::Bool, _) => format!("{name} = true"),
            (Wanted::Text | Wanted::Path, Given::Number(n) | Given::Bool(n)) => {
                format!("{name} = \"{n}\"")
            }
            (Wanted::Duration, Given::Number(n)) => format!("{name} = \"{n}s\""),
            (Wanted::Duration, _) => format!("{name} = \"10s\""),
            (Wanted::List, Given::Number(n)) => format!("{name} = [{n}]"),
            (Wanted::Table(t), _) => format!("[{t}]"),
            _ => String::new(),
        }
    }
}

/// A value as written on its line (`5`, `true`, `[1, 2]`), said for what it is.
fn given_raw(v: &str) -> String {
    let v = v.trim();
    if v.starts_with('[') {
        format!("{v} is a list")
    } else if v == "true" || v == "false" {
        format!("{v} is a true/false")
    } else if v.starts_with('{') {
        format!("{v} is a table")
    } else {
        format!("{v} is a number")
    }
}

/// The words a key that names a choice takes, as the file spells them (`key` dotted, an
/// `[[output]]`'s with its index).
fn choices(key: &str) -> Option<&'static [&'static str]> {
    let key = match key.split_once('[') {
        Some((array, rest)) => format!("{array}{}", &rest[rest.find(']')? + 1..]),
        None => key.to_string(),
    };
    Some(match key.as_str() {
        "attitude.format" => &["auto", "ashtech", "posmv", "seapath", "hdt"],
        "correction.model" => &["auto", "cos", "sin"],
        "correction.estimator" => &["paper", "offset"],
        "policy.startup" => &["pass-through", "silent"],
        "output.kind" => &["serial", "udp", "stdout"],
        "output.sentence" => &["mirror", "hdt", "ths"],
        _ => return None,
    })
}

/// The configuration's spelling (`model = "auto"`), for messages that quote a setting back.
impl fmt::Display for ModelForm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ModelForm::Cos => "cos",
            ModelForm::Sin => "sin",
            ModelForm::Auto => "auto",
        })
    }
}

/// The configuration's spelling (`format = "seapath"`).
impl fmt::Display for AttitudeFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AttitudeFormat::Auto => "auto",
            AttitudeFormat::Ashtech => "ashtech",
            AttitudeFormat::Posmv => "posmv",
            AttitudeFormat::Seapath => "seapath",
            AttitudeFormat::Hdt => "hdt",
        })
    }
}

/// The configuration's spelling (`estimator = "paper"`).
impl fmt::Display for EstimatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            EstimatorKind::Paper => "paper",
            EstimatorKind::Offset => "offset",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use std::path::Path;

    /// Each word a message offers is one the file takes, and each Display name reads back.
    #[test]
    fn the_words_offered_are_the_words_taken() {
        let keys = [
            ("attitude", "format"),
            ("correction", "model"),
            ("correction", "estimator"),
            ("policy", "startup"),
        ];
        for (table, key) in keys {
            for w in choices(&format!("{table}.{key}")).unwrap() {
                let text = format!("[{table}]\n{key} = \"{w}\"\n");
                Config::parse(&text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"));
            }
        }
        for w in choices("output[0].kind").unwrap() {
            let place = match *w {
                "serial" => "port = \"/dev/null\"",
                "udp" => "addr = \"127.0.0.1:9\"",
                _ => "",
            };
            let text = format!("[[output]]\nkind = \"{w}\"\n{place}\n");
            Config::parse(&text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"));
        }
        for w in choices("output[1].sentence").unwrap() {
            let text = format!("[[output]]\nkind = \"stdout\"\nsentence = \"{w}\"\n");
            Config::parse(&text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"));
        }
        for w in choices("correction.model").unwrap() {
            let c = Config::parse(
                &format!("[correction]\nmodel = \"{w}\"\n"),
                Path::new("t.toml"),
            )
            .unwrap();
            assert_eq!(c.correction.model.to_string(), *w);
        }
        for w in choices("attitude.format").unwrap() {
            let c = Config::parse(
                &format!("[attitude]\nformat = \"{w}\"\n"),
                Path::new("t.toml"),
            )
            .unwrap();
            assert_eq!(c.attitude[0].format.to_string(), *w);
        }
        for w in choices("correction.estimator").unwrap() {
            let c = Config::parse(
                &format!("[correction]\nestimator = \"{w}\"\n"),
                Path::new("t.toml"),
            )
            .unwrap();
            assert_eq!(c.correction.estimator.to_string(), *w);
        }
    }
}
