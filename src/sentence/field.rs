//! Field-level helpers shared by the sentence parsers: splitting a data part on commas and
//! reading the numbers NMEA carries.
//!
//! NMEA numbers are `[+-]digits[.digits]`: no exponent, no `inf`/`nan`, no spaces. Leading zeros
//! and a `+` sign are common (`+04.22`, `-000.56`, `048.15`). [`f64_field`] reads them without
//! going through `str::parse` in the usual case, and gives the same `f64`, bit for bit.

use super::{Reject, TimeTag};

/// The comma-separated fields of a sentence's data part (what follows `address,` up to `*`).
/// A field that is absent (the sentence is shorter) is `None`; one that is present but empty is
/// `Some(b"")`: the parsers tell the two apart where the layout requires a field.
pub(crate) struct Fields<'a> {
    rest: Option<&'a [u8]>,
}

impl<'a> Fields<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Fields { rest: Some(data) }
    }

    /// The next field, or `Malformed` when the sentence has no more fields.
    pub(crate) fn required(&mut self) -> Result<&'a [u8], Reject> {
        self.next().ok_or(Reject::Malformed)
    }

    /// The next field, empty when the sentence has no more fields: for trailing optional fields,
    /// which some units leave off.
    pub(crate) fn optional(&mut self) -> &'a [u8] {
        self.next().unwrap_or(b"")
    }

    /// Skips `n` fields that gyrofix does not read; `Malformed` if the sentence ends first.
    pub(crate) fn skip_fields(&mut self, n: usize) -> Result<(), Reject> {
        for _ in 0..n {
            self.required()?;
        }
        Ok(())
    }
}

impl<'a> Iterator for Fields<'a> {
    type Item = &'a [u8];

    fn next(&mut self) -> Option<&'a [u8]> {
        let rest = self.rest?;
        match rest.iter().position(|&b| b == b',') {
            Some(i) => {
                self.rest = Some(&rest[i + 1..]);
                Some(&rest[..i])
            }
            None => {
                self.rest = None;
                Some(rest)
            }
        }
    }
}

/// Powers of ten that are exact in an `f64` (10^22 is the largest).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Reads an NMEA decimal number. Empty, or anything but `[+-]digits[.digits]` with at least one
/// digit, is `BadField`.
///
/// The fast path is Clinger's: when the digits (at most 19 of them, so they fit a u64) form an
/// integer of at most 2^53 and at most 22 of them follow the point, the value is that integer
/// divided by an exact power of ten, and one IEEE division rounds it correctly, which is what
/// `str::parse` returns. Anything longer (rare in NMEA) goes to `str::parse` itself; it cannot
/// accept more than we do because the syntax has been checked already. A number too long to
/// be finite (hundreds of digits: line noise) is `BadField`, never infinity.
pub(crate) fn f64_field(s: &[u8]) -> Result<f64, Reject> {
    match number_prefix(s) {
        (Number::Exact(v), used) if used == s.len() => Ok(v),
        (Number::Long, used) if used == s.len() => std::str::from_utf8(s)
            .ok()
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .ok_or(Reject::BadField),
        _ => Err(Reject::BadField),
    }
}

/// What [`number_prefix`] found at the front of its input.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Number {
    /// `[+-]digits[.digits]` with at least one digit, short enough for the fast path: its value.
    Exact(f64),
    /// The same syntax, too long for the fast path (`str::parse` must read it).
    Long,
    /// No digit: not a number.
    Missing,
}

