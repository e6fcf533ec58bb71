//! A log file's format decided when it is opened, and the warnings its format calls for.

use super::{timer_for, ReadOptions, TimeFormat, DETECT_BYTES};
use crate::replay::{FileCounts, LogLines};
use std::fs::File;
use std::path::Path;

/// The lines of `f` (opened from `path`) in its format: `--time-format`'s, or the one its first
/// bytes show (read without moving the file's position). A file that cannot be read that way (a
/// pipe) is taken as ISO 8601 unless a format is forced.
pub fn open_lines(f: File, path: &Path, opts: &ReadOptions) -> Result<LogLines<File>, String> {
    use std::os::unix::fs::FileExt;
    let mut head = vec![0u8; DETECT_BYTES];
    let mut n = 0;
    let whole = loop {
        match f.read_at(&mut head[n..], n as u64) {
            Ok(0) => break true,
            Ok(k) => {
                n += k;
                if n == head.len() {
                    break false;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            // Not seekable, or unreadable: the reader meets (and keeps) a read error itself.
            Err(_) => {
                n = 0;
                break true;
            }
        }
    };
    let (_, timer) = timer_for(path, &head[..n], whole, opts)?;
    Ok(LogLines::with_timer(f, timer))
}

/// The warnings of files in formats without arrival times (plain sentences: one warning for
/// all of them) and of lines dropped for coming before the file's first time.
pub fn warnings(files: &[FileCounts]) -> Vec<String> {
    let mut w = Vec::new();
    let plain: Vec<String> = files
        .iter()
        .filter(|f| f.format == TimeFormat::Plain)
        .map(|f| f.path.display().to_string())
        .collect();
    if !plain.is_empty() {
        w.push(format!(
            "{}: sentences without timestamps, each timed by the last ZDA, RMC or GGA UTC of its \
             file: the arrival times, and so the lag between the gyro and the GPS, are unknown, \
             and the lines of one second share its time",
            plain.join(", ")
        ));
    }
    for f in files.iter().filter(|f| f.untimed > 0) {
        let before = match f.format {
            TimeFormat::Uhdas => "before the first $UNIXD (or after a bad one)",
            _ => "before the file's first ZDA or RMC date and UTC",
        };
        w.push(format!(
            "{}: {} lines {before} dropped: they have no time",
            f.path.display(),
            f.untimed
        ));
    }
    w
}
