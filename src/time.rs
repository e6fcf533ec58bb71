//! UTC timestamps as integer microseconds since the Unix epoch, the log's ISO 8601 form, and
//! GPS time (UTC plus the leap seconds, [`gps_utc_offset`]).
//!
//! The raw-log format (`2014-08-01T00:00:00.183000Z $HEHDT,...`) is parsed on the replay hot path,
//! millions of times a second, so the fixed layout is parsed by hand here, and first. Other
//! layouts that OpenRVDAS and friends write are accepted too; what [`parse_iso`] takes is
//!
//! ```text
//! YYYY-MM-DD(T| )HH:MM:SS[.f…](Z|z|±HH:MM|±HHMM|±HH|nothing)
//! ```
//!
//! - a date that exists in the proleptic Gregorian calendar (`2014-02-31` is no date);
//! - seconds up to 60 (a leap second, which counts as the next minute's first);
//! - a fraction of 1 to 9 digits, of which the first 6 count (microseconds, truncated);
//! - a UTC offset, which is taken off (`00:30+02:00` is `22:30Z` the day before), and no zone at
//!   all is UTC, as a raw log's stamp always is.

/// Microseconds since 1970-01-01T00:00:00Z. Integer, so that a replay reproduces the daemon exactly.
pub type Micros = i64;

pub const MICROS_PER_SEC: i64 = 1_000_000;
pub const MICROS_PER_DAY: i64 = 86_400 * MICROS_PER_SEC;

/// Seconds (possibly fractional) to microseconds, rounded.
pub fn secs(s: f64) -> Micros {
    (s * 1e6).round() as Micros
}

/// Microseconds to seconds.
pub fn to_secs(t: Micros) -> f64 {
    t as f64 * 1e-6
}

/// Unix time of the GPS epoch, 1980-01-06T00:00:00Z, seconds.
pub const GPS_EPOCH_UNIX_S: i64 = 315_964_800;
/// Seconds in a GPS week.
pub const SECONDS_PER_WEEK: i64 = 604_800;

/// GPS − UTC in seconds at `t`: the leap seconds inserted since the GPS epoch (1980-01-06), 18
/// since 2017-01-01. GPS time has none of its own, so a GPS time of week (Ashtech `$PASHR,ATT`)
/// runs ahead of UTC by this much.
///
/// The table is IERS Bulletin C's (the announcements of each leap second, TAI − UTC from
/// 19 s in 1980 to 37 s since 2017-01-01; GPS − UTC is TAI − UTC − 19 s). IERS announces a
/// leap second about six months ahead, in Bulletin C: a new one needs a new entry here, or
/// GPS times of week after it read one second off (and every latency from them with it).
pub fn gps_utc_offset(t: Micros) -> i64 {
    // (Unix time at which the offset took effect, offset)
    const LEAPS: [(i64, i64); 18] = [
        (362_793_600, 1),
        (394_329_600, 2),
        (425_865_600, 3),
        (489_024_000, 4),
        (567_993_600, 5),
        (631_152_000, 6),
        (662_688_000, 7),
        (709_948_800, 8),
        (741_484_800, 9),
        (773_020_800, 10),
        (820_454_400, 11),
        (867_715_200, 12),
        (915_148_800, 13),
        (1_136_073_600, 14),
        (1_230_768_000, 15),
        (1_341_100_800, 16),
        (1_435_708_800, 17),
        (1_483_228_800, 18),
    ];
    let s = t.div_euclid(MICROS_PER_SEC);
    LEAPS
        .iter()
        .rev()
        .find(|(at, _)| s >= *at)
        .map_or(0, |l| l.1)
}

/// GPS time at UTC `t`, microseconds since the GPS epoch (leap seconds added).
pub fn gps_micros(t: Micros) -> i64 {
    t + (gps_utc_offset(t) - GPS_EPOCH_UNIX_S) * MICROS_PER_SEC
}

/// Days since the epoch for a proleptic Gregorian date (H. Hinnant's `days_from_civil`).
pub fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let m = m as i64;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The civil date (year, month, day) of a day number since the epoch.
pub fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = if z >= 0 { z } else { z - 146_096 } / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    (y, m, d)
}

/// Day number (since the epoch) of a timestamp.
pub fn day_of(t: Micros) -> i64 {
    t.div_euclid(MICROS_PER_DAY)
}

/// Day of the year, 1-based, as the paper's "Julian day" column.
pub fn day_of_year(t: Micros) -> u32 {
    let day = day_of(t);
    let (y, _, _) = civil_from_days(day);
    (day - days_from_civil(y, 1, 1) + 1) as u32
}

