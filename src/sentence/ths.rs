//! THS: true heading and status (NMEA 0183 v3), the gyro sentence that says whether its heading
//! can be trusted.
//!
//! ```text
//!        1   2
//!        |   |
//! $--THS,x.x,a*hh
//! ```
//! 1. Heading, degrees true. Empty when the unit has none.
//! 2. Mode: `A` autonomous, `E` estimated (dead reckoning), `M` manual input, `S` simulator,
//!    `V` data not valid.
//!
//! Only A and E carry a heading of the ship: a manually entered or simulated heading is not a
//! measurement, and V says so itself. E is usable but flagged ([`ThsMode::Estimated`]).

use super::field::{heading_field, Fields};
use super::{Reject, ThsMode};

/// Parses the data part (after `$--THS,`, before `*`).
///
/// The heading is checked before the mode: an empty heading is `EmptyHeading` whatever the mode
/// (`$SKTHS,,*57`), an unreadable or out-of-range one `BadField`. Then mode `A` and `E` are
/// accepted; `M` is `ManualMode`, `S` `SimulatorMode`, and `V`, an empty or missing mode or
/// anything else is `NotValid`.
pub fn parse(data: &[u8]) -> Result<(f64, ThsMode), Reject> {
    let mut fields = Fields::new(data);
    let heading = heading_field(fields.required()?)?;
    let mode = match fields.optional() {
        b"A" => ThsMode::Autonomous,
        b"E" => ThsMode::Estimated,
        b"M" => return Err(Reject::ManualMode),
        b"S" => return Err(Reject::SimulatorMode),
        _ => return Err(Reject::NotValid),
    };
    Ok((heading, mode))
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_sentence, ParseOptions, Sentence, Talker};
    use super::*;

    fn sentence(line: &str) -> Result<Sentence, Reject> {
        parse_sentence(line.as_bytes(), ParseOptions::default())
    }

    fn ths(talker: &[u8; 2], heading: f64, mode: ThsMode) -> Result<Sentence, Reject> {
        Ok(Sentence::Ths {
            talker: Talker(*talker),
            heading,
            mode,
        })
    }

    #[test]
    fn usable_modes() {
        assert_eq!(
            sentence("$INTHS,304.5,A*25"),
            ths(b"IN", 304.5, ThsMode::Autonomous)
        );
        assert_eq!(
            sentence("$GPTHS,123.456,A*30"),
            ths(b"GP", 123.456, ThsMode::Autonomous)
        );
        assert_eq!(
            sentence("$HETHS,90.0,E*10"),
            ths(b"HE", 90.0, ThsMode::Estimated)
        );
        assert_eq!(
            sentence("$GNTHS,121.15,A*1F"),
            ths(b"GN", 121.15, ThsMode::Autonomous)
        );
    }

    #[test]
    fn unusable_modes() {
        assert_eq!(sentence("$HETHS,90.0,M*18"), Err(Reject::ManualMode));
        assert_eq!(sentence("$HETHS,90.0,S*06"), Err(Reject::SimulatorMode));
        assert_eq!(sentence("$HETHS,123.456,V*3D"), Err(Reject::NotValid));
    }

    #[test]
    fn empty_heading_comes_before_mode() {
        assert_eq!(sentence("$SKTHS,,*57"), Err(Reject::EmptyHeading));
        assert_eq!(parse(b",V"), Err(Reject::EmptyHeading));
        assert_eq!(parse(b",A"), Err(Reject::EmptyHeading));
    }

    #[test]
    fn typo_for_comma_fails_its_checksum() {
        // gpsd's comment has '.' for ',': the checksum is the corrected sentence's.
        assert_eq!(sentence("$GNTHS,121.15.A*1F"), Err(Reject::Checksum));
        // With a checksum of its own it still is no THS: "121.15.A" is no number.
        assert_eq!(sentence("$GNTHS,121.15.A*1D"), Err(Reject::BadField));
    }

    #[test]
    fn data_part() {
        assert_eq!(parse(b"0.0,A"), Ok((0.0, ThsMode::Autonomous)));
        assert_eq!(parse(b"360,E"), Ok((0.0, ThsMode::Estimated)));
        assert_eq!(parse(b"12.5"), Err(Reject::NotValid));
        assert_eq!(parse(b"12.5,"), Err(Reject::NotValid));
        assert_eq!(parse(b"12.5,a"), Err(Reject::NotValid));
        assert_eq!(parse(b"12.5,AA"), Err(Reject::NotValid));
        assert_eq!(parse(b"400,A"), Err(Reject::BadField));
    }
}
