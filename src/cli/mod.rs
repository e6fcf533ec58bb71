//! The command line: one module per subcommand, each with its clap arguments and a `run`.
//! `main.rs` only dispatches.
//!
//! Stdout of the offline commands goes through [`print()`]: a reader that has gone away (EPIPE,
//! `| head`) ends the output quietly, any other failure (ENOSPC) is an error. SIGPIPE stays
//! ignored, as Rust sets it, for every command: `gyrofix run` must outlive a closed stdout
//! output, and `gyrofix status` writes its request to a socket whose peer may close, which must
//! be an error message, not a silent death by signal.

pub mod check_config;
pub mod demo;
pub mod fit;
pub mod man;
pub mod replay;
pub mod report;
pub mod run;
pub mod simulate;
pub mod status;

use crate::config::Config;
use crate::engine::{Engine, EngineState, Fleet};
use crate::replay::{Logs, NamedLog};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The raw logs and configuration that `replay`, `fit` and `report` read.
#[derive(clap::Args, Debug, Clone)]
pub struct LogArgs {
    /// Gyro raw-log files (`<UTC time>Z $HEHDT,...` per line: the daemon's
    /// `gyro-YYYY-MM-DD.log`, or OpenRVDAS logs); several are merged in time order. Several
    /// gyros: NAME=FILE (NAME 1-32 of A-Z a-z 0-9 _ -), repeatable; the gyros in the order their
    /// names first come, the first the primary, and a bare FILE is the gyro named `gyro`.
    #[arg(long, num_args = 1.., required = true, value_name = "[NAME=]FILE",
          value_parser = crate::replay::units::parse_named_log)]
    pub gyro: Vec<NamedLog>,
    /// GPS attitude raw-log files (`attitude-YYYY-MM-DD.log`); several receivers: NAME=FILE, as
    /// for --gyro (a bare FILE is the receiver named `attitude`).
    #[arg(long, num_args = 1.., required = true, value_name = "[NAME=]FILE",
          value_parser = crate::replay::units::parse_named_log)]
    pub attitude: Vec<NamedLog>,
    /// Configuration (the daemon's file, so the same screening and model settings apply);
    /// without it the built-in defaults apply.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The logs' time format, for every file; without it each file's is told from its first
    /// lines. iso: `2014-08-01T00:00:00.183Z $HEHDT,...` (gyrofix, OpenRVDAS); usap:
    /// `14+213:00:00:00.183 $HEHDT,...` (USAP DAS: year, day of year, time); uhdas: UHDAS raw,
    /// `$UNIXD,<decimal day>,<days since boot>` before the sentences, the year from the file
    /// name (`km2015_323_07200.gps`) or --year; scs: `08/01/2014,00:00:00.183,$HEHDT,...` (NOAA
    /// SCS); plain: sentences alone, each timed by the last ZDA/RMC/GGA UTC of its file (arrival
    /// times, and so the lag, are then unknown; lines before the first UTC are dropped and
    /// counted). See docs/formats.md.
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub time_format: Option<crate::replay::TimeFormat>,
    /// The year of UHDAS raw files whose name does not give it (decimal day 0 is 1 January
    /// 00:00 UTC of it); a UHDAS file without either is an error.
    #[arg(long, value_name = "YYYY")]
    pub year: Option<i32>,
}

impl LogArgs {
    /// How the logs are read: `--time-format`, `--year`.
    pub fn read_options(&self) -> crate::replay::ReadOptions {
        crate::replay::ReadOptions {
            time_format: self.time_format,
            year: self.year,
        }
    }

    pub fn config(&self) -> Result<Config, String> {
        load_config(self.config.as_deref())
    }

    /// The files by unit, and the units' names in priority order.
    pub fn logs(&self) -> Logs {
        Logs::new(&self.gyro, &self.attitude)
    }
}

