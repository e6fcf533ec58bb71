//! NOAA Scientific Computer System (SCS) stamps: `08/01/2014,00:00:00.183,$HEHDT,218.53,T*12` —
//! month/day/year, the time of day with a fraction of 1 to 9 digits or none, each followed by a
//! comma, then the sentence.

use super::{fraction, hms, num, Split};
use crate::time::{days_from_civil, Micros, MICROS_PER_DAY};

/// An SCS stamp reader: the date of the last line is kept, a log's lines share it.
#[derive(Clone, Debug, Default)]
pub struct Scs {
    date: [u8; 10],
    midnight: Option<Micros>,
}

impl Scs {
    /// The time and sentence of one line; [`Split::Bad`] unless it is an SCS line.
    #[inline]
    pub fn split(&mut self, line: &[u8]) -> Split {
        match self.parse(line) {
            Some((t, sep)) if sep + 1 < line.len() && line[sep] == b',' => {
                let sentence = super::after_spaces(line, sep);
                if sentence < line.len() {
                    Split::Timed { t, sentence }
                } else {
                    Split::Bad
                }
            }
            _ => Split::Bad,
        }
    }

    /// The stamp's time and the offset of the comma after it.
    #[inline]
    pub fn parse(&mut self, line: &[u8]) -> Option<(Micros, usize)> {
        if line.len() < 19 || line[2] != b'/' || line[5] != b'/' || line[10] != b',' {
            return None;
        }
        let midnight = match self.midnight {
            Some(m) if line[..10] == self.date => m,
            _ => {
                let m = date(&line[..10])?;
                self.date.copy_from_slice(&line[..10]);
                self.midnight = Some(m);
                m
            }
        };
        let tod = hms(&line[11..19])?;
        let (frac, n) = fraction(&line[19..])?;
        Some((midnight + tod + frac, 19 + n))
    }
}

/// `MM/DD/YYYY` at its midnight, for a date that exists.
fn date(b: &[u8]) -> Option<Micros> {
    let (m, d, y) = (num(&b[0..2])?, num(&b[3..5])?, i64::from(num(&b[6..10])?));
    if !(1..=12).contains(&m) || d == 0 {
        return None;
    }
    let days = days_from_civil(y, m, d);
    // A day past the month's end is the next month's: not a date.
    if crate::time::civil_from_days(days) != (y, m, d) {
        return None;
    }
    Some(days * MICROS_PER_DAY)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_iso;

    fn t(s: &str) -> Micros {
        parse_iso(s.as_bytes()).unwrap()
    }

    #[test]
    fn an_scs_line_is_month_day_year_and_time() {
        let mut s = Scs::default();
        assert_eq!(
            s.split(b"08/01/2014,00:00:00.183,$HEHDT,218.53,T*12"),
            Split::Timed {
                t: t("2014-08-01T00:00:00.183Z"),
                sentence: 24
            }
        );
        assert_eq!(
            s.split(b"08/01/2014,23:59:59,$X"),
            Split::Timed {
                t: t("2014-08-01T23:59:59Z"),
                sentence: 20
            }
        );
        assert_eq!(
            s.split(b"02/29/2016,12:00:00.250,$X"),
            Split::Timed {
                t: t("2016-02-29T12:00:00.25Z"),
                sentence: 24
            }
        );
        for bad in [
            &b"02/29/2015,12:00:00.250,$X"[..],
            b"13/01/2014,00:00:00,$X",
            b"08/01/2014,00:00:00.183,",
            b"08/01/2014,00:00:00.183 $X",
            b"08/01/2014 00:00:00.183,$X",
            b"2014-08-01T00:00:00Z $X",
        ] {
            assert_eq!(s.split(bad), Split::Bad, "{}", String::from_utf8_lossy(bad));
        }
    }
}
