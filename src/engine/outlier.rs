//! The outlier reference: what a new a-ghdg is judged against. GPS compasses that resolve the
//! wrong carrier-phase ambiguity report a heading degrees off and flag it good, so a pair is
//! accepted only near the median of the recently accepted ones; a new level that persists
//! (another gyro switched in) is adopted after [`OUTLIER_HOLD`].

use super::robust::RecentRing;
use super::tally::Tally;
use crate::time::{Micros, MICROS_PER_SEC};

/// Candidates the outlier median needs before it can judge.
const OUTLIER_MIN: usize = 5;
/// How long every candidate may disagree with the accepted a-ghdg before their new level is
/// taken as real (another gyro switched in, its settings changed) rather than an ambiguity error
/// that claims to be good. Shorter runs are rejected whatever their length in records.
pub(super) const OUTLIER_HOLD: Micros = 120 * MICROS_PER_SEC;
/// The accepted a-ghdg stop being the outlier reference this long after the last of them: after
/// a gap the ship may be on a heading where the curve differs by more than `outlier`.
const REFERENCE_AGE: Micros = 300 * MICROS_PER_SEC;

pub(super) struct OutlierRef {
    /// Every a-ghdg that reached the outlier test: the reference until enough are accepted.
    candidates: RecentRing,
    /// The accepted a-ghdg: the outlier reference. Not the candidates: a run of ambiguity errors
    /// longer than half their window would otherwise become the median and be accepted.
    reference: RecentRing,
    /// When the current run of outliers began.
    since: Option<Micros>,
    /// Values either median needs: [`OUTLIER_MIN`], or the whole window when that is smaller.
    min: usize,
}

impl OutlierRef {
    /// Medians over the last `window` values.
    pub(super) fn new(window: usize) -> Self {
        OutlierRef {
            candidates: RecentRing::new(window),
            reference: RecentRing::new(window),
            since: None,
            min: OUTLIER_MIN.min(window),
        }
    }

    /// The median an a-ghdg at `t` is judged against: of the accepted ones while they are
    /// recent (the newest good pair at `last_pair`) and enough, else of all candidates (at the
    /// start, after a gap or a new level).
    pub(super) fn median_at(&self, t: Micros, last_pair: Option<Micros>) -> Option<f64> {
        let recent = last_pair.is_some_and(|lp| t - lp <= REFERENCE_AGE && t >= lp);
        if recent && self.reference.len() >= self.min {
            self.reference.median()
        } else {
            self.candidates.median()
        }
    }

    /// Judges the a-ghdg `a` of a pair at `t` against the reference, `limit` degrees either
    /// way; counts in `tally` why it is refused. Whether it is accepted (and now part of the
    /// reference).
    pub(super) fn judge(
        &mut self,
        t: Micros,
        a: f64,
        last_pair: Option<Micros>,
        limit: f64,
        tally: &mut Tally,
    ) -> bool {
        self.candidates.push(a);
        if self.candidates.len() < self.min {
            tally.reject("warming up");
            return false;
        }
        let med = self.median_at(t, last_pair).unwrap_or(a);
        if (a - med).abs() > limit {
            let since = *self.since.get_or_insert(t);
            if t - since < OUTLIER_HOLD {
                tally.reject("outlier");
                return false;
            }
            // Disagreeing for that long is a new level: judged against the candidates again.
            tally.reject("a-ghdg level change");
            self.reference.clear();
            self.since = None;
            let med = self.candidates.median().unwrap_or(a);
            if (a - med).abs() > limit {
                tally.reject("outlier");
                return false;
            }
        }
        self.since = None;
        self.reference.push(a);
        true
    }

    /// Ends the current run of outliers (the clock stepped: its start no longer compares).
    pub(super) fn end_run(&mut self) {
        self.since = None;
    }

    /// Forgets every value: after a gyro restart the new curve may sit anywhere, and the
    /// a-ghdg seen before the cut judge nothing after it.
    pub(super) fn clear(&mut self) {
        self.candidates.clear();
        self.reference.clear();
        self.since = None;
    }
}
