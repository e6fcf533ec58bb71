//! The demo's scorer: pairs every corrected sentence the daemon sends with the truth of the gyro
//! line it answers, whichever gyro that was, and scores it; with two gyros it also measures how
//! the output was carried through the primary's failure (sentences, switches, gaps, steps).
//!
//! **Pairing.** The feeder hands over the truth of every well-formed gyro line before it sends
//! the line ([`Pairing::line`]). The daemon's tap says, for each sentence, the stamp of the gyro
//! line it answers and that line's heading ([`Corrected::t`], [`Corrected::gyro_heading`]); the
//! sentence is the line of the gyro whose pending truth has that time (within
//! [`MATCH_WINDOW`]: the simulated clock stamps a line at its arrival exactly, the live one
//! within moments) and that heading. The two gyros send at the same instants, within 2 ms,
//! but about 1° apart, so the heading tells them apart. With one gyro this is the pairing in
//! order of the one-gyro demo, sentence for sentence.
//!
//! **Missing.** A line of the gyro the output follows that got no sentence is missing (the
//! demo's check); a line of another gyro is not followed, which is the fleet's rule, not a
//! fault: it is counted, not refused.
//!
//! **A switch** is a sentence from another gyro than the one before. A switch within
//! `stale_after` of the first sentence is the start (the fleet's own rule: a preferred gyro
//! heard at the start takes over at once) and is not counted. At each switch the output's step
//! beyond the ship's own turn is `|Δ sent − Δ true heading|` between the two sentences.

use crate::angle::wrap180;
use crate::engine::{Corrected, Source};
use crate::sim::score::{ErrorStats, Score, Scorer};
use crate::sim::Truth;
use crate::time::Micros;
use std::collections::VecDeque;

/// How far a sentence's stamp may be from its gyro line's arrival in the simulator: less than
/// half the 5 Hz gyro's period, so that one gyro's lines are never confused.
pub const MATCH_WINDOW: Micros = 80_000;
/// How close the tap's gyro heading must be to the line's (both are the printed value).
const HEADING_MATCH: f64 = 0.0005;

/// A change of the gyro the output follows, as the sentences show it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchSeen {
    /// The first sentence from the new gyro.
    pub t: Micros,
    pub from: usize,
    pub to: usize,
    /// Time since the sentence before, seconds.
    pub gap_s: f64,
    /// `|Δ sent − Δ true heading|` across the switch, degrees: what the switch added.
    pub step_deg: f64,
}

/// How the output was carried through the primary gyro's failure, and its switches.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Failover {
    /// The failure `[off, on)`, if there is one.
    pub window: Option<(Micros, Micros)>,
    /// Sentences inside the failure, by the gyro they answer.
    pub during_by_gyro: Vec<u64>,
    /// The corrected heading's error inside the failure.
    pub during: ErrorStats,
    /// Switches after the start, in order.
    pub switches: Vec<SwitchSeen>,
    /// Sentences by the gyro they answer, over the whole survey.
    pub by_gyro: Vec<u64>,
    /// Longest time between two sentences, seconds: at a switch, and anywhere else.
    pub longest_gap_at_switch_s: f64,
    pub longest_gap_elsewhere_s: f64,
    /// Well-formed lines of a gyro the output did not follow, by gyro.
    pub not_followed: Vec<u64>,
}

impl Failover {
    /// Sentences inside the failure.
    pub fn during_total(&self) -> u64 {
        self.during_by_gyro.iter().sum()
    }

    /// The largest step beyond the ship's turn at any switch, degrees.
    pub fn largest_step_deg(&self) -> f64 {
        self.switches.iter().map(|s| s.step_deg).fold(0.0, f64::max)
    }
}

/// What the pairing found.
#[derive(Clone, Debug)]
pub struct Paired {
    pub score: Score,
    /// Sentences received.
    pub outputs: u64,
    /// Sentences that would not parse, had no tap entry or no gyro line waiting for them, or
    /// whose wire heading disagrees with the tap.
    pub unmatched: u64,
    /// Well-formed lines of the gyro followed that got no sentence.
    pub missing: u64,
    pub failover: Failover,
}

/// The last sentence scored: its truth, the gyro it answered and the heading sent.
#[derive(Clone, Copy, Debug)]
struct Last {
    gyro: usize,
    t: Micros,
    sent: f64,
    true_heading: f64,
}

/// See the [module docs](self).
pub struct Pairing {
    /// Each gyro's well-formed lines not yet answered, in time order.
    pending: Vec<VecDeque<Truth>>,
    scorer: Scorer,
    during: Scorer,
    stale_after: Micros,
    first: Option<Micros>,
    last: Option<Last>,
    outputs: u64,
    unmatched: u64,
    missing: u64,
    failover: Failover,
}

