//! The corrected heading sentence we emit: `$HEHDT,123.45,T*hh\r\n` or `$HETHS,123.45,A*hh\r\n`.
//! Uppercase checksum, CRLF, heading rounded to the configured decimals and always in [0, 360).

use super::checksum::{hex_upper, xor};
use super::{HeadingKind, Talker, ThsMode};

/// A formatted sentence in a fixed buffer: no allocation per gyro sentence.
#[derive(Clone, Copy)]
pub struct SentenceBuf {
    buf: [u8; 96],
    len: usize,
}

impl Default for SentenceBuf {
    fn default() -> Self {
        SentenceBuf {
            buf: [0; 96],
            len: 0,
        }
    }
}

impl std::fmt::Debug for SentenceBuf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl SentenceBuf {
    /// The whole sentence including CR LF.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    pub fn as_str(&self) -> &str {
        std::str::from_utf8(self.as_bytes()).unwrap_or("")
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Largest number of decimals the formatter writes.
pub const MAX_DECIMALS: u8 = 6;

/// Formats a heading sentence into `out`: `$ttHDT,h.hh,T*HH\r\n` or `$ttTHS,h.hh,A*HH\r\n`
/// (`E` for [`ThsMode::Estimated`]). `decimals` above [`MAX_DECIMALS`] are clamped.
///
/// The heading is wrapped into [0, 360) first, then rounded to `decimals` (ties up), and the
/// rounded value is wrapped again in integer arithmetic, so a value that rounds up to 360 is
/// written as north: 359.996 with 2 decimals is `0.00`, never `360.00`. The integer part has no
/// leading zeros (`48.15`, not the `048.15` some gyros send).
///
/// Writes nothing (`out.is_empty()`) when the sentence would be malformed: a heading that is NaN
/// or infinite, or a talker that is not two ASCII uppercase letters or digits, or starts with `P`
/// (which would make the sentence proprietary). Callers must check `out.is_empty()` before
/// sending.
pub fn format_heading(
    out: &mut SentenceBuf,
    kind: HeadingKind,
    talker: Talker,
    heading: f64,
    decimals: u8,
) {
    out.len = 0;
    if !heading.is_finite() || !talker.is_emittable() {
        return;
    }
    let decimals = decimals.min(MAX_DECIMALS);
    let scale = 10i64.pow(u32::from(decimals));
    // Wrapped before rounding, so that ties round the same way (up) whichever turn the input
    // was given in. `%` is exact; adding 360 may round up to 360 itself, which the integer wrap
    // below turns into 0 like any value that rounds up to 360.
    let mut wrapped = heading % 360.0;
    if wrapped < 0.0 {
        wrapped += 360.0;
    }
    // |wrapped * scale| <= 3.6e8: the cast is exact after rounding.
    let units = ((wrapped * scale as f64).round() as i64).rem_euclid(360 * scale);

    let mut w = Writer {
        buf: &mut out.buf,
        len: 0,
    };
    w.put(b"$");
    w.put(&talker.0);
    w.put(match kind {
        HeadingKind::Hdt => b"HDT,",
        HeadingKind::Ths(_) => b"THS,",
    });
    w.put_uint((units / scale) as u64, 1);
    if decimals > 0 {
        w.put(b".");
        w.put_uint((units % scale) as u64, usize::from(decimals));
    }
    w.put(match kind {
        HeadingKind::Hdt => b",T",
        HeadingKind::Ths(ThsMode::Autonomous) => b",A",
        HeadingKind::Ths(ThsMode::Estimated) => b",E",
    });
    let cs = xor(&w.buf[1..w.len]);
    w.put(b"*");
    w.put(&hex_upper(cs));
    w.put(b"\r\n");
    out.len = w.len;
}

/// Appends to the fixed buffer. The longest sentence we write (`$ttTHS,359.999999,A*HH\r\n`,
/// 24 bytes) is far inside it, so no bounds can be hit.
struct Writer<'a> {
    buf: &'a mut [u8; 96],
    len: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        self.buf[self.len..self.len + bytes.len()].copy_from_slice(bytes);
        self.len += bytes.len();
    }

    /// `v` in decimal, zero-padded to at least `width` digits.
    fn put_uint(&mut self, mut v: u64, width: usize) {
        let mut digits = [0u8; 20];
        let mut n = 0;
        while v > 0 || n < width {
            digits[digits.len() - 1 - n] = b'0' + (v % 10) as u8;
            v /= 10;
            n += 1;
        }
        self.put(&digits[digits.len() - n..]);
    }
}

#[cfg(test)]
mod tests {
    use super::super::checksum;
    use super::super::{parse, ParseOptions, Sentence};
    use super::*;
    use proptest::prelude::*;

