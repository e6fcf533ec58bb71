//! `gyrofix fit`: the Θm/Θi table per UTC day from raw logs, like the paper's Table 2.
//!
//! With several gyros and receivers (`--gyro NAME=FILE`), every line runs through the fleet as
//! in `gyrofix replay`, and the table is the primary pair's: the steps of the engine of the
//! first gyro with the first receiver, the model of that gyro.
//!
//! After the table (not with `--csv`): the uncertainty's calibration, each source's share of
//! rows within 1σ and 2σ of GPS records held back from the engine (`report::calibration`).

use crate::config::{Config, ModelForm};
use crate::engine::fit::{fit, fit_auto, Coverage, Fit, StepObs};
use crate::engine::model::{ErrorModel, Form};
use crate::engine::{Engine, Fleet, StepRecord};
use crate::replay::{LogMerge, Logs, ReadOptions, ReplayCounts};
use crate::time::{date_string, day_of, day_of_year, Micros, MICROS_PER_DAY};
use std::io::Write;
use std::path::PathBuf;

/// Fit the gyro's heading-dependent error model per UTC day (the paper's Table 2).
///
/// Columns: day of year, date, noon latitude (when position is logged), Θm (correction at 0°),
/// Θi (at 180°), form (cos | sin), good steps, residual RMS (degrees), comment (which parameter
/// was held and why). A parameter the day's headings do not constrain keeps the previous day's
/// value.
///
/// With several gyros and receivers (--gyro NAME=FILE ...), the fit is of the primary pair:
/// the first gyro, with the first receiver.
#[derive(clap::Args, Debug)]
pub struct FitArgs {
    #[command(flatten)]
    pub logs: super::LogArgs,
    /// Comma-separated values instead of an aligned table.
    #[arg(long)]
    pub csv: bool,
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct DayFit {
    pub day: i64,
    pub noon_latitude: Option<f64>,
    pub fit: Option<Fit>,
}

struct DayAcc {
    day: i64,
    steps: Vec<StepObs>,
    noon: Option<(Micros, f64)>,
}

/// Fits each UTC day of the logs in turn, the previous day's model as the prior. A read error
/// is an error, once the logs are read: [`fit_days_counted`] has the days it read too.
pub fn fit_days(
    cfg: &Config,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
) -> Result<Vec<DayFit>, String> {
    let (rows, counts) = fit_days_counted(cfg, gyro, attitude)?;
    match counts.read_error() {
        Some(e) => Err(e),
        None => Ok(rows),
    }
}

/// [`fit_days`] with what was read of each file, also when a read error cut one short
/// ([`ReplayCounts::read_error`]): the days fitted from what was read, and the counts.
pub fn fit_days_counted(
    cfg: &Config,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
) -> Result<(Vec<DayFit>, ReplayCounts), String> {
    fit_days_counted_with(cfg, gyro, attitude, &ReadOptions::default())
}

/// [`fit_days_counted`] with `--time-format` and `--year`.
pub fn fit_days_counted_with(
    cfg: &Config,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    read: &ReadOptions,
) -> Result<(Vec<DayFit>, ReplayCounts), String> {
    fit_days_logs(cfg, &Logs::single(gyro, attitude), read)
}

/// [`fit_days_counted_with`] of several units: the primary pair's days (see [`FitArgs`]).
pub fn fit_days_logs(
    cfg: &Config,
    logs: &Logs,
    read: &ReadOptions,
) -> Result<(Vec<DayFit>, ReplayCounts), String> {
    let params = crate::replay::fleet_params_of(cfg, &logs.gyros, &logs.receivers)?;
    let mut fleet = Fleet::new(&params);
    fleet.engine_mut(0, 0).record_steps(true);
    let mut merge = LogMerge::open_logs(logs, read)?;
    let cov = Coverage {
        within: cfg.correction.coverage,
        steps: cfg.correction.coverage_steps,
    };
    let mut prior: Option<ErrorModel> = fleet.engine(0, 0).usable_model();
    let mut rows = Vec::new();
    let mut acc: Option<DayAcc> = None;
    let finish = |acc: DayAcc, prior: &mut Option<ErrorModel>, rows: &mut Vec<DayFit>| {
        let f = match cfg.correction.model {
            ModelForm::Auto => {
                fit_auto(&acc.steps, prior.map_or(Form::Cos, |p| p.form), *prior, cov)
            }
            ModelForm::Cos => fit(&acc.steps, Form::Cos, *prior, cov),
            ModelForm::Sin => fit(&acc.steps, Form::Sin, *prior, cov),
        };
        if let Some(f) = &f {
            *prior = Some(f.model);
        }
        rows.push(DayFit {
            day: acc.day,
            noon_latitude: acc.noon.map(|n| n.1),
            fit: f,
        });
    };
    let take = |engine: &mut Engine,
                acc: &mut Option<DayAcc>,
                rows: &mut Vec<DayFit>,
                prior: &mut Option<ErrorModel>| {
        for s in engine.take_steps() {
            let day = day_of(s.start);
            if acc.as_ref().is_some_and(|a| a.day != day) {
                finish(acc.take().expect("present"), prior, rows);
            }
            let a = acc.get_or_insert_with(|| DayAcc {
                day,
                steps: Vec::new(),
                noon: None,
            });
            note_step(a, &s);
        }
    };
    let counts = merge.run_fleet(&mut fleet, |fleet, _, _, _| {
        take(fleet.engine_mut(0, 0), &mut acc, &mut rows, &mut prior);
    });
    fleet.finish();
    take(fleet.engine_mut(0, 0), &mut acc, &mut rows, &mut prior);
    if let Some(a) = acc.take() {
        finish(a, &mut prior, &mut rows);
    }
    Ok((rows, counts))
}

fn note_step(a: &mut DayAcc, s: &StepRecord) {
    if s.fitted {
        if let (Some(h), Some(c)) = (s.pair_heading, s.observed) {
            a.steps.push(StepObs {
                t: (s.start + s.end) / 2,
                heading: h,
                correction: c,
            });
        }
    }
    if let Some(lat) = s.latitude {
        let noon = a.day * MICROS_PER_DAY + MICROS_PER_DAY / 2;
        let d = (s.start - noon).abs();
        if a.noon.is_none_or(|(bd, _)| d < bd) {
            a.noon = Some((d, lat));
        }
    }
}

/// `67°05'S`, as the paper writes latitudes.
pub fn format_latitude(lat: f64) -> String {
    let hemi = if lat < 0.0 { 'S' } else { 'N' };
    let total_min = (lat.abs() * 60.0).round() as i64;
    format!("{}°{:02}'{}", total_min / 60, total_min % 60, hemi)
}

pub fn write_table(rows: &[DayFit], csv: bool, out: &mut dyn Write) -> std::io::Result<()> {
    if csv {
        writeln!(
            out,
            "day,date,noon_latitude,theta_m,theta_i,form,good_steps,rms,comment"
        )?;
    } else {
        writeln!(
            out,
            "{:>4}  {:10}  {:>9}  {:>7}  {:>7}  {:4}  {:>10}  {:>6}  comment",
            "day", "date", "noon lat", "Θm", "Θi", "form", "good steps", "rms"
        )?;
    }
    for r in rows {
        let doy = day_of_year(r.day * MICROS_PER_DAY);
        let date = date_string(r.day);
        let lat = r.noon_latitude.map(format_latitude).unwrap_or_default();
        let (m, i, form, n, rms, comment) = match &r.fit {
            Some(f) => (
                format!("{:.2}", f.model.theta_m),
                format!("{:.2}", f.model.theta_i),
                f.model.form.as_str().to_string(),
                f.steps.to_string(),
                format!("{:.3}", f.rms),
                f.comment.clone(),
            ),
            None => (
                String::new(),
                String::new(),
                String::new(),
                "0".into(),
                String::new(),
                "no good steps".into(),
            ),
        };
        if csv {
            let lat_csv = r
                .noon_latitude
                .map(|l| format!("{l:.4}"))
                .unwrap_or_default();
            writeln!(
                out,
                "{doy},{date},{lat_csv},{m},{i},{form},{n},{rms},\"{comment}\""
            )?;
        } else {
            writeln!(out, "{doy:>4}  {date:10}  {lat:>9}  {m:>7}  {i:>7}  {form:4}  {n:>10}  {rms:>6}  {comment}")?;
        }
    }
    Ok(())
}

/// The table of what was read, the warnings, then a read error if one cut a file short.
pub fn run(args: &FitArgs) -> Result<(), String> {
    let cfg = args.logs.config()?;
    let read = args.logs.read_options();
    let (rows, counts) = fit_days_logs(&cfg, &args.logs.logs(), &read)?;
    let stdout = std::io::stdout();
    match write_table(&rows, args.csv, &mut stdout.lock()) {
        Ok(()) => {}
        Err(e) if super::is_closed_pipe(&e) => return Ok(()),
        Err(e) => return Err(format!("writing to stdout: {}", super::io_reason(&e))),
    }
    if !args.csv && counts.read_error().is_none() {
        print_calibration(&cfg, &args.logs.logs(), &read)?;
    }
    crate::replay::print_warnings(&counts);
    counts.read_error().map_or(Ok(()), Err)
}

/// The uncertainty's calibration against GPS records held back from the engine
/// ([`crate::report::calibration`]), after the table, when any record could be scored.
fn print_calibration(
    cfg: &Config,
    logs: &crate::replay::Logs,
    read: &ReadOptions,
) -> Result<(), String> {
    use crate::report::calibration::{held_back_logs, HoldBack};
    let (cal, _) = held_back_logs(cfg, logs, read, HoldBack::default())?;
    if !cal.by_source.any() {
        return Ok(());
    }
    super::print(format!("\n{}", cal.table()).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latitudes_as_the_paper_writes_them() {
        assert_eq!(format_latitude(-(67.0 + 5.0 / 60.0)), "67°05'S");
        assert_eq!(format_latitude(-22.0018), "22°00'S");
        assert_eq!(format_latitude(51.5), "51°30'N");
    }
}