impl Pairing {
    /// For `gyros` gyros, the primary failing over `window`, and the fleet's `stale_after`.
    pub fn new(gyros: usize, window: Option<(Micros, Micros)>, stale_after: Micros) -> Pairing {
        let n = gyros.max(1);
        Pairing {
            pending: vec![VecDeque::new(); n],
            scorer: Scorer::new(),
            during: Scorer::new(),
            stale_after,
            first: None,
            last: None,
            outputs: 0,
            unmatched: 0,
            missing: 0,
            failover: Failover {
                window,
                during_by_gyro: vec![0; n],
                by_gyro: vec![0; n],
                not_followed: vec![0; n],
                ..Failover::default()
            },
        }
    }

    /// Gyro `unit` is about to send a well-formed line whose truth is `truth`.
    pub fn line(&mut self, unit: usize, truth: Truth) {
        if let Some(q) = self.pending.get_mut(unit) {
            q.push_back(truth);
        }
    }

    /// A sentence came out: `wire` is its heading as sent (`None`: it did not parse), `tapped`
    /// the daemon's tap of it.
    pub fn sentence(&mut self, wire: Option<f64>, tapped: Option<Corrected>) {
        self.outputs += 1;
        let (Some(h), Some(c)) = (wire, tapped) else {
            self.unmatched += 1;
            return;
        };
        if crate::angle::diff(c.corrected_heading, h).abs() > 0.006 {
            self.unmatched += 1;
        }
        let Some((g, i)) = self.find(&c) else {
            self.unmatched += 1;
            return;
        };
        // Lines older than the one answered got no sentence: missing if they are the followed
        // gyro's (it answers now and answered last), else not followed.
        let followed = |k: usize, last: &Option<Last>| k == g && last.is_none_or(|l| l.gyro == g);
        for k in 0..self.pending.len() {
            let stale = if k == g {
                i
            } else {
                let q = &self.pending[k];
                q.iter()
                    .position(|t| t.t >= c.t - MATCH_WINDOW)
                    .unwrap_or(q.len())
            };
            let dropped = self.pending[k].drain(..stale).count() as u64;
            if followed(k, &self.last) {
                self.missing += dropped;
            } else {
                self.failover.not_followed[k] += dropped;
            }
        }
        let truth = self.pending[g].pop_front().expect("found above");
        self.score(g, &truth, h, c.source, c.uncertainty);
    }

    /// The gyro, and the place in its queue, of the line `c` answers.
    fn find(&self, c: &Corrected) -> Option<(usize, usize)> {
        let mut found = None;
        for (g, q) in self.pending.iter().enumerate() {
            let hit = q
                .iter()
                .enumerate()
                .skip_while(|(_, t)| t.t < c.t - MATCH_WINDOW)
                .take_while(|(_, t)| t.t <= c.t + MATCH_WINDOW)
                .find(|(_, t)| wrap180(t.gyro_heading - c.gyro_heading).abs() < HEADING_MATCH);
            if let Some((i, _)) = hit {
                // Both gyros could read the same: the one the output followed last.
                let last = self.last.map(|l| l.gyro);
                if found.is_none() || last == Some(g) {
                    found = Some((g, i));
                }
            }
        }
        found
    }

    fn score(&mut self, g: usize, truth: &Truth, sent: f64, source: Source, sigma: f64) {
        self.scorer.add_with_sigma(truth, sent, source, sigma);
        let f = &mut self.failover;
        f.by_gyro[g] += 1;
        if let Some((off, on)) = f.window {
            if (off..on).contains(&truth.t) {
                f.during_by_gyro[g] += 1;
                self.during.add(truth, sent, source);
            }
        }
        let first = *self.first.get_or_insert(truth.t);
        if let Some(l) = self.last {
            let gap_s = (truth.t - l.t) as f64 / 1e6;
            if l.gyro != g {
                let step =
                    wrap180(wrap180(sent - l.sent) - wrap180(truth.true_heading - l.true_heading));
                f.longest_gap_at_switch_s = f.longest_gap_at_switch_s.max(gap_s);
                if truth.t - first > self.stale_after {
                    f.switches.push(SwitchSeen {
                        t: truth.t,
                        from: l.gyro,
                        to: g,
                        gap_s,
                        step_deg: step.abs(),
                    });
                }
            } else {
                f.longest_gap_elsewhere_s = f.longest_gap_elsewhere_s.max(gap_s);
            }
        }
        self.last = Some(Last {
            gyro: g,
            t: truth.t,
            sent,
            true_heading: truth.true_heading,
        });
    }

