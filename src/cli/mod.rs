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
use std::path::Path;

/// The configuration at `path`, or the built-in defaults.
pub fn load_config(path: Option<&Path>) -> Result<Config, String> {
    match path {
        Some(p) => Config::load(p).map_err(|e| e.to_string()),
        None => Ok(Config::default()),
    }
}
