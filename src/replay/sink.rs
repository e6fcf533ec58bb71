//! Where the replay's rows go: [`RowSink`], fed on the caller's thread in order. The CSV
//! ([`Csv`]) is today's output; `netcdf.rs` and `ensemble.rs` are the others.

use super::csv::{GyroName, RowWriter, CSV_HEADER};
use super::ReplayCounts;
use crate::engine::Corrected;
use std::io::Write;

/// CSV bytes gathered before a write.
const WRITE_CHUNK: usize = 1 << 16;

/// The rows of a replay, in order. `push` is on the replay's hot path: one call per row.
pub trait RowSink {
    /// Once the logs are open, before the first row: a header. `gyros` are the names of the
    /// gyros, in priority order, that a row's gyro index is into.
    fn start(&mut self, _gyros: &[String]) {}
    /// One corrected heading of gyro `gyro`; `stamp` is its gyro line's timestamp text.
    fn push(&mut self, stamp: &[u8], gyro: usize, c: &Corrected);
    /// `false` once writing has failed: the replay stops.
    fn ok(&self) -> bool;
    /// After the last row: writes what is left; the error fails the replay.
    fn finish(&mut self, counts: &ReplayCounts) -> Result<(), String>;
}

/// `gyrofix replay`'s CSV ([`CSV_HEADER`], [`RowWriter`]'s rows) to `out`.
pub struct Csv<'a> {
    out: &'a mut dyn Write,
    writer: RowWriter,
    written: std::io::Result<()>,
    /// The gyros' names, for the `gyro` column.
    names: Vec<GyroName>,
}

impl<'a> Csv<'a> {
    pub fn new(out: &'a mut dyn Write) -> Csv<'a> {
        Csv {
            out,
            writer: RowWriter::new(),
            written: Ok(()),
            names: Vec::new(),
        }
    }
}

impl RowSink for Csv<'_> {
    /// The header, once every file has opened (a file that does not leaves stdout empty).
    fn start(&mut self, gyros: &[String]) {
        self.names = gyros.iter().map(|n| GyroName::new(n)).collect();
        self.written = self.out.write_all(CSV_HEADER.as_bytes());
    }

    #[inline]
    fn push(&mut self, stamp: &[u8], gyro: usize, c: &Corrected) {
        self.writer.push(stamp, c, &self.names[gyro]);
        if self.writer.len() >= WRITE_CHUNK && self.written.is_ok() {
            self.written = self.out.write_all(self.writer.take());
        }
    }

    fn ok(&self) -> bool {
        self.written.is_ok()
    }

    fn finish(&mut self, _: &ReplayCounts) -> Result<(), String> {
        std::mem::replace(&mut self.written, Ok(()))
            .and_then(|_| self.out.write_all(self.writer.take()))
            .and_then(|_| self.out.flush())
            .map_err(|e| format!("writing the CSV: {e}"))
    }
}
