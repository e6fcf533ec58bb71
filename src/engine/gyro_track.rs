//! The last few seconds of gyro headings, for pairing: the gyro interpolated (angle-aware) to
//! any instant, never across a gap, and the rate of turn there.

use super::fifo::{Fifo, COMPACT};
use crate::angle::{diff, lerp};
use crate::time::{Micros, MICROS_PER_SEC};

/// Why the gyro could not be read at an instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Miss {
    /// The instant is outside the samples held.
    NoGyro,
    /// The samples either side are further apart than allowed.
    GyroGap,
}

impl Miss {
    pub fn as_str(&self) -> &'static str {
        match self {
            Miss::NoGyro => "no gyro",
            Miss::GyroGap => "gyro gap",
        }
    }
}

/// A gyro heading and how it got there from the sample before.
#[derive(Clone, Copy, Debug)]
struct Sample {
    t: Micros,
    heading: f64,
    /// The short way from the previous sample's heading to this one, degrees per microsecond
    /// (0 for the first): [`GyroTrack::at_many`] interpolates a hundred instants per record
    /// with a multiplication each, rather than a division and two wraps per instant. Worked out
    /// once a sample, at 20 Hz.
    slope: f64,
}

/// The samples live in a `Fifo`, a contiguous slice, not a `VecDeque`: every lookup walks or
/// searches them, and a deque's indexing works out the wrap on each access (the lag estimator
/// reads a hundred instants per attitude record).
#[derive(Clone, Debug)]
pub struct GyroTrack {
    buf: Fifo<Sample>,
    retain: Micros,
}

impl GyroTrack {
    /// Holds samples for `retain` microseconds behind the newest.
    pub fn new(retain: Micros) -> Self {
        GyroTrack {
            buf: Fifo::with_capacity(COMPACT + 256),
            retain,
        }
    }

    /// The samples held, oldest first.
    #[inline]
    fn samples(&self) -> &[Sample] {
        self.buf.as_slice()
    }

    pub fn clear(&mut self) {
        self.buf.clear();
    }

    pub fn newest(&self) -> Option<Micros> {
        self.samples().last().map(|s| s.t)
    }

    /// Adds a sample. Samples arrive in time order; one that is not later than the newest is
    /// dropped (two lines stamped within the same microsecond, or a clock that stepped back,
    /// which the engine handles before calling this).
    pub fn push(&mut self, t: Micros, heading: f64) {
        let slope = match self.samples().last() {
            Some(last) if t <= last.t => return,
            Some(last) => diff(heading, last.heading) / (t - last.t) as f64,
            None => 0.0,
        };
        self.buf.push_back(Sample { t, heading, slope });
        while self.buf.len() > 2 && self.buf.front().is_some_and(|s| t - s.t > self.retain) {
            self.buf.pop_front();
        }
    }

    /// Index of the first sample at or after `t`. Looked for from the newest end first: an
    /// attitude record is paired as soon as the gyro has passed its instant, so the answer is
    /// nearly always among the last few samples, where a binary search over the whole retained
    /// span would take its every step. Further back, the binary search over what is left.
    #[inline]
    fn after(&self, t: Micros) -> usize {
        const SCAN: usize = 16;
        let samples = self.samples();
        let mut j = samples.len();
        let stop = j.saturating_sub(SCAN);
        while j > stop {
            if samples[j - 1].t < t {
                return j;
            }
            j -= 1;
        }
        // Every sample from `j` on is at or after `t`: the first one is in `..j`.
        samples[..j].partition_point(|s| s.t < t)
    }

    /// The heading at `t`, interpolated between the samples either side.
    pub fn at(&self, t: Micros, max_gap: Micros) -> Result<f64, Miss> {
        let samples = self.samples();
        let i = self.after(t);
        if i >= samples.len() {
            return Err(Miss::NoGyro);
        }
        let s1 = samples[i];
        if s1.t == t {
            return Ok(s1.heading);
        }
        if i == 0 {
            return Err(Miss::NoGyro);
        }
        let s0 = samples[i - 1];
        if s1.t - s0.t > max_gap {
            return Err(Miss::GyroGap);
        }
        Ok(lerp(
            s0.heading,
            s1.heading,
            (t - s0.t) as f64 / (s1.t - s0.t) as f64,
        ))
    }

    /// The headings at `t0 + lags[k]` for increasing `lags`, in one pass (the lag estimator asks
    /// for a hundred instants a few tens of milliseconds apart). `false` if any is missing.
    ///
    /// For differencing only: a value is [`GyroTrack::at`]'s up to a whole turn (and rounding),
    /// not wrapped into [0, 360) — the interpolation goes on from the earlier sample's heading
    /// along its segment's slope.
    pub fn at_many(&self, t0: Micros, lags: &[Micros], max_gap: Micros, out: &mut [f64]) -> bool {
        let Some(&first) = lags.first() else {
            return true;
        };
        let samples = self.samples();
        let mut i = self.after(t0 + first);
        debug_assert_eq!(out.len(), lags.len());
        for (o, &lag) in out.iter_mut().zip(lags) {
            let t = t0 + lag;
            while i < samples.len() && samples[i].t < t {
                i += 1;
            }
            let Some(s1) = samples.get(i) else {
                return false;
            };
            if s1.t == t {
                *o = s1.heading;
                continue;
            }
            let Some(s0) = i.checked_sub(1).and_then(|j| samples.get(j)) else {
                return false;
            };
            if s1.t - s0.t > max_gap {
                return false;
            }
            *o = s0.heading + s1.slope * (t - s0.t) as f64;
        }
        true
    }

