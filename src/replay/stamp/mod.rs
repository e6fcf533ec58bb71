//! The time formats of the raw logs ships keep, besides gyrofix's own (and OpenRVDAS's) ISO 8601:
//! which one a file is in, decided once from its first lines, and a reader for each that takes a
//! line's time and where its sentence starts, on the replay's hot path.
//!
//! | format | a line | module |
//! | --- | --- | --- |
//! | `iso` | `2014-08-01T00:00:00.183000Z $HEHDT,218.53,T*12` | `crate::time::IsoParser`, in `lines.rs` |
//! | `usap` | `14+213:00:00:00.183 $HEHDT,218.53,T*12` (US Antarctic Program DAS) | [`usap`] |
//! | `uhdas` | `$UNIXD,212.0000021,3.1` then the sentence(s) it stamps | [`uhdas`] |
//! | `scs` | `08/01/2014,00:00:00.183,$HEHDT,218.53,T*12` (NOAA SCS) | [`scs`] |
//! | `plain` | `$HEHDT,218.53,T*12`, timed by the file's own ZDA, RMC or GGA | [`plain`] |
//!
//! Detection ([`detect`]) looks at the file's first lines (up to [`DETECT_LINES`] of its first
//! [`DETECT_BYTES`]): the first line in a stamped layout decides; a `$UNIXD` line among them makes
//! it UHDAS; sentences alone make it plain. A file whose lines are `<something> <sentence>` with
//! a stamp in no known layout is read as ISO 8601, as before: its lines are dropped, counted and
//! named in a warning. Anything else is an error naming its first line and the formats known.
//!
//! Within a file, a line that the file's format does not read but that carries a stamp of
//! another stamped layout (ISO 8601, USAP, SCS) is read by that stamp: a logger reconfigured
//! mid-cruise loses nothing. A line in none is a bad line, as in gyrofix's own logs.

mod files;
pub mod plain;
pub mod scs;
pub mod uhdas;
pub mod usap;

use crate::time::{days_from_civil, Micros, MICROS_PER_DAY, MICROS_PER_SEC};
use std::path::Path;

pub use files::{open_lines, warnings};

/// Bytes of a file read to decide its format.
pub const DETECT_BYTES: usize = 1 << 16;
/// Lines looked at to decide it.
pub const DETECT_LINES: usize = 64;

/// A raw log's time format (`--time-format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum TimeFormat {
    /// gyrofix's and OpenRVDAS's `2014-08-01T00:00:00.183000Z $HEHDT,...`.
    Iso,
    /// US Antarctic Program DAS: `14+213:00:00:00.183 $HEHDT,...` (year, day of year, time).
    Usap,
    /// UHDAS raw: `$UNIXD,<decimal day>,<days since boot>` before the sentences it stamps; the
    /// year from the file name (`km2015_323_07200.gps`) or `--year`. (`$PYRTM,<year>,<decimal
    /// day>,...` and `$UNIXT,<Unix seconds>` too.)
    Uhdas,
    /// NOAA SCS: `08/01/2014,00:00:00.183,$HEHDT,...`.
    Scs,
    /// Sentences without stamps, each timed by the last ZDA, RMC or GGA UTC of the same file.
    Plain,
}

impl TimeFormat {
    pub const ALL: [TimeFormat; 5] = [
        TimeFormat::Iso,
        TimeFormat::Usap,
        TimeFormat::Uhdas,
        TimeFormat::Scs,
        TimeFormat::Plain,
    ];

    pub fn name(self) -> &'static str {
        match self {
            TimeFormat::Iso => "iso",
            TimeFormat::Usap => "usap",
            TimeFormat::Uhdas => "uhdas",
            TimeFormat::Scs => "scs",
            TimeFormat::Plain => "plain",
        }
    }

    /// A line in this format, for messages.
    pub fn example(self) -> &'static str {
        match self {
            TimeFormat::Iso => "2014-08-01T00:00:00.183000Z $HEHDT,218.53,T*12",
            TimeFormat::Usap => "14+213:00:00:00.183 $HEHDT,218.53,T*12",
            TimeFormat::Uhdas => "$UNIXD,212.0000021,3.1 then $HEHDT,218.53,T*12",
            TimeFormat::Scs => "08/01/2014,00:00:00.183,$HEHDT,218.53,T*12",
            TimeFormat::Plain => "$HEHDT,218.53,T*12 timed by the file's $--ZDA/RMC/GGA",
        }
    }

    /// `iso (2014-08-01T...), usap (...), ...`: the formats gyrofix reads, for an error.
    pub fn known() -> String {
        let all: Vec<String> = TimeFormat::ALL
            .iter()
            .map(|f| format!("{} ({})", f.name(), f.example()))
            .collect();
        all.join("; ")
    }
}

