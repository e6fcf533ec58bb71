//! Screening of GPS attitude records on their own quality figures, before pairing: the Ashtech
//! reset flag and mrms/brms, POS MV heading standard deviation, aiding and IMU status, the
//! Seapath heading quality of the latest `$PSXN,20`, a THS in dead reckoning (mode E), and
//! pitch/roll limits. (The outlier screen against the recent median needs the gyro, so it
//! happens after pairing, in the engine.)

use super::params::{AttitudeFormat, Screening};
use crate::sentence::{SeapathQuality, Sentence, ThsMode};

/// Set of reasons a record failed; a record can fail several at once and each is counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reasons(u16);

const NAMES: [&str; 10] = [
    "reacquisition flag",
    "mrms",
    "brms",
    "heading accuracy",
    "aiding",
    "heading quality",
    "pitch",
    "roll",
    "estimated heading",
    "imu status",
];

impl Reasons {
    pub const FLAG: Reasons = Reasons(1);
    pub const MRMS: Reasons = Reasons(2);
    pub const BRMS: Reasons = Reasons(4);
    pub const HEADING_SD: Reasons = Reasons(8);
    pub const AIDING: Reasons = Reasons(16);
    pub const SEAPATH_QUALITY: Reasons = Reasons(32);
    pub const PITCH: Reasons = Reasons(64);
    pub const ROLL: Reasons = Reasons(128);
    pub const ESTIMATED: Reasons = Reasons(256);
    pub const IMU: Reasons = Reasons(512);

    fn add(&mut self, r: Reasons) {
        self.0 |= r.0;
    }

    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    pub fn contains(&self, r: Reasons) -> bool {
        self.0 & r.0 == r.0
    }

    /// The names of the reasons, as used in counters and `tests/data/sentences.tsv`.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        NAMES
            .iter()
            .enumerate()
            .filter(move |(i, _)| self.0 & (1 << i) != 0)
            .map(|(_, n)| *n)
    }
}

/// The family an attitude record belongs to. When one input carries several (a Seapath sends
/// `$PSXN,23` and `$INHDT` with the same heading), the family with quality figures wins.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum AttitudeFamily {
    Hdt = 0,
    Seapath = 1,
    Ashtech = 2,
    PosMv = 3,
}

impl AttitudeFamily {
    /// Every family, in the order of their values.
    pub const ALL: [AttitudeFamily; 4] = [
        AttitudeFamily::Hdt,
        AttitudeFamily::Seapath,
        AttitudeFamily::Ashtech,
        AttitudeFamily::PosMv,
    ];

    /// Higher is preferred.
    pub fn priority(&self) -> u8 {
        match self {
            AttitudeFamily::Hdt => 0,
            AttitudeFamily::Seapath => 1,
            AttitudeFamily::Ashtech | AttitudeFamily::PosMv => 2,
        }
    }

    /// Whether an input configured for `format` takes this family.
    pub fn allowed(&self, format: AttitudeFormat) -> bool {
        matches!(
            (format, self),
            (AttitudeFormat::Auto, _)
                | (AttitudeFormat::Ashtech, AttitudeFamily::Ashtech)
                | (AttitudeFormat::Posmv, AttitudeFamily::PosMv)
                | (
                    AttitudeFormat::Seapath,
                    AttitudeFamily::Seapath | AttitudeFamily::Hdt
                )
                | (AttitudeFormat::Hdt, AttitudeFamily::Hdt)
        )
    }
}

/// An attitude record's heading and family, if the sentence is one.
pub fn attitude_heading(s: &Sentence) -> Option<(f64, AttitudeFamily)> {
    match s {
        Sentence::Ashtech(a) => Some((a.heading, AttitudeFamily::Ashtech)),
        Sentence::PosMv(p) => Some((p.heading, AttitudeFamily::PosMv)),
        Sentence::SeapathAttitude(p) => Some((p.heading, AttitudeFamily::Seapath)),
        Sentence::Hdt { heading, .. } | Sentence::Ths { heading, .. } => {
            Some((*heading, AttitudeFamily::Hdt))
        }
        _ => None,
    }
}

/// Whether the Seapath quality gate applies to this record: Seapath `$PSXN,23` and the plain
/// HDT/THS of the same input.
pub fn quality_gated(s: &Sentence) -> bool {
    matches!(
        s,
        Sentence::SeapathAttitude(_) | Sentence::Hdt { .. } | Sentence::Ths { .. }
    )
}

fn over(v: Option<f64>, max: f64) -> bool {
    v.is_some_and(|v| v.is_nan() || v.abs() > max)
}

