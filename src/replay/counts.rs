//! What a replay counted beyond the engine's statistics (lines, bad lines, read errors,
//! talkers per file), and the warnings those counts make: a file mostly bad lines, a file given
//! under the wrong input, a gyro input with more than one talker.

use super::lines::LogLines;
use super::stamp::TimeFormat;
use super::EXPECTED_LINE;
use crate::engine::Input;
use crate::sentence::Talker;
use std::fs::File;
use std::path::{Path, PathBuf};

/// What a replay counted beyond the engine's own statistics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayCounts {
    /// Lines without a timestamp the reader could parse.
    pub bad_log_lines: u64,
    pub rows: u64,
    /// The rows by gyro, in priority order (one gyro: `[rows]`).
    pub gyro_rows: Vec<u64>,
    /// The changes of the gyro the output follows, the start one of them (a fleet's
    /// [`Switch`](crate::engine::fleet::Switch)es).
    pub switches: u64,
    /// The CSV's `correction` column over those rows: what was added to the gyro.
    pub row_correction: Welford,
    /// Each file, in the order given (gyro files first).
    pub files: Vec<FileCounts>,
}

/// What was read of one file.
#[derive(Clone, Debug, PartialEq)]
pub struct FileCounts {
    pub path: PathBuf,
    pub input: Input,
    /// The unit of `input` it is from (0: the first, or the only one).
    pub unit: usize,
    /// Lines with a timestamp, handed on to the engine.
    pub lines: u64,
    /// Lines without a timestamp that parses, or too long to be a log line.
    pub bad: u64,
    /// The start of the first bad line.
    pub first_bad: Option<Vec<u8>>,
    /// The read error that ended the file early.
    pub read_error: Option<String>,
    /// Gyro headings by talker, in the order the talkers came (gyro files only).
    pub talkers: Talkers,
    /// Lines of an attitude file that are a gyrocompass's heading (`$HEHDT`, ...), and the
    /// first one's address: the gyro's log given as the GPS's.
    pub compass_lines: u64,
    pub compass_first: Option<[u8; 5]>,
    /// The file's time format (detected, or `--time-format`).
    pub format: TimeFormat,
    /// Lines dropped for coming before the first time the file gives (plain, UHDAS).
    pub untimed: u64,
}

impl FileCounts {
    pub(super) fn new(path: &Path, input: Input) -> FileCounts {
        FileCounts {
            path: path.to_path_buf(),
            input,
            unit: 0,
            lines: 0,
            bad: 0,
            first_bad: None,
            read_error: None,
            talkers: Talkers::default(),
            compass_lines: 0,
            compass_first: None,
            format: TimeFormat::Iso,
            untimed: 0,
        }
    }

    /// Counts an attitude file's sentence if it is a gyrocompass's heading.
    #[inline]
    pub(super) fn note_attitude(&mut self, sentence: &[u8]) {
        if let Some(address) = compass_heading(sentence) {
            self.compass_lines += 1;
            self.compass_first.get_or_insert(address);
        }
    }

    /// The reader's counts and error, at the end of the file (or of the replay).
    pub(super) fn read_from(&mut self, lines: &LogLines<File>) {
        self.bad = lines.bad_lines();
        self.first_bad = lines.first_bad().map(<[u8]>::to_vec);
        self.read_error = lines.read_error().map(|e| e.to_string());
        self.format = lines.format();
        self.untimed = lines.untimed();
    }

    /// `FILE: 5000 of 5000 lines ...` when more than half of the file's lines were bad.
    fn mostly_bad(&self) -> Option<String> {
        let all = self.lines + self.bad;
        if self.bad * 2 <= all {
            return None;
        }
        let first = self
            .first_bad
            .as_deref()
            .map(|b| {
                format!(
                    ", the first: \"{}\"",
                    String::from_utf8_lossy(b).escape_debug()
                )
            })
            .unwrap_or_default();
        Some(format!(
            "{}: {} of {all} lines dropped, without a UTC timestamp gyrofix reads{first}; a raw-log line is \"{EXPECTED_LINE}\"",
            self.path.display(),
            self.bad,
        ))
    }
}

/// The address (`HEHDT`) of a heading from a compass's talker — HE (north-seeking gyro), HN
/// (non-north-seeking), HC (magnetic) — by its text alone, checksum or not, so that the replay
/// and [`LogMerge`](super::LogMerge) count alike: what an attitude file should not hold.
#[inline]
pub(crate) fn compass_heading(sentence: &[u8]) -> Option<[u8; 5]> {
    match sentence {
        [b'$', b'H', k @ (b'E' | b'N' | b'C'), a, b, c, b',', ..]
            if matches!([*a, *b, *c], [b'H', b'D', b'T'] | [b'T', b'H', b'S']) =>
        {
            Some([b'H', *k, *a, *b, *c])
        }
        _ => None,
    }
}

