//! The fuzz harnesses and the invariants they check, shared by the cargo-fuzz targets in
//! `fuzz_targets/` and by `tests/fuzz_regressions.rs` (which includes this file with `#[path]`, so
//! it must use nothing but `gyrofix` and `std`).
//!
//! Every harness panics when an invariant breaks; libFuzzer reports the panic as a crash. The
//! invariants are those of docs/design.md §2 ("bad input: never panics, never emits a malformed or
//! out-of-range sentence") made concrete:
//! - nothing panics (no overflow, no index out of range, no `unwrap` on bad input);
//! - the framer only emits `$`/`!` + printable ASCII, at most `max_len` bytes, and what it emits
//!   does not depend on how the stream was cut into chunks;
//! - a parsed heading is finite and in [0, 360), other figures finite;
//! - every corrected heading the engine returns has a finite correction no larger than
//!   `correction.max_correction`, and formatted with any output format it is a sentence of at
//!   most 82 characters with a valid uppercase checksum and a heading in [0, 360) (each heading
//!   in the gyro's own format and in one of five others, taken in turn).

use gyrofix::config::{AttitudeFormat, Config, EstimatorKind, Lag, ModelForm, StartupPolicy};
use gyrofix::engine::{Corrected, Engine, Input, OutputFormat, SentenceChoice};
use gyrofix::sentence::format::SentenceBuf;
use gyrofix::sentence::framer::Framer;
use gyrofix::sentence::{self, ParseOptions, Sentence, Talker};
use gyrofix::time::Micros;
use std::time::Duration;

/// Reads fuzz bytes as numbers; past the end everything reads as zero, so any input decodes.
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
    pub fn i16(&mut self) -> i16 {
        self.u16() as i16
    }
    pub fn i32(&mut self) -> i32 {
        i32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    /// Up to `n` bytes (fewer at the end).
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let start = self.pos.min(self.data.len());
        let end = (start + n).min(self.data.len());
        self.pos = start + n;
        &self.data[start..end]
    }
    pub fn rest(&mut self) -> &'a [u8] {
        let start = self.pos.min(self.data.len());
        self.pos = self.data.len();
        &self.data[start..]
    }
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// Puts `*` and the checksum of everything after the first byte (the `$`) at the end of `line`.
fn push_checksum(line: &mut Vec<u8>) {
    let x = line.iter().skip(1).fold(0u8, |a, &c| a ^ c);
    line.extend_from_slice(&[b'*', HEX[usize::from(x >> 4)], HEX[usize::from(x & 15)]]);
}

/// Makes `line` the sentence `$<body>*XX`, `body` being what `args` formats. One buffer is
/// reused for every line, where `format!` made two strings a line.
fn nmea(line: &mut Vec<u8>, args: std::fmt::Arguments) {
    use std::io::Write;
    line.clear();
    line.push(b'$');
    line.write_fmt(args)
        .expect("writing to a Vec does not fail");
    push_checksum(line);
}

/// The checksum and the heading of a formatted sentence, checked by hand (not with our parser).
fn check_emitted(s: &[u8], want: f64, decimals: u8) {
    let text = std::str::from_utf8(s).expect("emitted sentence is not UTF-8");
    assert!(s.len() <= 82, "emitted {} bytes: {text:?}", s.len());
    assert!(text.starts_with('$') && text.ends_with("\r\n"), "{text:?}");
    let body_end = text.rfind('*').expect("no checksum");
    let body = &text[1..body_end];
    assert!(
        body.bytes()
            .all(|b| (0x20..=0x7e).contains(&b) && b != b'*' && b != b'$'),
        "{text:?}"
    );
    let cs = &s[body_end + 1..s.len() - 2];
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    assert_eq!(
        cs,
        [HEX[usize::from(x >> 4)], HEX[usize::from(x & 15)]],
        "checksum of {text:?}"
    );
    let mut fields = body.split(',');
    let (Some(address), Some(heading), Some(_), None) =
        (fields.next(), fields.next(), fields.next(), fields.next())
    else {
        panic!("not three fields: {text:?}");
    };
    assert!(
        address.len() == 5 && matches!(&address[2..], "HDT" | "THS"),
        "{text:?}"
    );
    let h: f64 = heading.parse().expect("heading field");
    assert!(
        (0.0..360.0).contains(&h),
        "heading {h} out of range: {text:?}"
    );
    // The written heading is the corrected one, rounded (north may come out as 0).
    let tol = 0.5 * 10f64.powi(-i32::from(decimals.min(6))) + 1e-9;
    let d = (h - want).rem_euclid(360.0);
    assert!(
        d.min(360.0 - d) <= tol,
        "{text:?} does not say {want} to {decimals} decimals"
    );
    // And our own parser reads back what we wrote.
    match sentence::parse(&s[..s.len() - 2], ParseOptions::default()) {
        Ok(Sentence::Hdt { heading, .. } | Sentence::Ths { heading, .. }) => {
            assert!(
                (heading - h).abs() < 1e-9 || (h == 0.0 && heading == 0.0),
                "{text:?}"
            )
        }
        other => panic!("{text:?} parses as {other:?}"),
    }
}