/// How the logs are read: `--time-format` and `--year`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// The format of every file; `None` detects it per file.
    pub time_format: Option<TimeFormat>,
    /// The year of UHDAS files whose name does not give it.
    pub year: Option<i32>,
}

/// What one line of a file in a format other than ISO 8601 is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// A sentence at `sentence` (offset in the line), at time `t`.
    Timed { t: Micros, sentence: usize },
    /// A line that only carries time (`$UNIXD`): not a sentence.
    Time,
    /// A sentence before any time the file gives it (plain, UHDAS): dropped and counted.
    Untimed,
    /// Neither a line of the format nor a stamped line of another.
    Bad,
}

/// The per-file state of a reader for one of the formats other than ISO 8601.
#[derive(Clone, Debug)]
pub struct Timer {
    kind: Kind,
    /// For lines of another stamped layout in the file.
    usap: usap::Usap,
    scs: scs::Scs,
    iso: crate::time::IsoParser,
}

#[derive(Clone, Debug)]
enum Kind {
    Usap,
    Scs,
    Uhdas(uhdas::Uhdas),
    Plain(plain::Plain),
}

impl Timer {
    /// A reader for `format`; `None` for ISO 8601, which `lines.rs` reads itself. `year` is a
    /// UHDAS file's.
    pub fn new(format: TimeFormat, year: i32) -> Option<Timer> {
        let kind = match format {
            TimeFormat::Iso => return None,
            TimeFormat::Usap => Kind::Usap,
            TimeFormat::Scs => Kind::Scs,
            TimeFormat::Uhdas => Kind::Uhdas(uhdas::Uhdas::new(year)),
            TimeFormat::Plain => Kind::Plain(plain::Plain::default()),
        };
        Some(Timer {
            kind,
            usap: usap::Usap::default(),
            scs: scs::Scs::default(),
            iso: Default::default(),
        })
    }

    pub fn format(&self) -> TimeFormat {
        match self.kind {
            Kind::Usap => TimeFormat::Usap,
            Kind::Scs => TimeFormat::Scs,
            Kind::Uhdas(_) => TimeFormat::Uhdas,
            Kind::Plain(_) => TimeFormat::Plain,
        }
    }

    /// One non-blank line, its line end trimmed.
    #[inline]
    pub fn split(&mut self, line: &[u8]) -> Split {
        let s = match &mut self.kind {
            Kind::Usap => self.usap.split(line),
            Kind::Scs => self.scs.split(line),
            Kind::Uhdas(u) => u.split(line),
            Kind::Plain(p) => p.split(line),
        };
        match s {
            Split::Bad => self.other_stamp(line),
            s => s,
        }
    }

    /// A line not in the file's format, read by a stamp of another layout if it has one.
    #[cold]
    fn other_stamp(&mut self, line: &[u8]) -> Split {
        let s = match self.kind {
            Kind::Usap => Split::Bad,
            _ => self.usap.split(line),
        };
        if s != Split::Bad {
            return s;
        }
        let s = match self.kind {
            Kind::Scs => Split::Bad,
            _ => self.scs.split(line),
        };
        if s != Split::Bad {
            return s;
        }
        iso_split(&mut self.iso, line)
    }
}

/// An ISO 8601 stamped line, as `lines.rs` reads one, for a line of it in a file of another
/// format.
fn iso_split(iso: &mut crate::time::IsoParser, line: &[u8]) -> Split {
    let from = if line.len() > 11 && line[4] == b'-' && line[10] == b' ' {
        11
    } else {
        0
    };
    let Some(sp) = memchr::memchr(b' ', &line[from..]).map(|i| from + i) else {
        return Split::Bad;
    };
    match iso.parse(&line[..sp]) {
        Some(t) => Split::Timed {
            t,
            sentence: after_spaces(line, sp),
        },
        None => Split::Bad,
    }
}

/// Where the text after the separator at `sep` and any spaces after it starts.
#[inline]
pub(crate) fn after_spaces(line: &[u8], sep: usize) -> usize {
    let rest = &line[sep + 1..];
    sep + 1 + rest.iter().take_while(|&&b| b == b' ').count()
}

/// The number of `b`'s decimal digits, as `u32`; `None` unless all are digits (and some are).
#[inline]
pub(crate) fn num(b: &[u8]) -> Option<u32> {
    if b.is_empty() {
        return None;
    }
    let mut v = 0u32;
    for &c in b {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            return None;
        }
        v = v * 10 + u32::from(d);
    }
    Some(v)
}

