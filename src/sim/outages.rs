//! The GPS attitude receiver's coverage: when it gives good records, when it sends records
//! flagged bad (resolving its ambiguities again), and when it is silent.
//!
//! The paper (§2, §5) gives three figures for a typical 24 h at 68°S: 29 gaps of over a minute in
//! the records "irrespective of quality", 6 of them over ten minutes, and only 43 % of 15-minute
//! intervals with acceptable data. Gaps alone cannot make the last figure (29 gaps of a few
//! minutes spoil far fewer than 57 % of the intervals), and outages spread evenly over the day
//! would leave good data in most intervals. So the long silences sit in *bad spells*: hours in
//! which the receiver sends flagged records while it tries to resolve its ambiguities, drops out
//! again (most of the medium gaps fall here), and comes back flagged. Between the spells it is
//! mostly good, with isolated short dropouts and losses of lock.
//!
//! The process is drawn a day at a time, as a shuffled deck: each 24-h block from the start of
//! the run holds exactly
//!
//! | what | per day | silence | flagged records after it |
//! | --- | --- | --- | --- |
//! | bad spell: one long silence | 6 | 11–40 min | 23–33 min |
//! | ... and medium silences inside spells | 18 (spread at random over the 6) | 65 s–9.5 min, log-uniform | 23–33 min each |
//! | isolated medium silence | 5 | 65 s–9.5 min, log-uniform | 0.5–5 min |
//! | short dropout | 24 | 3–50 s | 2–20 s |
//! | lock lost without a silence | 8 | none | 2–12 min |
//!
//! The spells (about 2.5 h each) and the isolated outages come in random order, with good periods
//! between them that split the rest of the day at random (uniform spacings, at least 10 s each).
//! The silences' ranges keep clear of the 1-min and 10-min thresholds by more than a record period
//! at 2 Hz, and every silence is followed by flagged records, so every 24-h block has exactly 29
//! gaps of over a minute and 6 of over ten. The flagged durations were tuned so that the mean share
//! of good 15-min intervals is 43 % (43.2 % over 200 simulated days, sd 2.3 points from day to day;
//! good records 31 % of the time). With faults off the flagged records are not sent, so the
//! receiver is silent through the whole spell; `Truth::gps_available` does not change.
//!
//! The deck is a fixed-size array, refilled in place each day: constant memory. A second receiver
//! ([`Outages::for_unit`]) draws its own deck: the same figures, its gaps at other times.

use super::rng::{Rng, Stream};
use crate::time::{Micros, MICROS_PER_DAY, MICROS_PER_SEC};

/// What the receiver does at an instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpsState {
    /// Ambiguities fixed: good records.
    Good,
    /// Records flagged bad (flag 1, high baseline RMS): reacquiring.
    Flagged,
    /// No records (or, for some silences, records with empty fields).
    Silent,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Span {
    pub t0: Micros,
    pub t1: Micros,
    pub state: GpsState,
    /// A silence during which the receiver sends empty records rather than nothing.
    pub empty_records: bool,
}

const EMPTY: Span = Span {
    t0: 0,
    t1: 0,
    state: GpsState::Good,
    empty_records: false,
};

/// The day's deck, in seconds.
const LONG: usize = 6;
const LONG_SILENCE: (f64, f64) = (660.0, 2400.0);
const MEDIUM: usize = 23;
/// Of the medium silences, how many fall inside the long outages' bad spells.
const MEDIUM_IN_SPELLS: usize = 18;
const MEDIUM_SILENCE: (f64, f64) = (65.0, 570.0);
/// Flagged records after each silence inside a spell.
const SPELL_FLAGGED: (f64, f64) = (1380.0, 1980.0);
/// Reacquisition after an isolated medium silence.
const MEDIUM_FLAGGED: (f64, f64) = (30.0, 300.0);
const SHORT: usize = 24;
const SHORT_SILENCE: (f64, f64) = (3.0, 50.0);
const SHORT_FLAGGED: (f64, f64) = (2.0, 20.0);
/// Lock lost without a silence.
const FLAGGED_ONLY: usize = 8;
const FLAGGED_ONLY_S: (f64, f64) = (120.0, 720.0);
/// Items between good periods: the spells and the isolated outages.
const ITEMS: usize = LONG + (MEDIUM - MEDIUM_IN_SPELLS) + SHORT + FLAGGED_ONLY;
const SPANS: usize = 2 * (LONG + MEDIUM + SHORT) + FLAGGED_ONLY + ITEMS + 1;
const MIN_GOOD_S: f64 = 10.0;
/// Share of silences filled with empty records (when faults are on).
const EMPTY_SHARE: f64 = 0.3;
/// Reacquisition after the power comes back.
pub const REACQUIRE_AFTER_POWER: Micros = 8 * 60 * MICROS_PER_SEC;

