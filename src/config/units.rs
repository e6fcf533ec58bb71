//! Several gyros and attitude receivers (issue 27): `[gyro]` (one table, as before) or
//! `[[gyro]]` (an array of tables, in priority order), the same for `[attitude]`; each entry's
//! `name`, given or defaulted (`gyro`, `gyro2`, ...; `attitude`, `attitude2`, ...), which names
//! its raw log files, status and journal lines, so it must be a file name and unique across
//! both kinds; and what the engine's fleet is built from ([`Config::fleet_params`]).
//!
//! The one-or-many deserializer reads a table and an array of tables through serde's own
//! `MapAccessDeserializer` and `SeqAccessDeserializer`, so that an error inside an entry keeps
//! serde's message and its path (`gyro.baud`, `gyro[1].xyz`), as an untagged enum would not.

use super::locate::find_key_line;
use super::{AttitudeConfig, Config, ConfigError, GyroConfig};
use crate::engine::fleet::{GyroUnit, ReceiverUnit, MAX_UNITS};
use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;
use std::path::Path;

/// Longest name: it is part of a file name and of every status line.
pub const NAME_MAX: usize = 32;

/// An entry of `[gyro]` or `[attitude]`: what the deserializer needs to know of it.
pub(super) trait Unit {
    /// `gyro` or `attitude`: the table, and the stem of the default names.
    const KIND: &'static str;
    /// Records that the file wrote it as one of an array of tables (`[[gyro]]`), so that
    /// messages name it `gyro[1]` as serde does.
    fn set_listed(&mut self);
    /// Its name: empty when the file leaves it unset.
    fn name_mut(&mut self) -> &mut String;

    /// The `i`-th entry as read: named, if the file left it unnamed, by its position.
    fn read(mut self, i: usize) -> Self
    where
        Self: Sized,
    {
        let name = self.name_mut();
        if name.is_empty() {
            *name = default_name(Self::KIND, i);
        }
        self
    }
}

impl Unit for GyroConfig {
    const KIND: &'static str = "gyro";
    fn set_listed(&mut self) {
        self.listed = true;
    }
    fn name_mut(&mut self) -> &mut String {
        &mut self.name
    }
}

impl Unit for AttitudeConfig {
    const KIND: &'static str = "attitude";
    fn set_listed(&mut self) {
        self.listed = true;
    }
    fn name_mut(&mut self) -> &mut String {
        &mut self.name
    }
}

/// `deserialize_with` for `gyro` and `attitude`: one table is one entry, an array of tables
/// (or an array of inline tables) is several, at least one and at most [`MAX_UNITS`]; an entry
/// left unnamed is named by its position.
pub(super) fn one_or_many<'de, D, T>(d: D) -> Result<Vec<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Unit,
{
    struct OneOrMany<T>(PhantomData<T>);

    impl<'de, T: Deserialize<'de> + Unit> Visitor<'de> for OneOrMany<T> {
        type Value = Vec<T>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "a table [{0}] or tables [[{0}]]", T::KIND)
        }

        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Vec<T>, A::Error> {
            T::deserialize(MapAccessDeserializer::new(map)).map(|t| vec![t.read(0)])
        }

        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Vec<T>, A::Error> {
            let mut all = Vec::<T>::deserialize(SeqAccessDeserializer::new(seq))?;
            let kind = T::KIND;
            if all.is_empty() {
                return Err(de::Error::custom(format!(
                    "at least one {kind}: an empty list leaves the daemon nothing to read \
                     (leave `{kind}` out for the defaults)"
                )));
            }
            if all.len() > MAX_UNITS {
                return Err(de::Error::custom(format!(
                    "{} [[{kind}]] tables: at most {MAX_UNITS} (the daemon runs an engine for \
                     every gyro and receiver pair)",
                    all.len()
                )));
            }
            all.iter_mut().for_each(Unit::set_listed);
            Ok(all
                .into_iter()
                .enumerate()
                .map(|(i, t)| t.read(i))
                .collect())
        }
    }

    d.deserialize_any(OneOrMany(PhantomData))
}