/// `HH:MM:SS` as microseconds since midnight (seconds to 60, a leap second).
#[inline]
pub(crate) fn hms(b: &[u8]) -> Option<Micros> {
    if b.len() != 8 || b[2] != b':' || b[5] != b':' {
        return None;
    }
    let (h, m, s) = (num(&b[0..2])?, num(&b[3..5])?, num(&b[6..8])?);
    if h > 23 || m > 59 || s > 60 {
        return None;
    }
    Some(i64::from(h * 3600 + m * 60 + s) * MICROS_PER_SEC)
}

/// A fraction of a second after `HH:MM:SS`: `.` and 1 to 9 digits (the first 6 count), or
/// nothing. Returns its microseconds and its length in bytes.
#[inline]
pub(crate) fn fraction(b: &[u8]) -> Option<(Micros, usize)> {
    if b.first() != Some(&b'.') {
        return Some((0, 0));
    }
    let n = b[1..].iter().take_while(|c| c.is_ascii_digit()).count();
    if n == 0 || n > 9 {
        return None;
    }
    let mut v = 0i64;
    for i in 0..6 {
        v = v * 10
            + b.get(1 + i)
                .filter(|_| i < n)
                .map_or(0, |&c| i64::from(c - b'0'));
    }
    Some((v, n + 1))
}

/// Microseconds at midnight starting day `doy` (1-based) of `year`; `None` for a day the year
/// does not have.
pub(crate) fn year_day(year: i64, doy: u32) -> Option<Micros> {
    let leap = year % 4 == 0 && (year % 100 != 0 || year % 400 == 0);
    if doy == 0 || doy > 365 + u32::from(leap) {
        return None;
    }
    Some((days_from_civil(year, 1, 1) + i64::from(doy) - 1) * MICROS_PER_DAY)
}

/// A two-digit year: 80-99 is the 1900s, 00-79 the 2000s.
pub(crate) fn century(yy: u32) -> i64 {
    i64::from(yy) + if yy >= 80 { 1900 } else { 2000 }
}

/// `format_iso` for a stream of times, as a log's lines come: the date's text is kept while
/// the day is the same, and only the time of day is written (a tenth of the cost).
#[derive(Clone, Debug)]
pub struct StampWriter {
    day: i64,
    text: [u8; 27],
}

impl Default for StampWriter {
    fn default() -> Self {
        StampWriter {
            day: i64::MIN,
            text: [0; 27],
        }
    }
}

impl StampWriter {
    /// `2014-08-01T00:00:00.183000Z` for `t`, the same bytes as `format_iso`.
    #[inline]
    pub fn write(&mut self, t: Micros) {
        let day = t.div_euclid(MICROS_PER_DAY);
        if day != self.day {
            crate::time::format_iso(t, &mut self.text);
            self.day = day;
            return;
        }
        let us = t.rem_euclid(MICROS_PER_DAY);
        let secs = (us / MICROS_PER_SEC) as u32;
        let pair = |b: &mut [u8], v: u32| {
            b[0] = b'0' + (v / 10) as u8;
            b[1] = b'0' + (v % 10) as u8;
        };
        pair(&mut self.text[11..13], secs / 3600);
        pair(&mut self.text[14..16], secs / 60 % 60);
        pair(&mut self.text[17..19], secs % 60);
        let mut f = (us % MICROS_PER_SEC) as u32;
        for i in (20..26).rev() {
            self.text[i] = b'0' + (f % 10) as u8;
            f /= 10;
        }
    }

    /// The text of the last time written.
    #[inline]
    pub fn text(&self) -> &[u8; 27] {
        &self.text
    }
}

/// What one of a file's first lines says about its format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Looks {
    /// A line of this format, by its layout (a stamp with an impossible date still counts).
    Is(TimeFormat),
    /// An NMEA sentence without a stamp: plain, unless a `$UNIXD` line comes.
    Sentence,
    /// `<something> <sentence>`: a stamp in no layout gyrofix knows.
    UnknownStamp,
    Nothing,
}

