//! Measuring GPS attitude coverage the way the paper reports it (§2, §5): gaps of over one and
//! over ten minutes between attitude records of any quality, and the share of 15-minute
//! intervals that hold acceptable data.
//!
//! An interval counts as good when it holds at least one minute's worth of good records
//! ([`CoverageMeter::new`] takes the count): enough for a robust mean, and robust to a stray good
//! record inside a long outage. Gaps are counted between records, so a gap cut by the start or
//! the end of the window is not counted. The meter is streaming: constant memory.

use crate::time::{Micros, MICROS_PER_SEC};

/// What a run's attitude records show.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoverageStats {
    /// Records with a heading, of any quality.
    pub records: u64,
    /// Records that pass the quality screen.
    pub good_records: u64,
    /// Gaps between consecutive records longer than one minute.
    pub gaps_over_1min: u32,
    /// ... of which longer than ten minutes.
    pub gaps_over_10min: u32,
    /// The longest gap, seconds.
    pub longest_gap_s: f64,
    /// 15-minute intervals in the window, and how many of them were good.
    pub intervals: u32,
    pub good_intervals: u32,
}

impl CoverageStats {
    /// Share of good intervals, 0–1.
    pub fn good_fraction(&self) -> f64 {
        if self.intervals == 0 {
            0.0
        } else {
            self.good_intervals as f64 / self.intervals as f64
        }
    }
}

impl std::fmt::Display for CoverageStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} gaps > 1 min, {} > 10 min (longest {:.0} s); {} of {} 15-min intervals good ({:.1} %)",
            self.gaps_over_1min,
            self.gaps_over_10min,
            self.longest_gap_s,
            self.good_intervals,
            self.intervals,
            100.0 * self.good_fraction()
        )
    }
}

/// Accumulates [`CoverageStats`] from attitude records in time order.
#[derive(Clone, Debug)]
pub struct CoverageMeter {
    t0: Micros,
    interval: Micros,
    min_good: u32,
    last: Option<Micros>,
    cur: i64,
    cur_good: u32,
    stats: CoverageStats,
}

/// The paper's interval length.
pub const INTERVAL: Micros = 15 * 60 * MICROS_PER_SEC;

impl CoverageMeter {
    /// A meter for the window starting at `t0`, whose intervals need `min_good` good records
    /// (one minute's worth: `60 × attitude_hz`).
    pub fn new(t0: Micros, min_good: u32) -> CoverageMeter {
        CoverageMeter {
            t0,
            interval: INTERVAL,
            min_good,
            last: None,
            cur: 0,
            cur_good: 0,
            stats: CoverageStats::default(),
        }
    }

    /// One minute's worth of records at `hz`.
    pub fn min_good_for(hz: f64) -> u32 {
        (60.0 * hz).round().max(1.0) as u32
    }

    fn close_intervals_before(&mut self, idx: i64) {
        while self.cur < idx {
            if self.cur_good >= self.min_good {
                self.stats.good_intervals += 1;
            }
            self.stats.intervals += 1;
            self.cur += 1;
            self.cur_good = 0;
        }
    }

    /// An attitude record with a heading at `t`; `good` when it passes the quality screen.
    /// Records before the window's start are ignored.
    pub fn record(&mut self, t: Micros, good: bool) {
        if t < self.t0 {
            return;
        }
        let idx = (t - self.t0) / self.interval;
        self.close_intervals_before(idx);
        if let Some(last) = self.last {
            let gap = t - last;
            if gap > 60 * MICROS_PER_SEC {
                self.stats.gaps_over_1min += 1;
            }
            if gap > 600 * MICROS_PER_SEC {
                self.stats.gaps_over_10min += 1;
            }
            self.stats.longest_gap_s = self.stats.longest_gap_s.max(gap as f64 / 1e6);
        }
        self.last = Some(t);
        self.stats.records += 1;
        if good {
            self.stats.good_records += 1;
            self.cur_good += 1;
        }
    }

    /// The statistics of the window `[t0, end)`; only whole intervals are counted.
    pub fn finish(mut self, end: Micros) -> CoverageStats {
        let whole = (end - self.t0).max(0) / self.interval;
        self.close_intervals_before(whole);
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_gaps_and_good_intervals() {
        let s = MICROS_PER_SEC;
        let mut m = CoverageMeter::new(0, 120);
        // Interval 0: good records at 2 Hz for 5 min.
        let mut t = 0;
        while t < 300 * s {
            m.record(t, true);
            t += s / 2;
        }
        // A 90-s gap, then bad records to 20 min, then a 12-min gap, then good to 45 min.
        t += 90 * s;
        while t < 1200 * s {
            m.record(t, false);
            t += s / 2;
        }
        t += 720 * s;
        while t < 2700 * s {
            m.record(t, true);
            t += s / 2;
        }
        let st = m.finish(2700 * s);
        assert_eq!(st.intervals, 3);
        assert_eq!(st.gaps_over_1min, 2);
        assert_eq!(st.gaps_over_10min, 1);
        // Interval 0 good; interval 1 (15–30 min) has only bad records and the gap; interval 2
        // (30–45 min) has good records from 32 min on.
        assert_eq!(st.good_intervals, 2);
        assert!(
            (st.longest_gap_s - 720.5).abs() < 1e-9,
            "{}",
            st.longest_gap_s
        );
    }
}
