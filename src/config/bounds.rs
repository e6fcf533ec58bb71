//! Validation: the bounds every key must keep, as a table of rows walked in order by one small
//! function. Past these bounds the daemon would do something no one at sea wants (reopen a
//! line in a loop or never, drop every sentence as stale, take every gyro sentence as a power
//! cut, never fit the model, label an outage GPS) and say nothing about it; so each error names
//! the key and states the bound. The `[[output]]` tables, keyed by index, have their own loop.

use super::locate::{find_array_key_line, find_key_line, key_line};
use super::{Config, ConfigError, Dur, Lag, LeadMode, OutputKind};
use std::path::Path;
use std::time::Duration;

/// One bound, and the keys an error about it names: with several (a bound between two keys)
/// the first of them the file sets, else the first.
struct Row {
    keys: &'static [&'static str],
    bound: Bound,
}

enum Bound {
    /// The duration `value` at least `min`, `why` saying what goes wrong below it.
    AtLeast {
        value: fn(&Config) -> Dur,
        min: Duration,
        why: &'static str,
    },
    /// The duration `value` at most `max`: a value past it is a slip (10h for 10s) that would
    /// make the daemon quietly wrong rather than refuse.
    AtMost {
        value: fn(&Config) -> Dur,
        max: Duration,
        why: &'static str,
    },
    /// Any other rule: the message when the configuration breaks it.
    Rule(fn(&Config) -> Option<String>),
}

impl Bound {
    /// The message when `c` breaks the bound.
    fn broken(&self, c: &Config) -> Option<String> {
        match self {
            Bound::AtLeast { value, min, why } => at_least(value(c), *min, why),
            Bound::AtMost { value, max, why } => at_most(value(c), *max, why),
            Bound::Rule(rule) => rule(c),
        }
    }
}

/// A duration at least `min`; else the message, with `why`.
fn at_least(v: Dur, min: Duration, why: &str) -> Option<String> {
    (v.0 < min).then(|| format!("{v} is shorter than {}: {why}", Dur(min)))
}

/// A duration at most `max`; else the message, with `why`.
fn at_most(v: Dur, max: Duration, why: &str) -> Option<String> {
    (v.0 > max).then(|| format!("{v} is longer than {}: {why}", Dur(max)))
}

impl Config {
    /// Checks every bound in [`BOUNDS`] order, then the outputs; the first broken is the error.
    pub(super) fn validate(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
        for row in BOUNDS {
            if let Some(message) = row.bound.broken(self) {
                let key = row
                    .keys
                    .iter()
                    .copied()
                    .find(|k| key_line(text, k).is_some())
                    .unwrap_or(row.keys[0]);
                return Err(ConfigError {
                    file: path.to_owned(),
                    line: find_key_line(text, key),
                    key: Some(key.to_string()),
                    message,
                });
            }
        }
        self.validate_inputs(text, path)?;
        self.validate_outputs(text, path)?;
        self.validate_units(text, path)?;
        self.validate_sources(text, path)
    }

    /// Every `[gyro]` and `[attitude]` entry's own keys, named by its table (`gyro.baud`, or
    /// `gyro[1].baud` for the second `[[gyro]]`).
    fn validate_inputs(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
        let gyros = (self.gyro.iter()).map(|g| (&g.port, g.baud, g.timeout));
        let receivers = (self.attitude.iter()).map(|a| (&a.port, a.baud, a.timeout));
        let tables = self.gyro_tables().into_iter().chain(self.attitude_tables());
        for ((port_set, rate, timeout), table) in gyros.chain(receivers).zip(tables) {
            let broken = [
                ("baud", baud(rate)),
                ("port", port(port_set)),
                (
                    "timeout",
                    at_least(timeout, Duration::from_secs(1), TIMEOUT_SHORT),
                ),
                (
                    "timeout",
                    at_most(timeout, Duration::from_secs(3600), TIMEOUT_LONG),
                ),
            ];
            if let Some((k, Some(message))) = broken.into_iter().find(|(_, m)| m.is_some()) {
                let key = format!("{table}.{k}");
                return Err(ConfigError {
                    file: path.to_owned(),
                    line: find_key_line(text, &key),
                    key: Some(key),
                    message,
                });
            }
        }
        Ok(())
    }

