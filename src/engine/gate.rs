//! The quality gate over the attitude input: which family of records is in use when one input
//! carries several, and the Seapath quality report (`$PSXN,20`) that gates its headings. A
//! receiver's own screening figures are in [`screen`](super::screen); this is the state that
//! lasts between records.

use super::screen::{quality_gated, AttitudeFamily};
use crate::sentence::{SeapathQuality, Sentence};
use crate::time::{Micros, MICROS_PER_SEC};

/// How long a higher-quality attitude family seen on the input suppresses lower ones.
const FAMILY_HOLD: Micros = 5 * MICROS_PER_SEC;

pub(super) struct QualityGate {
    /// The latest quality report and when it came.
    report: Option<(Micros, SeapathQuality)>,
    /// Whether the attitude input has reported its quality since the start.
    seen: bool,
    /// When each family was last seen, by [`AttitudeFamily`] index.
    family_seen: [Option<Micros>; 4],
    /// How long a report gates the headings.
    age: Micros,
}

impl QualityGate {
    /// A gate whose reports hold for `age`.
    pub(super) fn new(age: Micros) -> Self {
        QualityGate {
            report: None,
            seen: false,
            family_seen: [None; 4],
            age,
        }
    }

    /// The receiver reported its heading quality at `t`.
    pub(super) fn report(&mut self, t: Micros, q: SeapathQuality) {
        self.report = Some((t, q));
        self.seen = true;
    }

    /// Notes a record of `family` at `t`; whether a family of higher priority was seen within
    /// [`FAMILY_HOLD`], which this record then gives way to.
    pub(super) fn superseded(&mut self, t: Micros, family: AttitudeFamily) -> bool {
        self.family_seen[family as usize] = Some(t);
        self.family_seen.iter().enumerate().any(|(i, seen)| {
            let other = AttitudeFamily::ALL[i];
            other.priority() > family.priority()
                && seen.is_some_and(|st| t - st <= FAMILY_HOLD && t >= st)
        })
    }

    /// The quality report still in force at `t`.
    pub(super) fn current(&self, t: Micros) -> Option<SeapathQuality> {
        self.report
            .filter(|(gt, _)| t - *gt <= self.age && t >= *gt)
            .map(|g| g.1)
    }

    /// Whether `s` must be refused as "quality stale": the receiver reports its heading
    /// quality, and no report is in force (`current` is `None`). A receiver that has stopped
    /// reporting (or whose last report is from before a clock step) is one whose quality is no
    /// longer known: its last word may have been "invalid". Without any report, as from a plain
    /// GPS compass, there is only the screening.
    pub(super) fn stale(&self, current: Option<SeapathQuality>, s: &Sentence) -> bool {
        current.is_none() && self.seen && quality_gated(s)
    }

    /// Forgets the reports and families seen (the clock stepped); that the input reports its
    /// quality is still known.
    pub(super) fn clear(&mut self) {
        self.report = None;
        self.family_seen = [None; 4];
    }
}