/// The output formats each corrected heading is written in.
const FORMATS: [OutputFormat; 6] = [
    OutputFormat {
        sentence: None,
        talker: None,
        decimals: 2,
    },
    OutputFormat {
        sentence: Some(SentenceChoice::Hdt),
        talker: Some(Talker(*b"GP")),
        decimals: 0,
    },
    OutputFormat {
        sentence: Some(SentenceChoice::Ths),
        talker: Some(Talker(*b"HE")),
        decimals: 6,
    },
    OutputFormat {
        sentence: None,
        talker: Some(Talker(*b"IN")),
        decimals: 3,
    },
    OutputFormat {
        sentence: Some(SentenceChoice::Hdt),
        talker: Some(Talker(*b"HC")),
        decimals: 255,
    },
    OutputFormat {
        sentence: Some(SentenceChoice::Ths),
        talker: None,
        decimals: 1,
    },
];

/// The invariants of one corrected heading.
pub fn check_corrected(cfg: &Config, c: &Corrected) {
    let max = cfg.correction.max_correction;
    assert!(
        c.correction.is_finite() && c.correction.abs() <= max,
        "correction {} (max {max}): {c:?}",
        c.correction
    );
    assert!(
        c.corrected_heading.is_finite() && (0.0..360.0).contains(&c.corrected_heading),
        "{c:?}"
    );
    assert!(
        c.gyro_heading.is_finite() && (0.0..360.0).contains(&c.gyro_heading),
        "{c:?}"
    );
    assert!(!c.uncertainty.is_nan() && c.uncertainty >= 0.0, "{c:?}");
    if let Some(s) = c.speed_error {
        assert!(s.is_finite(), "{c:?}");
    }
    let mut buf = SentenceBuf::default();
    // The mirrored default always, and one other format in turn (all six on every heading made
    // the engine target too slow to explore): over a run every format is checked many times.
    let other = 1
        + (c.t.rem_euclid(1 << 20) as usize ^ c.corrected_heading.to_bits() as usize)
            % (FORMATS.len() - 1);
    for fmt in [&FORMATS[0], &FORMATS[other]] {
        c.format(fmt, &mut buf);
        // Every gyro heading is emitted: the configured talkers are valid, and a mirrored one
        // the gyro spelled oddly is uppercased or becomes HE.
        assert!(!buf.is_empty(), "nothing written for {c:?} with {fmt:?}");
        check_emitted(buf.as_bytes(), c.corrected_heading, fmt.decimals);
    }
}

/// What a parsed sentence must look like.
pub fn check_sentence(s: &Sentence) {
    let heading = |h: f64| assert!(h.is_finite() && (0.0..360.0).contains(&h), "{s:?}");
    let finite = |v: Option<f64>| {
        if let Some(v) = v {
            assert!(v.is_finite(), "{s:?}")
        }
    };
    match s {
        Sentence::Hdt { heading: h, .. } | Sentence::Ths { heading: h, .. } => heading(*h),
        Sentence::Ashtech(a) => {
            heading(a.heading);
            [a.pitch, a.roll, a.mrms, a.brms]
                .into_iter()
                .for_each(finite);
        }
        Sentence::PosMv(a) => {
            heading(a.heading);
            assert!(a.time_of_day.is_finite(), "{s:?}");
            [
                a.roll,
                a.pitch,
                a.heave,
                a.roll_sd,
                a.pitch_sd,
                a.heading_sd,
            ]
            .into_iter()
            .for_each(finite);
        }
        Sentence::SeapathAttitude(a) => {
            heading(a.heading);
            [a.roll, a.pitch, a.heave].into_iter().for_each(finite);
        }
        Sentence::Navigation(n) => {
            [n.latitude, n.longitude, n.speed_kn, n.course]
                .into_iter()
                .for_each(finite);
            if let Some(c) = n.course {
                assert!((0.0..=360.0).contains(&c), "{s:?}");
            }
        }
        Sentence::ClockStep { seconds } => finite(Some(*seconds)),
        Sentence::SeapathQuality(_) | Sentence::Ignored => {}
    }
}