    fn fmt(kind: HeadingKind, talker: &[u8; 2], heading: f64, decimals: u8) -> String {
        let mut out = SentenceBuf::default();
        format_heading(&mut out, kind, Talker(*talker), heading, decimals);
        out.as_str().to_owned()
    }

    fn hdt(heading: f64, decimals: u8) -> String {
        fmt(HeadingKind::Hdt, b"HE", heading, decimals)
    }

    #[test]
    fn mirrors_the_gyro() {
        assert_eq!(hdt(274.07, 2), "$HEHDT,274.07,T*19\r\n");
        assert_eq!(
            fmt(HeadingKind::Hdt, b"GP", 274.07, 2),
            "$GPHDT,274.07,T*03\r\n"
        );
        assert_eq!(
            fmt(HeadingKind::Ths(ThsMode::Autonomous), b"IN", 304.5, 1),
            "$INTHS,304.5,A*25\r\n"
        );
        assert_eq!(
            fmt(HeadingKind::Ths(ThsMode::Estimated), b"HE", 90.0, 1),
            "$HETHS,90.0,E*10\r\n"
        );
        assert_eq!(hdt(48.15, 2), "$HEHDT,48.15,T*27\r\n");
    }

    #[test]
    fn never_360() {
        assert_eq!(hdt(359.996, 2), "$HEHDT,0.00,T*1F\r\n");
        assert_eq!(hdt(359.995, 2).split(',').nth(1), Some("0.00"));
        assert_eq!(hdt(359.994, 2).split(',').nth(1), Some("359.99"));
        assert_eq!(hdt(359.5, 0).split(',').nth(1), Some("0"));
        assert_eq!(hdt(359.4, 0).split(',').nth(1), Some("359"));
        assert_eq!(hdt(360.0, 2).split(',').nth(1), Some("0.00"));
        assert_eq!(
            hdt(f64::from_bits(360f64.to_bits() - 1), 6)
                .split(',')
                .nth(1),
            Some("0.000000")
        );
    }

    #[test]
    fn wraps_first() {
        assert_eq!(hdt(-90.0, 2).split(',').nth(1), Some("270.00"));
        assert_eq!(hdt(-0.004, 2).split(',').nth(1), Some("0.00"));
        assert_eq!(hdt(-0.006, 2).split(',').nth(1), Some("359.99"));
        assert_eq!(hdt(-0.0, 2).split(',').nth(1), Some("0.00"));
        assert_eq!(hdt(-1e-300, 3).split(',').nth(1), Some("0.000"));
        assert_eq!(hdt(720.25, 2).split(',').nth(1), Some("0.25"));
        assert_eq!(hdt(-719.75, 1).split(',').nth(1), Some("0.3"));
        assert_eq!(
            hdt(1e300, 2)
                .split(',')
                .nth(1)
                .map(|h| h.parse::<f64>().unwrap() < 360.0),
            Some(true)
        );
    }

    #[test]
    fn decimals_are_clamped() {
        assert_eq!(hdt(12.3456789, 6).split(',').nth(1), Some("12.345679"));
        assert_eq!(hdt(12.3456789, 200).split(',').nth(1), Some("12.345679"));
        assert_eq!(hdt(12.5, 0).split(',').nth(1), Some("13"));
        assert_eq!(hdt(0.05, 3).split(',').nth(1), Some("0.050"));
    }

