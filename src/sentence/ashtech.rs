//! Ashtech / Magellan / Trimble (ADU2, ADU5, ADU800, 3DF, ProFlex) attitude records.
//!
//! ```text
//!              1   2   3       4     5    6    7    8
//!              |   |   |       |     |    |    |    |
//! $PASHR,ATT,tow,heading,pitch,roll,mrms,brms,flag*hh
//! $PASHR,3DF,tow,heading,pitch,roll,mrms,brms,flag*hh          (3DF: same layout)
//! $PASHR,AT2,tow,heading,pitch,roll,mrms,brms,flag,...*hh      (AT2: more fields after flag)
//!
//!        1         2   3 4   5 6   7       8     9    10   11   12
//!        |         |   | |   | |   |       |     |    |    |    |
//! $--PAT,hhmmss.ss,lat,N,lon,W,alt,heading,pitch,roll,mrms,brms,flag*hh
//! ```
//! - `tow`: GPS seconds of the week (GPS time: UTC plus the leap seconds), and PAT's `hhmmss.ss`
//!   (UTC): the record's time tag, read for the receiver's latency only (`engine/latency.rs`);
//!   gyrofix times the records by arrival. An empty or unreadable tag is `None`, not a reason
//!   to reject the record. PAT's position is not read.
//! - heading, pitch, roll: degrees. Pitch or roll is empty on two-antenna units.
//! - mrms: carrier-phase measurement RMS error, metres; brms: baseline length RMS error, metres.
//!   UHDAS accepts mrms ≤ 0.015 and brms ≤ 0.2: that screening is the engine's, not the parser's.
//! - flag: attitude reset flag, 0 good, otherwise the ambiguities are being reacquired.
//!
//! With no solution the unit sends all of heading..flag empty
//! (`$PASHR,ATT,333631.0000,,,,,,*30`): that is `EmptyFields`, told apart from a record that has
//! attitude figures but no heading (`EmptyHeading`).
//!
//! Numbers carry `+` signs and leading zeros (`+04.22`, `-000.56`).

use super::field::{heading_field, opt_f64, u8_field, utc_tag, Cursor, Fields};
use super::{AshtechAttitude, AshtechKind, Reject, TimeTag};

/// The GPS time of week of a `tow` field, `None` unless it is a number in [0, 604 800] (one
/// past the week's last second, as a unit may round it).
fn tow_tag(tow: Option<f64>) -> Option<TimeTag> {
    tow.filter(|t| (0.0..=604_800.0).contains(t))
        .map(TimeTag::GpsTow)
}

/// Parses the data part of a `$PASHR,ATT|3DF|AT2,...` record, starting at the subtype field (the
/// caller has looked at it to choose this parser; `kind` says what it was).
pub fn parse_att(kind: AshtechKind, data: &[u8]) -> Result<AshtechAttitude, Reject> {
    // Most records in a log are whole and good: read those in one pass.
    match att_in_one_pass(kind, data) {
        Some(a) => Ok(a),
        None => att_by_fields(kind, data),
    }
}

/// [`parse_att`] field by field: what decides, and what says why a record is rejected.
fn att_by_fields(kind: AshtechKind, data: &[u8]) -> Result<AshtechAttitude, Reject> {
    let mut fields = Fields::new(data);
    fields.skip_fields(1)?; // subtype
    let tow = fields.required()?;
    attitude(kind, tow_tag(opt_f64(tow).ok().flatten()), &mut fields)
}

/// Parses the data part of a `$--PAT,...` record (after `$--PAT,`).
pub fn parse_pat(data: &[u8]) -> Result<AshtechAttitude, Reject> {
    let mut fields = Fields::new(data);
    let time = fields.required()?;
    fields.skip_fields(5)?; // lat, N/S, lon, E/W, altitude
    attitude(AshtechKind::Pat, utc_tag(time), &mut fields)
}

/// [`att_by_fields`] for a record with a heading and every field a number (or empty, where
/// [`attitude`] allows it): the same result, each number read as its field is scanned. `None`
/// for anything else, which [`att_by_fields`] then reads and says what is wrong with it.
#[inline]
fn att_in_one_pass(kind: AshtechKind, data: &[u8]) -> Option<AshtechAttitude> {
    let mut c = Cursor::new(data);
    c.skip()?; // subtype
    let time_tag = tow_tag(c.opt_f64()?);
    Some(AshtechAttitude {
        kind,
        time_tag,
        heading: c.heading()?,
        pitch: c.opt_f64()?,
        roll: c.opt_f64()?,
        mrms: c.opt_f64()?,
        brms: c.opt_f64()?,
        flag: c.last_u8()?,
    })
}

