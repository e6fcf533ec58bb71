//! `gyrofix report`: raw logs through the engine, drawn as the paper draws them, in a directory
//! of SVG files and an `index.html` that shows them with the summary numbers (no external
//! resources: it reads offline).
//!
//! - [`heading`]: correction against heading in 30° bins with ±1 sd and each day's fitted model
//!   curve (the paper's Fig. 4);
//! - [`timeline`]: correction against time (GPS step means, the engine's correction coloured by
//!   its source) over the gyro heading (Fig. 6), and the cross-track velocity error the raw gyro
//!   would have made, speed × sin(correction), when speed is logged (VTG/RMC);
//! - [`timing`]: the lag's cross-correlation curve, the GPS's latency and the lead's effect;
//! - [`html`]: the daily Θm/Θi table (Table 2) and the page.
//!
//! One streaming pass of the engine over the logs feeds [`Collected`]: per-bucket aggregates of
//! ship time ([`series`], bounded in number) and per-day heading bins, never the rows themselves,
//! so memory stays flat in the length of the logs. The daily fits come from a second pass,
//! [`crate::cli::fit::fit_days`], the same rows `gyrofix fit` prints.
//!
//! Several gyros and receivers (`--gyro NAME=FILE`, [`build_logs`]): the lines run through the
//! fleet as in `gyrofix replay`; the rows drawn are the output's (the gyro it follows), the
//! steps, fits, counts and model the primary pair's (the first gyro with the first receiver).

pub mod calibration;
pub mod heading;
pub mod html;
pub mod series;
pub mod svg;
pub mod timeline;
pub mod timing;

use crate::config::Config;
use crate::engine::{Engine, Fleet, FleetParams, Source, StepRecord};
use crate::replay::{LogMerge, Logs};
use crate::time::{day_of, iso_string, Micros};
use series::{source_index, Series};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Days whose heading bins are kept (the most recent); Fig. 4 draws these.
pub const BIN_DAYS: usize = 6;
/// Width of a heading bin, degrees.
pub const BIN_DEG: f64 = 30.0;

/// Mean and spread of the observed corrections of good steps in one heading bin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bin {
    pub n: u32,
    pub sum: f64,
    pub sum2: f64,
}

impl Bin {
    pub fn add(&mut self, v: f64) {
        self.n += 1;
        self.sum += v;
        self.sum2 += v * v;
    }
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }
    pub fn sd(&self) -> Option<f64> {
        (self.n > 1).then(|| {
            let n = self.n as f64;
            ((self.sum2 - self.sum * self.sum / n) / (n - 1.0))
                .max(0.0)
                .sqrt()
        })
    }
}

/// Everything the figures need, gathered in one pass.
#[derive(Clone, Debug, Default)]
pub struct Collected {
    pub series: Series,
    /// Heading bins of the last [`BIN_DAYS`] UTC days (day number → 12 bins centred on 0°, 30°, …).
    pub bins: BTreeMap<i64, [Bin; 12]>,
    pub first: Option<Micros>,
    pub last: Option<Micros>,
    pub rows: u64,
    pub rows_by_source: [u64; 4],
    pub rows_with_speed: u64,
    pub good_steps: u64,
    pub bad_log_lines: u64,
    /// What was read of each file; a read error is in here ([`build`] fails with it).
    pub counts: crate::replay::ReplayCounts,
    /// The engine's counters at the end (what `gyrofix replay`'s summary line prints).
    pub stats: crate::engine::Stats,
    /// Mean and sd of the accepted GPS − gyro pairs, degrees.
    pub accepted_mean_sd: Option<(f64, f64)>,
    /// The real-time model the engine corrects with at the end: None until the headings have
    /// constrained both Θm and Θi (it predicts from no half-known model).
    pub final_model: Option<crate::engine::model::ErrorModel>,
    /// The engine's own last refit (over its fit window, not a UTC day): what it has of a model
    /// when `final_model` is None.
    pub last_engine_fit: Option<crate::engine::FitRecord>,
    pub lag_s: f64,
    /// The primary pair's timing at the end.
    pub timing: timing::Timing,
}

