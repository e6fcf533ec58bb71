//! `gyrofix report --gyro FILE... --attitude FILE... --out DIR [--config FILE] [--state FILE]`: the logs
//! through the engine, drawn as the paper's Fig. 4, Fig. 6 and Table 2, with the cross-track
//! error, in `DIR/index.html` and its SVG files. See [`crate::report`].

use crate::engine::Engine;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    /// Gyro raw-log files (`<UTC time>Z $HEHDT,...` per line); several are merged in time order.
    #[arg(long, num_args = 1.., required = true)]
    pub gyro: Vec<PathBuf>,
    /// GPS attitude raw-log files.
    #[arg(long, num_args = 1.., required = true)]
    pub attitude: Vec<PathBuf>,
    /// Directory for index.html and the figures (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Configuration (the daemon's file), so the same thresholds apply; defaults without it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Start the engine from a saved state (the daemon's `[state] path`), as the daemon did
    /// when it wrote these logs; otherwise it starts cold.
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
}

pub fn run(args: &ReportArgs) -> Result<(), String> {
    let cfg = super::load_config(args.config.as_deref())?;
    let mut engine = Engine::new(&cfg);
    if let Some(p) = &args.state {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let s: crate::engine::EngineState =
            toml::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
        engine
            .restore(&s)
            .map_err(|e| format!("{}: {e}", p.display()))?;
    }
    let w = crate::report::build(
        &cfg,
        engine,
        &args.gyro,
        &args.attitude,
        &args.out,
        &crate::report::Extra::default(),
    )?;
    eprintln!(
        "report: {} files; open {}",
        w.files.len(),
        w.index.display()
    );
    Ok(())
}
