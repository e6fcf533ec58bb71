//! The CSV `gyrofix replay` writes: one row per corrected gyro sentence, numbers with a fixed
//! number of decimals written by hand (millions of rows: `format!` would be most of the cost).

use crate::engine::Corrected;

/// The CSV header of `gyrofix replay`; the first five columns are an interface (DESIGN §6).
pub const CSV_HEADER: &str =
    "time,gyro_heading,correction,corrected_heading,source,uncertainty,speed_error\n";

/// Appends `v` with exactly `decimals` decimals (at most 9). Non-finite values write nothing.
pub fn push_fixed(out: &mut Vec<u8>, v: f64, decimals: u32) {
    let mut row = Row::new();
    row.fixed(v, decimals);
    out.extend_from_slice(row.bytes());
}

/// Appends a heading with `decimals` decimals (at most 9), rounded so that it is always in
/// [0, 360): 359.99996 at 4 decimals is `0.0000`, never `360.0000`.
pub fn push_heading(out: &mut Vec<u8>, h: f64, decimals: u32) {
    let mut row = Row::new();
    row.heading(h, decimals);
    out.extend_from_slice(row.bytes());
}

/// Appends one CSV row for a corrected heading; `time` is the log's timestamp text, verbatim.
pub fn push_row(out: &mut Vec<u8>, time: &[u8], c: &Corrected) {
    out.extend_from_slice(time);
    let mut row = Row::new();
    row.byte(b',');
    row.fixed(c.gyro_heading, 3);
    row.byte(b',');
    row.fixed(c.correction, 4);
    row.byte(b',');
    row.heading(c.corrected_heading, 4);
    row.byte(b',');
    row.text(c.source.as_str().as_bytes());
    row.byte(b',');
    row.fixed(c.uncertainty, 3);
    row.byte(b',');
    if let Some(s) = c.speed_error {
        row.fixed(s, 3);
    }
    row.byte(b'\n');
    out.extend_from_slice(row.bytes());
}

const POW10: [u64; 10] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// The cells of a row after its time, written into a stack buffer and copied out once: the
/// numbers are written digit by digit in place, without a call per piece. Five numbers of at
/// most 27 bytes, the source name, the commas and the newline fit.
struct Row {
    b: [u8; 176],
    n: usize,
}

impl Row {
    fn new() -> Row {
        Row { b: [0; 176], n: 0 }
    }

    fn bytes(&self) -> &[u8] {
        &self.b[..self.n]
    }

    #[inline]
    fn byte(&mut self, c: u8) {
        self.b[self.n] = c;
        self.n += 1;
    }

    fn text(&mut self, t: &[u8]) {
        for &c in t {
            self.byte(c);
        }
    }

    fn fixed(&mut self, v: f64, decimals: u32) {
        match decimals {
            3 => self.fixed_n::<3>(v),
            4 => self.fixed_n::<4>(v),
            d => {
                if v.is_finite() {
                    let d = d.min(9);
                    self.units(round_i64(v * POW10[d as usize] as f64), d);
                }
            }
        }
    }

    fn heading(&mut self, h: f64, decimals: u32) {
        if h.is_finite() {
            let d = decimals.min(9);
            let full = 360 * POW10[d as usize] as i64;
            let units = round_i64(h * POW10[d as usize] as f64).rem_euclid(full);
            if d == 4 {
                self.units_n::<4>(units);
            } else {
                self.units(units, d);
            }
        }
    }

    /// [`Row::fixed`] with the decimals known at compile time, as the replay's columns are: the
    /// divisions by powers of ten become multiplications.
    fn fixed_n<const D: u32>(&mut self, v: f64) {
        if v.is_finite() {
            self.units_n::<D>(round_i64(v * POW10[D as usize] as f64));
        }
    }

    fn units_n<const D: u32>(&mut self, units: i64) {
        let scale = POW10[D as usize];
        self.digits(units, scale, D);
    }

    fn units(&mut self, units: i64, decimals: u32) {
        self.digits(units, POW10[decimals as usize], decimals);
    }

