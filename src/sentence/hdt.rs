//! HDT: heading, true. Gyrocompasses, GPS compasses, Seapath (`$INHDT`, `$GPHDT`), any talker.
//!
//! ```text
//!        1   2
//!        |   |
//! $--HDT,x.x,T*hh
//! ```
//! 1. Heading, degrees true. Empty when the unit has no heading (`$GPHDT,,T*1B`).
//! 2. `T`. Some units leave it empty as well when there is no heading (`$SKHDT,,*40`).

use super::field::{heading_field, Fields};
use super::Reject;

/// Parses the data part (after `$--HDT,`, before `*`) into the heading, in [0, 360).
///
/// Empty heading: `EmptyHeading` (whatever field 2 says). Field 2 other than `T` or empty:
/// `BadField`, since a heading not marked true must not be taken for one. A missing field 2 and
/// extra fields after it are tolerated.
pub fn parse(data: &[u8]) -> Result<f64, Reject> {
    let mut fields = Fields::new(data);
    let heading = heading_field(fields.required()?)?;
    match fields.optional() {
        b"T" | b"" => Ok(heading),
        _ => Err(Reject::BadField),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_sentence, ParseOptions, Reject, Sentence, Talker};
    use super::*;

    fn sentence(line: &str) -> Result<Sentence, Reject> {
        parse_sentence(line.as_bytes(), ParseOptions::default())
    }

    fn hdt(talker: &[u8; 2], heading: f64) -> Result<Sentence, Reject> {
        Ok(Sentence::Hdt {
            talker: Talker(*talker),
            heading,
        })
    }

    #[test]
    fn real_gyro_sentences() {
        assert_eq!(sentence("$HEHDT,341.8,T*21"), hdt(b"HE", 341.8));
        assert_eq!(sentence("$GPHDT,274.07,T*03"), hdt(b"GP", 274.07));
        assert_eq!(sentence("$HEHDT,274.07,T*19"), hdt(b"HE", 274.07));
        assert_eq!(sentence("$GPHDT,123.456,T*32"), hdt(b"GP", 123.456));
        assert_eq!(sentence("$HEHDT,287.3,T*21"), hdt(b"HE", 287.3));
        assert_eq!(sentence("$HEHDT,316.70,T*1C"), hdt(b"HE", 316.7));
        assert_eq!(sentence("$HEHDT,048.15,T*17"), hdt(b"HE", 48.15));
        // NBP1406 gyr1 (Meridian, lowercase hex) and s330 (Seapath 330).
        assert_eq!(sentence("$HEHDT,218.53,T*12"), hdt(b"HE", 218.53));
        assert_eq!(sentence("$HEHDT,218.19,T*1c"), hdt(b"HE", 218.19));
        assert_eq!(sentence("$INHDT,218.26,T*1A"), hdt(b"IN", 218.26));
    }

    #[test]
    fn no_heading() {
        assert_eq!(sentence("$GPHDT,,T*1B"), Err(Reject::EmptyHeading));
        assert_eq!(sentence("$SKHDT,,*40"), Err(Reject::EmptyHeading));
    }

    #[test]
    fn wrong_checksum() {
        // The GP checksum on an HE sentence.
        assert_eq!(sentence("$HEHDT,274.07,T*03"), Err(Reject::Checksum));
    }

    #[test]
    fn data_part() {
        assert_eq!(parse(b"274.07,T"), Ok(274.07));
        assert_eq!(parse(b"274.07"), Ok(274.07));
        assert_eq!(parse(b"360.0,T"), Ok(0.0));
        assert_eq!(parse(b"0,T"), Ok(0.0));
        assert_eq!(parse(b"274.07,M"), Err(Reject::BadField));
        assert_eq!(parse(b"361,T"), Err(Reject::BadField));
        assert_eq!(parse(b"-1,T"), Err(Reject::BadField));
        assert_eq!(parse(b"27a.07,T"), Err(Reject::BadField));
        assert_eq!(parse(b",T"), Err(Reject::EmptyHeading));
        assert_eq!(parse(b""), Err(Reject::EmptyHeading));
    }
}
