//! `gyrofix check-config`: validate a configuration file and say what is wrong, where.

use crate::config::Config;
use std::path::PathBuf;

/// Validate a configuration file before the daemon reads it.
///
/// Prints `FILE: ok (...)` with a summary, or `FILE:LINE: key `KEY`: what is wrong` and exits 1.
/// Unknown keys are errors. The daemon reads /etc/gyrofix/gyrofix.toml; after an edit, check it,
/// then `systemctl restart gyrofix`.
#[derive(clap::Args, Debug)]
pub struct CheckConfigArgs {
    /// The TOML file to check.
    pub file: PathBuf,
}

pub fn run(args: &CheckConfigArgs) -> Result<(), String> {
    let cfg = Config::load(&args.file).map_err(|e| e.to_string())?;
    println!(
        "{}: ok ({} output{}, step {}, model {:?}, attitude format {:?})",
        args.file.display(),
        cfg.output.len(),
        if cfg.output.len() == 1 { "" } else { "s" },
        cfg.correction.step,
        cfg.correction.model,
        cfg.attitude.format
    );
    Ok(())
}
