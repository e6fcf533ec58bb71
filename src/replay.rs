//! Raw logs back through the engine: reading `<UTC time>Z <sentence>` lines (the daemon's own
//! raw logs, or OpenRVDAS's, which are the same), merging the files of both inputs in time
//! order, streaming — memory does not grow with the length of the logs.
//!
//! Two ways through: [`LogMerge`] hands each raw line to a closure on the caller's thread (for
//! `fit`, `report` and the tests), and [`replay`] runs `gyrofix replay` as a pipeline that parses
//! each file on its own thread (see `replay/pipeline.rs`) with the same result.

mod csv;
mod lines;
mod pipeline;

pub use csv::{push_fixed, push_heading, push_row, RowWriter, CSV_HEADER};
pub use lines::{LineReader, LogLines, Stamped};
pub use pipeline::replay;

use crate::engine::{Engine, Input};
use crate::time::Micros;
use std::fs::File;
use std::path::{Path, PathBuf};

/// Opens a log for reading, naming it in the error.
fn open_log(path: &Path) -> Result<File, String> {
    File::open(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// One raw-log file and its current line.
struct LogFile {
    lines: LogLines<File>,
    input: Input,
    head: Option<Stamped>,
}

/// What a replay counted beyond the engine's own statistics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayCounts {
    /// Lines without a timestamp the reader could parse.
    pub bad_log_lines: u64,
    pub rows: u64,
}

/// The files of both inputs, merged in time order (ties: in the order the files were given,
/// gyro files first).
pub struct LogMerge {
    files: Vec<LogFile>,
}

impl LogMerge {
    pub fn open(gyro: &[PathBuf], attitude: &[PathBuf]) -> Result<LogMerge, String> {
        let mut files = Vec::new();
        for (p, input) in inputs(gyro, attitude) {
            let mut lines = LogLines::new(open_log(p)?);
            let head = lines.next_line();
            files.push(LogFile { lines, input, head });
        }
        Ok(LogMerge { files })
    }

    /// Calls `f(t, input, timestamp_text, sentence)` for every line in time order.
    pub fn for_each(&mut self, mut f: impl FnMut(Micros, Input, &[u8], &[u8])) -> ReplayCounts {
        while let Some(i) = earliest(self.files.iter().map(|lf| lf.head.as_ref().map(|h| h.t))) {
            let lf = &mut self.files[i];
            let h = lf.head.take().expect("head");
            f(
                h.t,
                lf.input,
                lf.lines.bytes(h.stamp),
                lf.lines.bytes(h.sentence),
            );
            lf.head = lf.lines.next_line();
        }
        ReplayCounts {
            bad_log_lines: self.files.iter().map(|f| f.lines.bad_lines()).sum(),
            rows: 0,
        }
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

/// Index of the earliest head, the first of equals; `None` when every file has ended.
fn earliest(heads: impl Iterator<Item = Option<Micros>>) -> Option<usize> {
    let mut best: Option<(usize, Micros)> = None;
    for (i, t) in heads.enumerate() {
        if let Some(t) = t {
            if best.is_none_or(|(_, bt)| t < bt) {
                best = Some((i, t));
            }
        }
    }
    best.map(|b| b.0)
}

/// The `summary:` line `gyrofix replay` ends with on stderr: `key=value` fields.
pub fn summary_line(engine: &Engine, counts: &ReplayCounts) -> String {
    use std::fmt::Write as _;
    let s = engine.stats();
    let mut line = format!(
        "summary: gyro_lines={} attitude_lines={} gyro_accepted={} attitude_records={} pairs={} accepted={} rows={} bad_log_lines={}",
        s.gyro_lines, s.attitude_lines, s.gyro_accepted, s.attitude_records, s.pairs, s.accepted, counts.rows, counts.bad_log_lines
    );
    let _ = write!(line, " lag_s={:.3}", engine.lag_s());
    match engine.accepted_mean_sd() {
        Some((m, sd)) => {
            let _ = write!(line, " mean_correction={m:.4} sd_correction={sd:.4}");
        }
        None => line.push_str(" mean_correction=nan sd_correction=nan"),
    }
    if let Some(m) = engine.model() {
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
