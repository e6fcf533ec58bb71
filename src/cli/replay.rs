//! `gyrofix replay`: raw logs through the engine, CSV on stdout, a `summary:` line on stderr.

use crate::engine::Engine;
use std::path::PathBuf;

/// Post-process raw logs: one CSV row per accepted gyro sentence.
///
/// Columns: time (the gyro line's timestamp as in the log), gyro_heading, correction (a-ghdg,
/// GPS − gyro, degrees), corrected_heading, source (gps | estimator | model | none),
/// uncertainty (1σ, degrees), speed_error (paper eq. 1, degrees, when position and speed are
/// logged). The last line on stderr is `summary:` with key=value counts and figures.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Gyro raw-log files (`<UTC time>Z $HEHDT,...` per line); several are merged in time order.
    #[arg(long, num_args = 1.., required = true)]
    pub gyro: Vec<PathBuf>,
    /// GPS attitude raw-log files.
    #[arg(long, num_args = 1.., required = true)]
    pub attitude: Vec<PathBuf>,
    /// Configuration (the daemon's file); without it the built-in defaults apply.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Start from a saved daemon state (`[state] path`), as the daemon did when it restored it:
    /// then the replay of its raw logs reproduces its output from a warm start too.
    #[arg(long)]
    pub state: Option<PathBuf>,
}

pub fn run(args: &ReplayArgs) -> Result<(), String> {
    let cfg = super::load_config(args.config.as_deref())?;
    let mut engine = Engine::new(&cfg);
    if let Some(p) = &args.state {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let state: crate::engine::EngineState = toml::from_str(&text)
            .map_err(|e| format!("{}: not a gyrofix state: {e}", p.display()))?;
        engine
            .restore(&state)
            .map_err(|e| format!("{}: {e}", p.display()))?;
    }
    let stdout = std::io::stdout();
    let mut lock = stdout.lock();
    let counts = crate::replay::replay(&mut engine, &args.gyro, &args.attitude, &mut lock)?;
    eprintln!("{}", crate::replay::summary_line(&engine, &counts));
    Ok(())
}
