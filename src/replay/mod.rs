//! Raw logs back through the engine: reading `<UTC time>Z <sentence>` lines (the daemon's own
//! raw logs, or OpenRVDAS's, which are the same), merging the files of both inputs in time
//! order, streaming — memory does not grow with the length of the logs.
//!
//! Two ways through: [`LogMerge`] hands each raw line to a closure on the caller's thread (for
//! `fit`, `report` and the tests), and [`replay`] runs `gyrofix replay` as a pipeline that parses
//! each file on its own thread (see `replay/pipeline.rs`) with the same result.
//!
//! A ship with several gyros and receivers replays as the daemon runs it: each file is of a
//! unit (`--gyro NAME=FILE`, [`units`]), every line goes to the [`Fleet`], and the rows are
//! those of the gyro the output follows. One gyro and one receiver is the fleet of one engine,
//! whose output is the [`Engine`]'s bit for bit.
//!
//! Bad input loses nothing silently: a directory or a file given twice is refused before
//! anything runs, a read error fails the replay once it has finished what it read
//! ([`ReplayCounts::read_error`]), and a file that was mostly bad lines, or a gyro input that
//! carried more than one talker, is named in a warning ([`ReplayCounts::warnings`]).

mod counts;
mod csv;
pub mod ensemble;
mod handoff;
mod lines;
pub mod netcdf;
mod order;
mod pipeline;
pub mod sink;
pub mod stamp;
pub mod units;

pub use counts::{FileCounts, ReplayCounts, Talkers, Welford};
pub use csv::{push_fixed, push_heading, push_row, GyroName, RowWriter, CSV_HEADER};
pub use lines::{LineReader, LogLines, Stamped};
pub use order::{StepOrder, CLOCK_BACK};
pub use pipeline::{replay, replay_all, replay_all_with, replay_fleet_into, replay_into};
pub use stamp::{ReadOptions, TimeFormat};
pub use units::{fleet_params_for, fleet_params_of, parse_named_log, Logs, NamedLog, UnitFile};

use crate::engine::{Corrected, Engine, Fleet, FleetOut, Input};
use crate::sentence::{self, Sentence, Talker};
use crate::time::Micros;
use std::fs::File;
use std::path::PathBuf;

/// A raw-log line as gyrofix reads it, for the warning about a file it could not read.
pub const EXPECTED_LINE: &str = "2014-08-01T00:00:00.183000Z $HEHDT,...";

/// A log opened for reading, the input and unit it feeds and the path it was given as.
struct Opened {
    lines: LogLines<File>,
    input: Input,
    unit: usize,
    path: PathBuf,
}

/// Opens every file of both inputs, gyro files first, before anything is read: a missing file
/// or a directory is an error naming it, not a shorter replay, and so is a file given twice
/// (under either input, by any path to it), whose every line would otherwise count double.
fn open_all(logs: &Logs, opts: &ReadOptions) -> Result<Vec<Opened>, String> {
    use std::os::unix::fs::MetadataExt;
    let mut files: Vec<(Opened, (u64, u64))> = Vec::new();
    for &UnitFile {
        path: ref p,
        input,
        unit,
    } in &logs.files
    {
        let named = |e: std::io::Error| format!("{}: {e}", p.display());
        let f = File::open(p).map_err(named)?;
        let meta = f.metadata().map_err(named)?;
        if meta.is_dir() {
            return Err(format!(
                "{}: is a directory; give the log files in it",
                p.display()
            ));
        }
        // The file itself (device and inode), not its path: `./g.log`, a symlink and a hard
        // link to it are the same file.
        let id = (meta.dev(), meta.ino());
        if let Some((first, _)) = files.iter().find(|(_, other)| *other == id) {
            let also = if first.path == *p {
                String::new()
            } else {
                format!(" as {}", first.path.display())
            };
            return Err(format!(
                "{}: given twice (under {}{also}, and under {}); each file may be given once",
                p.display(),
                logs.flag(first.input, first.unit),
                logs.flag(input, unit)
            ));
        }
        let lines = stamp::open_lines(f, p, opts)?;
        let path = p.clone();
        let opened = Opened {
            lines,
            input,
            unit,
            path,
        };
        files.push((opened, id));
    }
    Ok(files.into_iter().map(|(o, _)| o).collect())
}

/// One raw-log file and its current line.
struct LogFile {
    lines: LogLines<File>,
    input: Input,
    unit: usize,
    head: Option<Stamped>,
    counts: FileCounts,
}

/// The files of both inputs, merged in the order their lines were logged: by time (ties: in
/// the order the files were given, gyro files first), and across a step back of the logging
/// PC's clock by [`StepOrder`]'s epochs.
pub struct LogMerge {
    files: Vec<LogFile>,
}

