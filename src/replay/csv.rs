//! The CSV `gyrofix replay` writes: one row per corrected gyro sentence, numbers with a fixed
//! number of decimals written by hand (millions of rows: `format!` would be most of the cost).
//! Both heading columns are rounded within [0, 360): a gyro's 359.9996 is `0.000`, not `360.000`.
//! Then the name of the gyro behind the row (`gyro` when it was given none), and last the lead:
//! what the heading was carried forward by (`engine/lead.rs`), already in `corrected_heading`.

use crate::engine::Corrected;

/// The CSV header of `gyrofix replay`; the first five columns are an interface (docs/design.md §6).
pub const CSV_HEADER: &str =
    "time,gyro_heading,correction,corrected_heading,source,uncertainty,speed_error,gyro,lead\n";

/// A gyro's name as the `gyro` column writes it: padded, so that it goes into a row as one
/// fixed-size copy.
#[derive(Clone, Copy)]
pub struct GyroName {
    text: [u8; NAME],
    len: u8,
}

/// Room for a name ([`super::units::NAME_MAX`]).
const NAME: usize = 32;

impl GyroName {
    /// `name`, cut to 32 bytes (a unit name is at most that).
    pub fn new(name: &str) -> GyroName {
        let b = &name.as_bytes()[..name.len().min(NAME)];
        let mut text = [0; NAME];
        text[..b.len()].copy_from_slice(b);
        GyroName {
            text,
            len: b.len() as u8,
        }
    }
}

/// Appends `v` with exactly `decimals` decimals (at most 9). Non-finite values write nothing.
pub fn push_fixed(out: &mut Vec<u8>, v: f64, decimals: u32) {
    let mut row = Row::new(ROW_MAX);
    row.fixed(v, decimals);
    out.extend_from_slice(row.bytes());
}

/// Appends a heading with `decimals` decimals (at most 9), rounded so that it is always in
/// [0, 360): 359.99996 at 4 decimals is `0.0000`, never `360.0000`.
pub fn push_heading(out: &mut Vec<u8>, h: f64, decimals: u32) {
    let mut row = Row::new(ROW_MAX);
    row.heading(h, decimals);
    out.extend_from_slice(row.bytes());
}

/// Appends one CSV row for a corrected heading of the gyro named `gyro`; `time` is the log's
/// timestamp text, verbatim.
pub fn push_row(out: &mut Vec<u8>, time: &[u8], c: &Corrected, gyro: &str) {
    let mut w = RowWriter::new();
    w.push(time, c, &GyroName::new(gyro));
    out.extend_from_slice(w.take());
}

/// Writes rows as [`push_row`] does into a buffer of its own, which [`RowWriter::take`]
/// empties, remembering each number column's last value and its text. Along a log most cells
/// repeat the row above (a gyro repeats its heading sentence after sentence, the correction and
/// its uncertainty change with the GPS records, the speed error once a second): copying the text
/// back is cheaper than writing the number again. The rows go straight into the buffer, with
/// fixed-size copies where it can rather than a call to memcpy per piece.
pub struct RowWriter {
    row: Row,
    cells: [Cell; 6],
}

/// A column's last value (its bits) and its text.
#[derive(Clone, Copy)]
struct Cell {
    bits: u64,
    len: u8,
    text: [u8; CELL],
}

/// Longest cell text that is remembered (longer ones are written every time).
const CELL: usize = 16;
/// Room a row needs after its timestamp: six numbers of at most 27 bytes, the source name,
/// the commas and the newline, and a cell's fixed-size copy past the end; then the gyro's name.
const ROW_MAX: usize = 204 + NAME + 1;
/// The buffer a writer starts with; it grows only for a row that would not fit.
const WRITER_BUF: usize = 1 << 17;

impl Default for RowWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl RowWriter {
    pub fn new() -> RowWriter {
        // Bits that only a NaN has, with an empty text: what any NaN writes, so a first value
        // with these bits is written right. (0 would stand for +0.0, which writes digits.)
        let none = Cell {
            bits: f64::NAN.to_bits() ^ 1,
            len: 0,
            text: [0; CELL],
        };
        RowWriter {
            row: Row::new(WRITER_BUF),
            cells: [none; 6],
        }
    }

    /// Bytes written and not yet taken.
    pub fn len(&self) -> usize {
        self.row.n
    }

    pub fn is_empty(&self) -> bool {
        self.row.n == 0
    }

    /// The rows written since the last call, to be written out; the buffer starts over.
    pub fn take(&mut self) -> &[u8] {
        let n = std::mem::take(&mut self.row.n);
        &self.row.b[..n]
    }

