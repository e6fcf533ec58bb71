//! Which gyro or attitude receiver each log file of a replay is from: `--gyro NAME=FILE` and
//! `--attitude NAME=FILE` (a bare `FILE` is the unnamed unit's, `gyro` or `attitude`), the
//! units in the order their names first come on the command line (their priority, the first the
//! primary), and the [`FleetParams`] a replay of them runs with.

use crate::engine::fleet::{GyroUnit, ReceiverUnit};
use crate::engine::{FleetParams, Input, Params};
use std::path::{Path, PathBuf};

/// The name of a gyro given without one: [`FleetParams::single`]'s.
pub const DEFAULT_GYRO: &str = "gyro";
/// The name of an attitude receiver given without one.
pub const DEFAULT_ATTITUDE: &str = "attitude";
/// The longest unit name.
pub const NAME_MAX: usize = 32;

/// One `--gyro` or `--attitude` value: `FILE`, or `NAME=FILE`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NamedLog {
    /// `None` for a bare `FILE`: the unnamed unit's.
    pub name: Option<String>,
    pub path: PathBuf,
}

/// Parses `FILE` or `NAME=FILE` (clap's value parser for `--gyro` and `--attitude`). Anything
/// with a `=` is `NAME=FILE`, split at the first `=`, so a file whose name has one is given as
/// `gyro=FILE`.
pub fn parse_named_log(s: &str) -> Result<NamedLog, String> {
    let Some((name, path)) = s.split_once('=') else {
        return Ok(NamedLog {
            name: None,
            path: PathBuf::from(s),
        });
    };
    check_name(name)?;
    if path.is_empty() {
        return Err(format!("no file after \"{name}=\" (NAME=FILE)"));
    }
    Ok(NamedLog {
        name: Some(name.to_string()),
        path: PathBuf::from(path),
    })
}

/// A unit name: 1 to 32 of `A-Z a-z 0-9 _ -`.
pub fn check_name(name: &str) -> Result<(), String> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    if name.is_empty() || name.len() > NAME_MAX || !name.chars().all(ok_char) {
        return Err(format!(
            "unit name \"{}\" is not 1-{NAME_MAX} of A-Z a-z 0-9 _ - (NAME=FILE; a file whose \
             name has a '=' is given as gyro=FILE or attitude=FILE)",
            name.escape_debug()
        ));
    }
    Ok(())
}

/// One log file: the input it feeds and the unit of that input (its index in priority order).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnitFile {
    pub path: PathBuf,
    pub input: Input,
    pub unit: usize,
}

/// The logs of a replay by unit: the files, gyro files first, each in the order given (the
/// order ties are broken in), and each input's unit names in priority order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Logs {
    pub files: Vec<UnitFile>,
    pub gyros: Vec<String>,
    pub receivers: Vec<String>,
}

impl Logs {
    /// One gyro and one receiver (today's replay): every file unit 0 of its input.
    pub fn single(gyro: &[PathBuf], attitude: &[PathBuf]) -> Logs {
        let named = |paths: &[PathBuf]| -> Vec<NamedLog> {
            paths
                .iter()
                .map(|p| NamedLog {
                    name: None,
                    path: p.clone(),
                })
                .collect()
        };
        Logs::new(&named(gyro), &named(attitude))
    }

    /// The units in the order their names first come; a bare `FILE` is the unit named
    /// [`DEFAULT_GYRO`] (or [`DEFAULT_ATTITUDE`]), so that `--gyro a.log b.log` is one gyro.
    pub fn new(gyro: &[NamedLog], attitude: &[NamedLog]) -> Logs {
        let mut files = Vec::new();
        let mut names = [Vec::new(), Vec::new()];
        for (input, logs, default) in [
            (Input::Gyro, gyro, DEFAULT_GYRO),
            (Input::Attitude, attitude, DEFAULT_ATTITUDE),
        ] {
            let units: &mut Vec<String> = &mut names[input as usize];
            for l in logs {
                let name = l.name.as_deref().unwrap_or(default);
                let unit = match units.iter().position(|n| n == name) {
                    Some(i) => i,
                    None => {
                        units.push(name.to_string());
                        units.len() - 1
                    }
                };
                files.push(UnitFile {
                    path: l.path.clone(),
                    input,
                    unit,
                });
            }
        }
        let [gyros, receivers] = names;
        Logs {
            files,
            gyros,
            receivers,
        }
    }