impl LogMerge {
    pub fn open(gyro: &[PathBuf], attitude: &[PathBuf]) -> Result<LogMerge, String> {
        Self::open_with(gyro, attitude, &ReadOptions::default())
    }

    /// [`LogMerge::open`] with `--time-format` and `--year`.
    pub fn open_with(
        gyro: &[PathBuf],
        attitude: &[PathBuf],
        opts: &ReadOptions,
    ) -> Result<LogMerge, String> {
        Self::open_logs(&Logs::single(gyro, attitude), opts)
    }

    /// The files of several units ([`Logs`]), for [`LogMerge::run_fleet`].
    pub fn open_logs(logs: &Logs, opts: &ReadOptions) -> Result<LogMerge, String> {
        let files = open_all(logs, opts)?
            .into_iter()
            .map(
                |Opened {
                     mut lines,
                     input,
                     unit,
                     path,
                 }| {
                    let head = lines.next_line();
                    let counts = FileCounts {
                        unit,
                        ..FileCounts::new(&path, input)
                    };
                    LogFile {
                        lines,
                        input,
                        unit,
                        head,
                        counts,
                    }
                },
            )
            .collect();
        Ok(LogMerge { files })
    }

    /// Calls `f(t, input, timestamp_text, sentence)` for every line, in the order the lines
    /// were logged ([`StepOrder`]: by time, and across a step back of the clock by epoch).
    /// A read error is in the counts: see [`ReplayCounts::read_error`].
    pub fn for_each(&mut self, mut f: impl FnMut(Micros, Input, &[u8], &[u8])) -> ReplayCounts {
        let mut counts = self.for_each_corrected(|t, input, stamp, line| {
            f(t, input, stamp, line);
            None
        });
        counts.rows = 0;
        counts
    }

    /// [`LogMerge::for_each`] for a closure that feeds the line to an engine and returns what it
    /// corrected: those count as the rows, and their talkers as each file's. The counts are a
    /// one-gyro fleet's: its rows, and the start as the one switch once there is a row.
    pub fn for_each_corrected(
        &mut self,
        mut f: impl FnMut(Micros, Input, &[u8], &[u8]) -> Option<Corrected>,
    ) -> ReplayCounts {
        let mut counts = self.merge(1, |t, input, _, stamp, line| {
            let c = f(t, input, stamp, line);
            (c.map(|c| c.gyro_talker), c.map(|c| (0, c)))
        });
        // One engine: the output never changes gyro.
        counts.switches = 0;
        counts
    }

    /// Every line through `fleet` ([`Fleet::handle_parsed`], with its unit), in the order
    /// [`LogMerge::for_each`] takes them, then `after(fleet, t, stamp, out)`: `out` is the row
    /// the output carries, if the line made one. The rows are those, and the talkers of each
    /// gyro file's headings are its own, whether its gyro was followed or not (as the replay's).
    pub fn run_fleet(
        &mut self,
        fleet: &mut Fleet,
        mut after: impl FnMut(&mut Fleet, Micros, &[u8], Option<&FleetOut>),
    ) -> ReplayCounts {
        let mut counts = self.merge(fleet.gyros(), |t, input, unit, stamp, line| {
            let parsed = sentence::parse(line, fleet.parse_options(input, unit));
            let talker = match (input, parsed) {
                (Input::Gyro, Ok(Sentence::Hdt { talker, .. } | Sentence::Ths { talker, .. })) => {
                    Some(talker)
                }
                _ => None,
            };
            let out = fleet.handle_parsed(t, input, unit, parsed);
            after(fleet, t, stamp, out.as_ref());
            (talker, out.map(|o| (o.gyro, o.corrected)))
        });
        counts.switches = fleet
            .take_switches()
            .iter()
            .filter(|s| s.why != crate::engine::fleet::SwitchWhy::Start)
            .count() as u64;
        counts
    }

