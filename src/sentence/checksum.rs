//! NMEA 0183 checksum.
//!
//! ```text
//! $HEHDT,218.19,T*1c
//!  \____________/ \/
//!       body      checksum: XOR of the body's bytes, two hex digits
//! ```
//!
//! The body is everything between the start character (`$` or `!`) and `*`. The standard says the
//! hex digits are uppercase; real gyros send lowercase (NBP1406's Meridian does on a third of its
//! lines), so they are compared as numbers, not as text. Trailing whitespace after the checksum
//! (spaces, a stray CR from a CR CR LF line end) is not part of the sentence.

use super::Reject;

/// XOR of `bytes`: pass the body, without `$` and `*`.
pub fn xor(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |acc, &b| acc ^ b)
}

/// `line` without trailing spaces, tabs, CR and LF.
pub fn trim_end(line: &[u8]) -> &[u8] {
    let mut end = line.len();
    while end > 0 && matches!(line[end - 1], b' ' | b'\t' | b'\r' | b'\n') {
        end -= 1;
    }
    &line[..end]
}

/// A line split at its checksum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Split<'a> {
    /// The bytes the checksum covers: after the start character, before `*`.
    pub body: &'a [u8],
    /// The transmitted checksum, `None` when the line carries no `*`.
    pub checksum: Option<u8>,
}

impl Split<'_> {
    /// Whether the transmitted checksum matches the body (`false` when there is none).
    pub fn is_valid(&self) -> bool {
        self.checksum == Some(xor(self.body))
    }
}

/// Splits a sentence (`$` or `!` first, trailing whitespace allowed) into body and checksum.
/// `Malformed` if it does not start with `$`/`!`, or if a `*` is not followed by exactly two hex
/// digits and the end of the line: a truncated or garbled checksum is not a checksum.
pub fn split(line: &[u8]) -> Result<Split<'_>, Reject> {
    let line = trim_end(line);
    let rest = match line.split_first() {
        Some((b'$' | b'!', rest)) => rest,
        _ => return Err(Reject::Malformed),
    };
    match rest.iter().position(|&b| b == b'*') {
        None => Ok(Split {
            body: rest,
            checksum: None,
        }),
        Some(star) => {
            let checksum = hex_pair(&rest[star + 1..]).ok_or(Reject::Malformed)?;
            Ok(Split {
                body: &rest[..star],
                checksum: Some(checksum),
            })
        }
    }
}

/// Two hex digits, either case, and nothing else.
pub(crate) fn hex_pair(s: &[u8]) -> Option<u8> {
    match s {
        [hi, lo] => Some(hex_digit(*hi)? << 4 | hex_digit(*lo)?),
        _ => None,
    }
}

fn hex_digit(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'A'..=b'F' => Some(b - b'A' + 10),
        b'a'..=b'f' => Some(b - b'a' + 10),
        _ => None,
    }
}

/// Writes `x` as two uppercase hex digits, the form the standard asks for in what we emit.
pub(crate) fn hex_upper(x: u8) -> [u8; 2] {
    const DIGITS: &[u8; 16] = b"0123456789ABCDEF";
    [DIGITS[usize::from(x >> 4)], DIGITS[usize::from(x & 0x0f)]]
}

/// Printable ASCII, the only bytes a sentence may carry.
#[inline]
pub(crate) fn is_printable(b: u8) -> bool {
    (0x20..=0x7e).contains(&b)
}

