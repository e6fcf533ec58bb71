//! Position, motion and time: GGA, RMC and VTG, read for what the gyro speed error term of the
//! paper's eq. 1 needs (latitude, speed, course), and the UTC time of GGA, RMC, ZDA and GST, from
//! which the attitude receiver's latency is measured (`engine/latency.rs`). All become
//! [`Navigation`]; what a sentence does not carry, carries empty or flags as void is `None`.
//!
//! ```text
//!        1         2       3 4        5 6 7  8   9   10 11  12 13  14
//!        |         |       | |        | | |  |   |   |  |   |  |   |
//! $--GGA,hhmmss.ss,ddmm.mm,a,dddmm.mm,a,x,xx,x.x,x.x,M,x.x,M,x.x,xxxx*hh
//! ```
//! GGA: 1 time, 2–3 latitude N/S, 4–5 longitude E/W, 6 fix quality (0 = no fix: position `None`),
//! 7 satellites, 8 HDOP, 9–10 altitude, 11–12 geoid separation, 13 DGPS age, 14 station.
//!
//! ```text
//!        1         2 3       4 5        6 7   8   9      10  11 12
//!        |         | |       | |        | |   |   |      |   |  |
//! $--RMC,hhmmss.ss,A,ddmm.mm,a,dddmm.mm,a,x.x,x.x,ddmmyy,x.x,a,m*hh
//! ```
//! RMC: 1 time, 2 status (A valid, V void: everything `None`), 3–4 latitude, 5–6 longitude,
//! 7 speed over ground in knots, 8 course over ground in degrees true, 9 date, 10–11 magnetic
//! variation, 12 mode (NMEA 2.3).
//!
//! ```text
//!        1   2 3   4 5   6 7   8 9
//!        |   | |   | |   | |   | |
//! $--VTG,x.x,T,x.x,M,x.x,N,x.x,K,m*hh
//! ```
//! VTG: 1 course true, 3 course magnetic, 5 speed in knots, 7 speed in km/h, 9 mode (NMEA 2.3;
//! `N` = not valid: everything `None`).
//!
//! ```text
//!        1         2  3  4    5  6
//!        |         |  |  |    |  |
//! $--ZDA,hhmmss.ss,dd,mm,yyyy,zh,zm*hh
//! $--GST,hhmmss.ss,rms,sd_major,sd_minor,orientation,sd_lat,sd_lon,sd_alt*hh
//! ```
//! ZDA and GST: field 1, the UTC time, is all that is read. A time that is empty or no time of
//! day is `time_tag: None` (in GGA and RMC too): the tag is read leniently, never a rejection.
//!
//! Latitude and longitude come as degrees and decimal minutes; they are returned as decimal
//! degrees, north and east positive (`2200.110899,S` is −22.001 848 3°). Courses are checked
//! like headings: outside [0, 360] is `BadField`, 360 is 0.

use super::field::{f64_field, opt_course, opt_f64, opt_u8, utc_tag, Fields};
use super::{Navigation, Reject};

/// GGA data part (after `$--GGA,`). Only the time, latitude and longitude are read.
pub fn parse_gga(data: &[u8]) -> Result<Navigation, Reject> {
    let mut f = Fields::new(data);
    let time = f.optional();
    let (lat, ns, lon, ew) = (f.optional(), f.optional(), f.optional(), f.optional());
    // Without a fix the receiver may still send its last or a default position: not a position.
    if matches!(opt_u8(f.optional())?, None | Some(0)) {
        return Ok(Navigation::default());
    }
    Ok(Navigation {
        latitude: coordinate(lat, ns, 90, b'N', b'S')?,
        longitude: coordinate(lon, ew, 180, b'E', b'W')?,
        time_tag: utc_tag(time),
        ..Navigation::default()
    })
}

/// RMC data part (after `$--RMC,`).
pub fn parse_rmc(data: &[u8]) -> Result<Navigation, Reject> {
    let mut f = Fields::new(data);
    let time = f.optional();
    if f.optional() != b"A" {
        return Ok(Navigation::default());
    }
    let (lat, ns, lon, ew) = (f.optional(), f.optional(), f.optional(), f.optional());
    Ok(Navigation {
        latitude: coordinate(lat, ns, 90, b'N', b'S')?,
        longitude: coordinate(lon, ew, 180, b'E', b'W')?,
        speed_kn: opt_speed(f.optional())?,
        course: opt_course(f.optional())?,
        time_tag: utc_tag(time),
    })
}