/// Parses with and without allowing a missing checksum; allowing it can only accept more.
fn parse_both(line: &[u8]) {
    let strict = sentence::parse(line, ParseOptions::default());
    let lax = sentence::parse(
        line,
        ParseOptions {
            allow_missing_checksum: true,
        },
    );
    if let Ok(s) = &strict {
        check_sentence(s);
        assert_eq!(strict, lax, "{:?}", String::from_utf8_lossy(line));
    }
    if let Ok(s) = &lax {
        check_sentence(s);
    }
}

/// Framer target. Byte 0: `max_len` (0..=255, 0 meaning the default 160); byte 1: seed of the
/// chunk lengths; the rest: the stream. The stream is framed whole and in chunks, which must give
/// the same sentences and counters; each sentence must be well framed, and is then parsed.
pub fn framer(data: &[u8]) {
    let mut b = Bytes::new(data);
    let max_len = match b.u8() {
        0 => Framer::DEFAULT_MAX_LEN,
        n => usize::from(n),
    };
    let mut seed = u32::from(b.u8()) | 1;
    let stream = b.rest();

    let mut whole = Framer::new(max_len);
    let mut expected: Vec<Vec<u8>> = Vec::new();
    whole.push(stream, |s| expected.push(s.to_vec()));

    let mut cut = Framer::new(max_len);
    let mut got: Vec<Vec<u8>> = Vec::new();
    let mut rest = stream;
    while !rest.is_empty() {
        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
        let n = (((seed >> 16) % 40) as usize).min(rest.len());
        let (chunk, tail) = rest.split_at(n);
        cut.push(chunk, |s| got.push(s.to_vec()));
        rest = tail;
    }
    assert_eq!(got, expected, "chunking changed the sentences");
    assert_eq!(cut.stats(), whole.stats(), "chunking changed the counters");

    let starts = stream.iter().filter(|&&c| c == b'$' || c == b'!').count() as u64;
    let st = *whole.stats();
    assert_eq!(st.sentences, expected.len() as u64);
    assert!(st.sentences + st.partial + st.bad_bytes + st.overlong <= starts);
    for s in &expected {
        assert!(!s.is_empty() && s.len() <= max_len.max(1), "{s:?}");
        assert!(s[0] == b'$' || s[0] == b'!', "{s:?}");
        assert!(
            s[1..]
                .iter()
                .all(|&c| (0x20..=0x7e).contains(&c) && c != b'$' && c != b'!'),
            "{s:?}"
        );
        parse_both(s);
    }
    whole.reset();
    cut.reset();
    assert_eq!(cut.stats(), whole.stats());
}

/// Parse target: the bytes are one line, parsed as they are and with a `$` put in front.
pub fn parse(data: &[u8]) {
    parse_both(data);
    if data.first() != Some(&b'$') {
        let mut line = Vec::with_capacity(data.len() + 1);
        line.push(b'$');
        line.extend_from_slice(data);
        parse_both(&line);
    }
}

/// Addresses (with the subtype where the family has one) that reach each sentence family.
pub const FAMILIES: [&str; 16] = [
    "HEHDT",
    "GPHDT",
    "INTHS",
    "PASHR,ATT",
    "PASHR,3DF",
    "PASHR,AT2",
    "PASHR",
    "GPPAT",
    "PSXN,23",
    "PSXN,20",
    "PSXN",
    "GPGGA",
    "GPRMC",
    "INVTG",
    "HEHDG",
    "HEROT",
];

