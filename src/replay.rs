//! Raw logs back through the engine: reading `<UTC time>Z <sentence>` lines (the daemon's own
//! raw logs, or OpenRVDAS's, which are the same), merging the files of both inputs in time
//! order, streaming — memory does not grow with the length of the logs.

use crate::engine::{Corrected, Engine, Input};
use crate::time::{parse_iso, Micros};
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

/// One raw-log file, read a line at a time into a reused buffer.
struct LogFile {
    reader: BufReader<Box<dyn Read>>,
    input: Input,
    buf: Vec<u8>,
    /// Current line: timestamp and where the sentence starts and ends in `buf`.
    head: Option<(Micros, usize, usize, usize)>,
    bad_lines: u64,
}

impl LogFile {
    fn open(path: &Path, input: Input) -> Result<LogFile, String> {
        let f = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut lf = LogFile {
            reader: BufReader::with_capacity(1 << 16, Box::new(f)),
            input,
            buf: Vec::with_capacity(256),
            head: None,
            bad_lines: 0,
        };
        lf.advance();
        Ok(lf)
    }

    /// Reads up to the next line with a valid timestamp; lines without one are counted.
    fn advance(&mut self) {
        self.head = None;
        loop {
            self.buf.clear();
            match self.reader.read_until(b'\n', &mut self.buf) {
                Ok(0) | Err(_) => return,
                Ok(_) => {}
            }
            let mut end = self.buf.len();
            while end > 0 && matches!(self.buf[end - 1], b'\n' | b'\r' | b' ' | b'\t') {
                end -= 1;
            }
            if end == 0 {
                continue;
            }
            let line = &self.buf[..end];
            let Some(sp) = memchr::memchr(b' ', line) else {
                self.bad_lines += 1;
                continue;
            };
            let Some(t) = parse_iso(&line[..sp]) else {
                self.bad_lines += 1;
                continue;
            };
            let start = sp + 1 + line[sp + 1..].iter().take_while(|&&b| b == b' ').count();
            self.head = Some((t, sp, start, end));
            return;
        }
    }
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
        for p in gyro {
            files.push(LogFile::open(p, Input::Gyro)?);
        }
        for p in attitude {
            files.push(LogFile::open(p, Input::Attitude)?);
        }
        Ok(LogMerge { files })
    }

    /// Calls `f(t, input, timestamp_text, sentence)` for every line in time order.
    pub fn for_each(&mut self, mut f: impl FnMut(Micros, Input, &[u8], &[u8])) -> ReplayCounts {
        loop {
            let mut best: Option<(usize, Micros)> = None;
            for (i, lf) in self.files.iter().enumerate() {
                if let Some((t, ..)) = lf.head {
                    if best.is_none_or(|(_, bt)| t < bt) {
                        best = Some((i, t));
                    }
                }
            }
            let Some((i, t)) = best else { break };
            let lf = &mut self.files[i];
            let (_, sp, start, end) = lf.head.expect("head");
            f(t, lf.input, &lf.buf[..sp], &lf.buf[start..end]);
            lf.advance();
        }
        ReplayCounts {
            bad_log_lines: self.files.iter().map(|f| f.bad_lines).sum(),
            rows: 0,
        }
    }
}

/// The CSV header of `gyrofix replay`; the first five columns are an interface (DESIGN §6).
pub const CSV_HEADER: &str =
    "time,gyro_heading,correction,corrected_heading,source,uncertainty,speed_error\n";

/// Appends `v` with exactly `decimals` decimals. Non-finite values write nothing.
pub fn push_fixed(out: &mut Vec<u8>, v: f64, decimals: u32) {
    if !v.is_finite() {
        return;
    }
    let scale = 10i64.pow(decimals);
    let units = (v * scale as f64).round() as i64;
    push_units(out, units, decimals, scale);
}