/// XOR of the bytes from the start of `body` up to the first `*` (or the end), and where that
/// stops; `None` if a byte before it is not printable ASCII (0x20..=0x7e). This is the parser's
/// hot loop, so it takes eight bytes at a time while none of them is special.
#[inline]
pub fn scan_body(body: &[u8]) -> Option<(usize, u8)> {
    const LO: u64 = 0x0101_0101_0101_0101;
    const HI: u64 = 0x8080_8080_8080_8080;
    // Exact as booleans: whether any byte of `v` is zero / less than `n` (n <= 128).
    let has_zero = |v: u64| v.wrapping_sub(LO) & !v & HI != 0;
    let has_less = |v: u64, n: u64| v.wrapping_sub(n * LO) & !v & HI != 0;
    let mut acc = 0u64;
    let mut i = 0;
    while let Some(chunk) = body.get(i..i + 8) {
        let w = u64::from_le_bytes(chunk.try_into().expect("eight bytes"));
        if w & HI != 0
            || has_less(w, 0x20)
            || has_zero(w ^ (0x7f * LO))
            || has_zero(w ^ (0x2a * LO))
        {
            break; // a `*` or a byte that is not printable: the byte loop finds which
        }
        acc ^= w;
        i += 8;
    }
    acc ^= acc >> 32;
    acc ^= acc >> 16;
    acc ^= acc >> 8;
    let mut x = acc as u8;
    while i < body.len() && body[i] != b'*' {
        if !is_printable(body[i]) {
            return None;
        }
        x ^= body[i];
        i += 1;
    }
    Some((i, x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn real_sentences() {
        let s = split(b"$HEHDT,274.07,T*19").unwrap();
        assert_eq!(s.body, b"HEHDT,274.07,T");
        assert_eq!(s.checksum, Some(0x19));
        assert!(s.is_valid());
        // The GP sentence's checksum on an HE sentence (sentences.tsv).
        assert!(!split(b"$HEHDT,274.07,T*03").unwrap().is_valid());
        assert!(split(b"$GPHDT,274.07,T*03").unwrap().is_valid());
    }

    #[test]
    fn lowercase_hex_is_real_and_accepted() {
        // NBP1406 gyr1, Meridian gyro.
        assert!(split(b"$HEHDT,218.19,T*1c").unwrap().is_valid());
        assert!(split(b"$HEHDT,218.19,T*1C").unwrap().is_valid());
        assert!(split(b"$PASHR,225444.123,,,,,,,,,,*6b").unwrap().is_valid());
    }

    #[test]
    fn trailing_whitespace_is_tolerated() {
        for line in [
            &b"$HEHDT,218.19,T*1c \r"[..],
            b"$HEHDT,218.19,T*1c\r\r\n",
            b"$HEHDT,218.19,T*1c  ",
        ] {
            assert!(
                split(line).unwrap().is_valid(),
                "{:?}",
                String::from_utf8_lossy(line)
            );
        }
    }

    #[test]
    fn absent_checksum() {
        let s = split(b"$PASHR,ATT,348466.00,147.26310,-0.66647,0.28198,0.0011,0.0037,0").unwrap();
        assert_eq!(s.checksum, None);
        assert!(!s.is_valid());
        assert_eq!(s.body.first(), Some(&b'P'));
    }

    #[test]
    fn garbled_checksum_fields_are_malformed() {
        for line in [
            "$HEHDT,1,T*1",
            "$HEHDT,1,T*",
            "$HEHDT,1,T*123",
            "$HEHDT,1,T*G0",
            "$HEHDT,1,T*1C*1C",
            "HEHDT,1,T*1C",
            "",
        ] {
            assert_eq!(split(line.as_bytes()), Err(Reject::Malformed), "{line:?}");
        }
    }

    #[test]
    fn encapsulation_start_character() {
        assert!(split(b"!AIVDM,1,1,,B,15MgK45P3@G?fl0E`JbR0OwT0@MS,0*4D")
            .unwrap()
            .is_valid());
    }

    #[test]
    fn uppercase_hex_out() {
        assert_eq!(&hex_upper(0x1c), b"1C");
        assert_eq!(&hex_upper(0x00), b"00");
        assert_eq!(&hex_upper(0xff), b"FF");
    }

    /// The byte-at-a-time definition of `scan_body`.
    fn scan_body_slow(body: &[u8]) -> Option<(usize, u8)> {
        let end = body.iter().position(|&b| b == b'*').unwrap_or(body.len());
        body[..end]
            .iter()
            .all(|&b| is_printable(b))
            .then(|| (end, xor(&body[..end])))
    }

    proptest! {
        #[test]
        fn scan_body_is_the_bytewise_scan(
            body in proptest::collection::vec(
                prop_oneof![8 => 0x20u8..=0x7e, 1 => any::<u8>(), 1 => Just(b'*')], 0..120)
        ) {
            prop_assert_eq!(scan_body(&body), scan_body_slow(&body));
        }

        #[test]
        fn hex_round_trip(x in any::<u8>()) {
            prop_assert_eq!(hex_pair(&hex_upper(x)), Some(x));
            let lower = hex_upper(x).map(|b| b.to_ascii_lowercase());
            prop_assert_eq!(hex_pair(&lower), Some(x));
        }

        #[test]
        fn never_panics(line in proptest::collection::vec(any::<u8>(), 0..100)) {
            let _ = split(&line);
        }
    }
}