/// Per-family target, so that the fuzzer spends its time in each family's field parser rather
/// than on finding a checksum: byte 0 picks the address from [`FAMILIES`], byte 1 how the line
/// ends (right checksum, lowercase, wrong, none, trailing blanks), the rest is the data after the
/// address's comma.
pub fn parse_family(data: &[u8]) {
    let mut b = Bytes::new(data);
    let family = FAMILIES[usize::from(b.u8()) % FAMILIES.len()];
    let ending = b.u8();
    let fields = b.rest();
    let mut line = Vec::with_capacity(fields.len() + 16);
    line.push(b'$');
    line.extend_from_slice(family.as_bytes());
    line.push(b',');
    line.extend_from_slice(fields);
    let x = line[1..].iter().fold(0u8, |a, &c| a ^ c);
    match ending % 5 {
        0 => line.extend_from_slice(format!("*{x:02X}").as_bytes()),
        1 => line.extend_from_slice(format!("*{x:02x}").as_bytes()),
        2 => line.extend_from_slice(format!("*{:02X}", x ^ (ending | 1)).as_bytes()),
        3 => {}
        _ => line.extend_from_slice(format!("*{x:02X}\r \t").as_bytes()),
    }
    parse_both(&line);
    // The family parsers on their own, on the data alone.
    let _ = sentence::hdt::parse(fields);
    let _ = sentence::ths::parse(fields);
    let _ = sentence::seapath::parse(fields);
    let _ = sentence::position::parse_gga(fields);
    let _ = sentence::position::parse_rmc(fields);
    let _ = sentence::position::parse_vtg(fields);
    let _ = sentence::ashtech::parse_pat(fields);
    let _ = sentence::posmv::parse(fields);
    for kind in [
        sentence::AshtechKind::Att,
        sentence::AshtechKind::ThreeDf,
        sentence::AshtechKind::At2,
    ] {
        if let Ok(a) = sentence::ashtech::parse_att(kind, fields) {
            check_sentence(&Sentence::Ashtech(a));
        }
    }
}

/// Real sentences to draw lines from: the vectors and a few lines of each NBP1406 log.
pub fn dictionary() -> &'static [(Input, Vec<u8>)] {
    static DICT: std::sync::OnceLock<Vec<(Input, Vec<u8>)>> = std::sync::OnceLock::new();
    DICT.get_or_init(|| {
        let mut d = Vec::new();
        let tsv = include_str!("../../tests/data/sentences.tsv");
        for row in tsv.lines().filter(|l| !l.starts_with('#') && !l.is_empty()) {
            let mut cols = row.split('\t');
            let (Some(line), Some(role)) = (cols.next(), cols.next()) else {
                continue;
            };
            let input = if role == "gyro" {
                Input::Gyro
            } else {
                Input::Attitude
            };
            d.push((input, line.as_bytes().to_vec()));
        }
        for (input, log) in [
            (
                Input::Gyro,
                include_str!("../../tests/data/nbp1406/NBP1406_gyr1-2014-08-01"),
            ),
            (
                Input::Attitude,
                include_str!("../../tests/data/nbp1406/NBP1406_s330-2014-08-01"),
            ),
            (
                Input::Attitude,
                include_str!("../../tests/data/nbp1406/NBP1406_seap-2014-08-01"),
            ),
        ] {
            for l in log.lines().step_by(97).take(24) {
                if let Some((_, s)) = l.split_once(' ') {
                    d.push((input, s.as_bytes().to_vec()));
                }
            }
        }
        d
    })
}