fn looks(line: &[u8]) -> Looks {
    let b = line;
    let at = |i: usize| b.get(i).copied().unwrap_or(0);
    let digit = |i: usize| at(i).is_ascii_digit();
    if b.starts_with(b"$UNIXD,") || b.starts_with(b"$UNIXT,") || b.starts_with(b"$PYRTM,") {
        return Looks::Is(TimeFormat::Uhdas);
    }
    if (0..4).all(digit) && at(4) == b'-' && at(7) == b'-' && matches!(at(10), b'T' | b' ') {
        return Looks::Is(TimeFormat::Iso);
    }
    if digit(0) && digit(1) && at(2) == b'+' && (3..6).all(digit) && at(6) == b':' {
        return Looks::Is(TimeFormat::Usap);
    }
    if digit(0) && digit(1) && at(2) == b'/' && at(5) == b'/' && at(10) == b',' {
        return Looks::Is(TimeFormat::Scs);
    }
    if matches!(at(0), b'$' | b'!') {
        return Looks::Sentence;
    }
    if let Some(sp) = memchr::memchr(b' ', b) {
        let rest = &b[after_spaces(b, sp)..];
        if matches!(rest.first(), Some(b'$' | b'!')) {
            return Looks::UnknownStamp;
        }
    }
    Looks::Nothing
}

/// The format of a file whose first bytes are `head` (a prefix, possibly cut mid-line; `whole`
/// when it is the whole file). An empty file is ISO 8601 (it has no lines to read).
pub fn detect(head: &[u8], whole: bool) -> Result<TimeFormat, String> {
    let mut lines: Vec<&[u8]> = head
        .split(|&b| b == b'\n' || b == b'\r')
        .map(crate::sentence::checksum::trim_end)
        .collect();
    if !whole && lines.len() > 1 {
        lines.pop(); // cut short
    }
    let mut sentences = false;
    let mut unknown = false;
    let mut first: Option<&[u8]> = None;
    for line in lines.iter().filter(|l| !l.is_empty()).take(DETECT_LINES) {
        first.get_or_insert(line);
        match looks(line) {
            Looks::Is(f) => return Ok(f),
            Looks::Sentence => sentences = true,
            Looks::UnknownStamp => unknown = true,
            Looks::Nothing => {}
        }
    }
    match first {
        None => Ok(TimeFormat::Iso),
        Some(_) if sentences => Ok(TimeFormat::Plain),
        Some(_) if unknown => Ok(TimeFormat::Iso),
        Some(line) => {
            let shown: Vec<u8> = line.iter().copied().take(100).collect();
            Err(format!(
                "in no log format gyrofix knows: its first line is \"{}\"; gyrofix reads {}; \
                 --time-format forces one",
                String::from_utf8_lossy(&shown).escape_debug(),
                TimeFormat::known()
            ))
        }
    }
}

/// The year of a UHDAS raw file from its name, `<prefix><YYYY>_<DDD>_<SSSSS>.<ext>`
/// (`km2015_323_07200.gps`: 2015, decimal day 323, 7200 s into it).
pub fn uhdas_year(path: &Path) -> Option<i32> {
    let stem = path.file_stem()?.to_str()?.as_bytes();
    let n = stem.len();
    if n < 14 || stem[n - 6] != b'_' || stem[n - 10] != b'_' {
        return None;
    }
    num(&stem[n - 5..])?;
    num(&stem[n - 9..n - 6])?;
    let year = num(&stem[n - 14..n - 10])?;
    if n > 14 && stem[n - 15].is_ascii_digit() {
        return None;
    }
    Some(year as i32)
}