    /// The files of `input`, whatever their unit.
    pub fn paths(&self, input: Input) -> Vec<PathBuf> {
        self.files
            .iter()
            .filter(|f| f.input == input)
            .map(|f| f.path.clone())
            .collect()
    }

    /// The name of `input`'s unit `i`.
    pub fn name(&self, input: Input, i: usize) -> &str {
        match input {
            Input::Gyro => &self.gyros[i],
            Input::Attitude => &self.receivers[i],
        }
    }

    /// How a file's unit is named in a message: `--gyro`, or `--gyro NAME` for a named unit.
    pub(super) fn flag(&self, input: Input, i: usize) -> String {
        let (flag, default) = match input {
            Input::Gyro => ("--gyro", DEFAULT_GYRO),
            Input::Attitude => ("--attitude", DEFAULT_ATTITUDE),
        };
        match self.name(input, i) {
            n if n == default => flag.to_string(),
            n => format!("{flag} {n}"),
        }
    }

    /// The file at `path` (as given).
    pub fn file(&self, path: &Path) -> Option<&UnitFile> {
        self.files.iter().find(|f| f.path == path)
    }
}

/// The fleet a replay of `gyro_names` and `attitude_names` runs: [`FleetParams::single`] of the
/// configuration's engine parameters, with one unit per name, each gyro with the engine's
/// `gyro_allow_missing_checksum` and each receiver with its `attitude_format` and
/// `attitude_allow_missing_checksum`.
///
/// For `report`, which has the engine's parameters only; `replay` and `fit` take the
/// configuration's units with [`fleet_params_of`].
pub fn fleet_params_for(
    cfg_engine_params: Params,
    gyro_names: &[String],
    attitude_names: &[String],
) -> FleetParams {
    let mut fp = FleetParams::single(cfg_engine_params);
    let (gyro, receiver) = (fp.gyros[0].clone(), fp.receivers[0].clone());
    if !gyro_names.is_empty() {
        fp.gyros = gyro_names
            .iter()
            .map(|n| GyroUnit {
                name: n.clone(),
                ..gyro.clone()
            })
            .collect();
    }
    if !attitude_names.is_empty() {
        fp.receivers = attitude_names
            .iter()
            .map(|n| ReceiverUnit {
                name: n.clone(),
                ..receiver.clone()
            })
            .collect();
    }
    fp
}