/// Mutates a line: flip, delete, insert, duplicate a field, truncate; then maybe fixes the
/// checksum so that the mutated line gets past it.
fn mutate(line: &mut Vec<u8>, b: &mut Bytes) {
    let op = b.u8();
    let at = if line.is_empty() {
        0
    } else {
        usize::from(b.u8()) % line.len()
    };
    let v = b.u8();
    match op % 8 {
        0 => {}
        1 => {
            if let Some(c) = line.get_mut(at) {
                *c ^= v;
            }
        }
        2 => {
            if at < line.len() {
                line.remove(at);
            }
        }
        3 => line.insert(at, v),
        4 => line.truncate(at),
        5 => {
            // A field replaced by a number of another shape.
            let repl: &[u8] = match v % 8 {
                0 => b"",
                1 => b"360",
                2 => b"360.0000001",
                3 => b"-0.0",
                4 => b"1e308",
                5 => b"NaN",
                6 => b"359.9999999",
                _ => b"99999999999999999999",
            };
            let start = line[..at]
                .iter()
                .rposition(|&c| c == b',')
                .map_or(at, |p| p + 1);
            let end = line[at..]
                .iter()
                .position(|&c| c == b',' || c == b'*')
                .map_or(line.len(), |p| at + p);
            if start <= end {
                line.splice(start..end, repl.iter().copied());
            }
        }
        6 => line.extend_from_slice(b",,,,"),
        _ => line.extend_from_within(at..),
    }
    if v & 0x80 != 0 {
        // Fix the checksum: recompute it over whatever is before the last '*'.
        if let Some(star) = line.iter().rposition(|&c| c == b'*') {
            line.truncate(star);
        }
        push_checksum(line);
    }
}

/// The configuration: byte by byte, choices that keep it valid (what `Config::parse` accepts)
/// but move it far from the defaults, so that steps close and fits happen within few events.
pub fn config(b: &mut Bytes) -> Config {
    let mut cfg = Config::default();
    let f = b.u8();
    let g = b.u8();
    let h = b.u8();
    let k = b.u8();
    let c = &mut cfg.correction;
    c.max_correction = [10.0, 0.5, 3.0, 45.0][usize::from(f & 3)];
    c.step = dur([60, 1, 5, 900][usize::from((f >> 2) & 3)]);
    c.gap_step = dur([900, 1, 60, 5][usize::from((f >> 4) & 3)]);
    c.min_pairs = [10, 1, 2, 30][usize::from(f >> 6)];
    c.model = [
        ModelForm::Auto,
        ModelForm::Cos,
        ModelForm::Sin,
        ModelForm::Auto,
    ][usize::from(g & 3)];
    let theta = |v: u8, max: f64| match v % 4 {
        0 => None,
        1 => Some(max),
        2 => Some(-max),
        _ => Some((f64::from(v) - 128.0) / 128.0 * max),
    };
    c.theta_m = theta(h, c.max_correction);
    c.theta_i = theta(h.rotate_right(3), c.max_correction);
    c.estimator = if g & 4 == 0 {
        EstimatorKind::Paper
    } else {
        EstimatorKind::Offset
    };
    c.apply_speed_error = g & 8 != 0;
    c.lag = match (g >> 4) & 3 {
        0 => Lag::Auto,
        1 => Lag::Fixed(0.0),
        2 => Lag::Fixed(-c.lag_max.as_secs_f64()),
        _ => Lag::Fixed(0.8),
    };
    c.coverage_steps = usize::from(g >> 6) + 1;
    c.coverage = [45.0, 90.0, 1.0, 10.0][usize::from(k & 3)];
    c.fit_window = dur([86_400, 60, 3600, 1][usize::from((k >> 2) & 3)]);
    c.gps_window = dur([60, 1, 5, 600][usize::from((k >> 4) & 3)]);
    c.restart_gap = dur([300, 2, 30, 86_400][usize::from((k >> 6) & 3)]);
    c.change_steps = usize::from(h % 6) + 1;
    c.change_threshold = [0.75, 0.01, 5.0][usize::from(h % 3)];
    cfg.attitude[0].format = [
        AttitudeFormat::Auto,
        AttitudeFormat::Ashtech,
        AttitudeFormat::Posmv,
        AttitudeFormat::Seapath,
        AttitudeFormat::Hdt,
        AttitudeFormat::Auto,
        AttitudeFormat::Auto,
        AttitudeFormat::Auto,
    ][usize::from(k % 8)];
    cfg.attitude[0].allow_missing_checksum = h & 0x40 != 0;
    cfg.gyro[0].allow_missing_checksum = h & 0x20 != 0;
    cfg.policy.startup = if f & 0x80 != 0 && g & 0x80 != 0 {
        StartupPolicy::Silent
    } else {
        StartupPolicy::PassThrough
    };
    let s = &mut cfg.screening;
    s.outlier = [3.0, 0.05, 180.0][usize::from(k % 3)];
    s.outlier_window = [31, 3, 1001][usize::from(g % 3)];
    s.max_turn_rate = [3.0, 0.01, 1000.0][usize::from(f % 3)];
    s.max_gyro_gap = dur([2, 1, 3600][usize::from(h % 3)]);
    cfg
}