    /// Appends one CSV row for a corrected heading of gyro `gyro`; `time` is the log's timestamp
    /// text.
    #[inline]
    pub fn push(&mut self, time: &[u8], c: &Corrected, gyro: &GyroName) {
        let row = &mut self.row;
        row.reserve(time.len() + ROW_MAX);
        row.stamp(time);
        let cells = &mut self.cells;
        row.byte(b',');
        row.cell(&mut cells[0], c.gyro_heading, |r, v| r.heading_n::<3>(v));
        row.byte(b',');
        row.cell(&mut cells[1], c.correction, |r, v| r.fixed_n::<4>(v));
        row.byte(b',');
        row.cell(&mut cells[2], c.corrected_heading, |r, v| {
            r.heading_n::<4>(v)
        });
        row.byte(b',');
        row.text(c.source.as_str().as_bytes());
        row.byte(b',');
        row.cell(&mut cells[3], c.uncertainty, |r, v| r.fixed_n::<3>(v));
        row.byte(b',');
        // No speed error writes nothing, as a non-finite value does.
        let speed = c.speed_error.unwrap_or(f64::NAN);
        row.cell(&mut cells[4], speed, |r, v| r.fixed_n::<3>(v));
        row.byte(b',');
        // A backup heading has no gyro behind it: the column stays empty.
        if c.source != crate::engine::Source::Backup {
            row.name(gyro);
        }
        row.byte(b',');
        row.cell(&mut cells[5], c.lead, |r, v| r.fixed_n::<3>(v));
        row.byte(b'\n');
    }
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

/// Text written at `n` into a buffer that is longer than what it holds: the numbers are
/// written digit by digit in place, without a call per piece, and the fixed-size copies may
/// run past the end of what counts.
struct Row {
    b: Vec<u8>,
    n: usize,
}

impl Row {
    fn new(len: usize) -> Row {
        Row {
            b: vec![0; len],
            n: 0,
        }
    }

    /// Makes room for `extra` more bytes.
    #[inline]
    fn reserve(&mut self, extra: usize) {
        if self.n + extra > self.b.len() {
            self.b.resize(self.n + extra, 0);
        }
    }

    /// The timestamp text. From 16 to 32 bytes (ISO 8601 with microseconds is 27) as two
    /// 16-byte copies that overlap: a copy of a length known only at run time became a byte
    /// loop here, half the CSV's time.
    #[inline]
    fn stamp(&mut self, t: &[u8]) {
        let (at, len) = (self.n, t.len());
        if (16..=32).contains(&len) {
            self.b[at..at + 16].copy_from_slice(&t[..16]);
            self.b[at + len - 16..at + len].copy_from_slice(&t[len - 16..]);
        } else {
            self.b[at..at + len].copy_from_slice(t);
        }
        self.n = at + len;
    }

    fn bytes(&self) -> &[u8] {
        &self.b[..self.n]
    }

    #[inline]
    fn byte(&mut self, c: u8) {
        self.b[self.n] = c;
        self.n += 1;
    }

    /// Writes `v` with `write`, or the remembered text when `v` is the cell's last value.
    #[inline(always)]
    fn cell(&mut self, cell: &mut Cell, v: f64, write: impl Fn(&mut Row, f64)) {
        let start = self.n;
        if v.to_bits() == cell.bits {
            // A fixed-size copy (one vector move), then only `len` of it counts.
            self.b[start..start + CELL].copy_from_slice(&cell.text);
            self.n = start + cell.len as usize;
            return;
        }
        write(self, v);
        let len = self.n - start;
        if len <= CELL {
            cell.bits = v.to_bits();
            cell.len = len as u8;
            cell.text.copy_from_slice(&self.b[start..start + CELL]);
        }
    }

    /// A gyro's name: one fixed-size copy, of which only its length counts.
    #[inline]
    fn name(&mut self, g: &GyroName) {
        let at = self.n;
        self.b[at..at + NAME].copy_from_slice(&g.text);
        self.n = at + g.len as usize;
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
        match decimals {
            3 => self.heading_n::<3>(h),
            4 => self.heading_n::<4>(h),
            d => {
                if h.is_finite() {
                    let d = d.min(9);
                    let full = 360 * POW10[d as usize] as i64;
                    self.units(round_i64(h * POW10[d as usize] as f64).rem_euclid(full), d);
                }
            }
        }
    }