/// The reader for a file: its format (forced, or detected from `head`) and, for UHDAS, the year.
pub fn timer_for(
    path: &Path,
    head: &[u8],
    whole: bool,
    opts: &ReadOptions,
) -> Result<(TimeFormat, Option<Timer>), String> {
    let named = |e: String| format!("{}: {e}", path.display());
    let format = match opts.time_format {
        Some(f) => f,
        None => detect(head, whole).map_err(named)?,
    };
    // Only `$UNIXD` needs the year from outside; a file of `$PYRTM` or `$UNIXT` does not.
    let has = |s: &[u8]| memchr::memmem::find(head, s).is_some();
    let unixd = has(b"$UNIXD,") || !(has(b"$PYRTM,") || has(b"$UNIXT,"));
    let year = match format {
        TimeFormat::Uhdas => match opts.year.or_else(|| uhdas_year(path)) {
            Some(y) => y,
            None if !unixd => 1970,
            None => {
                return Err(named(
                    "a UHDAS raw file whose name does not give the year (it is \
                     <prefix><YYYY>_<DDD>_<SSSSS>.<ext>, as km2015_323_07200.gps): give --year"
                        .into(),
                ))
            }
        },
        _ => 0,
    };
    Ok((format, Timer::new(format, year)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_format_is_told_by_its_first_lines() {
        for (text, want) in [
            (
                "2014-08-01T00:00:00.183000Z $HEHDT,218.53,T*12\n",
                TimeFormat::Iso,
            ),
            ("2014-02-31T00:00:00Z $HEHDT,218.53,T*12\n", TimeFormat::Iso),
            ("2014-08-01 00:00:00Z $HEHDT,218.53,T*12\n", TimeFormat::Iso),
            ("14+213:00:00:00.183 $HEHDT,218.53,T*12\n", TimeFormat::Usap),
            (
                "08/01/2014,00:00:00.183,$HEHDT,218.53,T*12\n",
                TimeFormat::Scs,
            ),
            ("$UNIXD,212.0,1.0\n$HEHDT,218.53,T*12\n", TimeFormat::Uhdas),
            ("$HEHDT,218.53,T*12\n$UNIXD,212.0,1.0\n", TimeFormat::Uhdas),
            (
                "$GPZDA,000000.00,01,08,2014,,*6A\n$HEHDT,1,T\n",
                TimeFormat::Plain,
            ),
            ("\n\n1406851200.183 $HEHDT,218.53,T*12\n", TimeFormat::Iso),
            ("", TimeFormat::Iso),
        ] {
            assert_eq!(detect(text.as_bytes(), true), Ok(want), "{text:?}");
        }
    }

    #[test]
    fn a_file_in_no_known_format_is_an_error_naming_its_first_line() {
        let e = detect(b"\nhello world\nmore\n", true).unwrap_err();
        assert!(e.starts_with("in no log format gyrofix knows: its first line is \"hello world\""));
        for f in TimeFormat::ALL {
            assert!(e.contains(f.example()), "{e}");
        }
        // A prefix cut mid-line: the cut line is not judged.
        assert_eq!(detect(b"$HEHDT,1,T\n2014-08", false), Ok(TimeFormat::Plain));
    }

    #[test]
    fn the_uhdas_year_is_in_the_file_name() {
        for (name, want) in [
            ("km2015_323_07200.gps", Some(2015)),
            ("/data/raw/ashtech/nbp2019_001_00000.adu", Some(2019)),
            ("2015_323_07200.gps", Some(2015)),
            ("km2015_323_7200.gps", None),
            ("km12015_323_07200.gps", None),
            ("gyro.log", None),
        ] {
            assert_eq!(uhdas_year(Path::new(name)), want, "{name}");
        }
    }

    proptest::proptest! {
        /// Whatever the bytes, no reader panics, and a sentence starts inside its line.
        #[test]
        fn any_line_in_any_format(
            lines in proptest::collection::vec(
                proptest::collection::vec(proptest::sample::select(
                    b"0123456789+-:/.,$*TZ UNIXDPYRTMGPZDARMCGGA\r".to_vec()), 0..40), 0..20),
        ) {
            let text: Vec<u8> = lines.join(&b'\n');
            let _ = detect(&text, true);
            let _ = detect(&text, false);
            for format in TimeFormat::ALL {
                if let Some(mut timer) = Timer::new(format, 2014) {
                    for l in &lines {
                        if let Split::Timed { sentence, .. } = timer.split(l) {
                            proptest::prop_assert!(sentence <= l.len());
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn plain_sentences_with_a_star_in_the_address_are_not_utc() {
        let mut t = Timer::new(TimeFormat::Plain, 0).unwrap();
        assert_eq!(t.split(b"$G*ZDA,000000.00,01,08,2014"), Split::Untimed);
    }

    #[test]
    fn the_stamp_writer_writes_what_format_iso_does() {
        let mut w = StampWriter::default();
        let t0 = crate::time::parse_iso(b"2014-12-31T23:59:58.999999Z").unwrap();
        for dt in [
            0,
            1,
            999_999,
            1_000_001,
            86_399_000_000,
            86_400_000_000,
            -5,
            7_777_777,
        ] {
            let mut want = [0u8; 27];
            crate::time::format_iso(t0 + dt, &mut want);
            w.write(t0 + dt);
            assert_eq!(w.text(), &want, "{dt}");
        }
    }

    #[test]
    fn fractions_count_to_the_microsecond() {
        assert_eq!(fraction(b".183 $"), Some((183_000, 4)));
        assert_eq!(fraction(b".1234567"), Some((123_456, 8)));
        assert_eq!(fraction(b" $"), Some((0, 0)));
        assert_eq!(fraction(b". "), None);
        assert_eq!(
            year_day(2016, 366),
            Some(days_from_civil(2016, 12, 31) * MICROS_PER_DAY)
        );
        assert_eq!(year_day(2015, 366), None);
    }
}