/// ZDA or GST data part: the time in field 1, nothing else. Never rejected: a ZDA or GST that
/// is no use carries no tag.
pub fn parse_time_only(data: &[u8]) -> Navigation {
    let time = Fields::new(data).optional();
    Navigation {
        time_tag: utc_tag(time),
        ..Navigation::default()
    }
}

/// VTG data part (after `$--VTG,`).
pub fn parse_vtg(data: &[u8]) -> Result<Navigation, Reject> {
    let mut f = Fields::new(data);
    let course = f.optional();
    let _t = f.optional();
    let _magnetic = f.optional();
    let _m = f.optional();
    let speed = f.optional();
    let _n = f.optional();
    let _kmh = f.optional();
    let _k = f.optional();
    if f.optional() == b"N" {
        return Ok(Navigation::default());
    }
    Ok(Navigation {
        course: opt_course(course)?,
        speed_kn: opt_speed(speed)?,
        ..Navigation::default()
    })
}

/// Faster than any ship (a fast ferry makes 40 kn): a receiver's glitch, not a speed.
pub const SPEED_MAX_KN: f64 = 100.0;

/// A speed over ground, knots: empty is `None`, a negative one is no speed (`BadField`): the
/// speed error of paper eq. 1 would change sign with it. Nor is one over [`SPEED_MAX_KN`]: its
/// speed error, applied, would reject every pair.
fn opt_speed(s: &[u8]) -> Result<Option<f64>, Reject> {
    match opt_f64(s)? {
        Some(v) if !(0.0..=SPEED_MAX_KN).contains(&v) => Err(Reject::BadField),
        v => Ok(v),
    }
}