    /// Rate of turn at `t`, degrees per second, over the samples bracketing `t ± half a second`
    /// (one sample's quantisation step must not read as a turn).
    pub fn rate(&self, t: Micros) -> Option<f64> {
        let samples = self.samples();
        let half = MICROS_PER_SEC / 2;
        let lo = self.after(t - half).saturating_sub(1);
        let hi = self.after(t + half).min(samples.len().checked_sub(1)?);
        if hi <= lo {
            return None;
        }
        let (a, b) = (samples[lo], samples[hi]);
        Some(diff(b.heading, a.heading) / ((b.t - a.t) as f64 * 1e-6))
    }

    pub fn len(&self) -> usize {
        self.samples().len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples().is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: Micros = MICROS_PER_SEC;

    #[test]
    fn interpolates_across_north() {
        let mut g = GyroTrack::new(10 * S);
        g.push(0, 359.0);
        g.push(S, 1.0);
        assert!((g.at(S / 2, 2 * S).unwrap() - 0.0).abs() < 1e-9);
        assert!((g.at(S / 4, 2 * S).unwrap() - 359.5).abs() < 1e-9);
        assert_eq!(g.at(S, 2 * S), Ok(1.0));
        assert!((g.rate(S / 2).unwrap() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn refuses_gaps_and_the_future() {
        let mut g = GyroTrack::new(10 * S);
        g.push(0, 10.0);
        g.push(5 * S, 20.0);
        assert_eq!(g.at(S, 2 * S), Err(Miss::GyroGap));
        assert_eq!(g.at(6 * S, 2 * S), Err(Miss::NoGyro));
        assert_eq!(g.at(-S, 2 * S), Err(Miss::NoGyro));
    }

    #[test]
    fn forgets_old_samples() {
        let mut g = GyroTrack::new(2 * S);
        for i in 0..100 {
            g.push(i * S / 10, 0.0);
        }
        assert!(g.len() <= 22, "{}", g.len());
        g.push(S, 5.0); // out of order: dropped
        assert_eq!(g.newest(), Some(99 * S / 10));
    }

    /// The search from the newest end finds what a binary search over all of them finds, at
    /// every instant from before the first sample to after the last (the track is strictly
    /// increasing: `push` drops a sample not after the last).
    #[test]
    fn after_is_the_partition_point_everywhere() {
        let mut g = GyroTrack::new(1000 * S);
        let mut t = 0;
        for i in 0..300i64 {
            t += 1 + (i * 7919) % 50_000; // irregular intervals
            g.push(t, 0.0);
        }
        assert_eq!(g.len(), 300);
        let samples = g.samples().to_vec();
        for probe in (-10..t + 60_000)
            .step_by(997)
            .chain(samples.iter().flat_map(|s| [s.t - 1, s.t, s.t + 1]))
        {
            assert_eq!(
                g.after(probe),
                samples.partition_point(|s| s.t < probe),
                "{probe}"
            );
        }
        assert_eq!(GyroTrack::new(S).after(5), 0);
    }

    /// Hours of samples: what is held stays the retained span, the dropped front is cut off
    /// (the buffer does not grow with the log), and lookups still read the newest samples.
    #[test]
    fn a_long_run_holds_only_the_retained_span() {
        let mut g = GyroTrack::new(2 * S);
        let mut longest = 0;
        for i in 0..100_000i64 {
            g.push(i * S / 20, (i % 3600) as f64 * 0.1);
            longest = longest.max(g.buf.buffered());
        }
        assert!(g.len() <= 42, "{}", g.len());
        assert!(longest <= 2 * COMPACT + 42, "{longest}");
        let t = 99_999 * S / 20;
        assert_eq!(g.at(t, S), Ok((99_999 % 3600) as f64 * 0.1));
        let mid = g.at(t - S / 40, S).unwrap();
        assert!(
            (mid - ((99_998 % 3600) as f64 + 0.5) * 0.1).abs() < 1e-9,
            "{mid}"
        );
        assert_eq!(g.at(t - 3 * S, S), Err(Miss::NoGyro));
    }
}

#[cfg(test)]
mod at_many_tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn at_many_agrees_with_at(gaps in proptest::collection::vec(1i64..400_000, 5..60), t0 in 0i64..3_000_000, step in 1i64..200_000) {
            let mut g = GyroTrack::new(1 << 40);
            let mut t = 0;
            for (i, d) in gaps.iter().enumerate() {
                t += d;
                g.push(t, (i as f64 * 37.3) % 360.0);
            }
            let lags: Vec<Micros> = (0..20).map(|k| k * step).collect();
            let mut out = vec![0.0; lags.len()];
            let ok = g.at_many(t0, &lags, 300_000, &mut out);
            let each: Result<Vec<f64>, Miss> = lags.iter().map(|l| g.at(t0 + l, 300_000)).collect();
            prop_assert_eq!(ok, each.is_ok());
            if let Ok(v) = each {
                // The same heading, up to a whole turn and rounding.
                for (a, b) in v.iter().zip(&out) {
                    prop_assert!(diff(*a, *b).abs() < 1e-9, "{} {}", a, b);
                }
            }
        }
    }
}
