//! `gyrofix report --gyro FILE... --attitude FILE... --out DIR [--config FILE] [--state FILE]`: the logs
//! through the engine, drawn as the paper's Fig. 4, Fig. 6 and Table 2, with the cross-track
//! error, in `DIR/index.html` and its SVG files. See [`crate::report`].
//!
//! Several gyros and receivers (`--gyro NAME=FILE ...`): the rows drawn are the output's (the
//! gyro it follows, as `gyrofix replay`'s), the steps, daily fits and counts the primary pair's
//! (the first gyro with the first receiver), which --state starts from.

use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    #[command(flatten)]
    pub logs: super::LogArgs,
    /// Directory for index.html and the figures (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Start the engine from a saved state (the daemon's `[state] path`), as the daemon did
    /// when it wrote these logs; otherwise it starts cold.
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
}

pub fn run(args: &ReportArgs) -> Result<(), String> {
    let cfg = args.logs.config()?;
    let engine = super::engine_from(&cfg, args.state.as_deref())?;
    let w = crate::report::build_logs(
        &cfg,
        engine,
        &args.logs.logs(),
        &args.out,
        &crate::report::Extra {
            read: args.logs.read_options(),
            ..Default::default()
        },
    )?;
    say!(
        "report: {} files; open {}",
        w.files.len(),
        w.index.display()
    );
    for warning in &w.warnings {
        say!("gyrofix: warning: {warning}");
    }
    Ok(())
}
