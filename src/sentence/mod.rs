//! NMEA 0183 sentence parsing: the framer that turns a byte stream into candidate sentences,
//! checksum handling, one module per sentence family, and the formatter for what we emit.
//!
//! Everything here is pure and never panics on any input. `parse` takes one sentence (from `$`
//! up to, not including, CR/LF) and tells what it is, or why it cannot be used.

pub mod ashtech;
pub mod checksum;
mod field;
pub mod format;
pub mod framer;
pub mod hdt;
pub mod marker;
pub mod position;
pub mod posmv;
pub mod seapath;
pub mod tag_block;
pub mod ths;

/// The two-character talker of a `$ttSSS` sentence (`HE`, `GP`, `IN`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Talker(pub [u8; 2]);

impl Talker {
    pub const GP: Talker = Talker(*b"GP");
    pub const HE: Talker = Talker(*b"HE");

    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.0).unwrap_or("??")
    }

    /// Whether a sentence we emit may carry this talker: two ASCII uppercase letters or digits,
    /// not starting with `P` (which would make the sentence a proprietary one). The one rule
    /// [`format::format_heading`] applies and the configuration checks an output's talker by.
    pub fn is_emittable(&self) -> bool {
        self.0
            .iter()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit())
            && self.0[0] != b'P'
    }
}

/// THS mode indicator (field 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThsMode {
    /// A: autonomous.
    Autonomous,
    /// E: estimated (dead reckoning): usable, flagged.
    Estimated,
}

/// What the heading sentence we re-emit looks like.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadingKind {
    Hdt,
    Ths(ThsMode),
}

/// Which `$PASHR`-family layout an Ashtech attitude record came in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AshtechKind {
    Att,
    ThreeDf,
    At2,
    Pat,
}

/// The time a receiver stamped a record with, as it sent it: what the attitude receiver's own
/// latency is measured from (`engine/latency.rs`). Neither carries a date: the day or the week
/// is the receipt's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeTag {
    /// UTC seconds since midnight, fractional (up to 86 401 in a leap second): GGA, RMC, ZDA,
    /// GST, `$--PAT`, the POS MV `$PASHR`.
    Utc(f64),
    /// GPS seconds of the week, [0, 604 800]: Ashtech `$PASHR,ATT` / `3DF` / `AT2`. GPS time,
    /// which runs ahead of UTC by the leap seconds ([`crate::time::gps_utc_offset`]).
    GpsTow(f64),
}

/// Ashtech attitude (`$PASHR,ATT` / `$PASHR,3DF` / `$PASHR,AT2` / `$GPPAT`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AshtechAttitude {
    pub kind: AshtechKind,
    /// The record's time: the GPS time of week of ATT/3DF/AT2, PAT's UTC; `None` when the field
    /// is empty or not a time (the heading is used all the same).
    pub time_tag: Option<TimeTag>,
    pub heading: f64,
    pub pitch: Option<f64>,
    pub roll: Option<f64>,
    /// Measurement RMS error, metres.
    pub mrms: Option<f64>,
    /// Baseline RMS error, metres.
    pub brms: Option<f64>,
    /// Attitude reset flag: 0 good, otherwise reacquiring.
    pub flag: u8,
}

/// POS MV / OxTS / Trimble style `$PASHR,hhmmss.sss,heading,T,roll,pitch,heave,...`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PosMvAttitude {
    /// Seconds of the UTC day from field 1.
    pub time_of_day: f64,
    pub heading: f64,
    pub roll: Option<f64>,
    pub pitch: Option<f64>,
    pub heave: Option<f64>,
    pub roll_sd: Option<f64>,
    pub pitch_sd: Option<f64>,
    pub heading_sd: Option<f64>,
    /// GPS/GAMS aiding status (0 none, 1 GPS, 2 GAMS/RTK...).
    pub aiding: Option<u8>,
    /// IMU status flag.
    pub imu: Option<u8>,
}

/// Seapath `$PSXN,20,horiz,height,heading,rollpitch` quality (0 normal, 1 reduced, 2 invalid).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeapathQuality {
    pub horizontal: u8,
    pub height: u8,
    pub heading: u8,
    pub roll_pitch: u8,
}

impl SeapathQuality {
    /// What a `$PSXN,20` that could not be read ([`Reject::BadQuality`]) stands for: worse
    /// than invalid in every figure, so the headings it gates are rejected until a readable one.
    pub const UNREADABLE: SeapathQuality = SeapathQuality {
        horizontal: u8::MAX,
        height: u8::MAX,
        heading: u8::MAX,
        roll_pitch: u8::MAX,
    };
}

/// Seapath `$PSXN,23,roll,pitch,heading,heave`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeapathAttitude {
    pub roll: Option<f64>,
    pub pitch: Option<f64>,
    pub heading: f64,
    pub heave: Option<f64>,
}

