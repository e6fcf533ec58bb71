//! The command line: one module per subcommand, each with its clap arguments and a `run`.
//! `main.rs` only dispatches.
//!
//! Stdout of the offline commands goes through [`print`]: a reader that has gone away (EPIPE,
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
use crate::engine::{Engine, EngineState};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The raw logs and configuration that `replay`, `fit` and `report` read.
#[derive(clap::Args, Debug, Clone)]
pub struct LogArgs {
    /// Gyro raw-log files (`<UTC time>Z $HEHDT,...` per line: the daemon's
    /// `gyro-YYYY-MM-DD.log`, or OpenRVDAS logs); several are merged in time order.
    #[arg(long, num_args = 1.., required = true)]
    pub gyro: Vec<PathBuf>,
    /// GPS attitude raw-log files (`attitude-YYYY-MM-DD.log`).
    #[arg(long, num_args = 1.., required = true)]
    pub attitude: Vec<PathBuf>,
    /// Configuration (the daemon's file, so the same screening and model settings apply);
    /// without it the built-in defaults apply.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl LogArgs {
    pub fn config(&self) -> Result<Config, String> {
        load_config(self.config.as_deref())
    }
}

/// An engine for `cfg`, started from a saved daemon state when one is given.
pub fn engine_from(cfg: &Config, state: Option<&Path>) -> Result<Engine, String> {
    let mut engine = Engine::new(&cfg.engine_params());
    if let Some(p) = state {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let state: EngineState = toml::from_str(&text)
            .map_err(|e| format!("{}: not a gyrofix state: {e}", p.display()))?;
        engine
            .restore(&state)
            .map_err(|e| format!("{}: {e}", p.display()))?;
    }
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
/// how a write failed, so the command can end as [`print`] does (quietly for a closed pipe, the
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
    /// command's failure), `Some(Err)` with [`print`]'s message for another write error, `None`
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