impl Collected {
    fn step(&mut self, s: &StepRecord) {
        let (Some(h), Some(c)) = (s.pair_heading, s.observed) else {
            return;
        };
        if !s.fitted {
            return;
        }
        self.good_steps += 1;
        let mid = (s.start + s.end) / 2;
        self.series.add_observation(mid, c);
        let day = day_of(mid);
        let bins = self.bins.entry(day).or_insert([Bin::default(); 12]);
        // Bins centred on 0°, 30°, ...: ships steam cardinal courses, which then sit mid-bin.
        let i = ((crate::angle::wrap360(h) / BIN_DEG).round() as usize) % 12;
        bins[i].add(c);
        while self.bins.len() > BIN_DAYS {
            let first = *self.bins.keys().next().expect("non-empty");
            self.bins.remove(&first);
        }
    }
}

/// Progress on stderr when it is a terminal: the ship time reached, redrawn.
struct Ticker {
    on: bool,
    calls: u64,
    last: Instant,
    wall: Instant,
    label: &'static str,
}

impl Ticker {
    fn new(label: &'static str) -> Ticker {
        Ticker {
            on: std::io::stderr().is_terminal(),
            calls: 0,
            last: Instant::now(),
            wall: Instant::now(),
            label,
        }
    }
    fn tick(&mut self, t: Micros) {
        self.calls += 1;
        if !self.on || self.calls % 8192 != 0 || self.last.elapsed() < Duration::from_millis(150) {
            return;
        }
        self.last = Instant::now();
        say_part!(
            "\r{}: {} ({} lines, {:.1} s) ",
            self.label,
            &iso_string(t)[..19],
            self.calls,
            self.wall.elapsed().as_secs_f64()
        );
    }
    fn done(&self) {
        if self.on && self.calls >= 8192 {
            say!();
        }
    }
}

/// The engine (fresh, or restored from a saved state) over the logs, gathered for the figures.
pub fn collect(
    engine: Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
) -> Result<Collected, String> {
    collect_with(engine, gyro, attitude, &Default::default())
}

/// [`collect`] with `--time-format` and `--year`.
pub fn collect_with(
    engine: Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    read: &crate::replay::ReadOptions,
) -> Result<Collected, String> {
    collect_logs(engine, &Logs::single(gyro, attitude), read)
}

/// [`collect_with`] of several units: `engine` is the primary pair's (see the module's
/// documentation), the others start cold with its parameters.
pub fn collect_logs(
    engine: Engine,
    logs: &Logs,
    read: &crate::replay::ReadOptions,
) -> Result<Collected, String> {
    let base = FleetParams::single_of(&engine).engine;
    let mut fleet = Fleet::new(&crate::replay::fleet_params_for(
        base,
        &logs.gyros,
        &logs.receivers,
    ));
    *fleet.engine_mut(0, 0) = engine;
    let mut merge = LogMerge::open_logs(logs, read)?;
    fleet.engine_mut(0, 0).record_steps(true);
    let mut c = Collected::default();
    let mut ticker = Ticker::new("report");
    let counts = merge.run_fleet(&mut fleet, |fleet, t, _, row| {
        ticker.tick(t);
        if let Some(row) = row {
            let out = row.corrected;
            let engine = fleet.engine(row.gyro, row.receiver);
            c.first.get_or_insert(t);
            c.last = Some(t);
            c.rows += 1;
            c.rows_by_source[source_index(out.source)] += 1;
            // What the raw gyro would have put across the track: speed × sin(correction).
            let xtrack = engine
                .navigation()
                .speed_kn
                .map(|kn| kn * crate::sim::ship::KNOT * out.correction.to_radians().sin() * 100.0);
            if xtrack.is_some() {
                c.rows_with_speed += 1;
            }
            c.series
                .add_row(t, out.correction, out.source, out.gyro_heading, xtrack);
        }
        for s in fleet.engine_mut(0, 0).take_steps() {
            c.step(&s);
        }
    });
    fleet.finish();
    let engine = fleet.engine_mut(0, 0);
    for s in engine.take_steps() {
        c.step(&s);
    }
    ticker.done();
    c.bad_log_lines = counts.bad_log_lines;
    c.stats = engine.stats();
    c.accepted_mean_sd = engine.accepted_mean_sd();
    c.final_model = engine.usable_model();
    c.last_engine_fit = engine.fits().last().cloned();
    c.lag_s = engine.lag_s();
    c.timing = timing::Timing::of(engine);
    c.counts = counts;
    Ok(c)
}

