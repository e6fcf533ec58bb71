//! US Antarctic Program DAS stamps: `14+213:00:00:00.183 $HEHDT,218.53,T*12` — two-digit year
//! (80-99 the 1900s, else the 2000s), `+`, day of the year (001 is 1 January), the time of day,
//! a fraction of 1 to 9 digits or none, then spaces and the sentence.

use super::{after_spaces, century, fraction, hms, num, year_day, Split};
use crate::time::Micros;

/// A USAP stamp reader: the day (`YY+DDD`) of the last line is kept, a log's lines share it.
#[derive(Clone, Debug, Default)]
pub struct Usap {
    day: [u8; 6],
    midnight: Option<Micros>,
}

impl Usap {
    /// The time and sentence of one line; [`Split::Bad`] unless it is a USAP line.
    #[inline]
    pub fn split(&mut self, line: &[u8]) -> Split {
        match self.parse(line) {
            Some((t, sep)) if sep < line.len() && line[sep] == b' ' => {
                let sentence = after_spaces(line, sep);
                if sentence < line.len() {
                    Split::Timed { t, sentence }
                } else {
                    Split::Bad
                }
            }
            _ => Split::Bad,
        }
    }

    /// The stamp's time and the offset just after it.
    #[inline]
    pub fn parse(&mut self, line: &[u8]) -> Option<(Micros, usize)> {
        if line.len() < 15 || line[2] != b'+' || line[6] != b':' {
            return None;
        }
        let midnight = match self.midnight {
            Some(m) if line[..6] == self.day => m,
            _ => {
                let m = year_day(century(num(&line[..2])?), num(&line[3..6])?)?;
                self.day.copy_from_slice(&line[..6]);
                self.midnight = Some(m);
                m
            }
        };
        let tod = hms(&line[7..15])?;
        let (frac, n) = fraction(&line[15..])?;
        Some((midnight + tod + frac, 15 + n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_iso;

    fn t(s: &str) -> Micros {
        parse_iso(s.as_bytes()).unwrap()
    }

    #[test]
    fn a_usap_line_is_year_day_of_year_and_time() {
        let mut u = Usap::default();
        let line = b"14+213:00:00:00.183 $HEHDT,218.53,T*12";
        assert_eq!(
            u.split(line),
            Split::Timed {
                t: t("2014-08-01T00:00:00.183Z"),
                sentence: 20
            }
        );
        // The day kept, the time new; no fraction; several spaces.
        assert_eq!(
            u.split(b"14+213:23:59:60   $X"),
            Split::Timed {
                t: t("2014-08-02T00:00:00Z"),
                sentence: 18
            }
        );
        assert_eq!(
            u.split(b"16+366:12:00:00.5 $X").clone(),
            Split::Timed {
                t: t("2016-12-31T12:00:00.5Z"),
                sentence: 18
            }
        );
        assert_eq!(
            u.split(b"99+001:00:00:00 $X"),
            Split::Timed {
                t: t("1999-01-01T00:00:00Z"),
                sentence: 16
            }
        );
        for bad in [
            &b"15+366:00:00:00 $X"[..],
            b"14+000:00:00:00 $X",
            b"14+213:24:00:00 $X",
            b"14+213:00:00:00.183",
            b"14+213:00:00:00.183 ",
            b"14+213:00:00:00.$X",
            b"14+21a:00:00:00 $X",
            b"2014-08-01T00:00:00Z $X",
        ] {
            assert_eq!(u.split(bad), Split::Bad, "{}", String::from_utf8_lossy(bad));
        }
    }
}
