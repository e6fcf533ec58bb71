//! The command line: one module per subcommand, each with its clap arguments and a `run`.
//! `main.rs` only dispatches.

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
    let mut engine = Engine::new(cfg);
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
