//! UHDAS raw files: each sentence (or group of sentences) preceded by the PC's clock when it
//! came, `$UNIXD,<decimal day>,<days since boot>`. The decimal day is 0.0 at 1 January 00:00 UTC
//! of the file's year and runs on past 365 (366) into the next year; the year is not in the
//! line but in the file name, `<prefix><YYYY>_<DDD>_<SSSSS>.<ext>` (`km2015_323_07200.gps`).
//! The days since boot are not used.

use super::Split;
use crate::time::{days_from_civil, Micros, MICROS_PER_DAY};

#[derive(Clone, Debug)]
pub struct Uhdas {
    /// Microseconds at 1 January 00:00 UTC of the file's year: decimal day 0.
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
        if let Some(rest) = line.strip_prefix(b"$UNIXD,") {
            self.now = decimal_day(rest).map(|d| self.year_start + d);
            return match self.now {
                Some(_) => Split::Time,
                None => Split::Bad,
            };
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