    /// `units / scale` with exactly `decimals` decimals (`scale` is 10^decimals). Digits go in
    /// pairs from a table, right to left.
    #[inline(always)]
    fn digits(&mut self, units: i64, scale: u64, decimals: u32) {
        if units < 0 {
            self.byte(b'-');
        }
        let u = units.unsigned_abs();
        let (int, frac) = (u / scale, u % scale);
        let mut nd = 1;
        while nd < POW10_ALL.len() && int >= POW10_ALL[nd] {
            nd += 1;
        }
        let end = self.n
            + nd
            + if decimals > 0 {
                1 + decimals as usize
            } else {
                0
            };
        let mut p = end;
        if decimals > 0 {
            p = self.backwards(p, frac, decimals as usize);
            p -= 1;
            self.b[p] = b'.';
        }
        self.backwards(p, int, nd);
        self.n = end;
    }

    /// Writes the `count` low decimal digits of `v` ending before `end`; returns where they
    /// start.
    #[inline(always)]
    fn backwards(&mut self, end: usize, mut v: u64, count: usize) -> usize {
        let mut p = end;
        let mut k = count;
        while k >= 2 {
            let pair = (v % 100) as usize * 2;
            p -= 2;
            self.b[p] = PAIRS[pair];
            self.b[p + 1] = PAIRS[pair + 1];
            v /= 100;
            k -= 2;
        }
        if k == 1 {
            p -= 1;
            self.b[p] = b'0' + (v % 10) as u8;
        }
        p
    }
}

/// "00" to "99".
const PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// 10^0 to 10^19: how many digits an integer has.
const POW10_ALL: [u64; 20] = {
    let mut t = [1u64; 20];
    let mut i = 1;
    while i < 20 {
        t[i] = t[i - 1] * 10;
        i += 1;
    }
    t
};

/// `x.round() as i64` (halves away from zero) without the libm call `round` is on baseline
/// x86-64: adding the largest double below one half, then truncating, rounds the same way for
/// every finite value that fits (a value of 2^52 or more is already an integer).
#[inline]
fn round_i64(x: f64) -> i64 {
    (x + 0.499_999_999_999_999_94f64.copysign(x)) as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(v: f64, d: u32) -> String {
        let mut b = Vec::new();
        push_fixed(&mut b, v, d);
        String::from_utf8(b).unwrap()
    }

    fn heading(v: f64, d: u32) -> String {
        let mut b = Vec::new();
        push_heading(&mut b, v, d);
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn fixed_point_formatting() {
        assert_eq!(fixed(-1.11, 4), "-1.1100");
        assert_eq!(fixed(0.00004, 4), "0.0000");
        assert_eq!(fixed(-0.00004, 4), "0.0000");
        assert_eq!(fixed(218.53, 3), "218.530");
        assert_eq!(fixed(12.0, 0), "12");
        assert_eq!(fixed(f64::NAN, 2), "");
        assert_eq!(fixed(-9.2e18, 0), "-9200000000000000000");
        assert_eq!(fixed(1234567.0, 4), "1234567.0000");
        assert_eq!(fixed(0.5, 0), "1");
        assert_eq!(fixed(-0.05, 1), "-0.1");
    }

    #[test]
    fn rounds_halves_away_from_zero_like_f64_round() {
        for x in [
            0.5,
            -0.5,
            1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4503599627370495.5,
            4503599627370497.0,
            1e15 + 0.5,
            0.0,
            -0.0,
        ] {
            assert_eq!(round_i64(x), x.round() as i64, "{x}");
        }
    }

    proptest::proptest! {
        #[test]
        fn round_matches_f64_round(x in -1e12f64..1e12) {
            proptest::prop_assert_eq!(round_i64(x), x.round() as i64);
            let h = x * 1e-9;
            proptest::prop_assert_eq!(round_i64(h), h.round() as i64);
        }
    }

    #[test]
    fn headings_never_print_360() {
        assert_eq!(heading(359.99996, 4), "0.0000");
        assert_eq!(heading(359.99994, 4), "359.9999");
        assert_eq!(heading(-0.00001, 4), "0.0000");
        assert_eq!(heading(360.0, 2), "0.00");
    }
}