/// Reads `[+-]digits[.digits]` from the front of `s`, stopping at the first byte that cannot
/// continue it; returns what it read and how many bytes. The one digit loop of the parsers:
/// [`f64_field`] requires it to take the whole field, [`Cursor`] the bytes up to a comma.
#[inline(always)]
fn number_prefix(s: &[u8]) -> (Number, usize) {
    let (negative, mut i) = match s.first() {
        Some(b'-') => (true, 1),
        Some(b'+') => (false, 1),
        _ => (false, 0),
    };
    // Up to 19 digits cannot overflow a u64; more are `Long` (checked below), so the wrapping
    // here only ever produces a value that is thrown away.
    let mut mantissa: u64 = 0;
    let int_start = i;
    while let Some(d) = s.get(i).map(|b| b.wrapping_sub(b'0')).filter(|&d| d < 10) {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    let int_digits = i - int_start;
    let mut fraction_digits = 0;
    if s.get(i) == Some(&b'.') {
        i += 1;
        let start = i;
        while let Some(d) = s.get(i).map(|b| b.wrapping_sub(b'0')).filter(|&d| d < 10) {
            mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
            i += 1;
        }
        fraction_digits = i - start;
    }
    if int_digits + fraction_digits == 0 {
        return (Number::Missing, i);
    }
    if int_digits + fraction_digits > 19 || mantissa > (1 << 53) || fraction_digits >= POW10.len() {
        return (Number::Long, i);
    }
    let magnitude = mantissa as f64 / POW10[fraction_digits];
    (
        Number::Exact(if negative { -magnitude } else { magnitude }),
        i,
    )
}

/// Reads a data part field by field from the front, each number as it is scanned: one pass
/// over the bytes where [`Fields`] and then [`f64_field`] make two. For a parser's fast path
/// only: every method gives `None` on anything unusual (a number too long, a field that is
/// not a number), and the parser then reads the sentence again with [`Fields`], which says
/// exactly what is wrong with it.
pub(crate) struct Cursor<'a> {
    rest: &'a [u8],
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Cursor { rest: data }
    }

    /// Skips a field that is followed by a comma.
    #[inline]
    pub(crate) fn skip(&mut self) -> Option<()> {
        let i = self.rest.iter().position(|&b| b == b',')?;
        self.rest = &self.rest[i + 1..];
        Some(())
    }

    /// A field as [`opt_f64`] reads it (empty is `Some(None)`), which must be followed by a
    /// comma: there are more fields after it.
    #[inline]
    pub(crate) fn opt_f64(&mut self) -> Option<Option<f64>> {
        let (n, used) = number_prefix(self.rest);
        if self.rest.get(used) != Some(&b',') {
            return None;
        }
        let v = match n {
            Number::Exact(v) => Some(v),
            Number::Missing if used == 0 => None,
            _ => return None,
        };
        self.rest = &self.rest[used + 1..];
        Some(v)
    }

    /// A field as [`heading_field`] reads it, followed by a comma.
    #[inline]
    pub(crate) fn heading(&mut self) -> Option<f64> {
        self.opt_f64()?.and_then(|h| in_0_360(h).ok())
    }

    /// A field as [`u8_field`] reads it, followed by a comma or the end of the data (the fields
    /// after it, if any, are not read).
    #[inline]
    pub(crate) fn last_u8(&mut self) -> Option<u8> {
        let end = self
            .rest
            .iter()
            .position(|&b| b == b',')
            .unwrap_or(self.rest.len());
        let v = u8_field(&self.rest[..end]).ok()?;
        self.rest = &self.rest[end..];
        Some(v)
    }
}

/// Whether a field is a time of day's digits (digits, optionally a point and more digits): what
/// tells a POS MV `$PASHR` (field 1 a time) from an Ashtech one (field 1 a subtype).
pub fn is_time(field: &[u8]) -> bool {
    let (int, frac) = match field.iter().position(|&b| b == b'.') {
        Some(p) => (&field[..p], &field[p + 1..]),
        None => (field, &b""[..]),
    };
    !int.is_empty() && int.iter().all(u8::is_ascii_digit) && frac.iter().all(u8::is_ascii_digit)
}

/// Seconds of the day from `hhmmss[.sss]`; `BadField` unless it is a time of day (a leap second,
/// `ss` = 60, is allowed). Units that drop the hour's leading zero (`83944.821`) are read as
/// meant.
pub(crate) fn time_of_day(field: &[u8]) -> Result<f64, Reject> {
    if !is_time(field) {
        return Err(Reject::BadField);
    }
    let point = field.iter().position(|&b| b == b'.').unwrap_or(field.len());
    let int = &field[..point];
    if int.len() > 6 {
        return Err(Reject::BadField);
    }
    let hhmmss = int
        .iter()
        .fold(0u32, |acc, &b| acc * 10 + u32::from(b - b'0'));
    let (hh, mm, ss) = (hhmmss / 10_000, hhmmss / 100 % 100, hhmmss % 100);
    if hh > 23 || mm > 59 || ss > 60 {
        return Err(Reject::BadField);
    }
    // The fraction is read from its own digits: reading 183944.821 as one number would carry
    // that number's rounding error into the seconds.
    let fraction = if point + 1 < field.len() {
        f64_field(&field[point..])?
    } else {
        0.0
    };
    Ok(f64::from(hh * 3600 + mm * 60 + ss) + fraction)
}

/// A UTC time tag from a `hhmmss[.sss]` field; `None` when empty or not a time of day: a tag
/// is read leniently, and the sentence it came on is used whatever it says.
pub(crate) fn utc_tag(field: &[u8]) -> Option<TimeTag> {
    time_of_day(field).ok().map(TimeTag::Utc)
}

/// An optional number: empty is `None`.
pub(crate) fn opt_f64(s: &[u8]) -> Result<Option<f64>, Reject> {
    if s.is_empty() {
        Ok(None)
    } else {
        f64_field(s).map(Some)
    }
}