/// Talkers of satellite receivers and integrated navigation: a heading from one of them is a
/// GPS's, not a gyro's.
const GNSS_TALKERS: [[u8; 2]; 7] = [*b"GP", *b"GN", *b"GL", *b"GA", *b"GB", *b"GQ", *b"IN"];

/// Gyro headings counted by talker. The replay's engine thread counts a run of one talker with
/// one compare and an increment per heading; a new talker (once per file, in a good log) takes
/// the cold path.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Talkers {
    /// The talker of the current run and its headings so far.
    cur: Option<Talker>,
    run: u64,
    /// Earlier runs, by talker, in the order first seen.
    done: Vec<(Talker, u64)>,
}

impl Talkers {
    #[inline]
    pub fn note(&mut self, t: Talker) {
        if self.cur == Some(t) {
            self.run += 1;
        } else {
            self.switch(t);
        }
    }

    #[cold]
    fn switch(&mut self, t: Talker) {
        self.close_run();
        self.cur = Some(t);
        self.run = 1;
    }

    fn close_run(&mut self) {
        if let Some(c) = self.cur.take() {
            match self.done.iter_mut().find(|(k, _)| *k == c) {
                Some((_, n)) => *n += self.run,
                None => self.done.push((c, self.run)),
            }
        }
        self.run = 0;
    }

    /// Headings by talker, in the order the talkers first came.
    pub fn counts(&self) -> Vec<(Talker, u64)> {
        let mut all = self.clone();
        all.close_run();
        all.done
    }
}

/// A running mean and standard deviation (Welford's), of the values it was given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Welford {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Welford {
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Mean and sample standard deviation (0 for one value); `None` for none.
    pub fn mean_sd(&self) -> Option<(f64, f64)> {
        (self.n > 0).then(|| {
            let sd = if self.n > 1 {
                (self.m2 / (self.n - 1) as f64).sqrt()
            } else {
                0.0
            };
            (self.mean, sd)
        })
    }
}

impl ReplayCounts {
    pub(super) fn of(files: Vec<FileCounts>, rows: u64) -> ReplayCounts {
        ReplayCounts {
            bad_log_lines: files.iter().map(|f| f.bad).sum(),
            rows,
            gyro_rows: Vec::new(),
            switches: 0,
            row_correction: Welford::default(),
            files,
        }
    }

    /// `FILE: read error after N lines: <error>` for the first file a read error ended early:
    /// what was read of it went through, but the rest of it is missing.
    pub fn read_error(&self) -> Option<String> {
        self.files.iter().find_map(|f| {
            f.read_error.as_ref().map(|e| {
                format!(
                    "{}: read error after {} lines: {e}",
                    f.path.display(),
                    f.lines + f.bad
                )
            })
        })
    }

    /// Warnings for stderr, each a line of its own, without the `gyrofix: warning: `: a file
    /// more than half of whose lines were bad; files that look given under the wrong input (a
    /// gyro file without a gyro heading, an attitude file with a compass's); and a gyro input
    /// with more than one talker, or only a GPS's.
    pub fn warnings(&self) -> Vec<String> {
        let mut w: Vec<String> = self
            .files
            .iter()
            .filter_map(FileCounts::mostly_bad)
            .collect();
        w.extend(super::stamp::warnings(&self.files));
        for f in &self.files {
            let path = f.path.display();
            if f.input == Input::Gyro && f.lines > 0 && f.talkers.counts().is_empty() {
                w.push(format!(
                    "{path}: no gyro heading ($--HDT or $--THS) gyrofix could read in its {} lines, \
                     so no rows from it; a GPS's or attitude unit's log belongs under --attitude",
                    f.lines
                ));
            }
            if let (Input::Attitude, Some(first)) = (f.input, f.compass_first) {
                w.push(format!(
                    "{path}: {} headings from a compass's talker (the first ${}) under \
                     --attitude, taken as the GPS's; the gyro's log belongs under --gyro",
                    f.compass_lines,
                    String::from_utf8_lossy(&first)
                ));
            }
        }
        let gyros = self.files.iter().map(|f| f.unit + 1).max().unwrap_or(0);
        for g in 0..gyros {
            self.talker_warnings(g, &mut w);
        }
        w
    }