    #[test]
    fn writes_nothing_rather_than_a_malformed_sentence() {
        let mut out = SentenceBuf::default();
        format_heading(&mut out, HeadingKind::Hdt, Talker::HE, 12.0, 2);
        assert!(!out.is_empty());
        for h in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            format_heading(&mut out, HeadingKind::Hdt, Talker::HE, h, 2);
            assert_eq!(out.len(), 0, "{h}");
            assert_eq!(out.as_bytes(), b"");
        }
        for t in [*b"he", *b"H$", *b"\r\n", *b"H,", [0xc3, 0xa9], *b"PA"] {
            format_heading(&mut out, HeadingKind::Hdt, Talker(t), 12.0, 2);
            assert!(out.is_empty(), "{t:?}");
        }
    }

    /// Headings around the places where rounding and wrapping go wrong, and anywhere in between.
    fn heading() -> impl Strategy<Value = f64> {
        prop_oneof![
            -720.0..720.0f64,
            (0u32..2000).prop_map(|k| 360.0 - f64::from(k) * 1e-7),
            (0u32..2000).prop_map(|k| f64::from(k) * 1e-7),
            (0u32..2000).prop_map(|k| -f64::from(k) * 1e-7),
            (0u32..2000).prop_map(|k| -360.0 + f64::from(k) * 1e-7),
            (-4i32..=4, 0u32..=7)
                .prop_map(|(turn, k)| f64::from(turn) * 90.0 + f64::from(k) * 0.0625 - 0.25),
            Just(f64::from_bits(360f64.to_bits() - 1)),
            Just(-0.0),
        ]
    }

    fn kind() -> impl Strategy<Value = HeadingKind> {
        prop_oneof![
            Just(HeadingKind::Hdt),
            Just(HeadingKind::Ths(ThsMode::Autonomous)),
            Just(HeadingKind::Ths(ThsMode::Estimated)),
        ]
    }

    fn talker() -> impl Strategy<Value = Talker> {
        prop_oneof![
            Just(Talker::HE),
            Just(Talker::GP),
            Just(Talker(*b"IN")),
            Just(Talker(*b"HC")),
            "[A-OQ-Z0-9][A-Z0-9]".prop_map(|s| Talker(s.as_bytes().try_into().unwrap()))
        ]
    }

    /// Distance on the circle, degrees.
    fn circular(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(5000))]

        #[test]
        fn every_sentence_we_write_is_valid(h in heading(), decimals in 0u8..=6, kind in kind(), talker in talker()) {
            let mut out = SentenceBuf::default();
            format_heading(&mut out, kind, talker, h, decimals);
            let s = out.as_str();
            prop_assert!(s.ends_with("\r\n"), "{s:?}");
            prop_assert!(s.len() <= 82);
            let line = &s[..s.len() - 2];
            prop_assert!(line.bytes().all(|b| (0x20..=0x7e).contains(&b)));

            // Checksum valid, and uppercase as the standard asks.
            let split = checksum::split(line.as_bytes()).unwrap();
            prop_assert!(split.is_valid(), "{s:?}");
            let hex = &line[line.len() - 2..];
            prop_assert!(hex.bytes().all(|b| b.is_ascii_digit() || (b'A'..=b'F').contains(&b)), "{s:?}");

            // The number as written: `decimals` digits after the point, no leading zeros.
            let field = line.split(',').nth(1).unwrap();
            let written: f64 = field.parse().unwrap();
            match field.split_once('.') {
                Some((int, frac)) => {
                    prop_assert_eq!(frac.len(), usize::from(decimals));
                    prop_assert!(int == "0" || !int.starts_with('0'));
                }
                None => prop_assert_eq!(decimals, 0),
            }
            prop_assert!((0.0..360.0).contains(&written), "{s:?}");
            let half_unit = 0.5 * 10f64.powi(-i32::from(decimals));
            let off = circular(written, h);
            prop_assert!(off <= half_unit * (1.0 + 1e-9) + 1e-12, "{h} -> {s:?}: off by {off}");

            // Read back by our own parser.
            let parsed = parse(line.as_bytes(), ParseOptions::default()).unwrap();
            match (kind, parsed) {
                (HeadingKind::Hdt, Sentence::Hdt { talker: t, heading }) => {
                    prop_assert_eq!(t, talker);
                    prop_assert_eq!(heading, written);
                }
                (HeadingKind::Ths(mode), Sentence::Ths { talker: t, heading, mode: m }) => {
                    prop_assert_eq!(t, talker);
                    prop_assert_eq!(heading, written);
                    prop_assert_eq!(m, mode);
                }
                other => prop_assert!(false, "{s:?}: {other:?}"),
            }

            // And by an independent one (its heading is an f32: 360 - 1e-6 may read as 360.0).
            if kind == HeadingKind::Hdt {
                match nmea::parse_str(line) {
                    Ok(nmea::ParseResult::HDT(hdt)) => {
                        let theirs = f64::from(hdt.heading.unwrap());
                        prop_assert!((0.0..=360.0).contains(&theirs), "{s:?}: {theirs}");
                        prop_assert!((theirs - written).abs() < 1e-4, "{s:?}: {theirs}");
                    }
                    other => prop_assert!(false, "nmea crate on {s:?}: {other:?}"),
                }
            }
        }

        #[test]
        fn any_input_gives_a_valid_sentence_or_nothing(bits in any::<u64>(), decimals in any::<u8>(), t in any::<[u8; 2]>()) {
            let mut out = SentenceBuf::default();
            format_heading(&mut out, HeadingKind::Hdt, Talker(t), f64::from_bits(bits), decimals);
            if !out.is_empty() {
                let s = out.as_str();
                prop_assert!(s.len() <= 82 && s.ends_with("\r\n"));
                let parsed = parse(&out.as_bytes()[..out.len() - 2], ParseOptions::default());
                prop_assert!(matches!(parsed, Ok(Sentence::Hdt { .. })), "{s:?}: {parsed:?}");
            }
        }
    }
}