    /// [`Row::heading`] with the decimals known at compile time: rounded, then wrapped, so
    /// that what rounds up to 360 is written as 0.
    fn heading_n<const D: u32>(&mut self, h: f64) {
        if h.is_finite() {
            let full = 360 * POW10[D as usize] as i64;
            self.units_n::<D>(round_i64(h * POW10[D as usize] as f64).rem_euclid(full));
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

    proptest::proptest! {
        /// The writer that remembers cells writes what the one-row function writes, row after
        /// row, through repeats, ±0, NaN, no speed error, long numbers and long stamps.
        #[test]
        fn remembered_cells_write_the_same_rows(
            rows in proptest::collection::vec((0usize..8, 0usize..8, 0usize..8, 0usize..8, 0usize..4, proptest::bool::ANY), 1..60)
        ) {
            use crate::engine::{Corrected, Source};
            use crate::sentence::HeadingKind;
            let vals = [0.0, -0.0, 218.53, 359.99996, -1.23456, f64::NAN, 1.0e15, -9.2e18];
            let stamps: [&[u8]; 4] = [
                b"2014-08-01T00:00:00.183000Z",
                b"",
                b"2014-08-01T00:00:00.183000000+00:00",
                b"x",
            ];
            let mut w = RowWriter::new();
            let mut expect = Vec::new();
            for &(g, k, u, sp, st, none) in &rows {
                let c = Corrected {
                    t: 0,
                    gyro_heading: vals[g],
                    correction: vals[k],
                    corrected_heading: vals[(g + k) % 8],
                    source: Source::Gps,
                    uncertainty: vals[u],
                    speed_error: (!none).then_some(vals[sp]),
                    lead: vals[(k + u) % 8],
                    gyro_kind: HeadingKind::Hdt,
                    gyro_talker: crate::sentence::Talker(*b"HE"),
                };
                let name = ["gyro", "sperry-2"][g % 2];
                w.push(stamps[st], &c, &GyroName::new(name));
                push_row(&mut expect, stamps[st], &c, name);
            }
            proptest::prop_assert_eq!(w.take(), &expect[..]);
            proptest::prop_assert!(w.is_empty());
        }
    }

    #[test]
    fn headings_never_print_360() {
        assert_eq!(heading(359.99996, 4), "0.0000");
        assert_eq!(heading(359.99994, 4), "359.9999");
        assert_eq!(heading(-0.00001, 4), "0.0000");
        assert_eq!(heading(360.0, 2), "0.00");
        assert_eq!(heading(359.9996, 3), "0.000");
        assert_eq!(heading(359.9994, 3), "359.999");
    }

    fn row_of(gyro: f64, correction: f64) -> String {
        use crate::engine::{Corrected, Source};
        let c = Corrected {
            t: 0,
            gyro_heading: gyro,
            correction,
            corrected_heading: crate::angle::wrap360(gyro + correction),
            source: Source::Gps,
            uncertainty: 0.1,
            speed_error: None,
            lead: 0.0,
            gyro_kind: crate::sentence::HeadingKind::Hdt,
            gyro_talker: crate::sentence::Talker(*b"HE"),
        };
        let mut b = Vec::new();
        push_row(&mut b, b"2014-08-01T00:00:00.183000Z", &c, "gyro");
        String::from_utf8(b).unwrap()
    }

    #[test]
    fn a_gyro_heading_of_359_999999_is_written_0_000() {
        assert_eq!(
            row_of(359.999999, 0.0),
            "2014-08-01T00:00:00.183000Z,0.000,0.0000,0.0000,gps,0.100,,gyro,0.000\n"
        );
    }

    proptest::proptest! {
        /// Both heading columns of a row, for any heading within a few thousandths of 360 (or
        /// of 0) and any small correction, are in [0, 360) and within a rounding of the value.
        #[test]
        fn heading_columns_are_in_0_360(
            below in 0f64..0.002,
            near_zero in proptest::bool::ANY,
            correction in -0.01f64..0.01,
        ) {
            let gyro = if near_zero { below } else { 360.0 - below };
            let gyro = if gyro >= 360.0 { 0.0 } else { gyro };
            let row = row_of(gyro, correction);
            let cells: Vec<&str> = row.trim_end().split(',').collect();
            for (col, v, decimals) in [(1, gyro, 3), (3, crate::angle::wrap360(gyro + correction), 4)] {
                let x: f64 = cells[col].parse().unwrap();
                proptest::prop_assert!((0.0..360.0).contains(&x), "{row}");
                let off = (x - v).rem_euclid(360.0);
                let off = off.min(360.0 - off);
                proptest::prop_assert!(off <= 0.5 * 10f64.powi(-decimals) + 1e-9, "{row}");
            }
        }
    }
}
