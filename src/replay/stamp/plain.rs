//! Sentences without stamps: each line is timed by the last UTC the same file gave, from a
//! `$--ZDA` (date and time), a `$--RMC` with a valid fix (date and time) or a `$--GGA` (time of
//! day only: its date is the last ZDA's or RMC's, and a time of day more than 12 hours behind
//! the last one is the next day). A ZDA, RMC or GGA line gets its own time. Lines before the
//! first usable UTC have none and are dropped ([`Split::Untimed`]), counted, and named in a
//! warning. A UTC sentence with a checksum that does not match is not used.
//!
//! These are the GPS's times, not the arrival times of the lines: the lag between the gyro and
//! the GPS is then unknown, and every line of a second shares one time.

use super::{fraction, num, Split};
use crate::sentence::checksum::{hex_pair, xor};
use crate::time::{days_from_civil, Micros, MICROS_PER_DAY, MICROS_PER_SEC};

#[derive(Clone, Debug, Default)]
pub struct Plain {
    /// Day number (since the epoch) of the last date given.
    day: Option<i64>,
    /// The last UTC, which times the lines.
    now: Option<Micros>,
}

impl Plain {
    #[inline]
    pub fn split(&mut self, line: &[u8]) -> Split {
        if !matches!(line.first(), Some(b'$' | b'!')) {
            return Split::Bad;
        }
        if line.len() > 7 && line[6] == b',' && matches!(&line[3..6], b"ZDA" | b"RMC" | b"GGA") {
            self.utc(line);
        }
        match self.now {
            Some(t) => Split::Timed { t, sentence: 0 },
            None => Split::Untimed,
        }
    }

    #[cold]
    fn utc(&mut self, line: &[u8]) {
        let body = match memchr::memchr(b'*', line) {
            Some(star) => {
                let body = &line[1..star];
                if hex_pair(&line[star + 1..]) != Some(xor(body)) {
                    return;
                }
                body
            }
            None => &line[1..],
        };
        if body.len() < 6 {
            return; // a `*` inside the address
        }
        // The first ten fields, without allocating (RMC's date is the tenth).
        let mut f: [&[u8]; 10] = [&[]; 10];
        for (slot, field) in f.iter_mut().zip(body.split(|&b| b == b',')) {
            *slot = field;
        }
        let Some(tod) = f.get(1).and_then(|s| time_of_day(s)) else {
            return;
        };
        let day = match &body[2..5] {
            b"ZDA" => (|| {
                let (d, m, y) = (num(f.get(2)?)?, num(f.get(3)?)?, num(f.get(4)?)?);
                civil(i64::from(y), m, d)
            })(),
            b"RMC" if f.get(2) == Some(&&b"A"[..]) => (|| {
                let s = f.get(9)?;
                if s.len() != 6 {
                    return None;
                }
                let (d, m, yy) = (num(&s[0..2])?, num(&s[2..4])?, num(&s[4..6])?);
                civil(super::century(yy), m, d)
            })(),
            b"GGA" => {
                let (Some(day), Some(now)) = (self.day, self.now) else {
                    return;
                };
                let t = day * MICROS_PER_DAY + tod;
                let day = if t < now - MICROS_PER_DAY / 2 {
                    day + 1
                } else {
                    day
                };
                Some(day)
            }
            _ => None,
        };
        if let Some(day) = day {
            self.day = Some(day);
            self.now = Some(day * MICROS_PER_DAY + tod);
        }
    }
}

/// A date that exists, as its day number.
fn civil(y: i64, m: u32, d: u32) -> Option<i64> {
    if !(1..=12).contains(&m) || d == 0 {
        return None;
    }
    let days = days_from_civil(y, m, d);
    (crate::time::civil_from_days(days) == (y, m, d)).then_some(days)
}

/// NMEA's `hhmmss[.ss]` as microseconds since midnight.
fn time_of_day(s: &[u8]) -> Option<Micros> {
    if s.len() < 6 {
        return None;
    }
    let (h, m, sec) = (num(&s[0..2])?, num(&s[2..4])?, num(&s[4..6])?);
    if h > 23 || m > 59 || sec > 60 {
        return None;
    }
    let (frac, n) = fraction(&s[6..])?;
    if 6 + n != s.len() {
        return None;
    }
    Some(i64::from(h * 3600 + m * 60 + sec) * MICROS_PER_SEC + frac)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::parse_iso;

    fn t(s: &str) -> Micros {
        parse_iso(s.as_bytes()).unwrap()
    }

    fn with_sum(body: &str) -> Vec<u8> {
        format!("${body}*{:02X}", xor(body.as_bytes())).into_bytes()
    }

    fn timed(t: Micros) -> Split {
        Split::Timed { t, sentence: 0 }
    }

    #[test]
    fn lines_take_the_last_utc_of_the_file() {
        let mut p = Plain::default();
        assert_eq!(p.split(b"$HEHDT,1,T"), Split::Untimed);
        // A GGA before any date: no time yet.
        assert_eq!(
            p.split(&with_sum("GPGGA,235959.50,,,,,1,,,,,,,,")),
            Split::Untimed
        );
        let zda = with_sum("GPZDA,235959.00,31,07,2014,,");
        assert_eq!(p.split(&zda), timed(t("2014-07-31T23:59:59Z")));
        assert_eq!(p.split(b"$HEHDT,1,T"), timed(t("2014-07-31T23:59:59Z")));
        // GGA after the date, then across midnight.
        let gga = with_sum("GPGGA,235959.50,6705.00,S,,,1,,,,,,,,");
        assert_eq!(p.split(&gga), timed(t("2014-07-31T23:59:59.5Z")));
        let gga = with_sum("GPGGA,000000.25,6705.00,S,,,1,,,,,,,,");
        assert_eq!(p.split(&gga), timed(t("2014-08-01T00:00:00.25Z")));
        // RMC: with a fix only.
        let rmc = with_sum("GPRMC,000001.00,A,6705.00,S,,,,,010814,,");
        assert_eq!(p.split(&rmc), timed(t("2014-08-01T00:00:01Z")));
        let rmc = with_sum("GPRMC,000002.00,V,,,,,,,010180,,");
        assert_eq!(p.split(&rmc), timed(t("2014-08-01T00:00:01Z")));
        // A wrong checksum is not used; a line without one is.
        assert_eq!(
            p.split(b"$GPZDA,000005.00,01,08,2014,,*00"),
            timed(t("2014-08-01T00:00:01Z"))
        );
        assert_eq!(
            p.split(b"$INZDA,000006.00,01,08,2014,,"),
            timed(t("2014-08-01T00:00:06Z"))
        );
        assert_eq!(p.split(b"junk"), Split::Bad);
    }
}
