//! Raw logs back through the engine: reading `<UTC time>Z <sentence>` lines (the daemon's own
//! raw logs, or OpenRVDAS's, which are the same), merging the files of both inputs in time
//! order, streaming — memory does not grow with the length of the logs.
//!
//! Two ways through: [`LogMerge`] hands each raw line to a closure on the caller's thread (for
//! `fit`, `report` and the tests), and [`replay`] runs `gyrofix replay` as a pipeline that parses
//! each file on its own thread (see `replay/pipeline.rs`) with the same result.
//!
//! Bad input loses nothing silently: a directory or a file given twice is refused before
//! anything runs, a read error fails the replay once it has finished what it read
//! ([`ReplayCounts::read_error`]), and a file that was mostly bad lines, or a gyro input that
//! carried more than one talker, is named in a warning ([`ReplayCounts::warnings`]).

mod counts;
mod csv;
mod handoff;
mod lines;
mod order;
mod pipeline;

pub use counts::{FileCounts, ReplayCounts, Talkers};
pub use csv::{push_fixed, push_heading, push_row, RowWriter, CSV_HEADER};
pub use lines::{LineReader, LogLines, Stamped};
pub use order::{StepOrder, CLOCK_BACK};
pub use pipeline::{replay, replay_all};

use crate::engine::{Corrected, Engine, Input};
use crate::time::Micros;
use std::fs::File;
use std::path::PathBuf;

/// A raw-log line as gyrofix reads it, for the warning about a file it could not read.
pub const EXPECTED_LINE: &str = "2014-08-01T00:00:00.183000Z $HEHDT,...";

/// A log opened for reading, the input it feeds and the path it was given as.
struct Opened {
    lines: LogLines<File>,
    input: Input,
    path: PathBuf,
}

/// Opens every file of both inputs, gyro files first, before anything is read: a missing file
/// or a directory is an error naming it, not a shorter replay, and so is a file given twice
/// (under either input, by any path to it), whose every line would otherwise count double.
fn open_all(gyro: &[PathBuf], attitude: &[PathBuf]) -> Result<Vec<Opened>, String> {
    use std::os::unix::fs::MetadataExt;
    let mut files: Vec<(Opened, (u64, u64))> = Vec::new();
    for (p, input) in inputs(gyro, attitude) {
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
            let flag = |i: Input| match i {
                Input::Gyro => "--gyro",
                Input::Attitude => "--attitude",
            };
            let also = if first.path == *p {
                String::new()
            } else {
                format!(" as {}", first.path.display())
            };
            return Err(format!(
                "{}: given twice (under {}{also}, and under {}); each file may be given once",
                p.display(),
                flag(first.input),
                flag(input)
            ));
        }
        let lines = LogLines::new(f);
        let path = p.clone();
        files.push((Opened { lines, input, path }, id));
    }
    Ok(files.into_iter().map(|(o, _)| o).collect())
}

/// One raw-log file and its current line.
struct LogFile {
    lines: LogLines<File>,
    input: Input,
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
        let files = open_all(gyro, attitude)?
            .into_iter()
            .map(
                |Opened {
                     mut lines,
                     input,
                     path,
                 }| {
                    let head = lines.next_line();
                    let counts = FileCounts::new(&path, input);
                    LogFile {
                        lines,
                        input,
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
    /// corrected: those count as the rows, and their talkers as each file's.
    pub fn for_each_corrected(
        &mut self,
        mut f: impl FnMut(Micros, Input, &[u8], &[u8]) -> Option<Corrected>,
    ) -> ReplayCounts {
        let mut order = StepOrder::new(self.files.len());
        for (i, lf) in self.files.iter().enumerate() {
            order.set_head(i, lf.head.as_ref().map(|h| h.t));
        }
        let mut rows = 0;
        while let Some(i) = order.first() {
            let lf = &mut self.files[i];
            let h = lf.head.take().expect("head");
            lf.counts.lines += 1;
            if lf.input == Input::Attitude {
                lf.counts.note_attitude(lf.lines.bytes(h.sentence.clone()));
            }
            let c = f(
                h.t,
                lf.input,
                lf.lines.bytes(h.stamp),
                lf.lines.bytes(h.sentence),
            );
            if let Some(c) = c {
                rows += 1;
                lf.counts.talkers.note(c.gyro_talker);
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
        ReplayCounts::of(files, rows)
    }
}

/// [`ReplayCounts::warnings`] on stderr, `gyrofix: warning: ...` each: the commands print them
/// when they are done, where the last lines are read.
pub fn print_warnings(counts: &ReplayCounts) {
    for w in counts.warnings() {
        say!("gyrofix: warning: {w}");
    }
}

/// The files with the input each feeds, gyro files first: the order ties are broken in.
fn inputs<'a>(
    gyro: &'a [PathBuf],
    attitude: &'a [PathBuf],
) -> impl Iterator<Item = (&'a PathBuf, Input)> {
    gyro.iter()
        .map(|p| (p, Input::Gyro))
        .chain(attitude.iter().map(|p| (p, Input::Attitude)))
}

/// The `summary:` line `gyrofix replay` ends with on stderr: `key=value` fields.
pub fn summary_line(engine: &Engine, counts: &ReplayCounts) -> String {
    use std::fmt::Write as _;
    let s = engine.stats();
    let mut line = format!(
        "summary: gyro_lines={} attitude_lines={} gyro_accepted={} attitude_records={} pairs={} accepted={} rows={} bad_log_lines={}",
        s.gyro_lines, s.attitude_lines, s.gyro_accepted, s.attitude_records, s.pairs, s.pairs_accepted, counts.rows, counts.bad_log_lines
    );
    let _ = write!(line, " lag_s={:.3}", engine.lag_s());
    match engine.accepted_mean_sd() {
        Some((m, sd)) => {
            let _ = write!(line, " mean_correction={m:.4} sd_correction={sd:.4}");
        }
        None => line.push_str(" mean_correction=nan sd_correction=nan"),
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
