//! Raw logs back through the engine: reading `<UTC time>Z <sentence>` lines (the daemon's own
//! raw logs, or OpenRVDAS's, which are the same), merging the files of both inputs in time
//! order, streaming — memory does not grow with the length of the logs.
//!
//! Two ways through: [`LogMerge`] hands each raw line to a closure on the caller's thread (for
//! `fit`, `report` and the tests), and [`replay`] runs `gyrofix replay` as a pipeline that parses
//! each file on its own thread (see `replay/pipeline.rs`) with the same result.

mod csv;
mod lines;
mod order;
mod pipeline;

pub use csv::{push_fixed, push_heading, push_row, RowWriter, CSV_HEADER};
pub use lines::{LineReader, LogLines, Stamped};
pub use order::{StepOrder, CLOCK_BACK};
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

/// The files of both inputs, merged in the order their lines were logged: by time (ties: in
/// the order the files were given, gyro files first), and across a step back of the logging
/// PC's clock by [`StepOrder`]'s epochs.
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

    /// Calls `f(t, input, timestamp_text, sentence)` for every line, in the order the lines
    /// were logged ([`StepOrder`]: by time, and across a step back of the clock by epoch).
    pub fn for_each(&mut self, mut f: impl FnMut(Micros, Input, &[u8], &[u8])) -> ReplayCounts {
        let mut order = StepOrder::new(self.files.len());
        for (i, lf) in self.files.iter().enumerate() {
            order.set_head(i, lf.head.as_ref().map(|h| h.t));
        }
        while let Some(i) = order.first() {
            let lf = &mut self.files[i];
            let h = lf.head.take().expect("head");
            f(
                h.t,
                lf.input,
                lf.lines.bytes(h.stamp),
                lf.lines.bytes(h.sentence),
            );
            order.take(i);
            lf.head = lf.lines.next_line();
            order.set_head(i, lf.head.as_ref().map(|h| h.t));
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