/// heading, pitch, roll, mrms, brms, flag: the part all four layouts share (the time tag,
/// which they do not, read by the caller).
fn attitude(
    kind: AshtechKind,
    time_tag: Option<TimeTag>,
    fields: &mut Fields<'_>,
) -> Result<AshtechAttitude, Reject> {
    let heading = fields.next();
    // A no-solution record is recognised even if the unit shortened it.
    let rest: [Option<&[u8]>; 5] = std::array::from_fn(|_| fields.next());
    if heading.is_some_and(<[u8]>::is_empty) {
        let all_empty = rest.iter().all(|f| f.unwrap_or_default().is_empty());
        return Err(if all_empty {
            Reject::EmptyFields
        } else {
            Reject::EmptyHeading
        });
    }
    let (Some(heading), [Some(pitch), Some(roll), Some(mrms), Some(brms), Some(flag)]) =
        (heading, rest)
    else {
        return Err(Reject::Malformed);
    };
    Ok(AshtechAttitude {
        kind,
        time_tag,
        heading: heading_field(heading)?,
        pitch: opt_f64(pitch)?,
        roll: opt_f64(roll)?,
        mrms: opt_f64(mrms)?,
        brms: opt_f64(brms)?,
        // Without the flag nobody can say the ambiguities are fixed: not a usable record.
        flag: u8_field(flag)?,
    })
}

#[cfg(test)]
mod tests {
    use super::super::field::f64_field;
    use super::super::{parse as parse_sentence, ParseOptions, Sentence};
    use super::*;

    fn sentence(line: &str) -> Result<AshtechAttitude, Reject> {
        match parse_sentence(line.as_bytes(), ParseOptions::default())? {
            Sentence::Ashtech(a) => Ok(a),
            other => panic!("{line}: {other:?}"),
        }
    }

    #[test]
    fn att_good() {
        // UHDAS Ashtech diagnostics.
        let a =
            sentence("$PASHR,ATT,88536.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0*0E").unwrap();
        assert_eq!(
            a,
            AshtechAttitude {
                kind: AshtechKind::Att,
                time_tag: Some(TimeTag::GpsTow(88_536.0)),
                heading: 345.964,
                pitch: Some(0.039),
                roll: Some(-0.9052),
                mrms: Some(0.0024),
                brms: Some(0.0144),
                flag: 0,
            }
        );
    }

    #[test]
    fn att_bad_quality_still_parses() {
        // Reacquiring, brms far out: the engine rejects it, the parser carries the figures.
        let a =
            sentence("$PASHR,ATT,74432.0000,35.3421,0.0000,0.0000,0.0013,19150.0205,1*15").unwrap();
        assert_eq!(a.heading, 35.3421);
        assert_eq!(a.brms, Some(19150.0205));
        assert_eq!(a.flag, 1);
    }

    #[test]
    fn no_solution() {
        assert_eq!(
            sentence("$PASHR,ATT,333631.0000,,,,,,*30"),
            Err(Reject::EmptyFields)
        );
        assert_eq!(
            parse_att(AshtechKind::Att, b"ATT,333631.0000,,,"),
            Err(Reject::EmptyFields)
        );
        assert_eq!(
            parse_att(AshtechKind::Att, b"ATT,333631.0000,,0.1,,,,0"),
            Err(Reject::EmptyHeading)
        );
        assert_eq!(
            parse_att(AshtechKind::Att, b"ATT,333631.0000,,,,,,0"),
            Err(Reject::EmptyHeading)
        );
    }

    #[test]
    fn two_antenna_unit_with_empty_roll_and_plus_signs() {
        // ProFlex 800 manual.
        let a = sentence("$PASHR,ATT,310080.0,248.57,+04.22,,0.0027,0.0000,0*2B").unwrap();
        assert_eq!(a.heading, 248.57);
        assert_eq!(a.pitch, Some(4.22));
        assert_eq!(a.roll, None);
        assert_eq!(a.mrms, Some(0.0027));
        assert_eq!(a.brms, Some(0.0));
    }

    #[test]
    fn without_checksum_only_where_allowed() {
        let line = b"$PASHR,ATT,348466.00,147.26310,-0.66647,0.28198,0.0011,0.0037,0";
        assert_eq!(
            parse_sentence(line, ParseOptions::default()),
            Err(Reject::MissingChecksum)
        );
        let allow = ParseOptions {
            allow_missing_checksum: true,
        };
        let Ok(Sentence::Ashtech(a)) = parse_sentence(line, allow) else {
            panic!()
        };
        assert_eq!(a.heading, 147.2631);
        assert_eq!(a.roll, Some(0.28198));
    }