/// A small unsigned integer (flags, status codes): digits only, at most 255.
pub(crate) fn u8_field(s: &[u8]) -> Result<u8, Reject> {
    if s.is_empty() {
        return Err(Reject::BadField);
    }
    let mut v: u32 = 0;
    for &b in s {
        if !b.is_ascii_digit() {
            return Err(Reject::BadField);
        }
        v = v * 10 + u32::from(b - b'0');
        if v > u32::from(u8::MAX) {
            return Err(Reject::BadField);
        }
    }
    Ok(v as u8)
}

/// An optional small integer: empty is `None`.
pub(crate) fn opt_u8(s: &[u8]) -> Result<Option<u8>, Reject> {
    if s.is_empty() {
        Ok(None)
    } else {
        u8_field(s).map(Some)
    }
}

/// A heading (or course) in degrees true. Empty is `EmptyHeading`; outside [0, 360] is
/// `BadField`. 360 is north, like 0, and is returned as 0 so that callers only ever see
/// [0, 360); `-0` comes back as `+0` for the same reason.
pub(crate) fn heading_field(s: &[u8]) -> Result<f64, Reject> {
    if s.is_empty() {
        return Err(Reject::EmptyHeading);
    }
    angle(s)
}

/// An optional course over ground: empty is `None`, otherwise as [`heading_field`].
pub(crate) fn opt_course(s: &[u8]) -> Result<Option<f64>, Reject> {
    if s.is_empty() {
        Ok(None)
    } else {
        angle(s).map(Some)
    }
}

fn angle(s: &[u8]) -> Result<f64, Reject> {
    in_0_360(f64_field(s)?)
}