/// A quality figure over its limit or missing: a record that leaves its RMS empty gives no
/// reason to trust it (as a POS MV without its heading SD). An infinite limit checks nothing,
/// for a receiver that never fills them in.
fn rms_fails(v: Option<f64>, max: f64) -> bool {
    max != f64::INFINITY && v.is_none_or(|v| v.is_nan() || v.abs() > max)
}

/// Checks a record's own quality figures. `gate` is the latest Seapath quality record still
/// young enough to apply; it gates Seapath `$PSXN,23` and the plain HDT of the same input.
pub fn screen(s: &Sentence, cfg: &Screening, gate: Option<&SeapathQuality>) -> Reasons {
    let mut r = Reasons::default();
    let (pitch, roll) = match s {
        Sentence::Ashtech(a) => {
            if a.flag != 0 {
                r.add(Reasons::FLAG);
            }
            if rms_fails(a.mrms, cfg.mrms_max) {
                r.add(Reasons::MRMS);
            }
            if rms_fails(a.brms, cfg.brms_max) {
                r.add(Reasons::BRMS);
            }
            (a.pitch, a.roll)
        }
        Sentence::PosMv(p) => {
            // A POS MV that gives no heading standard deviation gives no reason to trust it.
            if p.heading_sd
                .is_none_or(|sd| sd.is_nan() || sd > cfg.heading_sd_max)
            {
                r.add(Reasons::HEADING_SD);
            }
            if cfg.aiding_min > 0 && p.aiding.is_none_or(|a| a < cfg.aiding_min) {
                r.add(Reasons::AIDING);
            }
            if !cfg.imu_ok.is_empty() && p.imu.is_none_or(|s| !cfg.imu_ok.contains(&s)) {
                r.add(Reasons::IMU);
            }
            (p.pitch, p.roll)
        }
        Sentence::SeapathAttitude(p) => (p.pitch, p.roll),
        // A GPS compass's THS in mode E is its dead reckoning (it lost the GPS and coasts on
        // its own rate sensor): a heading from the gyro's side of the comparison, not a GPS
        // reference to correct the gyro with. (From the gyro, mode E is usable and flagged.)
        Sentence::Ths {
            mode: ThsMode::Estimated,
            ..
        } => {
            r.add(Reasons::ESTIMATED);
            (None, None)
        }
        _ => (None, None),
    };
    if quality_gated(s) {
        if let Some(q) = gate {
            if q.heading > cfg.seapath_quality_max {
                r.add(Reasons::SEAPATH_QUALITY);
            }
        }
    }
    if over(pitch, cfg.pitch_max) {
        r.add(Reasons::PITCH);
    }
    if over(roll, cfg.roll_max) {
        r.add(Reasons::ROLL);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sentence::{parse, ParseOptions};

    fn reasons(line: &[u8], cfg: &Screening) -> Reasons {
        screen(&parse(line, ParseOptions::default()).unwrap(), cfg, None)
    }

    /// The ProFlex 800 manual's two-antenna record (sentences.tsv) leaves roll empty and is
    /// good; the same record with its RMS figures empty has nothing to be trusted on.
    #[test]
    fn empty_rms_figures_fail_their_limits_and_an_empty_roll_does_not() {
        let cfg = Screening::default();
        assert!(reasons(
            b"$PASHR,ATT,310080.0,248.57,+04.22,,0.0027,0.0000,0*2B",
            &cfg
        )
        .is_empty());
        let r = reasons(b"$PASHR,ATT,310080.0,248.57,+04.22,,,,0*2E", &cfg);
        assert!(r.contains(Reasons::MRMS) && r.contains(Reasons::BRMS));
        assert_eq!(r.names().collect::<Vec<_>>(), ["mrms", "brms"]);
        let r = reasons(b"$PASHR,ATT,310080.0,248.57,+04.22,,0.0027,,0*35", &cfg);
        assert!(!r.contains(Reasons::MRMS) && r.contains(Reasons::BRMS));
    }

    #[test]
    fn an_infinite_rms_limit_checks_nothing() {
        let cfg = Screening {
            mrms_max: f64::INFINITY,
            brms_max: f64::INFINITY,
            ..Screening::default()
        };
        assert!(reasons(b"$PASHR,ATT,310080.0,248.57,+04.22,,,,0*2E", &cfg).is_empty());
        let flagged = reasons(b"$PASHR,ATT,310080.0,248.57,+04.22,,,,1*2F", &cfg);
        assert_eq!(flagged.names().collect::<Vec<_>>(), ["reacquisition flag"]);
    }
}