/// One item of the deck: a bad spell, or an isolated outage.
#[derive(Clone, Copy, Debug, Default)]
struct Item {
    /// Index of the spell, if this is one.
    spell: Option<usize>,
    silence: f64,
    flagged: f64,
}

/// The coverage process.
#[derive(Clone, Debug)]
pub struct Outages {
    rng: Rng,
    start: Micros,
    block: i64,
    spans: Box<[Span; SPANS]>,
    len: usize,
    idx: usize,
    prev: Span,
    /// All instruments off, then the receiver reacquires.
    power_cut: Option<(Micros, Micros)>,
}

impl Outages {
    pub fn new(seed: u64, start: Micros, power_cut: Option<(Micros, Micros)>) -> Outages {
        Outages::for_unit(seed, 0, start, power_cut)
    }

    /// The coverage of receiver `unit` (0: the primary, as [`Outages::new`]): the same deck, drawn
    /// from a stream of its own, so its gaps fall elsewhere. The power cut is the ship's.
    pub fn for_unit(
        seed: u64,
        unit: usize,
        start: Micros,
        power_cut: Option<(Micros, Micros)>,
    ) -> Outages {
        let mut o = Outages {
            rng: Rng::for_unit(seed, Stream::Outages, unit),
            start,
            block: -1,
            spans: Box::new([EMPTY; SPANS]),
            len: 0,
            idx: 0,
            prev: Span {
                t0: i64::MIN,
                t1: start,
                state: GpsState::Good,
                empty_records: false,
            },
            power_cut,
        };
        o.fill_next_block();
        o
    }

    fn push_span(&mut self, t: &mut Micros, secs: f64, state: GpsState, empty: bool) {
        let d = (secs * 1000.0).round() as Micros * 1000;
        if d > 0 && self.len < SPANS {
            self.spans[self.len] = Span {
                t0: *t,
                t1: *t + d,
                state,
                empty_records: empty,
            };
            *t += d;
            self.len += 1;
        }
    }