fn in_0_360(h: f64) -> Result<f64, Reject> {
    if !(0.0..=360.0).contains(&h) {
        return Err(Reject::BadField);
    }
    Ok(if h == 360.0 { 0.0 } else { h + 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn same_as_std(s: &str) {
        let ours = f64_field(s.as_bytes()).unwrap_or_else(|e| panic!("{s:?}: {e:?}"));
        let std: f64 = s
            .parse()
            .unwrap_or_else(|e| panic!("std rejects {s:?}: {e}"));
        assert_eq!(
            ours.to_bits(),
            std.to_bits(),
            "{s:?}: ours {ours:e}, std {std:e}"
        );
    }

    #[test]
    fn numbers_seen_in_real_sentences() {
        for s in [
            "274.07",
            "048.15",
            "+04.22",
            "-000.56",
            "-00029.59",
            "19150.0205",
            "0.0024",
            "2200.110899",
            "01756.359432",
            "0",
            "-0",
            "-0.000",
            "360",
            "5.",
            ".5",
            "-.5",
            "+0.0",
            "333631.0000",
        ] {
            same_as_std(s);
        }
    }

    #[test]
    fn long_inputs_take_the_slow_path_and_stay_exact() {
        for s in [
            "12345678901234567890.5",
            "9007199254740993",
            "0.00000000000000000000000001",
            "123.4567890123456789012345",
            "1797693134862315708145274237317043567981",
        ] {
            same_as_std(s);
        }
    }

    #[test]
    fn rejects_what_is_not_an_nmea_number() {
        for s in [
            "", "+", "-", ".", "-.", "1.2.3", "1e5", "inf", "nan", "1,5", " 1", "1 ", "--1", "+-1",
            "0x10", "١",
        ] {
            assert_eq!(f64_field(s.as_bytes()), Err(Reject::BadField), "{s:?}");
        }
    }

    #[test]
    fn headings_are_in_0_360_and_360_is_north() {
        assert_eq!(heading_field(b"360"), Ok(0.0));
        assert_eq!(heading_field(b"360.000"), Ok(0.0));
        assert_eq!(
            heading_field(b"-0.0").map(f64::to_bits),
            Ok(0.0f64.to_bits())
        );
        assert_eq!(heading_field(b"359.99"), Ok(359.99));
        assert_eq!(heading_field(b"360.01"), Err(Reject::BadField));
        assert_eq!(heading_field(b"-0.01"), Err(Reject::BadField));
        assert_eq!(heading_field(b""), Err(Reject::EmptyHeading));
        assert_eq!(opt_course(b""), Ok(None));
    }

    #[test]
    fn small_integers() {
        assert_eq!(u8_field(b"0"), Ok(0));
        assert_eq!(u8_field(b"00"), Ok(0));
        assert_eq!(u8_field(b"255"), Ok(255));
        assert_eq!(u8_field(b"256"), Err(Reject::BadField));
        assert_eq!(u8_field(b"99999999999"), Err(Reject::BadField));
        assert_eq!(u8_field(b"+1"), Err(Reject::BadField));
        assert_eq!(u8_field(b""), Err(Reject::BadField));
        assert_eq!(opt_u8(b""), Ok(None));
    }

    #[test]
    fn fields_tell_absent_from_empty() {
        let mut f = Fields::new(b"a,,b");
        assert_eq!(f.required(), Ok(&b"a"[..]));
        assert_eq!(f.required(), Ok(&b""[..]));
        assert_eq!(f.required(), Ok(&b"b"[..]));
        assert_eq!(f.required(), Err(Reject::Malformed));
        assert_eq!(f.optional(), b"");
        assert_eq!(Fields::new(b"").count(), 1);
        assert_eq!(Fields::new(b",").count(), 2);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        #[test]
        fn equals_str_parse_on_nmea_syntax(s in "[+-]?[0-9]{0,24}(\\.[0-9]{0,24})?") {
            prop_assume!(s.bytes().any(|b| b.is_ascii_digit()));
            same_as_std(&s);
        }

        #[test]
        fn equals_str_parse_on_printed_floats(
            v in prop_oneof![-1e7..1e7f64, -1.0..1.0f64, proptest::num::f64::NORMAL.prop_map(|v| v % 1e25), Just(-0.0)],
            d in 0usize..12,
        ) {
            same_as_std(&format!("{v:.d$}"));
            same_as_std(&format!("{v}"));
        }

        /// Accepted exactly when the text is an NMEA number (a sign, digits, at most one
        /// point, at least one digit), and then as `str::parse` reads it.
        #[test]
        fn accepts_nmea_numbers_only(s in "[-+.0-9e ]{0,12}") {
            let body = s.strip_prefix(['+', '-']).unwrap_or(&s);
            let nmea = body.bytes().any(|b| b.is_ascii_digit())
                && body.bytes().all(|b| b.is_ascii_digit() || b == b'.')
                && body.bytes().filter(|&b| b == b'.').count() <= 1;
            match f64_field(s.as_bytes()) {
                Ok(v) => {
                    prop_assert!(nmea, "{s:?} accepted as {v}");
                    prop_assert_eq!(v.to_bits(), s.parse::<f64>().unwrap().to_bits());
                }
                Err(e) => prop_assert!(!nmea, "{s:?} refused: {e:?}"),
            }
        }

        /// Fields are what splitting on every comma gives (bytes of every value, commas dense
        /// and sparse, lengths across the eight-byte steps).
        #[test]
        fn fields_are_the_split_on_commas(
            s in proptest::collection::vec(prop_oneof![3 => any::<u8>(), 1 => Just(b',')], 0..60)
        ) {
            let ours: Vec<&[u8]> = Fields::new(&s).collect();
            let want: Vec<&[u8]> = s.split(|&b| b == b',').collect();
            prop_assert_eq!(ours, want);
        }

        /// A cursor reads each field as the field-by-field helpers read it, or declines: never a
        /// different number, never a field out of step.
        #[test]
        fn cursor_reads_as_the_fields_do(s in "([+-]?[0-9]{0,3}[.]?[0-9]{0,3}|[0-9a-z+.-]{0,3}),{0,2}".prop_map(|f| f.repeat(3))) {
            let mut fields = Fields::new(s.as_bytes());
            let mut c = Cursor::new(s.as_bytes());
            for _ in 0..6 {
                let Some(f) = fields.next() else { break };
                let more = fields.rest.is_some();
                match (c.rest.len(), c.opt_f64()) {
                    (_, Some(v)) => {
                        prop_assert!(more, "a number with no comma after it: {:?}", s);
                        prop_assert_eq!(format!("{v:?}"), format!("{:?}", opt_f64(f).unwrap()));
                    }
                    (left, None) => {
                        // Declined: nothing was taken, and the field is not one it reads.
                        prop_assert_eq!(left, c.rest.len());
                        prop_assert!(!more || opt_f64(f).is_err() || f.len() > 19);
                        break;
                    }
                }
            }
        }

        #[test]
        fn never_panics(s in proptest::collection::vec(any::<u8>(), 0..40)) {
            let _ = f64_field(&s);
            let _ = u8_field(&s);
            let _ = heading_field(&s);
        }
    }
}

#[cfg(test)]
mod overflow_tests {
    use super::*;

    #[test]
    fn a_number_too_long_to_be_finite_is_a_bad_field() {
        // Hundreds of digits overflow to infinity: a bad field, not a number.
        let long = format!("{}0.35", "8".repeat(400));
        assert_eq!(f64_field(long.as_bytes()), Err(Reject::BadField));
        assert_eq!(
            f64_field(format!("-{long}").as_bytes()),
            Err(Reject::BadField)
        );
        // Long but finite still parses as `str::parse` does.
        let ok = format!("{}1.5", "0".repeat(40));
        assert_eq!(f64_field(ok.as_bytes()), Ok(1.5));
    }
}