    /// The `[[output]]` tables: what each kind needs, and what the formatter can emit.
    fn validate_outputs(&self, text: &str, path: &Path) -> Result<(), ConfigError> {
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

/// A positive number ("inf" allowed: not checked); else the message.
fn positive_or_inf(v: f64) -> Option<String> {
    (v.is_nan() || v <= 0.0).then(|| format!("{v} must be a positive number (inf: not checked)"))
}

/// A finite positive number; else the message.
fn positive(v: f64) -> Option<String> {
    (!(v.is_finite() && v > 0.0)).then(|| format!("{v} must be a positive number"))
}

/// A finite number, 0 or more; else the message.
fn not_negative(v: f64) -> Option<String> {
    (!(v.is_finite() && v >= 0.0)).then(|| format!("{v} must be a finite number, 0 or more"))
}

/// A Θ given, within ±max_correction; else the message.
fn theta(v: Option<f64>, max_correction: f64) -> Option<String> {
    let v = v?;
    (!v.is_finite() || v.abs() > max_correction)
        .then(|| format!("{v} is outside ±max_correction ({max_correction})"))
}

/// A serial rate within [`BAUD_MIN`, `BAUD_MAX`]; else the message.
fn baud(b: u32) -> Option<String> {
    (!(BAUD_MIN..=BAUD_MAX).contains(&b)).then(|| baud_message(b))
}

/// A port that is not set, or names something; else the message.
fn port(p: &Option<std::path::PathBuf>) -> Option<String> {
    p.as_ref()
        .is_some_and(|p| p.as_os_str().is_empty())
        .then(|| EMPTY_PORT.into())
}

/// `gps_timeout` at least the lag (`lag_name`, `lag`) plus a second; else the message.
fn gps_timeout_covers(c: &Config, lag_name: &str, lag: Duration) -> Option<String> {
    let need = lag.saturating_add(Duration::from_secs(1));
    let t = c.correction.gps_timeout;
    (t.0 < need).then(|| {
        format!(
            "gps_timeout {t} is shorter than {lag_name} + 1s ({}): a GPS record is paired only \
             once the gyro has passed its time plus the lag, so GPS at 1 Hz would count as \
             absent between its pairs (below the lag, always)",
            Dur(need)
        )
    })
}

/// Why a line is reopened: shared by every input's timeout.
const TIMEOUT_SHORT: &str = "a line silent this long is closed and reopened, so it would be \
                             reopened between its own sentences, over and over";
const TIMEOUT_LONG: &str = "a line silent this long is reopened, and a port that stopped \
                            delivering (a stuck adapter) would go that long without";

/// Every bound, in the order they are checked (the first broken is reported).
const BOUNDS: &[Row] = &[
    Row {
        keys: &["web.listen"],
        bound: Bound::Rule(|c| {
            let l = &c.web.listen;
            (!l.is_empty() && l.parse::<std::net::SocketAddr>().is_err()).then(|| {
                format!("{l:?} is not address:port (\"127.0.0.1:8080\", \"[::1]:8080\"; \"\" for no web page)")
            })
        }),
    },
    Row {
        keys: &["correction.step"],
        bound: Bound::Rule(|c| {
            let step = c.correction.step;
            (step.0 < Duration::from_secs(1)).then(|| format!("step {step} is shorter than 1s"))
        }),
    },
    Row {
        keys: &["correction.gap_step"],
        bound: Bound::Rule(|c| {
            let g = c.correction.gap_step;
            (g.0 < Duration::from_secs(1)).then(|| format!("{g} is shorter than 1s"))
        }),
    },
    Row {
        keys: &["correction.min_pairs"],
        bound: Bound::Rule(|c| (c.correction.min_pairs == 0).then(|| "must be at least 1".into())),
    },
    Row {
        keys: &["correction.theta_m"],
        bound: Bound::Rule(|c| theta(c.correction.theta_m, c.correction.max_correction)),
    },
    Row {
        keys: &["correction.theta_i"],
        bound: Bound::Rule(|c| theta(c.correction.theta_i, c.correction.max_correction)),
    },
    Row {
        keys: &["correction.max_correction"],
        bound: Bound::Rule(|c| {
            let m = c.correction.max_correction;
            (!(m > 0.0 && m <= 45.0)).then(|| "must be in (0, 45] degrees".into())
        }),
    },
    Row {
        keys: &["correction.coverage"],
        bound: Bound::Rule(|c| {
            let v = c.correction.coverage;
            (!(v > 0.0 && v <= 90.0)).then(|| "must be in (0, 90] degrees".into())
        }),
    },
    Row {
        keys: &["correction.lag_max"],
        bound: Bound::Rule(|c| {
            (c.correction.lag_max.0 > Duration::from_secs(30)).then(|| "at most 30s".into())
        }),
    },
    Row {
        keys: &["correction.lag"],
        bound: Bound::Rule(|c| match c.correction.lag {
            Lag::Fixed(l) if l.abs() > c.correction.lag_max.as_secs_f64() => {
                Some(format!("{l}s is beyond lag_max ({})", c.correction.lag_max))
            }
            _ => None,
        }),
    },
    Row {
        keys: &["correction.lead"],
        bound: Bound::Rule(|c| match c.correction.lead {
            // The predictor's taps and history span seconds, not minutes; no gyro lags more.
            LeadMode::Fixed(l) if l > 5.0 => Some(format!("{l}s is more than 5s")),
            _ => None,
        }),
    },
    Row {
        keys: &["screening.mrms_max"],
        bound: Bound::Rule(|c| positive_or_inf(c.screening.mrms_max)),
    },
    Row {
        keys: &["screening.brms_max"],
        bound: Bound::Rule(|c| positive_or_inf(c.screening.brms_max)),
    },
    Row {
        keys: &["screening.heading_sd_max"],
        bound: Bound::Rule(|c| positive(c.screening.heading_sd_max)),
    },
    Row {
        keys: &["screening.pitch_max"],
        bound: Bound::Rule(|c| positive(c.screening.pitch_max)),
    },
    Row {
        keys: &["screening.roll_max"],
        bound: Bound::Rule(|c| positive(c.screening.roll_max)),
    },
    Row {
        keys: &["screening.outlier"],
        bound: Bound::Rule(|c| positive(c.screening.outlier)),
    },
    Row {
        keys: &["screening.max_turn_rate"],
        bound: Bound::Rule(|c| positive(c.screening.max_turn_rate)),
    },
    Row {
        keys: &["screening.outlier_window"],
        bound: Bound::Rule(|c| {
            let w = c.screening.outlier_window;
            (!(3..=1001).contains(&w)).then(|| "must be between 3 and 1001".into())
        }),
    },
    Row {
        keys: &["correction.gps_timeout"],
        bound: Bound::AtMost {
            value: |c| c.correction.gps_timeout,
            max: Duration::from_secs(600),
            why: "GPS counts as present this long after its last pair, so through a longer \
                  outage the correction would go out labelled gps, with the GPS's uncertainty, \
                  while the gyro drifts",
        },
    },
    Row {
        keys: &["correction.step"],
        bound: Bound::AtMost {
            value: |c| c.correction.step,
            max: Duration::from_secs(3600),
            why: "the model is fitted to the mean a-ghdg of each step (the paper's steps are \
                  minutes long), and a longer step averages across course changes",
        },
    },
    Row {
        keys: &["correction.gap_step"],
        bound: Bound::AtMost {
            value: |c| c.correction.gap_step,
            max: Duration::from_secs(6 * 3600),
            why: "inside a GPS gap the estimate is carried forward once a gap step (the paper's \
                  15 min), and a longer one reacts to a course change hours late",
        },
    },
    Row {
        keys: &["correction.min_pairs", "correction.step"],
        bound: Bound::Rule(|c| {
            let c = &c.correction;
            // 100 Hz is faster than any attitude receiver sends.
            let most_pairs = c.step.0.as_secs_f64() * 100.0;
            (c.min_pairs as f64 > most_pairs).then(|| {
                format!(
                    "min_pairs {} is more than a step of {} can hold even at 100 Hz ({}): no \
                     step would be good and the model would never be fitted",
                    c.min_pairs, c.step, most_pairs as u64
                )
            })
        }),
    },
    Row {
        keys: &["screening.max_turn_rate"],
        bound: Bound::Rule(|c| {
            let r = c.screening.max_turn_rate;
            (r < 0.1).then(|| {
                format!(
                    "{r} °/s is below 0.1: a ship at sea yaws faster than that, and no record \
                     would pair"
                )
            })
        }),
    },
    Row {
        keys: &["screening.outlier"],
        bound: Bound::Rule(|c| {
            let o = c.screening.outlier;
            (o > 45.0).then(|| format!("{o}° is more than 45°: it would screen nothing"))
        }),
    },
    Row {
        keys: &["screening.seapath_quality_max"],
        bound: Bound::Rule(|c| {
            let q = c.screening.seapath_quality_max;
            (q > 1).then(|| {
                format!(
                    "{q} accepts headings the Seapath itself reports as invalid ($PSXN,20 \
                     heading quality: 0 normal, 1 reduced, 2 invalid): at most 1"
                )
            })
        }),
    },
    Row {
        keys: &["screening.max_gyro_gap"],
        bound: Bound::AtLeast {
            value: |c| c.screening.max_gyro_gap,
            min: Duration::from_millis(100),
            why: "the gyro is not interpolated across a longer gap, so no GPS record would pair \
                  with a gyro sending at 10 Hz or slower",
        },
    },
    Row {
        keys: &["screening.seapath_quality_age"],
        bound: Bound::AtLeast {
            value: |c| c.screening.seapath_quality_age,
            min: Duration::from_secs(1),
            why: "a Seapath quality record ($PSXN,20) gates the headings for this long and a \
                  heading without a younger one is rejected (quality stale), so a receiver \
                  reporting once a second would have its headings rejected between reports",
        },
    },
    Row {
        keys: &["correction.restart_gap", "screening.max_gyro_gap"],
        bound: Bound::Rule(|c| {
            let (r, g) = (c.correction.restart_gap, c.screening.max_gyro_gap);
            (r <= g).then(|| {
                format!(
                    "restart_gap {r} must be longer than screening.max_gyro_gap ({g}): every gyro \
                     gap the pairing interpolates across would be taken as a restart (a power \
                     cut) and the fit's steps thrown away"
                )
            })
        }),
    },
    Row {
        keys: &["correction.gps_window"],
        bound: Bound::AtLeast {
            value: |c| c.correction.gps_window,
            min: Duration::from_secs(1),
            why: "the GPS correction is the mean of the good pairs in this window, which would \
                  then hold one record or none",
        },
    },
    Row {
        keys: &["correction.lag_max"],
        bound: Bound::Rule(|c| {
            // The lag search's grid: with the lag estimated, a `lag_max` below it searches 0 only.
            let grid = Duration::from_secs_f64(crate::engine::lag::GRID_S);
            let max = c.correction.lag_max;
            (c.correction.lag == Lag::Auto && max.0 < grid).then(|| {
                format!(
                    "{max} is shorter than {}: with lag = \"auto\" the search steps in {} and \
                     would try a lag of 0 only; for no lag write lag = \"0s\"",
                    Dur(grid),
                    Dur(grid)
                )
            })
        }),
    },
    // A GPS record is paired once the gyro has passed its time plus the lag, and GPS counts as
    // fresh while the newest pair's record is younger than gps_timeout: a timeout below the lag
    // calls GPS absent from its first pair on, and one below the lag plus the records' interval
    // calls it absent between pairs (GPS and model take turns).
    Row {
        keys: &["correction.gps_timeout", "correction.lag_max"],
        bound: Bound::Rule(|c| match c.correction.lag {
            Lag::Auto => gps_timeout_covers(c, "lag_max", c.correction.lag_max.0),
            Lag::Fixed(_) => None,
        }),
    },
    Row {
        keys: &["correction.gps_timeout", "correction.lag"],
        bound: Bound::Rule(|c| match c.correction.lag {
            Lag::Auto => None,
            // A negative lag (the gyro leads) pairs a record as soon as it arrives.
            Lag::Fixed(l) => gps_timeout_covers(
                c,
                "lag",
                Duration::try_from_secs_f64(l.max(0.0)).unwrap_or(Duration::MAX),
            ),
        }),
    },
    Row {
        keys: &["correction.coverage_steps"],
        bound: Bound::Rule(|c| {
            (c.correction.coverage_steps == 0).then(|| {
                "must be at least 1 (0 would refit a parameter from no steps near its heading)"
                    .into()
            })
        }),
    },
    Row {
        keys: &[
            "correction.fit_window",
            "correction.step",
            "correction.coverage_steps",
        ],
        bound: Bound::Rule(|c| {
            let c = &c.correction;
            let need = c
                .step
                .0
                .saturating_mul(u32::try_from(c.coverage_steps).unwrap_or(u32::MAX));
            (c.fit_window.0 < need).then(|| {
                format!(
                    "fit_window {} is shorter than coverage_steps × step ({} × {} = {}), the time \
                     the steps a refit needs take to collect: the model would seldom or never \
                     be fitted",
                    c.fit_window,
                    c.coverage_steps,
                    c.step,
                    Dur(need)
                )
            })
        }),
    },
    Row {
        keys: &["correction.change_steps"],
        bound: Bound::Rule(|c| {
            (c.correction.change_steps == 0).then(|| {
                "must be at least 1 (0 would declare a change of the gyro's curve on every \
                 good step)"
                    .into()
            })
        }),
    },
    Row {
        keys: &["correction.change_threshold"],
        bound: Bound::Rule(|c| {
            let t = c.correction.change_threshold;
            (!(t.is_finite() && t > 0.0)).then(|| {
                format!(
                    "{t} must be a positive number of degrees (0 would count every good step \
                     towards a change of the gyro's curve)"
                )
            })
        }),
    },
    Row {
        keys: &["uncertainty.gps_sd"],
        bound: Bound::Rule(|c| not_negative(c.uncertainty.gps_sd)),
    },
    Row {
        keys: &["uncertainty.drift_per_hour"],
        bound: Bound::Rule(|c| not_negative(c.uncertainty.drift_per_hour)),
    },
    Row {
        keys: &["uncertainty.model_sd"],
        bound: Bound::Rule(|c| not_negative(c.uncertainty.model_sd)),
    },
    Row {
        keys: &["policy.stale_after"],
        bound: Bound::AtLeast {
            value: |c| c.policy.stale_after,
            min: Duration::from_millis(100),
            why: "a heading older than this is never sent, so every corrected heading would be \
                  dropped as stale",
        },
    },
    Row {
        keys: &["policy.stale_after"],
        bound: Bound::AtMost {
            value: |c| c.policy.stale_after,
            max: Duration::from_secs(60),
            why: "a heading that old is no heading for an ADCP",
        },
    },
    Row {
        keys: &["policy.hold"],
        bound: Bound::AtLeast {
            value: |c| c.policy.hold,
            min: Duration::from_secs(1),
            why: "a preferred gyro is returned to once it has been healthy this long, so a line \
                  that drops out and comes back would move the output back and forth with it",
        },
    },
    Row {
        keys: &["policy.hold"],
        bound: Bound::AtMost {
            value: |c| c.policy.hold,
            max: Duration::from_secs(3600),
            why: "the output would stay on a gyro further down the list for that long after \
                  the preferred one is back, which is no longer a hold but a switch by hand",
        },
    },
    Row {
        keys: &["state.interval"],
        bound: Bound::AtLeast {
            value: |c| c.state.interval,
            min: Duration::from_secs(1),
            why: "the daemon saves its state at most once a second",
        },
    },
];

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
