//! NMEA 0183 sentence parsing: the framer that turns a byte stream into candidate sentences,
//! checksum handling, one module per sentence family, and the formatter for what we emit.
//!
//! Everything here is pure and never panics on any input. `parse` takes one sentence (from `$`
//! up to, not including, CR/LF) and tells what it is, or why it cannot be used.

pub mod ashtech;
pub mod checksum;
pub mod format;
pub mod framer;
pub mod hdt;
pub mod position;
pub mod posmv;
pub mod seapath;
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

/// Ashtech attitude (`$PASHR,ATT` / `$PASHR,3DF` / `$PASHR,AT2` / `$GPPAT`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AshtechAttitude {
    pub kind: AshtechKind,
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

/// Seapath `$PSXN,23,roll,pitch,heading,heave`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeapathAttitude {
    pub roll: Option<f64>,
    pub pitch: Option<f64>,
    pub heading: f64,
    pub heave: Option<f64>,
}

/// What GGA, RMC and VTG tell about the ship's position and motion; fields a sentence does not
/// carry (or carries empty, or flags void) are `None`.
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
    /// GGA, RMC or VTG.
    Navigation(Navigation),
    /// A well-formed sentence that carries no true heading (HDG, HDM, ROT, ZDA, `$PASHR,POS`,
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
pub fn parse(line: &[u8], opts: ParseOptions) -> Result<Sentence, Reject> {
    let _ = (line, opts);
    unimplemented!("sentence::parse")
}