    fn fill_next_block(&mut self) {
        self.block += 1;
        let t0 = self.start + self.block * MICROS_PER_DAY;
        let r = &mut self.rng;
        // The spells: each long silence with some of the medium ones, in random order, each
        // silence followed by flagged records. (silence, flagged) per part.
        let mut spells = [[(0.0f64, 0.0f64); MEDIUM_IN_SPELLS + 1]; LONG];
        let mut parts = [1usize; LONG];
        for _ in 0..MEDIUM_IN_SPELLS {
            parts[r.below(LONG as u64) as usize] += 1;
        }
        for (spell, &np) in spells.iter_mut().zip(&parts) {
            let long_at = r.below(np as u64) as usize;
            for (i, p) in spell.iter_mut().enumerate().take(np) {
                let s = if i == long_at {
                    r.range(LONG_SILENCE.0, LONG_SILENCE.1)
                } else {
                    r.log_range(MEDIUM_SILENCE.0, MEDIUM_SILENCE.1)
                };
                *p = (s, r.range(SPELL_FLAGGED.0, SPELL_FLAGGED.1));
            }
        }
        // The items between good periods: spells and isolated outages.
        let mut items = [Item::default(); ITEMS];
        let mut n = 0;
        for k in 0..LONG {
            items[n] = Item {
                spell: Some(k),
                silence: 0.0,
                flagged: 0.0,
            };
            n += 1;
        }
        for _ in 0..MEDIUM - MEDIUM_IN_SPELLS {
            items[n] = Item {
                spell: None,
                silence: r.log_range(MEDIUM_SILENCE.0, MEDIUM_SILENCE.1),
                flagged: r.range(MEDIUM_FLAGGED.0, MEDIUM_FLAGGED.1),
            };
            n += 1;
        }
        for _ in 0..SHORT {
            items[n] = Item {
                spell: None,
                silence: r.range(SHORT_SILENCE.0, SHORT_SILENCE.1),
                flagged: r.range(SHORT_FLAGGED.0, SHORT_FLAGGED.1),
            };
            n += 1;
        }
        for _ in 0..FLAGGED_ONLY {
            items[n] = Item {
                spell: None,
                silence: 0.0,
                flagged: r.range(FLAGGED_ONLY_S.0, FLAGGED_ONLY_S.1),
            };
            n += 1;
        }
        for i in (1..n).rev() {
            let j = r.below(i as u64 + 1) as usize;
            items.swap(i, j);
        }
        let silent: f64 = items[..n].iter().map(|it| it.silence).sum::<f64>()
            + spells.iter().flatten().map(|p| p.0).sum::<f64>();
        let flagged: f64 = items[..n].iter().map(|it| it.flagged).sum::<f64>()
            + spells.iter().flatten().map(|p| p.1).sum::<f64>();
        // The good periods split what is left, uniformly at random (at least MIN_GOOD_S each).
        let day = MICROS_PER_DAY as f64 / 1e6;
        let room = day - MIN_GOOD_S * n as f64 - silent;
        // If a day's outages leave no room (they do not with these ranges: the mean is 17 h of
        // 24, the sd under 1 h), shorten the flagged periods, never the silences.
        let squeeze = if flagged > room { room / flagged } else { 1.0 };
        let spare = (room - flagged * squeeze).max(0.0);
        let mut w = [0.0f64; ITEMS];
        for x in w.iter_mut().take(n) {
            *x = r.exp1();
        }
        let wsum: f64 = w[..n].iter().sum();
        let mut empty = [false; LONG + MEDIUM + SHORT];
        for e in empty.iter_mut() {
            *e = r.chance(EMPTY_SHARE);
        }
        self.len = 0;
        let mut t = t0;
        let mut e = 0;
        for i in 0..n {
            let it = items[i];
            self.push_span(
                &mut t,
                MIN_GOOD_S + spare * w[i] / wsum,
                GpsState::Good,
                false,
            );
            let list: &[(f64, f64)] = match it.spell {
                Some(k) => &spells[k][..parts[k]],
                None => &[(it.silence, it.flagged)],
            };
            for &(s, f) in list {
                if s > 0.0 {
                    self.push_span(&mut t, s, GpsState::Silent, empty[e]);
                    e += 1;
                }
                self.push_span(&mut t, f * squeeze, GpsState::Flagged, false);
            }
        }
        // Whatever rounding left over goes to the last span, so that blocks tile exactly.
        self.spans[self.len - 1].t1 = t0 + MICROS_PER_DAY;
        self.idx = 0;
    }

    fn span_at(&mut self, t: Micros) -> Span {
        while t >= self.spans[self.idx].t1 {
            self.prev = self.spans[self.idx];
            self.idx += 1;
            if self.idx == self.len {
                self.fill_next_block();
            }
        }
        let s = self.spans[self.idx];
        if t < s.t0 {
            self.prev
        } else {
            s
        }
    }