/// What GGA, RMC and VTG tell about the ship's position and motion, and GGA, RMC, ZDA and GST
/// of the time; fields a sentence does not carry (or carries empty, or flags void) are `None`.
/// ZDA and GST carry nothing but their time.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Navigation {
    /// Degrees, north positive.
    pub latitude: Option<f64>,
    /// Degrees, east positive.
    pub longitude: Option<f64>,
    /// Speed over ground, knots.
    pub speed_kn: Option<f64>,
    /// Course over ground, degrees true.
    pub course: Option<f64>,
    /// The sentence's UTC time ([`TimeTag::Utc`]): not from a GGA without a fix nor a void
    /// RMC, whose receiver may not know the time yet.
    pub time_tag: Option<TimeTag>,
}

/// A sentence that parsed and passed its checksum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sentence {
    /// `$--HDT` heading true.
    Hdt {
        talker: Talker,
        heading: f64,
    },
    /// `$--THS` heading true with mode A or E (M, S, V are rejections).
    Ths {
        talker: Talker,
        heading: f64,
        mode: ThsMode,
    },
    Ashtech(AshtechAttitude),
    PosMv(PosMvAttitude),
    SeapathQuality(SeapathQuality),
    SeapathAttitude(SeapathAttitude),
    /// GGA, RMC, VTG, ZDA or GST.
    Navigation(Navigation),
    /// gyrofix's own raw-log marker: the PC's clock stepped forward by `seconds` just before
    /// the next line ([`marker`]).
    ClockStep {
        seconds: f64,
    },
    /// A well-formed sentence that carries no true heading (HDG, HDM, ROT, `$PASHR,POS`,
    /// `$PSXN,22`, unknown or proprietary types...): skipped without harm.
    Ignored,
}

/// Why a sentence cannot be used. `as_str` gives the names used in `tests/data/sentences.tsv`
/// and in the counters the daemon reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reject {
    /// Not `$`/`!` + address, non-printable bytes, or no fields.
    Malformed,
    /// `*hh` present and wrong (compared case-insensitively).
    Checksum,
    /// No `*hh` and the input does not allow that.
    MissingChecksum,
    /// The heading field is empty.
    EmptyHeading,
    /// An attitude record whose fields are all empty (no solution).
    EmptyFields,
    /// A number that does not parse, or a heading outside [0, 360].
    BadField,
    /// THS mode M.
    ManualMode,
    /// THS mode S.
    SimulatorMode,
    /// THS mode V or another unknown mode.
    NotValid,
    /// A Seapath `$PSXN,20` quality record whose figures cannot be read. Not a plain
    /// `BadField`: the engine takes it as a quality report it could not read, which gates the
    /// headings after it as an invalid one would (`SeapathQuality::UNREADABLE`).
    BadQuality,
}

impl Reject {
    pub fn as_str(&self) -> &'static str {
        match self {
            Reject::Malformed => "malformed",
            Reject::Checksum => "checksum",
            Reject::MissingChecksum => "missing checksum",
            Reject::EmptyHeading => "empty heading",
            Reject::EmptyFields => "empty fields",
            Reject::BadField => "bad field",
            Reject::ManualMode => "manual mode",
            Reject::SimulatorMode => "simulator mode",
            Reject::NotValid => "not valid",
            Reject::BadQuality => "bad quality record",
        }
    }
}

/// Per-input parsing options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParseOptions {
    /// Accept sentences that carry no `*hh` (some Ashtech units are set up that way).
    pub allow_missing_checksum: bool,
}

