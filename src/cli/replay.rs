//! `gyrofix replay`: raw logs through the engine, CSV on stdout, a `summary:` line on stderr.

use std::path::PathBuf;

/// Post-process raw logs: one CSV row per accepted gyro sentence.
///
/// The CSV's columns, in order:
///
/// time: UTC, the gyro line's timestamp exactly as logged.
///
/// gyro_heading: degrees true, [0, 360): the gyro's heading.
///
/// correction: degrees, GPS − gyro (a-ghdg), added to the gyro heading: positive when the gyro
/// reads low.
///
/// corrected_heading: degrees true, [0, 360): gyro_heading + correction.
///
/// source: no unit, where the correction came from: gps (the GPS pairs of the last
/// gps_window), estimator (in a GPS gap: the last GPS value blended toward the model), model
/// (the model alone), none (no correction yet: correction 0).
///
/// uncertainty: degrees, 1σ of the correction; grows with the time since the last good GPS.
///
/// speed_error: degrees, the gyro speed error of paper eq. 1, 0.0635·S·cos C·sec L (S knots,
/// C course, L latitude, from the logged GGA/RMC/VTG; empty without them). Positive on
/// northerly courses, negative on southerly ones: −0.505 at 9 kn on 215° at 22°S. It is added
/// to correction, as it stands, only with `apply_speed_error = true` in [correction] (for a
/// gyro whose own speed compensation is off); otherwise it is only reported and correction
/// does not contain it.
///
/// The last line on stderr is `summary:` with key=value counts and figures: mean_pair_a_ghdg
/// and sd_pair_a_ghdg are of the accepted GPS − gyro pairs (degrees, one per attitude record),
/// mean_csv_correction and sd_csv_correction of the correction column above (one per row).
/// Before it, `gyrofix: warning:` lines name a file that was mostly lines gyrofix could not
/// read, logs that look given under the wrong input, and gyro files that carried more than one
/// talker. A read error fails the replay once the CSV and the summary of what it read are
/// written.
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
    let counts = match crate::replay::replay_all(&mut engine, &logs.gyro, &logs.attitude, &mut out)
    {
        Ok(c) => c,
        // `| head`: the reader has what it wanted; a full disk: print's one-line error.
        Err(e) => return out.outcome().unwrap_or(Err(e)),
    };
    crate::replay::print_warnings(&counts);
    say!("{}", crate::replay::summary_line(&engine, &counts));
    // What was read is accounted for above; the error is the last line.
    counts.read_error().map_or(Ok(()), Err)
}