    /// The receiver's state at `t`, and whether a silence is filled with empty records. Times
    /// may go back a little (a latency) from the latest asked for.
    pub fn at(&mut self, t: Micros) -> (GpsState, bool) {
        if let Some((c0, c1)) = self.power_cut {
            if t >= c0 && t < c1 {
                return (GpsState::Silent, false);
            }
            if t >= c1 && t < c1 + REACQUIRE_AFTER_POWER {
                return (GpsState::Flagged, false);
            }
        }
        let s = self.span_at(t);
        (s.state, s.empty_records && s.state == GpsState::Silent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::coverage::CoverageMeter;

    /// Coverage of `days` days sampled at 2 Hz, one stats per day.
    fn days(seed: u64, days: i64) -> Vec<crate::sim::coverage::CoverageStats> {
        let mut o = Outages::new(seed, 0, None);
        let mut out = vec![];
        for d in 0..days {
            let t0 = d * MICROS_PER_DAY;
            let mut m = CoverageMeter::new(t0, 120);
            let mut t = t0;
            while t < t0 + MICROS_PER_DAY {
                let (s, _) = o.at(t);
                if s != GpsState::Silent {
                    m.record(t, s == GpsState::Good);
                }
                t += MICROS_PER_SEC / 2;
            }
            out.push(m.finish(t0 + MICROS_PER_DAY));
        }
        out
    }

    #[test]
    fn blocks_tile_the_time_line() {
        let mut o = Outages::new(3, 1000, None);
        let mut last_end = 1000;
        for _ in 0..3 {
            for i in 0..o.len {
                assert_eq!(o.spans[i].t0, last_end);
                assert!(o.spans[i].t1 > o.spans[i].t0);
                last_end = o.spans[i].t1;
            }
            o.fill_next_block();
        }
    }

    /// Every day has exactly the paper's 29 and 6 gaps (a gap can be lost only where it spans
    /// midnight of the measuring window, which the deck never does as each block starts good).
    #[test]
    fn every_day_has_29_gaps_over_a_minute_and_6_over_ten() {
        for seed in 0..4 {
            for st in days(seed, 5) {
                assert_eq!(st.gaps_over_1min, 29, "seed {seed}: {st}");
                assert_eq!(st.gaps_over_10min, 6, "seed {seed}: {st}");
            }
        }
    }

    /// Mean share of good 15-min intervals over 200 simulated days: 43 % ± 1 (the standard error
    /// of that mean is about 0.3 %); single days spread by a few percent.
    #[test]
    fn good_interval_share_is_43_percent_on_average() {
        let stats: Vec<_> = (0..8).flat_map(|seed| days(100 + seed, 25)).collect();
        let all: Vec<f64> = stats.iter().map(|s| s.good_fraction()).collect();
        let time_good = stats
            .iter()
            .map(|s| s.good_records as f64 / 172_800.0)
            .sum::<f64>()
            / stats.len() as f64;
        eprintln!("good time {:.1} %", 100.0 * time_good);
        let n = all.len() as f64;
        let mean = all.iter().sum::<f64>() / n;
        let sd = (all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let min = all.iter().cloned().fold(1.0, f64::min);
        let max = all.iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "good intervals: mean {:.2} %, sd {:.2} %, range {:.1}–{:.1} %",
            100.0 * mean,
            100.0 * sd,
            100.0 * min,
            100.0 * max
        );
        assert!((mean - 0.43).abs() < 0.01, "mean {mean}");
        assert!(sd < 0.05, "sd {sd}");
    }

    /// The second receiver: the same figures, its gaps at other times.
    #[test]
    fn a_second_receiver_has_the_same_figures_and_other_gaps() {
        let (mut a, mut b) = (Outages::new(7, 0, None), Outages::for_unit(7, 1, 0, None));
        let mut m = CoverageMeter::new(0, 120);
        let (mut only_a, mut only_b) = (0, 0);
        let mut t = 0;
        while t < MICROS_PER_DAY {
            let (sa, sb) = (a.at(t).0, b.at(t).0);
            if sb != GpsState::Silent {
                m.record(t, sb == GpsState::Good);
            }
            only_a += (sa == GpsState::Good && sb != GpsState::Good) as u32;
            only_b += (sb == GpsState::Good && sa != GpsState::Good) as u32;
            t += MICROS_PER_SEC / 2;
        }
        let st = m.finish(MICROS_PER_DAY);
        assert_eq!((st.gaps_over_1min, st.gaps_over_10min), (29, 6), "{st}");
        // Each good for hours when the other is not (2 Hz samples).
        assert!(only_a > 7200 && only_b > 7200, "{only_a} {only_b}");
    }

    #[test]
    fn power_cut_silences_then_flags() {
        let s = MICROS_PER_SEC;
        let mut o = Outages::new(1, 0, Some((100 * s, 200 * s)));
        assert_eq!(o.at(150 * s).0, GpsState::Silent);
        assert_eq!(o.at(250 * s).0, GpsState::Flagged);
        assert_eq!(
            o.at(200 * s + REACQUIRE_AFTER_POWER - 1).0,
            GpsState::Flagged
        );
    }

    #[test]
    fn looking_back_a_little_is_answered() {
        let mut o = Outages::new(5, 0, None);
        let step = 1800 * MICROS_PER_SEC;
        for k in 1..48 {
            let t = k * step;
            let _ = o.at(t);
            let back = o.at(t - MICROS_PER_SEC / 5);
            let mut fresh = Outages::new(5, 0, None);
            assert_eq!(fresh.at(t - MICROS_PER_SEC / 5), back);
        }
    }
}
