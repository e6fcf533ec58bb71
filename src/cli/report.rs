//! `gyrofix report --gyro FILE... --attitude FILE... --out DIR [--config FILE]`: the logs
//! through the engine, drawn as the paper's Fig. 4, Fig. 6 and Table 2, with the cross-track
//! error, in `DIR/index.html` and its SVG files. See [`crate::report`].

use crate::engine::Engine;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    #[arg(long, num_args = 1.., required = true)]
    pub gyro: Vec<PathBuf>,
    #[arg(long, num_args = 1.., required = true)]
    pub attitude: Vec<PathBuf>,
    /// Directory for index.html and the figures (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[arg(long)]
    pub config: Option<PathBuf>,
}

pub fn run(args: &ReportArgs) -> Result<(), String> {
    let cfg = super::load_config(args.config.as_deref())?;
    let engine = Engine::new(&cfg);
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
