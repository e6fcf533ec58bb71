//! Kongsberg Seapath proprietary `$PSXN` records (Seapath 200, 320, 330).
//!
//! ```text
//!           1     2      3       4
//!           |     |      |       |
//! $PSXN,20,horiz,height,heading,rollpitch*hh     quality: 0 normal, 1 reduced, 2 invalid
//! $PSXN,23,roll,pitch,heading,heave*hh           degrees, degrees, degrees true, metres
//! $PSXN,22,...                                   (gyro calibration and others: not read)
//! ```
//!
//! A Seapath heading is only as good as the latest `$PSXN,20` says: the engine gates each
//! `$PSXN,23` (and the unit's `$--HDT`) on the heading quality that came before it. So a quality
//! record that cannot be read (a field empty, not a number, or missing) is a rejection of its
//! own, `BadQuality`, never a guess: the receiver did report a quality, and nobody can tell
//! which, so the engine gates the headings after it as it would an invalid one, until a record
//! it can read. (As a plain `BadField` it left a receiver that only ever sent unreadable
//! records looking like one that reports no quality, and its headings went in ungated.)

use super::field::{heading_field, opt_f64, u8_field, Fields};
use super::{Reject, SeapathAttitude, SeapathQuality, Sentence};

/// Parses the data part of a `$PSXN` record (after `$PSXN,`, starting with the subtype).
/// Subtypes other than 20 and 23 are `Ignored`.
pub fn parse(data: &[u8]) -> Result<Sentence, Reject> {
    let mut fields = Fields::new(data);
    match fields.required()? {
        b"20" => parse_quality(&mut fields)
            .map(Sentence::SeapathQuality)
            .map_err(|_| Reject::BadQuality),
        b"23" => parse_attitude(&mut fields).map(Sentence::SeapathAttitude),
        _ => Ok(Sentence::Ignored),
    }
}

/// All four quality figures are required: a missing or empty one is `Malformed` or `BadField`.
fn parse_quality(fields: &mut Fields<'_>) -> Result<SeapathQuality, Reject> {
    Ok(SeapathQuality {
        horizontal: u8_field(fields.required()?)?,
        height: u8_field(fields.required()?)?,
        heading: u8_field(fields.required()?)?,
        roll_pitch: u8_field(fields.required()?)?,
    })
}

/// Roll, pitch and heave may be empty; an empty heading is `EmptyHeading`.
fn parse_attitude(fields: &mut Fields<'_>) -> Result<SeapathAttitude, Reject> {
    let roll = opt_f64(fields.required()?)?;
    let pitch = opt_f64(fields.required()?)?;
    let heading = heading_field(fields.required()?)?;
    let heave = opt_f64(fields.optional())?;
    Ok(SeapathAttitude {
        roll,
        pitch,
        heading,
        heave,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_sentence, ParseOptions};
    use super::*;

    fn sentence(line: &str) -> Result<Sentence, Reject> {
        parse_sentence(line.as_bytes(), ParseOptions::default())
    }

    #[test]
    fn quality() {
        let q = |horizontal, height, heading, roll_pitch| {
            Ok(Sentence::SeapathQuality(SeapathQuality {
                horizontal,
                height,
                heading,
                roll_pitch,
            }))
        };
        // NBP1406 seap and s330.
        assert_eq!(sentence("$PSXN,20,1,0,0,0*3A"), q(1, 0, 0, 0));
        assert_eq!(sentence("$PSXN,20,1,0,1,0*3B"), q(1, 0, 1, 0));
        assert_eq!(parse(b"20,0,0,2,0"), q(0, 0, 2, 0));
        // Each a quality report nobody can read.
        for bad in [
            "20,0,0,,0",
            "20,0,0,x,0",
            "20,0,0,0",
            "20,0,0,2,x",
            "20,0,0,2,",
            "20,,,2,0",
            "20,0,0,+2,0",
            "20,0,0, 2,0",
            "20,0,0,256,0",
        ] {
            assert_eq!(parse(bad.as_bytes()), Err(Reject::BadQuality), "{bad}");
        }
        assert_eq!(
            sentence("$PSXN,20,0,0,2,x*71"),
            Err(Reject::BadQuality),
            "through the framer"
        );
    }

    #[test]
    fn attitude() {
        // NBP1406 seap.
        assert_eq!(
            sentence("$PSXN,23,0.58,-1.09,218.83,0.78*1F"),
            Ok(Sentence::SeapathAttitude(SeapathAttitude {
                roll: Some(0.58),
                pitch: Some(-1.09),
                heading: 218.83,
                heave: Some(0.78),
            }))
        );
        assert_eq!(
            parse(b"23,,,218.83"),
            Ok(Sentence::SeapathAttitude(SeapathAttitude {
                roll: None,
                pitch: None,
                heading: 218.83,
                heave: None
            }))
        );
        assert_eq!(parse(b"23,0.58,-1.09,,0.78"), Err(Reject::EmptyHeading));
        assert_eq!(parse(b"23,0.58,-1.09,418.83,0.78"), Err(Reject::BadField));
        assert_eq!(parse(b"23,0.58,-1.09"), Err(Reject::Malformed));
    }

    #[test]
    fn other_subtypes_are_ignored_but_checksummed() {
        assert_eq!(sentence("$PSXN,22,0.03,-0.80*1F"), Ok(Sentence::Ignored));
        assert_eq!(sentence("$PSXN,22,0.03,-0.80*1E"), Err(Reject::Checksum));
        assert_eq!(parse(b"99"), Ok(Sentence::Ignored));
    }
}