fn dur(s: u64) -> gyrofix::config::Dur {
    gyrofix::config::Dur(Duration::from_secs(s))
}

/// One attitude record of the given family for heading `h` (one line, or two for Seapath),
/// written into `line` and handed to `each` line by line; `q` spoils its quality figures.
fn attitude_line(
    line: &mut Vec<u8>,
    family: u8,
    h: f64,
    q: u8,
    t: Micros,
    mut each: impl FnMut(&[u8]),
) {
    let tod = (t.rem_euclid(86_400_000_000)) as f64 * 1e-6;
    let bad = q % 8 == 7;
    match family % 5 {
        0 => nmea(
            line,
            format_args!(
                "PASHR,ATT,{tod:.3},{h:.4},0.50,-1.20,{},{},{}",
                if bad { "0.0500" } else { "0.0020" },
                if q % 8 == 6 { "0.9000" } else { "0.0150" },
                u8::from(q % 8 == 5)
            ),
        ),
        1 => {
            let hh = (tod / 3600.0) as u32;
            let mm = ((tod / 60.0) as u32) % 60;
            let ss = tod % 60.0;
            nmea(
                line,
                format_args!(
                    "PASHR,{hh:02}{mm:02}{ss:06.3},{h:.2},T,-1.63,1.51,0.14,0.020,0.020,{},2,1",
                    if bad { "0.500" } else { "0.012" }
                ),
            )
        }
        2 => {
            nmea(
                line,
                format_args!("PSXN,20,0,0,{},0", if bad { 2 } else { q % 2 }),
            );
            each(line);
            nmea(line, format_args!("PSXN,23,0.58,-1.09,{h:.2},0.78"));
        }
        3 => nmea(line, format_args!("GPHDT,{h:.3},T")),
        _ => nmea(
            line,
            format_args!(
                "GPPAT,{tod:.2},2200.11,S,01756.36,W,10.0,{h:.4},0.5,-1.2,0.0020,0.0150,{}",
                u8::from(bad)
            ),
        ),
    }
    each(line);
}

/// Heading from 16 fuzz bits, with the edges that break heading code made likely.
fn heading_of(v: u16) -> f64 {
    match v % 16 {
        0 => 0.0,
        1 => 359.999,
        2 => 360.0,
        3 => 179.995,
        4 => 0.004,
        _ => f64::from(v) / 65536.0 * 360.0,
    }
}

/// Times are kept to the years 0000–9999 that a raw log's timestamp can say.
const T_MIN: Micros = -62_000_000_000_000_000;
const T_MAX: Micros = 253_000_000_000_000_000;

/// The most lines one engine input feeds the engine, give or take the rest of the last record
/// (each gyro or attitude line counts; clock steps and state round trips do not): about 25
/// minutes of bursts (two or three lines a second) or 50 of a GPS gap. Enough: [`config`] offers
/// steps of 1 or 5 s closed on 1 or 2 pairs, with which fits, gaps and the estimator happen
/// within a hundred or two lines, and the seeds still reach every source of correction. It was
/// 20 000; an execution is mostly the engine's work per line, so the budget sets the speed of
/// the target.
pub const EVENT_BUDGET: u32 = 3_000;

/// Engine target. Bytes 0–3: the configuration ([`config`]). Then events until the bytes run out,
/// each an op byte and its arguments:
/// - 0: a line from the [`dictionary`], mutated (and maybe re-checksummed), after a delta of
///   -3.3..+3.3 s;
/// - 1: a gyro HDT or THS with a fuzzed heading, decimals and talker;
/// - 2: an attitude record of a fuzzed family, heading = last gyro + a fuzzed a-ghdg, quality;
/// - 3: a burst: `n` seconds of a 1 Hz gyro and a 1 Hz attitude receiver on one course with one
///   a-ghdg (which may be far beyond `max_correction`), turning at a fuzzed rate: what makes good
///   steps, fits, gaps and the estimator happen;
/// - 4: a clock step of -2^31..2^31 ms (a day back or forward is in range), with the op's high
///   bit also the daemon's `#GYROFIX,CLOCKSTEP` marker for it on the gyro input;
/// - 5: raw fuzz bytes as a line on either input;
/// - 6: a GPS gap: the gyro alone for `n` seconds on a fuzzed course change;
/// - 7: `Engine::state` saved and restored into a fresh engine, which carries on.
///
/// The whole input is capped at [`EVENT_BUDGET`] lines fed to the engine, so that executions
/// stay fast: the rest of a longer input is ignored. Every returned [`Corrected`] is checked
/// with [`check_corrected`]; so is the status at the end.
pub fn engine(data: &[u8]) {
    engine_run(data);
}

