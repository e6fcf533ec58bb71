//! UHDAS raw files: each sentence (or group of sentences) preceded by the PC's clock when it
//! came, `$UNIXD,<decimal day>,<days since boot>`. The decimal day is 0.0 at 1 January 00:00 UTC
//! of the file's year and runs on past 365 (366) into the next year; the year is not in the
//! line but in the file name, `<prefix><YYYY>_<DDD>_<SSSSS>.<ext>` (`km2015_323_07200.gps`).
//! The days since boot are not used.
//!
//! UHDAS's readers (`asc2bin`) know two other clock sentences, read here too: `$PYRTM,<year>,
//! <decimal day>,<days since boot>` (older nav logs: the year in the line, so no file name is
//! needed) and `$UNIXT,<Unix seconds>`.

use super::Split;
use crate::time::{days_from_civil, Micros, MICROS_PER_DAY};

#[derive(Clone, Debug)]
pub struct Uhdas {
    /// Microseconds at 1 January 00:00 UTC of the file's year: decimal day 0 of `$UNIXD`.
    year_start: Micros,
    /// The time of the last `$UNIXD` line; `None` before the first (or after a bad one).
    now: Option<Micros>,
}

/// Fraction digits of the decimal day that count (10^-12 day is 86 ns).
const FRACTION_DIGITS: usize = 12;

impl Uhdas {
    pub fn new(year: i32) -> Uhdas {
        Uhdas {
            year_start: days_from_civil(i64::from(year), 1, 1) * MICROS_PER_DAY,
            now: None,
        }
    }

    #[inline]
    pub fn split(&mut self, line: &[u8]) -> Split {
        if line.starts_with(b"$UNIX") || line.starts_with(b"$PYRTM,") {
            if let Some(t) = self.clock(line) {
                self.now = Some(t);
                return Split::Time;
            }
            if line.len() > 6 && line[6] == b',' {
                self.now = None;
                return Split::Bad;
            }
        }
        if !matches!(line.first(), Some(b'$' | b'!')) {
            return Split::Bad;
        }
        match self.now {
            Some(t) => Split::Timed { t, sentence: 0 },
            None => Split::Untimed,
        }
    }
}

impl Uhdas {
    /// The time a clock sentence gives; `None` for a bad one.
    #[cold]
    fn clock(&self, line: &[u8]) -> Option<Micros> {
        let (kind, rest) = line.split_at_checked(7)?;
        match kind {
            b"$UNIXD," => Some(self.year_start + decimal_day(rest)?),
            b"$UNIXT," => {
                let end = rest.iter().position(|&c| c == b',' || c == b'*');
                let text = std::str::from_utf8(&rest[..end.unwrap_or(rest.len())]).ok()?;
                let secs: f64 = text.parse().ok().filter(|s: &f64| s.is_finite())?;
                Some((secs * 1e6).round() as Micros)
            }
            b"$PYRTM," => {
                let comma = memchr::memchr(b',', rest)?;
                let year = super::num(&rest[..comma]).filter(|y| (1970..=9999).contains(y))?;
                let start = days_from_civil(i64::from(year), 1, 1) * MICROS_PER_DAY;
                Some(start + decimal_day(&rest[comma + 1..])?)
            }
            _ => None,
        }
    }
}

/// `323.0833449,...` (the field up to a comma, a `*` or the end) as microseconds, rounded.
pub fn decimal_day(b: &[u8]) -> Option<Micros> {
    let end = b
        .iter()
        .position(|&c| c == b',' || c == b'*')
        .unwrap_or(b.len());
    let field = &b[..end];
    let (int, frac) = match memchr::memchr(b'.', field) {
        Some(i) => (&field[..i], &field[i + 1..]),
        None => (field, &b""[..]),
    };
    if int.is_empty() || int.len() > 6 || !int.iter().all(u8::is_ascii_digit) {
        return None;
    }
    if !frac.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let days = int.iter().fold(0i64, |v, &c| v * 10 + i64::from(c - b'0'));
    let frac = &frac[..frac.len().min(FRACTION_DIGITS)];
    let num = frac
        .iter()
        .fold(0u128, |v, &c| v * 10 + u128::from(c - b'0'));
    let den = 10u128.pow(frac.len() as u32);
    let us = (num * MICROS_PER_DAY as u128 * 2 + den) / (2 * den);
    Some(days * MICROS_PER_DAY + us as Micros)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_iso;

    fn t(s: &str) -> Micros {
        parse_iso(s.as_bytes()).unwrap()
    }

    #[test]
    fn a_unixd_line_times_the_sentences_after_it() {
        let mut u = Uhdas::new(2015);
        assert_eq!(u.split(b"$HEHDT,1,T"), Split::Untimed);
        assert_eq!(u.split(b"$UNIXD,323.0833449,12.5"), Split::Time);
        let want = t("2015-11-20T02:00:00.99936Z"); // 0.0833449 d is 7200.99936 s
        for line in [&b"$HEHDT,1,T"[..], b"$PASHR,ATT,1,2,3"] {
            assert_eq!(
                u.split(line),
                Split::Timed {
                    t: want,
                    sentence: 0
                }
            );
        }
        // Past the year's end: the next year.
        assert_eq!(u.split(b"$UNIXD,365.5,40"), Split::Time);
        assert_eq!(
            u.split(b"$X"),
            Split::Timed {
                t: t("2016-01-01T12:00:00Z"),
                sentence: 0
            }
        );
        // A bad one: the lines after it wait for the next good one.
        assert_eq!(u.split(b"$UNIXD,12a.5,40"), Split::Bad);
        assert_eq!(u.split(b"$X"), Split::Untimed);
        assert_eq!(u.split(b"junk"), Split::Bad);
        // The other clock sentences UHDAS writes.
        assert_eq!(
            u.split(b"$PYRTM,2019,275.8333333333333,75.8928819"),
            Split::Time
        );
        assert_eq!(
            u.split(b"$X"),
            Split::Timed {
                t: t("2019-10-03T20:00:00Z"),
                sentence: 0
            }
        );
        assert_eq!(u.split(b"$UNIXT,1406851200.183"), Split::Time);
        assert_eq!(
            u.split(b"$X"),
            Split::Timed {
                t: t("2014-08-01T00:00:00.183Z"),
                sentence: 0
            }
        );
        assert_eq!(u.split(b"$PYRTM,19,275.8,1"), Split::Bad);
        assert_eq!(u.split(b"$X"), Split::Untimed);
    }

    #[test]
    fn the_decimal_day_is_exact_to_the_microsecond() {
        assert_eq!(decimal_day(b"0"), Some(0));
        assert_eq!(decimal_day(b"0.5,1"), Some(MICROS_PER_DAY / 2));
        assert_eq!(
            decimal_day(b"1.00000001157407407"),
            Some(MICROS_PER_DAY + 1_000)
        );
        assert_eq!(decimal_day(b""), None);
        assert_eq!(decimal_day(b"-1.5"), None);
        assert_eq!(decimal_day(b".5"), None);
    }
}
