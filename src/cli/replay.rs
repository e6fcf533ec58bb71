//! `gyrofix replay`: raw logs through the engine, CSV on stdout, a `summary:` line on stderr.

use std::path::PathBuf;

/// Post-process raw logs: one CSV row per accepted gyro sentence.
///
/// Columns: time (the gyro line's timestamp as in the log), gyro_heading, correction (a-ghdg,
/// GPS − gyro, degrees), corrected_heading, source (gps | estimator | model | none),
/// uncertainty (1σ, degrees), speed_error (paper eq. 1, degrees, when position and speed are
/// logged). The last line on stderr is `summary:` with key=value counts and figures; before it,
/// `gyrofix: warning:` lines name a file that was mostly lines gyrofix could not read, logs that
/// look given under the wrong input, and gyro files that carried more than one talker. A read
/// error fails the replay once the CSV and the summary of what it read are written.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub logs: super::LogArgs,
    /// Start from a saved daemon state (`[state] path`), as the daemon did when it restored it:
    /// then the replay of its raw logs reproduces its output from a warm start too.
    #[arg(long)]
    pub state: Option<PathBuf>,
}

pub fn run(args: &ReplayArgs) -> Result<(), String> {
    let cfg = args.logs.config()?;
    let mut engine = super::engine_from(&cfg, args.state.as_deref())?;
    let mut out = super::PipeOut::new(std::io::stdout().lock());
    let logs = &args.logs;
    let read = logs.read_options();
    let counts = match crate::replay::replay_all_with(
        &mut engine,
        &logs.gyro,
        &logs.attitude,
        &read,
        &mut out,
    ) {
        Ok(c) => c,
        // `| head`: the reader has what it wanted; a full disk: print's one-line error.
        Err(e) => return out.outcome().unwrap_or(Err(e)),
    };
    crate::replay::print_warnings(&counts);
    say!("{}", crate::replay::summary_line(&engine, &counts));
    // What was read is accounted for above; the error is the last line.
    counts.read_error().map_or(Ok(()), Err)
}
