//! `gyrofix replay`: raw logs through the engine, CSV on stdout (or NetCDF, or the ensembles), a
//! `summary:` line on stderr.

use std::path::PathBuf;

/// Post-process raw logs: one CSV row per accepted gyro sentence.
///
/// The CSV's columns, in order:
///
/// time: UTC, the gyro line's timestamp exactly as logged (for logs other than ISO 8601, the
/// line's UTC written as gyrofix writes its own).
///
/// gyro_heading: degrees true, [0, 360): the gyro's heading.
///
/// correction: degrees, GPS − gyro (a-ghdg), added to the gyro heading: positive when the gyro
/// reads low.
///
/// corrected_heading: degrees true, [0, 360): gyro_heading + correction + lead.
///
/// source: no unit, where the correction came from: gps (the GPS pairs of the last
/// gps_window), estimator (in a GPS gap: the last GPS value blended toward the model), model
/// (the model alone), none (no correction yet: correction 0), backup (no gyro healthy, with
/// `[policy] backup = "attitude"`, the default: the row is an attitude record's, its heading in
/// corrected_heading aligned to the primary receiver, gyro_heading and gyro empty).
///
/// uncertainty: degrees, 1σ of the corrected heading (timing included), learnt from the data;
/// grows with the time since the last good GPS.
///
/// speed_error: degrees, the gyro speed error of paper eq. 1, 0.0635·S·cos C·sec L (S knots,
/// C course, L latitude, from the logged GGA/RMC/VTG; empty without them). Positive on
/// northerly courses, negative on southerly ones: −0.505 at 9 kn on 215° at 22°S. It is added
/// to correction, as it stands, only with `apply_speed_error = true` in `[correction]` (for a
/// gyro whose own speed compensation is off); otherwise it is only reported and correction
/// does not contain it.
///
/// gyro: no unit, the name of the gyro behind the row: `gyro` for logs given without names
/// (--gyro FILE), otherwise NAME of --gyro NAME=FILE.
///
/// lead: degrees, what the heading was carried forward by, so that it is the ship's at the
/// sentence's time and not the gyro's late view of it (`lead` in `[correction]`; 0.000 when none
/// is applied).
///
/// Several gyros and receivers: --gyro NAME=FILE and --attitude NAME=FILE, repeatable, the
/// units in the order their names first come (the first the primary). The rows are those of the
/// gyro the output follows, as the daemon sends them: the first gyro with an accepted sentence
/// within `[policy] stale_after`, a preferred one again once it has been so for `[policy] hold`.
/// With a --config of several `[[gyro]]` or `[[attitude]]`, the names are its entries', given in
/// its order.
///
/// The last line on stderr is `summary:` with key=value counts and figures: mean_pair_a_ghdg
/// and sd_pair_a_ghdg are of the accepted GPS − gyro pairs (degrees, one per attitude record),
/// mean_csv_correction and sd_csv_correction of the correction column above (one per row),
/// attitude_latency_s the GPS's own latency from its time tags (nan: none usable), lead on or
/// off at the end, lead_rms and unled_rms the heading's RMS against the GPS at the same instant
/// with the lead and without (degrees; nan until scored).
/// With several units, the counts are the primary pair's (the first gyro with the first
/// receiver), then switches (the output's changes of gyro, after the start) and
/// rows.NAME per gyro.
/// Before it, `gyrofix: warning:` lines name a file that was mostly lines gyrofix could not
/// read, logs that look given under the wrong input, gyro files that carried more than one talker,
/// and logs without arrival times. A read error fails the replay once the output and the summary of what it read
/// are written.
///
/// With --format netcdf --out FILE, the same rows go into a CF-1.8 NetCDF-3 time series
/// instead; with --ensemble 300s, the output is the correction per ensemble, as UHDAS's
/// ens_hcorr.asc (dh = gyro − GPS). See docs/formats.md.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub logs: super::LogArgs,
    /// Start from a saved daemon state (`[state] path`), as the daemon did when it restored it:
    /// then the replay of its raw logs reproduces its output from a warm start too. With
    /// several gyros or receivers, the other pairs' files beside it
    /// (`<stem>-<gyro>-<receiver>.toml`) are read too.
    #[arg(long)]
    pub state: Option<PathBuf>,
    /// What to write: csv (one row per corrected gyro sentence, on stdout or into --out), or
    /// netcdf (the same rows as a CF-1.8 NetCDF-3 time series: time, gyro_heading, correction,
    /// corrected_heading, uncertainty, speed_error, source and gyro_index as flags; needs --out).
    #[arg(long, value_enum, default_value_t = Format::Csv, value_name = "FORMAT")]
    pub format: Format,
    /// Write into FILE instead of stdout (replaced if it exists; a NetCDF file appears only
    /// once complete).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Instead of the rows, the correction averaged over ensembles of this length (`300s`,
    /// `5min`), as UHDAS's ens_hcorr.asc: decimal day at the ensemble's end, mean and standard
    /// deviation of dh = gyro − GPS (UHDAS's sign, the negative of the correction column), the
    /// rows averaged, and whether the ensemble was filled by the estimator (1) or the model (2)
    /// for want of GPS rows (0: GPS; 3: uncorrected). A text table, on stdout or into --out.
    #[arg(long, value_name = "DURATION", value_parser = ensemble_len)]
    pub ensemble: Option<std::time::Duration>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Csv,
    Netcdf,
}