/// `ddmm.mmmm` (`dddmm.mmmm` for longitude) and its hemisphere letter to signed degrees.
/// Empty value: `None`. Minutes ≥ 60, more than `max_degrees`, a sign, or a hemisphere other
/// than the two expected: `BadField`.
fn coordinate(
    value: &[u8],
    hemisphere: &[u8],
    max_degrees: u32,
    positive: u8,
    negative: u8,
) -> Result<Option<f64>, Reject> {
    if value.is_empty() {
        return Ok(None);
    }
    let point = value.iter().position(|&b| b == b'.').unwrap_or(value.len());
    if !(2..=5).contains(&point) {
        return Err(Reject::BadField);
    }
    let (degrees, minutes) = value.split_at(point - 2);
    if !degrees.iter().chain(&minutes[..2]).all(u8::is_ascii_digit) {
        return Err(Reject::BadField);
    }
    let degrees = degrees
        .iter()
        .fold(0u32, |acc, &b| acc * 10 + u32::from(b - b'0'));
    // Minutes are read from their own digits so the degrees part adds no rounding of its own.
    let minutes = f64_field(minutes)?;
    if minutes >= 60.0 {
        return Err(Reject::BadField);
    }
    let magnitude = f64::from(degrees) + minutes / 60.0;
    if magnitude > f64::from(max_degrees) {
        return Err(Reject::BadField);
    }
    match hemisphere {
        [h] if *h == positive => Ok(Some(magnitude)),
        [h] if *h == negative => Ok(Some(-magnitude)),
        _ => Err(Reject::BadField),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_sentence, ParseOptions, Sentence};
    use super::*;

    fn nav(line: &str) -> Navigation {
        match parse_sentence(line.as_bytes(), ParseOptions::default()) {
            Ok(Sentence::Navigation(n)) => n,
            other => panic!("{line}: {other:?}"),
        }
    }

    fn close(a: Option<f64>, b: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() < 1e-8)
    }

    #[test]
    fn gga_southern_western() {
        // NBP1406 s330.
        let n = nav("$INGGA,000000.16,2200.110899,S,01756.359432,W,1,12,0.7,-2.76,M,4.67,M,,*6C");
        assert!(close(n.latitude, -22.00184832), "{n:?}");
        assert!(close(n.longitude, -(17.0 + 56.359432 / 60.0)), "{n:?}");
        assert_eq!((n.speed_kn, n.course), (None, None));
        // NBP1406 seap: empty geoid separation.
        let n = nav("$GPGGA,000000.70,2200.112071,S,01756.360200,W,1,10,0.9,1.04,M,,M,,*41");
        assert!(close(n.latitude, -(22.0 + 0.112071 / 60.0)));
    }

    #[test]
    fn gga_without_fix_has_no_position() {
        assert_eq!(
            parse_gga(b"000000.16,2200.110899,S,01756.359432,W,0,00,,,M,,M,,"),
            Ok(Navigation::default())
        );
        assert_eq!(parse_gga(b",,,,,,,,,,,,,"), Ok(Navigation::default()));
        assert_eq!(parse_gga(b""), Ok(Navigation::default()));
    }

    #[test]
    fn rmc() {
        // NBP1406 s330.
        let n =
            nav("$INRMC,000000.16,A,2200.110899,S,01756.359432,W,9.1,215.11,010814,24.7,W,A*3B");
        assert!(close(n.latitude, -22.00184832));
        assert_eq!((n.speed_kn, n.course), (Some(9.1), Some(215.11)));
        assert_eq!(
            parse_rmc(b"000000.16,V,2200.110899,S,01756.359432,W,9.1,215.11,010814,24.7,W,N"),
            Ok(Navigation::default())
        );
        let n = parse_rmc(b"000000.16,A,4916.45,N,12311.12,E,0.0,,010814,,,A").unwrap();
        assert!(close(n.latitude, 49.0 + 16.45 / 60.0));
        assert!(close(n.longitude, 123.0 + 11.12 / 60.0));
        assert_eq!((n.speed_kn, n.course), (Some(0.0), None));
        assert_eq!(
            parse_rmc(b"000000.16,A,2200.110899,S,01756.359432,W,-9.1,215.11,010814,24.7,W,A"),
            Err(Reject::BadField)
        );
        assert_eq!(parse_vtg(b"215.11,T,,M,-9.1,N,,K,A"), Err(Reject::BadField));
        assert_eq!(
            parse_vtg(b"215.11,T,,M,99999,N,,K,A"),
            Err(Reject::BadField)
        );
        assert_eq!(
            parse_vtg(b"215.11,T,,M,100.5,N,,K,A"),
            Err(Reject::BadField)
        );
        assert_eq!(
            parse_vtg(b"215.11,T,,M,40.0,N,,K,A").unwrap().speed_kn,
            Some(40.0)
        );
        assert_eq!(
            parse_vtg(b"215.11,T,,M,-0.0,N,,K,A").unwrap().speed_kn,
            Some(-0.0)
        );
    }

    #[test]
    fn vtg() {
        // NBP1406 s330 and seap (the latter without magnetic course and km/h).
        let n = nav("$INVTG,215.11,T,239.79,M,9.1,N,16.9,K,A*05");
        assert_eq!(
            n,
            Navigation {
                course: Some(215.11),
                speed_kn: Some(9.1),
                ..Navigation::default()
            }
        );
        let n = nav("$GPVTG,213.66,T,,M,9.4,N,,K,A*1E");
        assert_eq!((n.course, n.speed_kn), (Some(213.66), Some(9.4)));
        assert_eq!(
            parse_vtg(b"213.66,T,,M,9.4,N,,K,N"),
            Ok(Navigation::default())
        );
        assert_eq!(
            parse_vtg(b"360.0,T,,M,9.4,N,,K,A").map(|n| n.course),
            Ok(Some(0.0))
        );
        assert_eq!(parse_vtg(b"361.0,T,,M,9.4,N,,K,A"), Err(Reject::BadField));
    }

    #[test]
    fn coordinates() {
        assert_eq!(coordinate(b"0000.000", b"N", 90, b'N', b'S'), Ok(Some(0.0)));
        assert_eq!(
            coordinate(b"9000.000", b"S", 90, b'N', b'S'),
            Ok(Some(-90.0))
        );
        assert_eq!(coordinate(b"18000", b"E", 180, b'E', b'W'), Ok(Some(180.0)));
        assert_eq!(coordinate(b"30", b"N", 90, b'N', b'S'), Ok(Some(0.5)));
        assert_eq!(coordinate(b"", b"", 90, b'N', b'S'), Ok(None));
        for bad in [
            &b"9000.001"[..],
            b"2260.0",
            b"-2200.0",
            b"+2200.0",
            b"2.5",
            b"123456.0",
            b"22a0.0",
            b"2200.1.1",
        ] {
            assert_eq!(
                coordinate(bad, b"N", 90, b'N', b'S'),
                Err(Reject::BadField),
                "{bad:?}"
            );
        }
        assert_eq!(
            coordinate(b"2200.0", b"", 90, b'N', b'S'),
            Err(Reject::BadField)
        );
        assert_eq!(
            coordinate(b"2200.0", b"E", 90, b'N', b'S'),
            Err(Reject::BadField)
        );
    }
}