/// [`engine`], telling how many corrected headings came from each source (gps, estimator,
/// model, none): the seeds must reach them all.
pub fn engine_run(data: &[u8]) -> [u64; 4] {
    let mut sources = [0u64; 4];
    let mut b = Bytes::new(data);
    let cfg = config(&mut b);
    let mut e = Engine::new(&cfg.engine_params());
    let mut t: Micros = 1_406_851_200_000_000; // 2014-08-01
    let mut gyro_h = 218.5f64;
    let mut budget = EVENT_BUDGET;
    let dict = dictionary();
    // Every line the harness makes is written here, so that no event allocates.
    let mut line = Vec::with_capacity(128);

    let mut feed = |e: &mut Engine, t: Micros, input: Input, line: &[u8], budget: &mut u32| {
        *budget = budget.saturating_sub(1);
        if let Some(c) = e.handle(t, input, line) {
            check_corrected(&cfg, &c);
            sources[c.source as usize] += 1;
            assert_eq!(c.t, t, "{c:?}");
        }
    };
    let step = |t: &mut Micros, d: i64| *t = t.saturating_add(d).clamp(T_MIN, T_MAX);

    while !b.is_empty() && budget > 0 {
        let op = b.u8();
        match op % 8 {
            0 => {
                let (input, dict_line) = &dict[usize::from(b.u16()) % dict.len()];
                line.clear();
                line.extend_from_slice(dict_line);
                mutate(&mut line, &mut b);
                step(&mut t, i64::from(b.i16()) * 100);
                let input = if op & 0x80 != 0 { flip(*input) } else { *input };
                feed(&mut e, t, input, &line, &mut budget);
            }
            1 => {
                gyro_h = heading_of(b.u16());
                let flags = b.u8();
                let dec = usize::from(flags % 5);
                let talker = ["HE", "GP", "IN", "he", "PX", "00"][usize::from(flags >> 5) % 6];
                if flags & 0x10 != 0 {
                    let mode = ["A", "E", "M", "S", "V"][usize::from(flags >> 2) % 5];
                    nmea(&mut line, format_args!("{talker}THS,{gyro_h:.dec$},{mode}"));
                } else {
                    nmea(&mut line, format_args!("{talker}HDT,{gyro_h:.dec$},T"));
                }
                step(&mut t, i64::from(b.i16()) * 1000);
                feed(&mut e, t, Input::Gyro, &line, &mut budget);
            }
            2 => {
                let fam = b.u8();
                let a = f64::from(b.i16()) / 100.0;
                let q = b.u8();
                step(&mut t, i64::from(b.i16()) * 1000);
                let h = (gyro_h + a).rem_euclid(360.0);
                attitude_line(&mut line, fam, h, q, t, |l| {
                    feed(&mut e, t, Input::Attitude, l, &mut budget)
                });
            }
            3 => {
                let course = heading_of(b.u16());
                let a = f64::from(b.i16()) / 1000.0; // ±32.8°
                let secs = u32::from(b.u16()) % 3600 + 1;
                let fam = b.u8();
                let q = b.u8();
                let turn = f64::from(b.i16()) / 32768.0 * 5.0; // deg/s
                for i in 0..secs {
                    if budget == 0 {
                        break;
                    }
                    step(&mut t, 1_000_000);
                    let s = f64::from(i);
                    let truth = (course + turn * s + 0.5 * (s * 0.6).sin()).rem_euclid(360.0);
                    gyro_h = (truth - a).rem_euclid(360.0);
                    nmea(&mut line, format_args!("HEHDT,{gyro_h:.2},T"));
                    feed(&mut e, t, Input::Gyro, &line, &mut budget);
                    // A bad record every now and then, as q says.
                    let qi = if i % 16 == u32::from(q % 16) { q } else { 0 };
                    let ta = t + 300_000;
                    attitude_line(&mut line, fam, truth, qi, ta, |l| {
                        feed(&mut e, ta, Input::Attitude, l, &mut budget)
                    });
                }
            }
            4 => {
                let d = i64::from(b.i32()) * 1000;
                step(&mut t, d);
                // The op's high bit: the daemon noticed the step and marked it in the gyro log.
                if op & 0x80 != 0 {
                    sentence::marker::push_clock_step(&mut line, d as f64 * 1e-6);
                    feed(&mut e, t, Input::Gyro, &line, &mut budget);
                }
            }
            5 => {
                let n = usize::from(b.u8());
                let line = b.take(n);
                let input = if op & 0x80 != 0 {
                    Input::Gyro
                } else {
                    Input::Attitude
                };
                step(&mut t, i64::from(b.i16()) * 1000);
                feed(&mut e, t, input, line, &mut budget);
            }
            6 => {
                let secs = u32::from(b.u16()) % 7200 + 1;
                let target = heading_of(b.u16());
                let from = gyro_h;
                for i in 0..secs {
                    if budget == 0 {
                        break;
                    }
                    step(&mut t, 1_000_000);
                    let frac = (f64::from(i) / 60.0).min(1.0);
                    let d = (target - from + 540.0).rem_euclid(360.0) - 180.0;
                    gyro_h = (from + d * frac).rem_euclid(360.0);
                    nmea(&mut line, format_args!("HEHDT,{gyro_h:.2},T"));
                    feed(&mut e, t, Input::Gyro, &line, &mut budget);
                }
            }
            _ => {
                let state = e.state(t);
                let mut fresh = Engine::new(&cfg.engine_params());
                // A state that the engine itself saved must restore (or be refused cleanly).
                if fresh.restore(&state).is_ok() {
                    e = fresh;
                }
            }
        }
    }
    e.finish();
    let st = e.status();
    if let Some(c) = st.correction {
        assert!(
            c.is_finite() && c.abs() <= cfg.correction.max_correction,
            "{st:?}"
        );
    }
    if let Some(u) = st.uncertainty {
        assert!(!u.is_nan(), "{st:?}");
    }
    for v in [st.theta_m, st.theta_i].into_iter().flatten() {
        assert!(v.is_finite(), "{st:?}");
    }
    sources
}