fn ensemble_len(s: &str) -> Result<std::time::Duration, String> {
    let d = humantime::parse_duration(s).map_err(|e| e.to_string())?;
    if d.as_micros() == 0 {
        return Err("an ensemble lasts more than zero".into());
    }
    Ok(d)
}

pub fn run(args: &ReplayArgs) -> Result<(), String> {
    if args.format == Format::Netcdf && args.out.is_none() {
        return Err("--format netcdf needs --out FILE (NetCDF is not written to a pipe)".into());
    }
    if args.format == Format::Netcdf && args.ensemble.is_some() {
        return Err(
            "--ensemble writes a text table: it goes with --format csv (the default)".into(),
        );
    }
    let cfg = args.logs.config()?;
    let units = args.logs.logs();
    let mut fleet = super::fleet_from(&cfg, &units, args.state.as_deref())?;
    let logs = &args.logs;
    let read = logs.read_options();
    let file = match (&args.out, args.format) {
        (Some(p), Format::Csv) => Some(
            std::fs::File::create(p)
                .map(std::io::BufWriter::new)
                .map_err(|e| format!("{}: {e}", p.display()))?,
        ),
        _ => None,
    };
    let mut out: super::PipeOut<Box<dyn std::io::Write>> = super::PipeOut::new(match file {
        Some(f) => Box::new(f),
        None => Box::new(std::io::stdout().lock()),
    });
    // The NetCDF's gyro_files and attitude_files: NAME=FILE when there are several units.
    let files = |input| {
        let several = units.gyros.len() > 1 || units.receivers.len() > 1;
        units
            .files
            .iter()
            .filter(|f| f.input == input)
            .map(|f| match several {
                true => PathBuf::from(format!(
                    "{}={}",
                    units.name(input, f.unit),
                    f.path.display()
                )),
                false => f.path.clone(),
            })
            .collect()
    };
    let result = match (args.format, args.ensemble, &args.out) {
        (Format::Netcdf, _, Some(path)) => {
            let meta = crate::replay::netcdf::Meta {
                gyro_files: files(crate::engine::Input::Gyro),
                attitude_files: files(crate::engine::Input::Attitude),
                config_file: logs.config.clone(),
                config_text: match &logs.config {
                    Some(p) => std::fs::read_to_string(p).unwrap_or_default(),
                    None => "(none: the built-in defaults)".into(),
                },
                config_effective: format!("{cfg:#?}"),
                command: std::env::args().collect::<Vec<_>>().join(" "),
            };
            let mut sink = crate::replay::netcdf::Netcdf::new(path, meta);
            crate::replay::replay_fleet_into(&mut fleet, &units, &read, &mut sink)
        }
        (_, Some(len), _) => {
            let us = i64::try_from(len.as_micros()).unwrap_or(i64::MAX);
            let mut sink = crate::replay::ensemble::Ensembles::new(&mut out, us);
            crate::replay::replay_fleet_into(&mut fleet, &units, &read, &mut sink)
        }
        _ => {
            let mut sink = crate::replay::sink::Csv::new(&mut out);
            crate::replay::replay_fleet_into(&mut fleet, &units, &read, &mut sink)
        }
    };
    let counts = match result {
        Ok(c) => c,
        // `| head`: the reader has what it wanted; a full disk: print's one-line error.
        Err(e) => return out.outcome().unwrap_or(Err(e)),
    };
    crate::replay::print_warnings(&counts);
    say!("{}", crate::replay::fleet_summary_line(&fleet, &counts));
    // What was read is accounted for above; the error is the last line.
    counts.read_error().map_or(Ok(()), Err)
}