/// `deserialize_with` for `name`: 1 to [`NAME_MAX`] letters, digits, `-` or `_` (it names files).
/// Refused inside the reader's own call, so the error carries the value's line.
pub(super) fn name<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    struct Name;

    impl Visitor<'_> for Name {
        type Value = String;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a name in quotes")
        }

        fn visit_str<E: de::Error>(self, v: &str) -> Result<String, E> {
            name_problem(v).map_or(Ok(v.to_string()), |m| Err(E::custom(m)))
        }
    }

    d.deserialize_str(Name)
}

/// What is wrong with `name`, if anything.
fn name_problem(name: &str) -> Option<String> {
    const RULE: &str = "a name is 1 to 32 letters, digits, `-` or `_` (it names the raw log \
                        files, <name>-YYYY-MM-DD.log)";
    if name.is_empty() {
        return Some(format!(
            "is empty: {RULE}; or leave the key out for the default"
        ));
    }
    if name.chars().count() > NAME_MAX {
        return Some(format!(
            "`{name}` is {} characters long: {RULE}",
            name.chars().count()
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
    {
        return Some(format!("`{name}` has {c:?} in it: {RULE}"));
    }
    None
}

/// The default name of the `i`-th entry of `kind`: `gyro`, `gyro2`, `gyro3`...
fn default_name(kind: &str, i: usize) -> String {
    match i {
        0 => kind.to_string(),
        _ => format!("{kind}{}", i + 1),
    }
}

/// The table of the `i`-th entry of `kind` as the file writes it, for messages: `gyro` for a
/// single `[gyro]`, `gyro[1]` for the second `[[gyro]]`.
pub(super) fn table(kind: &str, i: usize, listed: bool) -> String {
    if listed || i > 0 {
        format!("{kind}[{i}]")
    } else {
        kind.to_string()
    }
}

impl Config {
    /// The table each gyro is written in (`gyro`, or `gyro[0]`, `gyro[1]`... for `[[gyro]]`).
    pub fn gyro_tables(&self) -> Vec<String> {
        let g = &self.gyro;
        (0..g.len())
            .map(|i| table("gyro", i, g[i].listed))
            .collect()
    }

    /// The table each attitude receiver is written in, as [`Config::gyro_tables`].
    pub fn attitude_tables(&self) -> Vec<String> {
        let a = &self.attitude;
        (0..a.len())
            .map(|i| table("attitude", i, a[i].listed))
            .collect()
    }

    /// The entries' names, each used once across gyros and receivers (they share one log
    /// directory). Their count and spelling were refused by the reader.
    pub(super) fn validate_units(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
        let names = self.gyro.iter().map(|g| &g.name);
        let names = names.chain(self.attitude.iter().map(|a| &a.name));
        let tables = self.gyro_tables().into_iter().chain(self.attitude_tables());
        let mut seen: Vec<(&String, String)> = Vec::new();
        for (name, table) in names.zip(tables) {
            if let Some((_, first)) = seen.iter().find(|(n, _)| *n == name) {
                let key = format!("{table}.name");
                return Err(ConfigError {
                    file: path.to_owned(),
                    line: find_key_line(text, &key),
                    key: Some(key),
                    message: format!(
                        "`{name}` is already the name of {first}: each gyro and attitude \
                         receiver needs a name of its own (it names their raw log files, \
                         status and journal lines)"
                    ),
                });
            }
            seen.push((name, table));
        }
        Ok(())
    }

    /// The fleet the engine runs: the shared engine parameters, then every gyro and receiver
    /// in the file's order (its priority), and the output policy's times.
    pub fn fleet_params(&self) -> crate::engine::FleetParams {
        crate::engine::FleetParams {
            engine: self.engine_params(),
            gyros: self
                .gyro
                .iter()
                .map(|g| GyroUnit {
                    name: g.name.clone(),
                    allow_missing_checksum: g.allow_missing_checksum,
                })
                .collect(),
            receivers: self
                .attitude
                .iter()
                .map(|a| ReceiverUnit {
                    name: a.name.clone(),
                    format: a.format,
                    allow_missing_checksum: a.allow_missing_checksum,
                })
                .collect(),
            stale_after: self.policy.stale_after.micros(),
            hold: self.policy.hold.micros(),
            backup: self.policy.backup == super::BackupPolicy::Attitude,
        }
    }
}