/// What `build` wrote.
#[derive(Clone, Debug, Default)]
pub struct Written {
    pub files: Vec<PathBuf>,
    pub index: PathBuf,
    /// [`crate::replay::ReplayCounts::warnings`] of the logs, for stderr.
    pub warnings: Vec<String>,
}

/// Extra material for the page (the demo's score table).
#[derive(Clone, Debug, Default)]
pub struct Extra {
    pub title: Option<String>,
    /// Preformatted text shown first, under its heading.
    pub sections: Vec<(String, String)>,
    /// How the logs are read (`--time-format`, `--year`).
    pub read: crate::replay::ReadOptions,
}

/// The whole report: collect, fit the days, draw, write `dir` (created if missing). A read error
/// that cut a file short fails it, once the report of what was read is written.
pub fn build(
    cfg: &Config,
    engine: Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    dir: &Path,
    extra: &Extra,
) -> Result<Written, String> {
    build_logs(cfg, engine, &Logs::single(gyro, attitude), dir, extra)
}

/// [`build`] of several units (see the module's documentation).
pub fn build_logs(
    cfg: &Config,
    engine: Engine,
    logs: &Logs,
    dir: &Path,
    extra: &Extra,
) -> Result<Written, String> {
    let c = collect_logs(engine, logs, &extra.read)?;
    let (days, fit_counts) = crate::cli::fit::fit_days_logs(cfg, logs, &extra.read)?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let fig4 = heading::figure(&c, &days);
    let fig6 = timeline::correction_figure(&c);
    let xtrack = timeline::xtrack_figure(&c);
    let table = html::table2(&days);
    let mut files = Vec::new();
    let mut write = |name: &str, text: &str| -> Result<(), String> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        files.push(p);
        Ok(())
    };
    write("fig4_correction_vs_heading.svg", &fig4)?;
    write("fig6_correction_vs_time.svg", &fig6)?;
    if let Some(x) = &xtrack {
        write("cross_track_error.svg", x)?;
    }
    write("timing.svg", &timing::figure(&c.timing))?;
    write(
        "table2_daily_fits.html",
        &html::standalone("Daily fits (Table 2)", &table),
    )?;
    // The uncertainty against GPS held back from a third pass of the engine.
    let (cal, _) =
        calibration::held_back_logs(cfg, logs, &extra.read, calibration::HoldBack::default())?;
    let mut extra = extra.clone();
    if cal.by_source.any() {
        extra
            .sections
            .push(("The uncertainty's calibration".into(), cal.table()));
    }
    let page = html::index(&c, &days, &fig4, &fig6, xtrack.as_deref(), &table, &extra);
    write("index.html", &page)?;
    // Either pass may have met the error (a file read twice can fail the second time).
    if let Some(e) = c.counts.read_error().or_else(|| fit_counts.read_error()) {
        return Err(e);
    }
    Ok(Written {
        index: dir.join("index.html"),
        files,
        warnings: c.counts.warnings(),
    })
}

/// Share of rows from one source, percent.
pub fn share(c: &Collected, s: Source) -> f64 {
    if c.rows == 0 {
        0.0
    } else {
        100.0 * c.rows_by_source[source_index(s)] as f64 / c.rows as f64
    }
}

/// The colour each source is drawn in.
pub fn source_colour(s: Source) -> &'static str {
    match s {
        Source::Gps => "#1a9850",
        Source::Estimator => "#f46d43",
        Source::Model => "#7b3294",
        Source::None => "#999999",
        Source::Backup => "#2c7bb6",
    }
}