    /// The end: lines still waiting are the followed gyro's missing ones, or not followed.
    pub fn finish(mut self) -> Paired {
        let last = self.last.map(|l| l.gyro);
        for (k, q) in self.pending.iter().enumerate() {
            let n = q.len() as u64;
            if last.is_none_or(|l| l == k) {
                self.missing += n;
            } else {
                self.failover.not_followed[k] += n;
            }
        }
        self.failover.during = self.during.score().corrected;
        Paired {
            score: self.scorer.score(),
            outputs: self.outputs,
            unmatched: self.unmatched,
            missing: self.missing,
            failover: self.failover,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sentence::{HeadingKind, Talker};

    fn truth(t: Micros, gyro: f64, truth: f64) -> Truth {
        Truth {
            t,
            true_heading: truth,
            gyro_heading: gyro,
            true_correction: wrap180(truth - gyro),
            gps_available: true,
            speed_kn: 10.0,
            latitude: -67.0,
        }
    }

    fn tap(t: Micros, gyro: f64, out: f64) -> Option<Corrected> {
        Some(Corrected {
            t,
            gyro_heading: gyro,
            correction: wrap180(out - gyro),
            corrected_heading: out,
            source: Source::Gps,
            uncertainty: 0.01,
            speed_error: None,
            lead: 0.0,
            gyro_kind: HeadingKind::Hdt,
            gyro_talker: Talker::HE,
        })
    }

    #[test]
    fn each_sentence_finds_its_own_gyro_s_line_and_a_switch_is_measured() {
        const S: Micros = 1_000_000;
        let mut p = Pairing::new(2, Some((10 * S, 20 * S)), 2 * S);
        // Gyro 0 reads 101.0, gyro 1 reads 100.0, the ship heads 100.5 turning 0.1°/s.
        let th = |t: Micros| 100.5 + 0.1 * (t / S) as f64;
        for k in 0..30 {
            let t = k * S;
            if !(10..20).contains(&k) {
                p.line(0, truth(t, 101.0 + 0.1 * k as f64, th(t)));
            }
            p.line(1, truth(t + 1500, 100.0 + 0.1 * k as f64, th(t)));
        }
        // The output follows gyro 0, gyro 1 from 12 s (stale after 2 s), gyro 0 again at 25.
        for k in 0..30 {
            let t = k * S;
            let (g, at) = match k {
                0..=9 | 25.. => (0, t),
                12..=24 => (1, t + 1500),
                _ => continue,
            };
            let gh = if g == 0 { 101.0 } else { 100.0 } + 0.1 * k as f64;
            // Sent: the truth, plus 0.03° from gyro 1.
            let out = th(t) + if g == 1 { 0.03 } else { 0.0 };
            p.sentence(Some(out), tap(at, gh, out));
        }
        let r = p.finish();
        assert_eq!((r.outputs, r.unmatched, r.missing), (28, 0, 0));
        let f = &r.failover;
        assert_eq!(f.by_gyro, vec![10 + 5, 13]);
        assert_eq!(f.during_by_gyro, vec![0, 8]);
        // Gyro 1's lines 0..=11 and 25..=29, and gyro 0's 20..=24, were not followed.
        assert_eq!(f.not_followed, vec![5, 12 + 5]);
        assert_eq!(f.switches.len(), 2);
        assert_eq!((f.switches[0].from, f.switches[0].to), (0, 1));
        assert!((f.switches[0].gap_s - 3.0015).abs() < 1e-9);
        assert!((f.largest_step_deg() - 0.03).abs() < 1e-9, "{f:?}");
        assert!((f.during.rms_deg - 0.03).abs() < 1e-9);
        assert!((f.longest_gap_at_switch_s - 3.0015).abs() < 1e-9);
        assert!((f.longest_gap_elsewhere_s - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_line_of_the_gyro_followed_without_a_sentence_is_missing() {
        let mut p = Pairing::new(1, None, 2_000_000);
        for k in 0..5 {
            p.line(0, truth(k * 200_000, 10.0, 11.0));
        }
        for k in [0, 1, 3] {
            p.sentence(Some(11.0), tap(k * 200_000, 10.0, 11.0));
        }
        // One the tap never saw, and one from no line at all.
        p.sentence(None, None);
        p.sentence(Some(11.0), tap(9_000_000, 10.0, 11.0));
        let r = p.finish();
        assert_eq!((r.outputs, r.unmatched, r.missing), (5, 2, 2));
        assert_eq!(r.score.corrected.n, 3);
        assert!(r.failover.switches.is_empty());
    }
}