    /// The talker warnings of gyro `g`'s files: a gyro's headings all from one GPS's talker, or
    /// from more than one talker (two gyros' talkers are their own).
    fn talker_warnings(&self, g: usize, w: &mut Vec<String>) {
        let talkers: Vec<(&FileCounts, Talker, u64)> = self
            .files
            .iter()
            .filter(|f| f.input == Input::Gyro && f.unit == g)
            .flat_map(|f| f.talkers.counts().into_iter().map(move |(t, n)| (f, t, n)))
            .collect();
        let mut distinct: Vec<Talker> = talkers.iter().map(|x| x.1).collect();
        distinct.sort_by_key(|t| t.0);
        distinct.dedup();
        if let [only] = distinct[..] {
            if GNSS_TALKERS.contains(&only.0) {
                let n: u64 = talkers.iter().map(|x| x.2).sum();
                w.push(format!(
                    "the gyro input's {n} headings are all from talker {}, a GPS's or \
                     navigation system's, not a gyrocompass's (HE): the corrections are against \
                     that heading; a GPS's file belongs under --attitude",
                    only.as_str()
                ));
            }
        }
        if distinct.len() > 1 {
            let list: Vec<String> = talkers
                .iter()
                .map(|(f, t, n)| format!("{} ×{n} in {}", t.as_str(), f.path.display()))
                .collect();
            w.push(format!(
                "the gyro input carried headings from {} talkers ({}), all taken as one gyro's; \
                 a GPS's or attitude unit's file ($GPHDT, $INHDT) belongs under --attitude",
                distinct.len(),
                list.join(", ")
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_compass_heading_is_known_by_its_address() {
        for (line, want) in [
            ("$HEHDT,181.00,T*2A", Some(*b"HEHDT")),
            ("$HNTHS,181.00,A*00", Some(*b"HNTHS")),
            ("$HCHDT,", Some(*b"HCHDT")),
            ("$GPHDT,181.00,T*2A", None),
            ("$INHDT,181.00,T*2A", None),
            ("$HEROT,0.5,A*00", None),
            ("$HEHDTX,1", None),
            ("$HEHDT", None),
            ("HEHDT,181.0", None),
        ] {
            assert_eq!(compass_heading(line.as_bytes()), want, "{line}");
        }
    }

    #[test]
    fn talkers_count_runs_into_totals_in_the_order_first_seen() {
        let mut t = Talkers::default();
        assert!(t.counts().is_empty());
        for (talker, n) in [(*b"HE", 3), (*b"GP", 2), (*b"HE", 4), (*b"IN", 1)] {
            for _ in 0..n {
                t.note(Talker(talker));
            }
        }
        let want = [(*b"HE", 7), (*b"GP", 2), (*b"IN", 1)].map(|(k, n)| (Talker(k), n));
        assert_eq!(t.counts(), want);
        assert_eq!(t.counts(), want, "counting does not change the tally");
    }

    #[test]
    fn a_read_error_names_the_file_and_the_lines_read_before_it() {
        let mut f = FileCounts::new(Path::new("/logs/gyro.log"), Input::Gyro);
        f.lines = 1200;
        f.bad = 3;
        let mut counts = ReplayCounts::of(vec![f.clone()], 1200);
        assert_eq!(counts.read_error(), None);
        f.read_error = Some("Input/output error (os error 5)".into());
        counts.files.push(f);
        assert_eq!(
            counts.read_error().as_deref(),
            Some("/logs/gyro.log: read error after 1203 lines: Input/output error (os error 5)")
        );
    }

    #[test]
    fn a_gyro_file_without_a_heading_is_warned_about() {
        let mut f = FileCounts::new(Path::new("g.log"), Input::Gyro);
        let warned = |f: &FileCounts| ReplayCounts::of(vec![f.clone()], 0).warnings();
        f.lines = 3;
        assert_eq!(
            warned(&f),
            ["g.log: no gyro heading ($--HDT or $--THS) gyrofix could read in its 3 lines, so no \
              rows from it; a GPS's or attitude unit's log belongs under --attitude"]
        );
        f.talkers.note(Talker::HE);
        assert!(warned(&f).is_empty());
        // An attitude file without one is as it should be.
        f = FileCounts::new(Path::new("a.log"), Input::Attitude);
        f.lines = 3;
        assert!(warned(&f).is_empty());
    }

    #[test]
    fn a_file_more_than_half_bad_is_warned_about() {
        let mut f = FileCounts::new(Path::new("g.log"), Input::Gyro);
        let warned = |f: &FileCounts| ReplayCounts::of(vec![f.clone()], 0).warnings();
        assert!(warned(&f).is_empty(), "an empty file is not lost");
        (f.lines, f.bad) = (5, 5);
        // Its five good lines are gyro headings (without any, that is a warning of its own).
        for _ in 0..5 {
            f.talkers.note(Talker::HE);
        }
        assert!(warned(&f).is_empty());
        f.bad = 6;
        f.first_bad = Some(b"1406851200.183 \"$HEHDT\"".to_vec());
        assert_eq!(
            warned(&f),
            [
                "g.log: 6 of 11 lines dropped, without a UTC timestamp gyrofix reads, the first: \
              \"1406851200.183 \\\"$HEHDT\\\"\"; a raw-log line is \
              \"2014-08-01T00:00:00.183000Z $HEHDT,...\""
            ]
        );
    }
}
