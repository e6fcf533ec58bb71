//! Notices an attitude line that keeps delivering while the engine uses none of it.
//!
//! The GPS can be present on the wire and still be of no use: a receiver reacquiring for an hour
//! (every `$PASHR,ATT` flagged), a Seapath that stopped sending its `$PSXN,20` quality (every
//! heading "quality stale"), the wrong `attitude.format`, thresholds set too tight, a port that
//! carries only GGA. The correction then quietly comes from the estimator and the model, and the
//! only trace is in the reject counters of the status line. This is the operator's warning: once,
//! when no pair has been accepted for `attitude.unused_warning` while attitude lines kept coming,
//! naming what happened to them; and once when pairs are accepted again. Only while the gyro
//! sends: without it nothing could pair, and the stopped output is reported already.
//!
//! Pure: the engine task passes in the monotonic time and the engine's counters every tick.

use crate::engine::Stats;
use std::collections::BTreeMap;
use std::time::Duration;
use tokio::time::Instant;

/// What the watch has to say, at most once per stretch without accepted pairs.
#[derive(Debug, PartialEq)]
pub enum Notice {
    /// For `quiet`, `lines` attitude lines came and no pair was accepted; what became of them,
    /// most first (reject reasons, pair rejections and `ignored` lines, which carry no heading).
    Unused {
        quiet: Duration,
        lines: u64,
        /// Of the lines, the records with a heading that passed every screen (they then did not
        /// pair, for the pair reasons among `reasons`).
        records: u64,
        reasons: Vec<(&'static str, u64)>,
    },
    /// Pairs are accepted again, after `after` without.
    Used { after: Duration },
}

impl Notice {
    /// `reasons` as `quality stale 2990, brms 10`; with none, what that means.
    pub fn reasons_text(records: u64, reasons: &[(&'static str, u64)]) -> String {
        if reasons.is_empty() {
            return if records == 0 {
                "no heading in them (navigation sentences only?)".into()
            } else {
                "none rejected, none paired yet".into()
            };
        }
        let v: Vec<String> = reasons.iter().map(|(r, n)| format!("{r} {n}")).collect();
        v.join(", ")
    }
}

pub struct AttitudeWatch {
    after: Duration,
    /// Start of the stretch without accepted pairs.
    since: Instant,
    /// The engine's counters then: every figure of a notice is a difference from these.
    start: Stats,
    warned: bool,
}

impl AttitudeWatch {
    /// Warns after `after` without an accepted pair; the stretch starts now.
    pub fn new(after: Duration, now: Instant, stats: &Stats) -> AttitudeWatch {
        AttitudeWatch {
            after,
            since: now,
            start: stats.clone(),
            warned: false,
        }
    }

    fn restart(&mut self, now: Instant, stats: &Stats) {
        *self = AttitudeWatch::new(self.after, now, stats);
    }

    /// Called every tick with the engine's counters.
    pub fn check(&mut self, now: Instant, stats: &Stats) -> Option<Notice> {
        if stats.pairs_accepted != self.start.pairs_accepted {
            let quiet = now.saturating_duration_since(self.since);
            let notice = self.warned.then_some(Notice::Used { after: quiet });
            self.restart(now, stats);
            return notice;
        }
        let lines = stats
            .attitude_lines
            .saturating_sub(self.start.attitude_lines);
        if lines == 0 {
            // Nothing has arrived since the last pair: the stretch starts with the first line
            // (at start-up, or after the line fell silent, which the input reports itself).
            self.since = now;
            return None;
        }
        let quiet = now.saturating_duration_since(self.since);
        // Without gyro sentences nothing could pair, and the output has stopped anyway (which
        // is said): the attitude is not what to look at.
        let gyro = stats.gyro_accepted > self.start.gyro_accepted;
        if self.warned || quiet < self.after || !gyro {
            return None;
        }
        self.warned = true;
        let before = not_gyro_lines(&self.start);
        let mut reasons: Vec<(&'static str, u64)> = not_gyro_lines(stats)
            .into_iter()
            .map(|(r, n)| (r, n.saturating_sub(before.get(r).copied().unwrap_or(0))))
            .filter(|&(_, n)| n > 0)
            .collect();
        let ignored = stats
            .attitude_ignored
            .saturating_sub(self.start.attitude_ignored);
        if ignored > 0 {
            reasons.push(("ignored", ignored));
        }
        // Most first; ties by name, as the counters are kept.
        reasons.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        Some(Notice::Unused {
            quiet,
            lines,
            records: stats
                .attitude_records
                .saturating_sub(self.start.attitude_records),
            reasons,
        })
    }
}

/// The reject counters less those about a gyro line itself: what happened to attitude lines,
/// records and pairs.
fn not_gyro_lines(stats: &Stats) -> BTreeMap<&'static str, u64> {
    stats
        .rejected
        .iter()
        .map(|(&r, &n)| {
            let gyro = stats.gyro_rejected.get(r).copied().unwrap_or(0);
            (r, n.saturating_sub(gyro))
        })
        .filter(|&(_, n)| n > 0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn engine_stats(accepted: u64, attitude_lines: u64, rejected: &[(&'static str, u64)]) -> Stats {
        // The gyro at twice the attitude's rate.
        Stats {
            pairs_accepted: accepted,
            attitude_lines,
            gyro_accepted: 2 * attitude_lines,
            rejected: rejected.iter().copied().collect(),
            ..Stats::default()
        }
    }

    const AFTER: Duration = Duration::from_secs(300);

    #[test]
    fn lines_unused_for_the_while_are_reported_once_then_their_return() {
        let t0 = Instant::now();
        let mut s = engine_stats(100, 500, &[]);
        let mut w = AttitudeWatch::new(AFTER, t0, &s);
        // Four minutes of flagged records: not yet.
        s = engine_stats(100, 2900, &[("reacquisition flag", 2400)]);
        assert_eq!(w.check(t0 + Duration::from_secs(240), &s), None);
        // Five: once, with what became of them.
        s = engine_stats(100, 3500, &[("reacquisition flag", 2990), ("turn rate", 3)]);
        s.attitude_ignored = 7;
        s.ignored = 7 + 500; // a gyro's ROT on the gyro input: not the attitude's
        s.attitude_records = 3; // the three that paired, and were rejected for the turn rate
        s.rejected.insert("checksum", 4);
        s.gyro_rejected.insert("checksum", 4); // the gyro's own: not the attitude's
        let n = w.check(t0 + Duration::from_secs(300), &s);
        assert_eq!(
            n,
            Some(Notice::Unused {
                quiet: AFTER,
                lines: 3000,
                records: 3,
                reasons: vec![
                    ("reacquisition flag", 2990),
                    ("ignored", 7),
                    ("turn rate", 3)
                ],
            })
        );
        assert_eq!(
            Notice::reasons_text(3, &[("reacquisition flag", 2990), ("ignored", 7)]),
            "reacquisition flag 2990, ignored 7"
        );
        assert_eq!(
            Notice::reasons_text(0, &[]),
            "no heading in them (navigation sentences only?)"
        );
        assert_eq!(
            Notice::reasons_text(5, &[]),
            "none rejected, none paired yet"
        );
        assert_eq!(w.check(t0 + Duration::from_secs(900), &s), None);
        // A pair accepted: said once, and the next stretch starts there.
        s.pairs_accepted = 101;
        let back = t0 + Duration::from_secs(1000);
        assert_eq!(
            w.check(back, &s),
            Some(Notice::Used {
                after: Duration::from_secs(1000)
            })
        );
        s.attitude_lines += 10;
        s.gyro_accepted += 20;
        assert_eq!(w.check(back + Duration::from_secs(299), &s), None);
        let n = w.check(back + Duration::from_secs(300), &s);
        assert!(matches!(n, Some(Notice::Unused { lines: 10, .. })), "{n:?}");
    }

    #[test]
    fn no_lines_or_pairs_accepted_in_time_say_nothing() {
        let t0 = Instant::now();
        let s = engine_stats(0, 0, &[]);
        let mut w = AttitudeWatch::new(AFTER, t0, &s);
        // No attitude line at all (none configured, or the line is silent, which the input
        // reports itself): nothing.
        assert_eq!(w.check(t0 + Duration::from_secs(3600), &s), None);
        // Then lines: the stretch starts with them, not an hour ago.
        let mut s = engine_stats(0, 10, &[]);
        assert_eq!(w.check(t0 + Duration::from_secs(3601), &s), None);
        s.attitude_lines = 3000;
        assert_eq!(w.check(t0 + Duration::from_secs(3600 + 299), &s), None);
        let n = w.check(t0 + Duration::from_secs(3600 + 300), &s);
        assert!(
            matches!(n, Some(Notice::Unused { lines: 3000, .. })),
            "{n:?}"
        );
        // Attitude lines but the gyro silent: nothing could pair, nothing said.
        let mut s = engine_stats(0, 10, &[]);
        let mut w = AttitudeWatch::new(AFTER, t0, &s);
        s.attitude_lines = 3000;
        assert_eq!(w.check(t0 + Duration::from_secs(600), &s), None);
        s.gyro_accepted += 1;
        assert!(w.check(t0 + Duration::from_secs(601), &s).is_some());
        // Pairs accepted all along: nothing, and no "used again" either.
        let mut s = engine_stats(0, 0, &[]);
        let mut w = AttitudeWatch::new(AFTER, t0, &s);
        for k in 1..100u64 {
            s.pairs_accepted = k;
            s.attitude_lines = 2 * k;
            assert_eq!(w.check(t0 + Duration::from_secs(10 * k), &s), None);
        }
    }
}