/// Parses one sentence: the bytes from `$` (or `!`) up to, not including, CR/LF. Trailing
/// whitespace is tolerated. Sentence types that gyrofix never uses are `Ok(Ignored)` without their
/// checksum being looked at (some proprietary gyro sentences compute it over the `$`, wrongly);
/// every type that gyrofix reads, or recognises as a heading it must not use (HDG, HDM), has its
/// checksum checked first.
///
/// In order:
/// 1. `Malformed`: no `$`/`!` first; a byte that is not printable ASCII; no `,` after the address;
///    an address that is not letters and digits, or is shorter than 5 (standard `ttSSS`) or 4
///    (proprietary `Pmmm...`). An address longer than 5 that is not proprietary is no type we
///    know: `Ignored` (`$HEHRC09476,-004*79`).
/// 2. Types we neither read nor recognise: `Ok(Ignored)`, checksum unread.
/// 3. Types we read or recognise (HDT, THS, HDG, HDM, ROT, GGA, RMC, VTG, ZDA, GST, PAT, `$PASHR`,
///    `$PSXN`): a `*` not followed by exactly two hex digits is `Malformed`; a wrong checksum
///    `Checksum`; none at all `MissingChecksum` unless [`ParseOptions::allow_missing_checksum`].
/// 4. HDG, HDM, ROT, `$PASHR` subtypes other than ATT/3DF/AT2 or a time (POS, LTN, ...) and
///    `$PSXN` other than 20 and 23: `Ok(Ignored)`.
/// 5. The sentence's own parser (see each module): `EmptyHeading`, `EmptyFields`, `BadField`,
///    `ManualMode`, `SimulatorMode`, `NotValid`, or `Malformed` for a record with too few fields.
///
/// A line starting with `#` is no sentence but one of gyrofix's own raw-log markers, read by
/// [`marker::parse`].
///
/// Headings come out in [0, 360) (360 is returned as 0). Never panics, never allocates.
///
/// The time tags (GGA, RMC, ZDA, GST, PAT, `$PASHR,ATT`) are read leniently: an empty one, or one
/// that is no time, is `time_tag: None`, never a rejection; the sentence is used for the rest.
pub fn parse(line: &[u8], opts: ParseOptions) -> Result<Sentence, Reject> {
    let line = checksum::trim_end(line);
    let rest = match line.split_first() {
        Some((b'$' | b'!', rest)) => rest,
        Some((b'#', _)) => return marker::parse(line),
        _ => return Err(Reject::Malformed),
    };
    // One pass over the bytes does the framing checks and the checksum: this is the hot path.
    let mut xor = 0u8;
    let mut i = 0;
    while i < rest.len() && rest[i].is_ascii_alphanumeric() {
        xor ^= rest[i];
        i += 1;
    }
    if rest.get(i) != Some(&b',') {
        return Err(Reject::Malformed);
    }
    let (address, comma) = (&rest[..i], i);
    let family = family(address)?;
    let Some((len, x)) = checksum::scan_body(&rest[i..]) else {
        return Err(Reject::Malformed);
    };
    xor ^= x;
    i += len;
    let (body, tail) = rest.split_at(i);
    if !tail.iter().all(|&b| checksum::is_printable(b)) {
        return Err(Reject::Malformed);
    }
    let Some(family) = family else {
        return Ok(Sentence::Ignored);
    };

    match tail {
        [] if opts.allow_missing_checksum => {}
        [] => return Err(Reject::MissingChecksum),
        [_star, hex @ ..] => match checksum::hex_pair(hex) {
            Some(cs) if cs == xor => {}
            Some(_) => return Err(Reject::Checksum),
            None => return Err(Reject::Malformed),
        },
    }

    let data = &body[comma + 1..];
    let talker = || Talker([address[0], address[1]]);
    match family {
        Family::Hdt => hdt::parse(data).map(|heading| Sentence::Hdt {
            talker: talker(),
            heading,
        }),
        Family::Ths => ths::parse(data).map(|(heading, mode)| Sentence::Ths {
            talker: talker(),
            heading,
            mode,
        }),
        Family::Pat => ashtech::parse_pat(data).map(Sentence::Ashtech),
        Family::Pashr => pashr(data),
        Family::Psxn => seapath::parse(data),
        Family::Gga => position::parse_gga(data).map(Sentence::Navigation),
        Family::Rmc => position::parse_rmc(data).map(Sentence::Navigation),
        Family::Vtg => position::parse_vtg(data).map(Sentence::Navigation),
        Family::Zda | Family::Gst => Ok(Sentence::Navigation(position::parse_time_only(data))),
        Family::NoTrueHeading => Ok(Sentence::Ignored),
    }
}

/// The sentence types whose checksum `parse` checks.
#[derive(Clone, Copy)]
enum Family {
    Hdt,
    Ths,
    Pat,
    Pashr,
    Psxn,
    Gga,
    Rmc,
    Vtg,
    /// Time and date, or the position's error statistics: read for their time only.
    Zda,
    Gst,
    /// Recognised, checked, and skipped: magnetic headings (HDG, HDM), rate of turn.
    NoTrueHeading,
}

/// `Ok(None)` for a well-formed address (letters and digits, checked by the caller) of a type we
/// do not use.
fn family(address: &[u8]) -> Result<Option<Family>, Reject> {
    if address.first() == Some(&b'P') {
        if address.len() < 4 {
            return Err(Reject::Malformed);
        }
        return Ok(match address {
            b"PASHR" => Some(Family::Pashr),
            b"PSXN" => Some(Family::Psxn),
            _ => None,
        });
    }
    if address.len() < 5 {
        return Err(Reject::Malformed);
    }
    if address.len() > 5 {
        return Ok(None);
    }
    Ok(match &address[2..] {
        b"HDT" => Some(Family::Hdt),
        b"THS" => Some(Family::Ths),
        b"PAT" => Some(Family::Pat),
        b"GGA" => Some(Family::Gga),
        b"RMC" => Some(Family::Rmc),
        b"VTG" => Some(Family::Vtg),
        b"ZDA" => Some(Family::Zda),
        b"GST" => Some(Family::Gst),
        b"HDG" | b"HDM" | b"ROT" => Some(Family::NoTrueHeading),
        _ => None,
    })
}

/// The two `$PASHR` families share an address; field 1 tells them apart.
fn pashr(data: &[u8]) -> Result<Sentence, Reject> {
    let subtype = data.split(|&b| b == b',').next().unwrap_or_default();
    let kind = match subtype {
        b"ATT" => AshtechKind::Att,
        b"3DF" => AshtechKind::ThreeDf,
        b"AT2" => AshtechKind::At2,
        t if posmv::is_time(t) => return posmv::parse(data).map(Sentence::PosMv),
        _ => return Ok(Sentence::Ignored),
    };
    ashtech::parse_att(kind, data).map(Sentence::Ashtech)
}

#[cfg(test)]
mod tests;