/// The fleet of `logs`' units for `cfg` ([`crate::replay::fleet_params_for`], the seam to the
/// configuration's own units), started from a saved daemon state when one is given: `state`
/// for the primary pair, and for the others the files the daemon keeps beside it
/// (`<stem>-<gyro>-<receiver>.toml`, [`crate::daemon::restore::pair_state_path`]). A pair
/// without its file starts cold, as the daemon's did; a file that is there but bad is an error.
pub fn fleet_from(cfg: &Config, logs: &Logs, state: Option<&Path>) -> Result<Fleet, String> {
    let params = crate::replay::fleet_params_of(cfg, &logs.gyros, &logs.receivers)?;
    let mut fleet = Fleet::new(&params);
    let Some(base) = state else {
        return Ok(fleet);
    };
    for g in 0..fleet.gyros() {
        for r in 0..fleet.receivers() {
            let path = crate::daemon::restore::pair_state_path(base, &params, g, r);
            if (g, r) != (0, 0) && !path.exists() {
                continue;
            }
            *fleet.engine_mut(g, r) = engine_at(&params.engine_params(g, r), &path)?;
        }
    }
    Ok(fleet)
}

/// An engine for `cfg`, started from a saved daemon state when one is given.
pub fn engine_from(cfg: &Config, state: Option<&Path>) -> Result<Engine, String> {
    match state {
        Some(p) => engine_at(&cfg.engine_params(), p),
        None => Ok(Engine::new(&cfg.engine_params())),
    }
}

/// An engine of `params` started from the saved state at `p`.
fn engine_at(params: &crate::engine::Params, p: &Path) -> Result<Engine, String> {
    let mut engine = Engine::new(params);
    let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
    let state: EngineState =
        toml::from_str(&text).map_err(|e| format!("{}: not a gyrofix state: {e}", p.display()))?;
    engine
        .restore(&state)
        .map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(engine)
}

/// The configuration at `path`, or the built-in defaults.
pub fn load_config(path: Option<&Path>) -> Result<Config, String> {
    match path {
        Some(p) => Config::load(p).map_err(|e| e.to_string()),
        None => Ok(Config::default()),
    }
}

/// Writes `bytes` to stdout and flushes them, for output that is a command's product (a script,
/// a table, JSON). `Ok` also when the reader has closed the pipe: like `cat | head`, the reader
/// took what it wanted, and neither a message nor a failure status would help anyone (exit 0
/// also keeps `set -o pipefail` scripts working). Any other failure is
/// `writing to stdout: <reason>`.
pub fn print(bytes: &[u8]) -> Result<(), String> {
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if is_closed_pipe(&e) => Ok(()),
        Err(e) => Err(format!("writing to stdout: {}", io_reason(&e))),
    }
}

/// True for the error a write gets when the reading end of its pipe or socket is closed.
/// Stdout for a command whose product streams out as it is made (replay's CSV): it remembers
/// how a write failed, so the command can end as [`print()`] does (quietly for a closed pipe, the
/// same one-line error otherwise), however deep in it the write failed.
pub struct PipeOut<W> {
    inner: W,
    failed: Option<std::io::Error>,
}

impl<W: Write> PipeOut<W> {
    pub fn new(inner: W) -> PipeOut<W> {
        PipeOut {
            inner,
            failed: None,
        }
    }

    /// After the command failed: `Some(Ok)` when the reader closed its end (`| head`, not the
    /// command's failure), `Some(Err)` with [`print()`]'s message for another write error, `None`
    /// when no write failed (the failure was something else).
    pub fn outcome(&self) -> Option<Result<(), String>> {
        self.failed.as_ref().map(|e| {
            if is_closed_pipe(e) {
                Ok(())
            } else {
                Err(format!("writing to stdout: {}", io_reason(e)))
            }
        })
    }

    fn keep<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            if self.failed.is_none() {
                self.failed = Some(std::io::Error::new(e.kind(), e.to_string()));
            }
        }
        r
    }
}

impl<W: Write> Write for PipeOut<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.keep(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.keep(r)
    }
}

pub fn is_closed_pipe(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::BrokenPipe
}

/// What went wrong, without the `(os error N)` that std appends: the user wants the reason.
pub fn io_reason(e: &std::io::Error) -> String {
    let s = e.to_string();
    match s.find(" (os error ") {
        Some(i) if s.ends_with(')') => s[..i].to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn io_reason_drops_the_os_error_number_only() {
        let full = std::io::Error::from_raw_os_error(28);
        assert_eq!(io_reason(&full), "No space left on device");
        let custom = std::io::Error::other("the CSV (column 3)");
        assert_eq!(io_reason(&custom), "the CSV (column 3)");
        assert!(is_closed_pipe(&std::io::Error::from_raw_os_error(32)));
        assert!(!is_closed_pipe(&full));
    }
}