/// The fleet a replay of these units runs, as the daemon of `cfg` ran it: the configuration's
/// own units and rules ([`crate::config::Config::fleet_params`]: each entry's keys, `stale_after`, `hold`,
/// `backup`), the logs' names matched to its entries. A configuration with one gyro (one
/// receiver) lends it to every name given; with several, each name must be one of them, given
/// in their priority order, or the replay would not be the daemon's.
pub fn fleet_params_of(
    cfg: &crate::config::Config,
    gyro_names: &[String],
    attitude_names: &[String],
) -> Result<FleetParams, String> {
    let mut fp = cfg.fleet_params();
    fn pick<U: Clone>(
        kind: &str,
        configured: &[U],
        name_of: fn(&U) -> &str,
        rename: fn(&mut U, &str),
        given: &[String],
    ) -> Result<Vec<U>, String> {
        if given.is_empty() {
            return Ok(configured.to_vec());
        }
        if let [one] = configured {
            return Ok(given
                .iter()
                .map(|n| {
                    let mut u = one.clone();
                    rename(&mut u, n);
                    u
                })
                .collect());
        }
        let names: Vec<&str> = configured.iter().map(name_of).collect();
        let mut last = None;
        let mut out = Vec::new();
        for n in given {
            let Some(i) = names.iter().position(|c| c == n) else {
                return Err(format!(
                    "--{kind} {n}: the configuration has no {kind} of that name (it has {})",
                    names.join(", ")
                ));
            };
            if last.is_some_and(|l| i < l) {
                return Err(format!(
                    "--{kind} {n}: give the {kind}s in the configuration's priority order ({}),                      as the daemon follows them",
                    names.join(", ")
                ));
            }
            last = Some(i);
            out.push(configured[i].clone());
        }
        Ok(out)
    }
    fp.gyros = pick(
        "gyro",
        &fp.gyros,
        |u| &u.name,
        |u, n| u.name = n.to_string(),
        gyro_names,
    )?;
    fp.receivers = pick(
        "attitude",
        &fp.receivers,
        |u| &u.name,
        |u, n| u.name = n.to_string(),
        attitude_names,
    )?;
    Ok(fp)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(s: &[&str]) -> Vec<NamedLog> {
        s.iter().map(|s| parse_named_log(s).unwrap()).collect()
    }

    #[test]
    fn names_are_checked() {
        assert_eq!(
            parse_named_log("logs/g.log").unwrap(),
            NamedLog {
                name: None,
                path: "logs/g.log".into()
            }
        );
        let n = parse_named_log("sperry_1-A=logs/x=y.log").unwrap();
        assert_eq!(n.name.as_deref(), Some("sperry_1-A"));
        assert_eq!(n.path, Path::new("logs/x=y.log"));
        assert!(parse_named_log(&format!("{}=g.log", "a".repeat(32))).is_ok());
        for bad in ["=g.log", "a b=g.log", "gyro.1=g.log", "ä=g.log"] {
            let e = parse_named_log(bad).unwrap_err();
            let name = bad.split('=').next().unwrap();
            assert!(e.contains(&format!("\"{name}\"")), "{bad}: {e}");
        }
        assert!(parse_named_log(&format!("{}=g.log", "a".repeat(33))).is_err());
        assert!(parse_named_log("g1=").is_err());
    }

    #[test]
    fn units_in_the_order_their_names_first_come() {
        let logs = Logs::new(
            &named(&["g2=a.log", "b.log", "g2=c.log", "g1=d.log"]),
            &named(&["s.log"]),
        );
        assert_eq!(logs.gyros, ["g2", "gyro", "g1"]);
        assert_eq!(logs.receivers, ["attitude"]);
        let units: Vec<(Input, usize)> = logs.files.iter().map(|f| (f.input, f.unit)).collect();
        assert_eq!(
            units,
            [
                (Input::Gyro, 0),
                (Input::Gyro, 1),
                (Input::Gyro, 0),
                (Input::Gyro, 2),
                (Input::Attitude, 0)
            ]
        );
        // Without names: one gyro and one receiver, as always.
        let one = Logs::single(&["a.log".into(), "b.log".into()], &["s.log".into()]);
        assert_eq!((one.gyros.len(), one.receivers.len()), (1, 1));
        assert!(one.files.iter().all(|f| f.unit == 0));
        assert_eq!(one.flag(Input::Gyro, 0), "--gyro");
        assert_eq!(logs.flag(Input::Gyro, 2), "--gyro g1");
    }

    #[test]
    fn the_fleet_keeps_each_units_keys_from_the_parameters() {
        let mut p = Params {
            gyro_allow_missing_checksum: true,
            ..Params::default()
        };
        p.attitude_allow_missing_checksum = true;
        let single = FleetParams::single(p.clone());
        let none = fleet_params_for(p.clone(), &[], &[]);
        assert_eq!(none.gyros, single.gyros);
        assert_eq!(none.receivers, single.receivers);
        let fp = fleet_params_for(p, &["g1".into(), "g2".into()], &["seapath".into()]);
        assert_eq!(fp.gyros.len(), 2);
        assert_eq!(fp.gyros[1].name, "g2");
        assert!(fp.gyros.iter().all(|g| g.allow_missing_checksum));
        assert_eq!(fp.receivers[0].name, "seapath");
        assert_eq!(fp.receivers[0].format, single.receivers[0].format);
        assert!(fp.receivers[0].allow_missing_checksum);
        assert_eq!((fp.stale_after, fp.hold), (single.stale_after, single.hold));
    }
}
