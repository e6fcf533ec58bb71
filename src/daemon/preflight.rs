//! Preflight: what cannot work in a configuration, found before anything opens, for
//! `gyrofix check-config` ([`preflight`]) and for the first phase of [`super::run_with`]
//! ([`preflight_edges`]), so that the two refuse the same things.

use super::input::InputSource;
use super::output::OutputSpec;
use crate::config::Config;
use crate::engine::Input;
use std::os::unix::fs::FileTypeExt;
use tracing::warn;

/// What [`super::run`] would refuse, or warn about, in a configuration before it opens anything: for
/// `gyrofix check-config`, so that a file it passes is one the daemon starts with (under
/// `Restart=always` a refused one restarts every second).
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// The key it is about, dotted (`gyro.port`, `output[1]`).
    pub key: String,
    /// The daemon refuses to start; otherwise it starts and warns.
    pub refused: bool,
    pub message: String,
}

pub fn preflight(cfg: &Config) -> Vec<Finding> {
    let mut out = Vec::new();
    let [gyro_source, attitude_source] = [
        cfg.gyro_sources()[0].clone(),
        cfg.attitude_sources()[0].clone(),
    ];
    if gyro_source.is_none() {
        out.push(Finding {
            key: "gyro.port".into(),
            refused: true,
            message: "not set (nor `udp`, nor `tcp`): `gyrofix run` refuses to start, there is no heading to correct \
                      (replay, fit and report need no port)"
                .into(),
        });
    }
    check_input_ports(cfg, &mut out);
    check_shared_lines(cfg, &mut out);
    if cfg.log.dir.exists() && !cfg.log.dir.is_dir() {
        out.push(Finding {
            key: "log.dir".into(),
            refused: true,
            message: format!("{} is not a directory", cfg.log.dir.display()),
        });
    }
    if cfg.state.path.is_dir() {
        out.push(Finding {
            key: "state.path".into(),
            refused: true,
            message: format!(
                "{} is a directory: name the state file in it (state.toml)",
                cfg.state.path.display()
            ),
        });
    }
    if attitude_source.is_none() {
        out.push(Finding {
            key: "attitude.port".into(),
            refused: false,
            message: NO_ATTITUDE.into(),
        });
    }
    for (i, o) in cfg.output.iter().enumerate() {
        if let Err(e) = OutputSpec::from_config(i, o) {
            out.push(Finding {
                key: format!("output[{i}]"),
                refused: true,
                message: e,
            });
        }
    }
    if cfg.output.is_empty() {
        out.push(Finding {
            key: "output".into(),
            refused: false,
            message: NO_OUTPUT.into(),
        });
    }
    out
}

/// The input ports: one that does not exist is waited for, or refused when required; one that
/// is not a character device never opens as a serial line.
fn check_input_ports(cfg: &Config, out: &mut Vec<Finding>) {
    for (name, key, port, required) in input_ports(cfg) {
        let (name, key) = (name.as_str(), key.as_str());
        match port.map(|p| (p, std::fs::metadata(p))) {
            Some((p, Err(_))) => out.push(Finding {
                key: key.into(),
                refused: required,
                message: if required {
                    missing_required(name, p)
                } else {
                    format!(
                        "{} does not exist (yet): the daemon waits for it",
                        p.display()
                    )
                },
            }),
            // A regular file or a directory never opens as a serial line: the daemon would retry
            // it every 5 s for as long as it runs.
            Some((p, Ok(m))) if !m.file_type().is_char_device() => out.push(Finding {
                key: key.into(),
                refused: true,
                message: format!("{} is not a serial device", p.display()),
            }),
            _ => {}
        }
    }
}

/// Every input's serial port as the messages name it: (the table as written, `gyro` or
/// `gyro[1]`; its `port` key; the port; required), the gyros first.
fn input_ports(cfg: &Config) -> Vec<(String, String, Option<&std::path::PathBuf>, bool)> {
    let gyros = cfg
        .gyro_tables()
        .into_iter()
        .zip(&cfg.gyro)
        .map(|(t, g)| (t, g.port.as_ref(), g.required));
    let attitudes = cfg
        .attitude_tables()
        .into_iter()
        .zip(&cfg.attitude)
        .map(|(t, a)| (t, a.port.as_ref(), a.required));
    gyros
        .chain(attitudes)
        .map(|(t, port, required)| (t.clone(), format!("{t}.port"), port, required))
        .collect()
}