    /// The merge itself: `f(t, input, unit, stamp, line)` for every line, in order; it returns
    /// the talker to count for the line's file and the row it made, with the row's gyro.
    fn merge(
        &mut self,
        gyros: usize,
        mut f: impl FnMut(
            Micros,
            Input,
            usize,
            &[u8],
            &[u8],
        ) -> (Option<Talker>, Option<(usize, Corrected)>),
    ) -> ReplayCounts {
        let mut order = StepOrder::new(self.files.len());
        for (i, lf) in self.files.iter().enumerate() {
            order.set_head(i, lf.head.as_ref().map(|h| h.t));
        }
        let mut rows = 0;
        let mut gyro_rows = vec![0; gyros];
        let mut row_correction = Welford::default();
        while let Some(i) = order.first() {
            let lf = &mut self.files[i];
            let h = lf.head.take().expect("head");
            lf.counts.lines += 1;
            if lf.input == Input::Attitude {
                lf.counts.note_attitude(lf.lines.bytes(h.sentence.clone()));
            }
            let (talker, row) = f(
                h.t,
                lf.input,
                lf.unit,
                lf.lines.stamp_text(&h),
                lf.lines.bytes(h.sentence),
            );
            if let Some(t) = talker {
                lf.counts.talkers.note(t);
            }
            if let Some((g, c)) = row {
                rows += 1;
                gyro_rows[g] += 1;
                row_correction.push(c.correction);
            }
            order.take(i);
            lf.head = lf.lines.next_line();
            order.set_head(i, lf.head.as_ref().map(|h| h.t));
        }
        let files = self
            .files
            .iter_mut()
            .map(|lf| {
                lf.counts.read_from(&lf.lines);
                lf.counts.clone()
            })
            .collect();
        ReplayCounts {
            row_correction,
            gyro_rows,
            ..ReplayCounts::of(files, rows)
        }
    }
}

/// [`ReplayCounts::warnings`] on stderr, `gyrofix: warning: ...` each: the commands print them
/// when they are done, where the last lines are read.
pub fn print_warnings(counts: &ReplayCounts) {
    for w in counts.warnings() {
        say!("gyrofix: warning: {w}");
    }
}

/// The `summary:` line `gyrofix replay` ends with on stderr: `key=value` fields.
///
/// Two pairs of figures that are easy to take one for the other: `mean_pair_a_ghdg` and
/// `sd_pair_a_ghdg` are of the accepted GPS − gyro pairs (a-ghdg, degrees), one per attitude
/// record; `mean_csv_correction` and `sd_csv_correction` are of the CSV's `correction` column,
/// one per row, which is those pairs averaged over `gps_window` and, in gaps, the estimator or
/// the model: its spread is much smaller.
pub fn summary_line(engine: &Engine, counts: &ReplayCounts) -> String {
    use std::fmt::Write as _;
    let s = engine.stats();
    let mut line = format!(
        "summary: gyro_lines={} attitude_lines={} gyro_accepted={} attitude_records={} pairs={} accepted={} rows={} bad_log_lines={}",
        s.gyro_lines, s.attitude_lines, s.gyro_accepted, s.attitude_records, s.pairs, s.pairs_accepted, counts.rows, counts.bad_log_lines
    );
    let _ = write!(line, " lag_s={:.3}", engine.lag_s());
    let opt = |v: Option<f64>, d: usize| v.map_or("nan".to_string(), |v| format!("{v:.d$}"));
    let scores = engine.lead_scores();
    let _ = write!(
        line,
        " attitude_latency_s={} lead={} lead_rms={} unled_rms={}",
        opt(engine.attitude_latency_s(), 3),
        if engine.lead_on() { "on" } else { "off" },
        opt(scores.map(|s| s.0), 4),
        opt(scores.map(|s| s.1), 4)
    );
    let pairs = engine.accepted_mean_sd();
    for (name, figures) in [
        ("pair_a_ghdg", pairs),
        ("csv_correction", counts.row_correction.mean_sd()),
    ] {
        match figures {
            Some((m, sd)) => {
                let _ = write!(line, " mean_{name}={m:.4} sd_{name}={sd:.4}");
            }
            None => {
                let _ = write!(line, " mean_{name}=nan sd_{name}=nan");
            }
        }
    }
    if let Some(m) = engine.usable_model() {
        let _ = write!(
            line,
            " form={} theta_m={:.3} theta_i={:.3}",
            m.form.as_str(),
            m.theta_m,
            m.theta_i
        );
    }
    for (why, n) in &s.rejected {
        let _ = write!(line, " rejected.{}={n}", why.replace(' ', "_"));
    }
    let _ = write!(line, " ignored={}", s.ignored);
    line
}

/// [`summary_line`] of a fleet: its primary pair's (gyro 0 with receiver 0), as one engine's;
/// with more than one gyro or receiver, then `switches=N` (the output's changes of gyro after
/// the start, as `gyrofix status` counts them) and `rows.<gyro>=N` for each gyro, in priority order.
pub fn fleet_summary_line(fleet: &Fleet, counts: &ReplayCounts) -> String {
    use std::fmt::Write as _;
    let mut line = summary_line(fleet.engine(0, 0), counts);
    if fleet.gyros() > 1 || fleet.receivers() > 1 {
        let _ = write!(line, " switches={}", counts.switches);
        for (g, unit) in fleet.params().gyros.iter().enumerate() {
            let n = counts.gyro_rows.get(g).copied().unwrap_or(0);
            let _ = write!(line, " rows.{}={n}", unit.name);
        }
    }
    line
}