fn push_units(out: &mut Vec<u8>, units: i64, decimals: u32, scale: i64) {
    if units < 0 {
        out.push(b'-');
    }
    let u = units.unsigned_abs();
    let int = u / scale as u64;
    let frac = u % scale as u64;
    let mut tmp = [0u8; 20];
    let mut i = tmp.len();
    let mut n = int;
    loop {
        i -= 1;
        tmp[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.extend_from_slice(&tmp[i..]);
    if decimals > 0 {
        out.push(b'.');
        let mut f = [b'0'; 12];
        let mut n = frac;
        for k in (0..decimals as usize).rev() {
            f[k] = b'0' + (n % 10) as u8;
            n /= 10;
        }
        out.extend_from_slice(&f[..decimals as usize]);
    }
}

/// Appends a heading with `decimals` decimals, rounded so that it is always in [0, 360):
/// 359.99996 at 4 decimals is `0.0000`, never `360.0000`.
pub fn push_heading(out: &mut Vec<u8>, h: f64, decimals: u32) {
    if !h.is_finite() {
        return;
    }
    let scale = 10i64.pow(decimals);
    let full = 360 * scale;
    let units = ((h * scale as f64).round() as i64).rem_euclid(full);
    push_units(out, units, decimals, scale);
}

/// Appends one CSV row for a corrected heading; `time` is the log's timestamp text, verbatim.
pub fn push_row(out: &mut Vec<u8>, time: &[u8], c: &Corrected) {
    out.extend_from_slice(time);
    out.push(b',');
    push_fixed(out, c.gyro_heading, 3);
    out.push(b',');
    push_fixed(out, c.correction, 4);
    out.push(b',');
    push_heading(out, c.corrected_heading, 4);
    out.push(b',');
    out.extend_from_slice(c.source.as_str().as_bytes());
    out.push(b',');
    push_fixed(out, c.uncertainty, 3);
    out.push(b',');
    if let Some(s) = c.speed_error {
        push_fixed(out, s, 3);
    }
    out.push(b'\n');
}

/// Replays the logs through `engine`, writing CSV to `out`.
pub fn replay(
    engine: &mut Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    out: &mut dyn Write,
) -> Result<ReplayCounts, String> {
    let mut merge = LogMerge::open(gyro, attitude)?;
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 17);
    buf.extend_from_slice(CSV_HEADER.as_bytes());
    let mut rows = 0u64;
    let mut err: Option<std::io::Error> = None;
    let mut counts = merge.for_each(|t, input, ts, line| {
        if let Some(c) = engine.handle(t, input, line) {
            push_row(&mut buf, ts, &c);
            rows += 1;
            if buf.len() > (1 << 16) && err.is_none() {
                if let Err(e) = out.write_all(&buf) {
                    err = Some(e);
                }
                buf.clear();
            }
        }
    });
    if let Some(e) = err {
        return Err(format!("writing the CSV: {e}"));
    }
    out.write_all(&buf)
        .and_then(|_| out.flush())
        .map_err(|e| format!("writing the CSV: {e}"))?;
    counts.rows = rows;
    Ok(counts)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: f64, d: u32) -> String {
        let mut b = Vec::new();
        push_fixed(&mut b, v, d);
        String::from_utf8(b).unwrap()
    }

    fn heading(v: f64, d: u32) -> String {
        let mut b = Vec::new();
        push_heading(&mut b, v, d);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn fixed_point_formatting() {
        assert_eq!(fixed(-1.11, 4), "-1.1100");
        assert_eq!(fixed(0.00004, 4), "0.0000");
        assert_eq!(fixed(-0.00004, 4), "0.0000");
        assert_eq!(fixed(218.53, 3), "218.530");
        assert_eq!(fixed(12.0, 0), "12");
        assert_eq!(fixed(f64::NAN, 2), "");
    }

    #[test]
    fn headings_never_print_360() {
        assert_eq!(heading(359.99996, 4), "0.0000");
        assert_eq!(heading(359.99994, 4), "359.9999");
        assert_eq!(heading(-0.00001, 4), "0.0000");
        assert_eq!(heading(360.0, 2), "0.00");
    }
}