fn flip(i: Input) -> Input {
    match i {
        Input::Gyro => Input::Attitude,
        Input::Attitude => Input::Gyro,
    }
}

/// Writes an engine input that drives a realistic sequence: used to make the seed corpus.
pub struct EngineSeed(pub Vec<u8>);

impl EngineSeed {
    pub fn new(config: [u8; 4]) -> Self {
        EngineSeed(config.to_vec())
    }
    pub fn dict_line(&mut self, idx: u16, mutation: [u8; 3], dt_100ms: i16) -> &mut Self {
        self.0.push(0);
        self.0.extend_from_slice(&idx.to_le_bytes());
        self.0.extend_from_slice(&mutation);
        self.0.extend_from_slice(&dt_100ms.to_le_bytes());
        self
    }
    pub fn burst(&mut self, course: u16, aghdg_mdeg: i16, secs: u16, fam: u8, q: u8) -> &mut Self {
        self.0.push(3);
        self.0.extend_from_slice(&course.to_le_bytes());
        self.0.extend_from_slice(&aghdg_mdeg.to_le_bytes());
        self.0.extend_from_slice(&secs.to_le_bytes());
        self.0.extend_from_slice(&[fam, q, 0, 0]);
        self
    }
    pub fn clock(&mut self, ms: i32) -> &mut Self {
        self.0.push(4);
        self.0.extend_from_slice(&ms.to_le_bytes());
        self
    }
    pub fn gap(&mut self, secs: u16, to: u16) -> &mut Self {
        self.0.push(6);
        self.0.extend_from_slice(&secs.to_le_bytes());
        self.0.extend_from_slice(&to.to_le_bytes());
        self
    }
    pub fn save_restore(&mut self) -> &mut Self {
        self.0.push(7);
        self
    }
}