fn digits(b: &[u8]) -> Option<u32> {
    if b.is_empty() {
        return None;
    }
    let mut v: u32 = 0;
    for &c in b {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v * 10 + (c - b'0') as u32;
    }
    Some(v)
}

/// Parses an ISO 8601 timestamp in the forms the module's documentation lists.
/// Returns `None` for anything else; a bad timestamp is a bad line, never a panic.
pub fn parse_iso(s: &[u8]) -> Option<Micros> {
    if s.len() < 19 {
        return None;
    }
    Some(date_micros(&s[..10])? + time_of_day(&s[10..])?)
}

/// `YYYY-MM-DD` as microseconds since the epoch at its midnight.
fn date_micros(s: &[u8]) -> Option<Micros> {
    if s[4] != b'-' || s[7] != b'-' {
        return None;
    }
    let y = digits(&s[0..4])? as i64;
    let mo = digits(&s[5..7])?;
    let d = digits(&s[8..10])?;
    if !(1..=12).contains(&mo) || d < 1 || d > days_in_month(y, mo) {
        return None;
    }
    Some(days_from_civil(y, mo, d) * MICROS_PER_DAY)
}

/// Days in month `m` (1-12) of year `y`, Gregorian leap years.
fn days_in_month(y: i64, m: u32) -> u32 {
    match m {
        2 if y % 4 == 0 && (y % 100 != 0 || y % 400 == 0) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// `THH:MM:SS[.ffffff][zone]` (or a space for `T`) as microseconds since midnight (UTC: less the
/// zone's offset, so possibly outside the day).
fn time_of_day(s: &[u8]) -> Option<Micros> {
    Some(whole_seconds(&s[..9])? + fraction_and_zone(&s[9..])?)
}

/// `THH:MM:SS` (or a space for `T`) as microseconds since midnight.
fn whole_seconds(s: &[u8]) -> Option<Micros> {
    if !(s[0] == b'T' || s[0] == b' ') || s[3] != b':' || s[6] != b':' {
        return None;
    }
    let h = digits(&s[1..3])? as i64;
    let mi = digits(&s[4..6])? as i64;
    let se = digits(&s[7..9])? as i64;
    if h > 23 || mi > 59 || se > 60 {
        return None;
    }
    Some((h * 3600 + mi * 60 + se) * MICROS_PER_SEC)
}

/// `[.ffffff][zone]` after the seconds, as microseconds, less the zone's UTC offset.
fn fraction_and_zone(mut rest: &[u8]) -> Option<Micros> {
    // The raw log's own layout, `.ffffffZ`, straight.
    if let [b'.', d @ .., b'Z'] = rest {
        if d.len() == 6 && d.iter().all(u8::is_ascii_digit) {
            return Some(d.iter().fold(0, |v, &c| v * 10 + i64::from(c - b'0')));
        }
    }
    let mut frac: i64 = 0;
    if let Some((&b'.', tail)) = rest.split_first() {
        let n = tail.iter().take_while(|c| c.is_ascii_digit()).count();
        if n == 0 || n > 9 {
            return None;
        }
        let mut scale = 100_000i64;
        for &c in &tail[..n.min(6)] {
            frac += (c - b'0') as i64 * scale;
            scale /= 10;
        }
        rest = &tail[n..];
    }
    Some(frac - utc_offset(rest)?)
}

/// The UTC offset of a zone designator, in microseconds: `Z`, `z` or nothing is UTC; `±HH:MM`,
/// `±HHMM` or `±HH` (hours to 23, minutes to 59) is local time that far ahead of UTC.
fn utc_offset(zone: &[u8]) -> Option<Micros> {
    let (sign, hhmm) = match zone {
        b"Z" | b"z" | b"" => return Some(0),
        [b'+', rest @ ..] => (1, rest),
        [b'-', rest @ ..] => (-1, rest),
        _ => return None,
    };
    let (h, m) = match hhmm {
        [h1, h2] => (digits(&[*h1, *h2])?, 0),
        [h1, h2, b':', m1, m2] | [h1, h2, m1, m2] => (digits(&[*h1, *h2])?, digits(&[*m1, *m2])?),
        _ => return None,
    };
    if h > 23 || m > 59 {
        return None;
    }
    Some(sign * i64::from(h * 3600 + m * 60) * MICROS_PER_SEC)
}

/// [`parse_iso`] for a stream of timestamps: a log's lines share their date for a whole day and
/// their second with the lines around them, so the last date and the last whole second are kept
/// and, when they repeat, only what follows is parsed.
#[derive(Clone, Debug, Default)]
pub struct IsoParser {
    date: [u8; 10],
    midnight: Option<Micros>,
    /// `YYYY-MM-DDTHH:MM:SS` of the last good timestamp and its value.
    second: [u8; 19],
    second_micros: Option<Micros>,
}

impl IsoParser {
    /// The same result as [`parse_iso`], always.
    pub fn parse(&mut self, s: &[u8]) -> Option<Micros> {
        if s.len() < 19 {
            return None;
        }
        if let Some(whole) = self.second_micros {
            if s[..19] == self.second {
                return Some(whole + fraction_and_zone(&s[19..])?);
            }
        }
        let midnight = match self.midnight {
            Some(m) if s[..10] == self.date => m,
            _ => {
                let m = date_micros(&s[..10])?;
                self.date.copy_from_slice(&s[..10]);
                self.midnight = Some(m);
                m
            }
        };
        let whole = midnight + whole_seconds(&s[10..19])?;
        let t = whole + fraction_and_zone(&s[19..])?;
        self.second.copy_from_slice(&s[..19]);
        self.second_micros = Some(whole);
        Some(t)
    }
}

/// Formats a timestamp as the raw log writes it: `2026-12-13T09:17:54.123456Z` (27 bytes).
pub fn format_iso(t: Micros, out: &mut [u8; 27]) {
    let day = day_of(t);
    let (y, mo, d) = civil_from_days(day);
    let us = t.rem_euclid(MICROS_PER_DAY);
    let secs = us / MICROS_PER_SEC;
    let frac = us % MICROS_PER_SEC;
    let put = |out: &mut [u8; 27], at: usize, width: usize, mut v: i64| {
        for i in (0..width).rev() {
            out[at + i] = b'0' + (v % 10) as u8;
            v /= 10;
        }
    };
    put(out, 0, 4, y.rem_euclid(10_000));
    out[4] = b'-';
    put(out, 5, 2, mo as i64);
    out[7] = b'-';
    put(out, 8, 2, d as i64);
    out[10] = b'T';
    put(out, 11, 2, secs / 3600);
    out[13] = b':';
    put(out, 14, 2, (secs / 60) % 60);
    out[16] = b':';
    put(out, 17, 2, secs % 60);
    out[19] = b'.';
    put(out, 20, 6, frac);
    out[26] = b'Z';
}

/// Formats a timestamp as an owned string (`2026-12-13T09:17:54.123456Z`).
pub fn iso_string(t: Micros) -> String {
    let mut b = [0u8; 27];
    format_iso(t, &mut b);
    String::from_utf8_lossy(&b).into_owned()
}

/// `YYYY-MM-DD` of a day number, for file names and the fit table.
pub fn date_string(day: i64) -> String {
    let (y, m, d) = civil_from_days(day);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The caching parser agrees with `parse_iso` line after line, whatever the lines: the
        /// cache must never carry a date into a line whose own date is bad or different.
        #[test]
        fn iso_parser_agrees_with_parse_iso(
            lines in proptest::collection::vec(
                (0usize..4, 0usize..27, proptest::sample::select(b"0129-+T:.Z x".to_vec())),
                1..40,
            )
        ) {
            let bases = [
                "2014-08-01T00:00:00.183000Z",
                "2014-08-02T23:59:59.999999Z",
                "1992-11-29 12:00:00Z",
                "2014-08-01T05:06:07+00:00",
                "2014-08-01T00:00:00.183-03:30",
            ];
            let mut p = IsoParser::default();
            for (b, at, byte) in lines {
                let mut s = bases[b].as_bytes().to_vec();
                if at < s.len() {
                    s[at] = byte;
                }
                prop_assert_eq!(p.parse(&s), parse_iso(&s), "{}", String::from_utf8_lossy(&s));
            }
        }
    }

    #[test]
    fn parses_the_nbp1406_layout() {
        let t = parse_iso(b"2014-08-01T00:00:00.183000Z").unwrap();
        assert_eq!(t, 1_406_851_200_183_000);
        assert_eq!(iso_string(t), "2014-08-01T00:00:00.183000Z");
    }

    #[test]
    fn accepts_other_fraction_widths_and_offsets() {
        assert_eq!(
            parse_iso(b"2014-08-01T00:00:00Z"),
            Some(1_406_851_200_000_000)
        );
        assert_eq!(
            parse_iso(b"2014-08-01T00:00:00.5+00:00"),
            Some(1_406_851_200_500_000)
        );
        assert_eq!(
            parse_iso(b"2014-08-01 00:00:00.123456789Z"),
            Some(1_406_851_200_123_456)
        );
    }

    #[test]
    fn takes_a_utc_offset_off() {
        let utc = parse_iso(b"2014-07-31T22:00:00.183Z").unwrap();
        for s in [
            &b"2014-08-01T00:00:00.183+02:00"[..],
            b"2014-08-01T00:00:00.183+0200",
            b"2014-08-01T00:00:00.183+02",
            b"2014-07-31T19:30:00.183-02:30",
            b"2014-07-31 19:30:00.183-0230",
        ] {
            assert_eq!(parse_iso(s), Some(utc), "{}", String::from_utf8_lossy(s));
            assert_eq!(IsoParser::default().parse(s), Some(utc));
        }
        assert_eq!(
            parse_iso(b"2014-08-01T00:00:00-00:00"),
            parse_iso(b"2014-08-01T00:00:00Z")
        );
    }

    #[test]
    fn takes_every_form_the_module_promises() {
        let t = 1_406_851_201_000_000; // 2014-08-01T00:00:01Z
        for (s, want) in [
            ("2014-08-01T00:00:01Z", t),
            ("2014-08-01 00:00:01Z", t),
            ("2014-08-01T00:00:01z", t),
            ("2014-08-01T00:00:01", t),
            ("2014-08-01T00:00:01.0000009Z", t),
            ("2014-08-01T00:00:01.25Z", t + 250_000),
            ("2014-08-01T01:00:01+01", t),
            ("2014-07-31T23:59:60Z", t - 1_000_000),
            ("2016-02-29T00:00:00Z", 1_456_704_000_000_000),
        ] {
            assert_eq!(parse_iso(s.as_bytes()), Some(want), "{s}");
        }
    }

    #[test]
    fn rejects_dates_that_do_not_exist() {
        for s in [
            "2014-02-29T00:00:00Z",
            "2014-02-31T00:00:00Z",
            "2014-04-31T00:00:00Z",
            "1900-02-29T00:00:00Z",
            "2014-08-00T00:00:00Z",
            "2014-08-32T00:00:00Z",
        ] {
            assert_eq!(parse_iso(s.as_bytes()), None, "{s}");
            assert_eq!(IsoParser::default().parse(s.as_bytes()), None, "{s}");
        }
        assert!(parse_iso(b"2000-02-29T00:00:00Z").is_some());
    }

    #[test]
    fn rejects_garbage() {
        for s in [
            &b""[..],
            b"2014-08-01",
            b"2014-13-01T00:00:00Z",
            b"2014-08-01T00:00:00.Z",
            b"2014-08-01T00:00:00Q",
            b"xxxx-08-01T00:00:00Z",
            b"2014-08-01T00:00:00+24:00",
            b"2014-08-01T00:00:00+02:60",
            b"2014-08-01T00:00:00+2:00",
            b"2014-08-01T00:00:00+02:0",
            b"2014-08-01T00:00:00+02:00Z",
            b"2014-08-01T00:00:00 +02:00",
            b"2014-08-01T00:00:00Z+02:00",
        ] {
            assert_eq!(parse_iso(s), None, "{:?}", String::from_utf8_lossy(s));
        }
    }

    #[test]
    fn leap_seconds_follow_bulletin_c() {
        // Bulletin C: 2016-12-31T23:59:60Z was the last; GPS − UTC went from 17 to 18 s.
        let new_year_2017 = days_from_civil(2017, 1, 1) * MICROS_PER_DAY;
        assert_eq!(gps_utc_offset(new_year_2017 - 1), 17);
        assert_eq!(gps_utc_offset(new_year_2017), 18);
        assert_eq!(
            gps_utc_offset(days_from_civil(2026, 12, 21) * MICROS_PER_DAY),
            18
        );
        // 1 s first on 1981-07-01, none before.
        assert_eq!(
            gps_utc_offset(days_from_civil(1981, 6, 30) * MICROS_PER_DAY),
            0
        );
        assert_eq!(
            gps_utc_offset(days_from_civil(1981, 7, 1) * MICROS_PER_DAY),
            1
        );
        // The GPS epoch is GPS time 0, and a week later the week's first second again.
        let epoch = GPS_EPOCH_UNIX_S * MICROS_PER_SEC;
        assert_eq!(gps_micros(epoch), 0);
        assert_eq!(epoch, days_from_civil(1980, 1, 6) * MICROS_PER_DAY);
    }

    #[test]
    fn day_of_year_matches_the_paper_calendar() {
        // 30 November 1992 is the paper's day 335.
        let t = days_from_civil(1992, 11, 30) * MICROS_PER_DAY;
        assert_eq!(day_of_year(t), 335);
        assert_eq!(date_string(day_of(t)), "1992-11-30");
    }
}