/// Ports named twice, by the inputs and the serial outputs.
fn check_shared_lines(cfg: &Config, out: &mut Vec<Finding>) {
    // Two readers of one line split its sentences between them, and two writers send every
    // sentence twice. One line read and written is a split cable (RX from the instrument, TX to
    // the ADCP) and works, at one baud rate: the second open sets the line for both.
    let mut ports: Vec<(String, std::path::PathBuf, bool, u32)> = Vec::new();
    let bauds = cfg
        .gyro
        .iter()
        .map(|g| g.baud)
        .chain(cfg.attitude.iter().map(|a| a.baud));
    let named = input_ports(cfg)
        .into_iter()
        .zip(bauds)
        .map(|((_, key, port, _), baud)| (key, port, true, baud))
        .chain(cfg.output.iter().enumerate().map(|(i, o)| {
            let serial = o.kind == crate::config::OutputKind::Serial;
            (
                format!("output[{i}].port"),
                o.port.as_ref().filter(|_| serial),
                false,
                o.baud,
            )
        }));
    for (key, port, input, baud) in named {
        let Some(p) = port else { continue };
        let real = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        for (first, _, first_input, first_baud) in ports.iter().filter(|(_, q, _, _)| *q == real) {
            let (refused, why) = if *first_input == input {
                let what = if input {
                    "two readers would split its sentences"
                } else {
                    "every sentence would go out twice"
                };
                (
                    true,
                    format!("one line per instrument and per output: {what}"),
                )
            } else if *first_baud != baud {
                (
                    true,
                    format!(
                        "read and written at {first_baud} and {baud} baud: one line has one rate"
                    ),
                )
            } else {
                (
                    false,
                    "read and written: right for a split cable (RX from the instrument, TX to \
                     the ADCP)"
                        .to_string(),
                )
            };
            out.push(Finding {
                key: key.clone(),
                refused,
                message: format!("{} is the same line as {first}, {why}", p.display()),
            });
        }
        ports.push((key, real, input, baud));
    }
}

pub(super) const NO_GYRO: &str = "[gyro] port is not set: there is no heading to correct";
pub(super) const NO_ATTITUDE: &str =
    "no [attitude] port: the correction comes from the model alone";
pub(super) const NO_OUTPUT: &str =
    "no [[output]] configured: the corrected heading goes nowhere (raw logs only)";

fn missing_required(name: &str, path: &std::path::Path) -> String {
    format!(
        "[{name}] port {} does not exist (required = true)",
        path.display()
    )
}

/// The input's source from the configuration: a serial port (checked as below), or a network
/// one (src/daemon/input/udp.rs, tcp.rs), opened by its task.
fn input_source(
    name: &str,
    source: Option<crate::config::Source>,
    required: bool,
) -> Result<Option<InputSource>, String> {
    use crate::config::Source;
    let (path, baud) = match source {
        None => return Ok(None),
        Some(Source::Udp(u)) => return Ok(Some(InputSource::Udp(u))),
        Some(Source::Tcp(a)) => return Ok(Some(InputSource::Tcp(a))),
        Some(Source::Serial { path, baud }) => (path, baud),
    };
    let path = &path;
    if !path.exists() {
        if required {
            return Err(missing_required(name, path));
        }
        warn!(line = name, port = %path.display(), "port does not exist yet: waiting for it");
    }
    Ok(Some(InputSource::Serial {
        path: path.clone(),
        baud,
    }))
}

/// What a run reads and writes, settled before anything opens.
pub(super) struct Lines {
    /// One per configured gyro, in priority order.
    pub gyros: Vec<InputSource>,
    /// One per configured receiver, in priority order (`None`: that entry has no source: the
    /// single `[attitude]` table left out, a ship without one).
    pub attitudes: Vec<Option<InputSource>>,
    pub outputs: Vec<OutputSpec>,
}

/// Preflight: the edges not given come from the configuration, and what cannot work (a
/// required port missing, an output that cannot be built) is refused here, with nothing opened.
/// `given` replaces the configured source of an input (`(kind, unit)`), for the demo and tests.
pub(super) fn preflight_edges(
    cfg: &Config,
    given: Vec<(Input, u8, InputSource)>,
    outputs: Option<Vec<OutputSpec>>,
) -> Result<Lines, String> {
    let mut given = given;
    let mut take = |input: Input, unit: usize| {
        given
            .iter()
            .position(|(i, u, _)| *i == input && *u as usize == unit)
            .map(|k| given.swap_remove(k).2)
    };
    let (gyro_units, attitude_units) = super::units::units(cfg);
    let mut gyros = Vec::new();
    for (g, u) in gyro_units.into_iter().enumerate() {
        let source = match take(Input::Gyro, g) {
            Some(s) => s,
            None => input_source(&u.name, u.source, u.required)?.ok_or(NO_GYRO)?,
        };
        gyros.push(source);
    }
    let mut attitudes = Vec::new();
    for (r, u) in attitude_units.into_iter().enumerate() {
        attitudes.push(match take(Input::Attitude, r) {
            Some(s) => Some(s),
            None => input_source(&u.name, u.source, u.required)?,
        });
    }
    if attitudes.iter().all(Option::is_none) {
        warn!("{NO_ATTITUDE}");
    }
    let outputs = match outputs {
        Some(o) => o,
        None => cfg
            .output
            .iter()
            .enumerate()
            .map(|(i, o)| OutputSpec::from_config(i, o))
            .collect::<Result<_, _>>()?,
    };
    if outputs.is_empty() {
        warn!("{NO_OUTPUT}");
    }
    Ok(Lines {
        gyros,
        attitudes,
        outputs,
    })
}
