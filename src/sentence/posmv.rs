//! The POS MV / OxTS / Trimble flavour of `$PASHR`: an inertial attitude record that borrowed
//! Ashtech's address but not its layout.
//!
//! ```text
//!        1          2       3 4    5     6     7       8        9          10     11
//!        |          |       | |    |     |     |       |        |          |      |
//! $PASHR,hhmmss.sss,heading,T,roll,pitch,heave,roll_sd,pitch_sd,heading_sd,aiding,imu*hh
//! ```
//! - 1: UTC time of day. This is what tells the family apart from Ashtech's `$PASHR,ATT,...`,
//!   whose field 1 is a subtype: see [`is_time`].
//! - 2: heading, degrees true; 3: `T`.
//! - 4: roll, 5: pitch, degrees; 6: heave, metres (empty on some units).
//! - 7–9: standard deviations of roll, pitch and heading, degrees. POS MV's own heading SD is
//!   about 0.012°; UHDAS throws out more than 0.018–0.02. That screening is the engine's.
//! - 10: aiding status (0 none, 1 GPS, 2 GAMS/RTK), 11: IMU status.
//!
//! Fields after the heading that a unit leaves off the end are `None`, like empty ones.

pub use super::field::is_time;
use super::field::{heading_field, opt_f64, opt_u8, time_of_day, Fields};
use super::{PosMvAttitude, Reject};

/// Parses the data part (after `$PASHR,`, before `*`, starting with the time).
///
/// Time not a time of day: `BadField`. Heading empty (or missing): `EmptyHeading`, whatever else
/// the record holds (`$PASHR,225444.123,,,,,,,,,,*6b`). Field 3 other than `T` or empty, or any
/// field that is present and not a number: `BadField`.
pub fn parse(data: &[u8]) -> Result<PosMvAttitude, Reject> {
    let mut fields = Fields::new(data);
    let time_of_day = time_of_day(fields.required()?)?;
    let heading = heading_field(fields.optional())?;
    if !matches!(fields.optional(), b"T" | b"") {
        return Err(Reject::BadField);
    }
    Ok(PosMvAttitude {
        time_of_day,
        heading,
        roll: opt_f64(fields.optional())?,
        pitch: opt_f64(fields.optional())?,
        heave: opt_f64(fields.optional())?,
        roll_sd: opt_f64(fields.optional())?,
        pitch_sd: opt_f64(fields.optional())?,
        heading_sd: opt_f64(fields.optional())?,
        aiding: opt_u8(fields.optional())?,
        imu: opt_u8(fields.optional())?,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_sentence, ParseOptions, Sentence};
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    fn sentence(line: &str) -> Result<PosMvAttitude, Reject> {
        match parse_sentence(line.as_bytes(), ParseOptions::default())? {
            Sentence::PosMv(a) => Ok(a),
            other => panic!("{line}: {other:?}"),
        }
    }

    #[test]
    fn pos_mv() {
        // UHDAS POS MV diagnostics: GAMS aiding 2, IMU 1.
        let a =
            sentence("$PASHR,183944.821,74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1*05").unwrap();
        assert!(close(a.time_of_day, 67_184.821));
        assert_eq!(
            a,
            PosMvAttitude {
                time_of_day: a.time_of_day,
                heading: 74.52,
                roll: Some(-1.63),
                pitch: Some(1.51),
                heave: Some(0.14),
                roll_sd: Some(0.02),
                pitch_sd: Some(0.02),
                heading_sd: Some(0.012),
                aiding: Some(2),
                imu: Some(1),
            }
        );
        let a =
            sentence("$PASHR,183945.321,74.41,T,-1.74,1.57,0.15,0.020,0.020,0.012,2,1*0C").unwrap();
        assert!(close(a.time_of_day, 67_185.321));
        assert_eq!(a.heading, 74.41);
    }

    #[test]
    fn oxts_with_poor_heading_accuracy_still_parses() {
        // gpsd rst39.log and NMEA.adoc: the engine rejects them on heading SD, the parser carries it.
        let a =
            sentence("$PASHR,204132.000,010.51,T,+00.39,-00.79,-00.84,0.151,0.075,0.555,1,0*03")
                .unwrap();
        assert_eq!(
            (a.heading, a.roll, a.heading_sd, a.aiding, a.imu),
            (10.51, Some(0.39), Some(0.555), Some(1), Some(0))
        );
        let a =
            sentence("$PASHR,085335.000,224.19,T,-01.26,+00.83,+00.00,0.101,0.113,0.267,1,0*06")
                .unwrap();
        assert_eq!(
            (a.heading, a.heave, a.heading_sd),
            (224.19, Some(0.0), Some(0.267))
        );
    }

    #[test]
    fn empty_heave_parses() {
        // pynmea2 test_ash.py, with and without heave.
        let a = sentence("$PASHR,130533.620,0.311,T,-80.467,-1.395,0.25,0.066,0.067,0.215,2,3*12")
            .unwrap();
        assert_eq!(
            (a.heading, a.heave, a.heading_sd),
            (0.311, Some(0.25), Some(0.215))
        );
        let a =
            sentence("$PASHR,130533.620,0.311,T,-80.467,-1.395,,0.066,0.067,0.215,2,3*0B").unwrap();
        assert_eq!(
            (a.heading, a.roll, a.heave, a.heading_sd, a.imu),
            (0.311, Some(-80.467), None, Some(0.215), Some(3))
        );
    }

    #[test]
    fn empty_heading() {
        // Signal K tests, lowercase hex.
        assert_eq!(
            sentence("$PASHR,225444.123,,,,,,,,,,*6b"),
            Err(Reject::EmptyHeading)
        );
        assert_eq!(parse(b"225444.123"), Err(Reject::EmptyHeading));
    }

    #[test]
    fn times() {
        assert!(is_time(b"183944.821"));
        assert!(is_time(b"183944"));
        assert!(is_time(b"183944."));
        assert!(!is_time(b"ATT"));
        assert!(!is_time(b"3DF"));
        assert!(!is_time(b""));
        assert!(!is_time(b".5"));
        assert!(!is_time(b"1.2.3"));
        assert_eq!(time_of_day(b"000000"), Ok(0.0));
        assert_eq!(time_of_day(b"235960.5"), Ok(86_400.5));
        assert!(close(time_of_day(b"83944.821").unwrap(), 31_184.821));
        assert_eq!(time_of_day(b"240000"), Err(Reject::BadField));
        assert_eq!(time_of_day(b"126000"), Err(Reject::BadField));
        assert_eq!(time_of_day(b"120061"), Err(Reject::BadField));
        assert_eq!(time_of_day(b"1200000"), Err(Reject::BadField));
    }

    #[test]
    fn short_records_and_bad_fields() {
        let a = parse(b"183944.821,74.52,T,-1.63,1.51").unwrap();
        assert_eq!(
            (a.heading, a.pitch, a.heave, a.imu),
            (74.52, Some(1.51), None, None)
        );
        assert_eq!(parse(b"183944.821,74.52").map(|a| a.heading), Ok(74.52));
        assert_eq!(parse(b"183944.821,74.52,M"), Err(Reject::BadField));
        assert_eq!(parse(b"183944.821,374.52,T"), Err(Reject::BadField));
        assert_eq!(parse(b"183944.821,74.52,T,x"), Err(Reject::BadField));
        assert_eq!(
            parse(b"183944.821,74.52,T,,,,,,,300,1"),
            Err(Reject::BadField)
        );
    }
}