    #[test]
    fn at2_has_more_after_the_flag() {
        let a = sentence(
            "$PASHR,AT2,562422.0000,254.6341,0.6977,0.1069,0.0028,0.0263,0,00,0.667,1.7814*65",
        )
        .unwrap();
        assert_eq!(
            (a.kind, a.heading, a.brms, a.flag),
            (AshtechKind::At2, 254.6341, Some(0.0263), 0)
        );
        let a = sentence(
            "$PASHR,AT2,562358.0000,254.2164,0.0000,0.0000,0.0000,999.0000,1,00,5.778,1.7030*6E",
        )
        .unwrap();
        assert_eq!((a.heading, a.brms, a.flag), (254.2164, Some(999.0), 1));
    }

    #[test]
    fn threedf_has_the_att_layout() {
        let line = "PASHR,3DF,88536.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0";
        let cs = super::super::checksum::xor(line.as_bytes());
        let a = sentence(&format!("${line}*{cs:02X}")).unwrap();
        assert_eq!(
            (a.kind, a.heading, a.flag),
            (AshtechKind::ThreeDf, 345.964, 0)
        );
    }

    #[test]
    fn pat_carries_position_before_heading() {
        let a = sentence(
            "$GPPAT,002525.50,4018.48676,N,07108.22871,W,-00029.59,70.4317,000.73,-000.56,0.0030,0.0337,0*54",
        )
        .unwrap();
        assert_eq!(
            a,
            AshtechAttitude {
                kind: AshtechKind::Pat,
                time_tag: Some(TimeTag::Utc(25.0 * 60.0 + 25.5)),
                heading: 70.4317,
                pitch: Some(0.73),
                roll: Some(-0.56),
                mrms: Some(0.003),
                brms: Some(0.0337),
                flag: 0,
            }
        );
        let a = sentence(
            "$GPPAT,015458.50,0459.6396,S,00000.0563,W,+00032.3,132.940,+00.00,+00.00,0.0052,0.0575,1*57",
        )
        .unwrap();
        assert_eq!((a.heading, a.flag), (132.94, 1));
    }

    #[test]
    fn malformed_and_bad_fields() {
        let att = |d: &[u8]| parse_att(AshtechKind::Att, d);
        assert_eq!(att(b"ATT"), Err(Reject::Malformed));
        assert_eq!(att(b"ATT,1,100.0,1,2,3,4"), Err(Reject::Malformed));
        assert_eq!(att(b"ATT,1,100.0,1,2,3,4,"), Err(Reject::BadField));
        assert_eq!(att(b"ATT,1,100.0,1,2,3,4,x"), Err(Reject::BadField));
        assert_eq!(att(b"ATT,1,400.0,1,2,3,4,0"), Err(Reject::BadField));
        assert_eq!(att(b"ATT,1,100.0,1..0,2,3,4,0"), Err(Reject::BadField));
        assert_eq!(att(b"ATT,1,360.0,,,,,0").map(|a| a.heading), Ok(0.0));
        assert_eq!(parse_pat(b"1,2,N,3,W"), Err(Reject::Malformed));
        assert_eq!(f64_field(b"-000.56"), Ok(-0.56));
    }

    #[test]
    fn whole_records_are_read_in_one_pass() {
        // The one-pass reading is not dead code: every good record of the shared vectors takes it.
        let tsv = include_str!("../../tests/data/sentences.tsv");
        let mut n = 0;
        for line in tsv
            .lines()
            .filter(|l| l.starts_with("$PASHR,ATT") || l.starts_with("$PASHR,3DF"))
        {
            let sentence = line.split('\t').next().unwrap();
            let data = &sentence.as_bytes()[7..sentence.rfind('*').unwrap_or(sentence.len())];
            if let Ok(a) = att_by_fields(AshtechKind::Att, data) {
                assert_eq!(
                    att_in_one_pass(AshtechKind::Att, data),
                    Some(a),
                    "{sentence}"
                );
                n += 1;
            }
        }
        assert!(n >= 3, "only {n} good ATT records in the vectors");
    }

    use proptest::prelude::*;

    /// A field of an attitude record: mostly numbers as units write them, sometimes empty,
    /// junk, or too long for the fast path.
    fn field() -> impl Strategy<Value = String> {
        prop_oneof![
            6 => "[+-]?[0-9]{0,4}(\\.[0-9]{0,5})?",
            1 => Just(String::new()),
            1 => "[0-9a-z.+*-]{0,4}",
            1 => "[0-9]{18,24}\\.[0-9]{0,3}",
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        /// Whatever the record, reading it in one pass (where it can) gives exactly what reading
        /// it field by field gives: the same figures, bit for bit, or the same reason to reject.
        #[test]
        fn one_pass_is_the_field_by_field_reading(
            tow in field(),
            fields in proptest::collection::vec(field(), 0..9),
        ) {
            let data = format!("ATT,{tow},{}", fields.join(","));
            let got = parse_att(AshtechKind::Att, data.as_bytes());
            let want = att_by_fields(AshtechKind::Att, data.as_bytes());
            prop_assert_eq!(format!("{got:?}"), format!("{want:?}"), "{}", data);
        }
    }
}
