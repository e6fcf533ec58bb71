//! Estimates the time lag of the gyro behind the GPS attitude receiver (beyond the paper).
//!
//! Two lines stamped at arrival carry different latencies: the gyro's own filtering, the
//! receiver's solution and output delay, serial buffering. Paired at the wrong lag, every yaw of
//! the ship turns into false a-ghdg. The lag is found by cross-correlating heading *changes*:
//! over each ~1 s interval between attitude records, the GPS heading change is correlated with
//! the gyro heading change over the same interval shifted by each candidate lag. The peak (with
//! parabolic refinement) is the lag. Sums decay with a time constant so the estimate follows
//! slow changes, and an estimate is only given once the ship has moved enough to tell.
//!
//! Sign: a positive lag means the gyro lags (the GPS leads), so a GPS record at `t` pairs with
//! the gyro at `t + lag`.

use super::gyro_track::GyroTrack;
use crate::angle::diff;
use crate::time::Micros;

/// Grid of candidate lags, seconds.
pub const GRID_S: f64 = 0.05;
/// Heading-change intervals shorter than this are skipped (too little motion in them).
const MIN_BASELINE: Micros = 900_000;
/// Longer than this and the previous record is too old to difference against.
const MAX_BASELINE: Micros = 3_000_000;
/// Energy of GPS heading changes (deg²) needed before an estimate is given.
const MIN_ENERGY: f64 = 2.0;
/// Correlation the peak must reach.
const MIN_CORRELATION: f64 = 0.6;

pub struct LagEstimator {
    lags: Vec<Micros>,
    sxy: Vec<f64>,
    syy: Vec<f64>,
    sxx: f64,
    prev_t: Option<Micros>,
    prev_gps: f64,
    prev_gyro: Vec<f64>,
    cur_gyro: Vec<f64>,
    decay_s: f64,
    estimate: Option<f64>,
    peak: f64,
}

impl LagEstimator {
    /// Searches lags in ±`max_s` seconds; sums decay with `decay_s`.
    pub fn new(max_s: f64, decay_s: f64) -> Self {
        let n = (max_s / GRID_S).round() as i64;
        let lags: Vec<Micros> = (-n..=n)
            .map(|k| (k as f64 * GRID_S * 1e6).round() as Micros)
            .collect();
        let m = lags.len();
        LagEstimator {
            lags,
            sxy: vec![0.0; m],
            syy: vec![0.0; m],
            sxx: 0.0,
            prev_t: None,
            prev_gps: 0.0,
            prev_gyro: vec![0.0; m],
            cur_gyro: vec![0.0; m],
            decay_s,
            estimate: None,
            peak: 0.0,
        }
    }

    /// The largest lag searched, microseconds.
    pub fn reach(&self) -> Micros {
        *self.lags.last().unwrap_or(&0)
    }

    /// Current estimate, seconds.
    pub fn estimate(&self) -> Option<f64> {
        self.estimate
    }

    /// Correlation at the peak of the current estimate.
    pub fn peak_correlation(&self) -> f64 {
        self.peak
    }

    /// The cross-correlation at each candidate lag, `(lag s, r)`, as the sums stand (empty
    /// before the ship has moved enough to tell): what the report draws.
    pub fn curve(&self) -> Vec<(f64, f64)> {
        if self.sxx < MIN_ENERGY {
            return Vec::new();
        }
        let r = |sxy: f64, syy: f64| {
            let d = (self.sxx * syy).sqrt();
            if d > 0.0 {
                sxy / d
            } else {
                0.0
            }
        };
        self.lags
            .iter()
            .zip(self.sxy.iter().zip(&self.syy))
            .map(|(&l, (&sxy, &syy))| (l as f64 * 1e-6, r(sxy, syy)))
            .collect()
    }

    /// Starts from a saved estimate until the data give their own.
    pub fn seed(&mut self, lag_s: f64) {
        self.estimate = Some(lag_s);
    }

    /// Starts over (after a clock step: the intervals no longer mean anything).
    pub fn reset_interval(&mut self) {
        self.prev_t = None;
    }

    /// Whether a record at `t` would be used: not one less than `MIN_BASELINE` after the
    /// last one used (a caller may then spare itself screening it).
    pub fn wants(&self, t: Micros) -> bool {
        self.prev_t
            .is_none_or(|pt| !(0..MIN_BASELINE).contains(&(t - pt)))
    }

    /// Feeds one screened attitude record. The gyro track must already cover `t + reach()`.
    pub fn update(&mut self, t: Micros, gps: f64, gyro: &GyroTrack, max_gap: Micros) {
        if let Some(pt) = self.prev_t {
            let dt = t - pt;
            if (0..MIN_BASELINE).contains(&dt) {
                return;
            }
            if !(0..=MAX_BASELINE).contains(&dt) {
                self.prev_t = None;
            }
        }
        if !gyro.at_many(t, &self.lags, max_gap, &mut self.cur_gyro) {
            self.prev_t = None;
            return;
        }
        if let Some(pt) = self.prev_t {
            let lambda = (-((t - pt) as f64 * 1e-6) / self.decay_s).exp();
            let dx = diff(gps, self.prev_gps);
            self.sxx = lambda * self.sxx + dx * dx;
            // Zipped, not indexed: four bounds checks a lag, a hundred lags a record.
            let sums = self.sxy.iter_mut().zip(self.syy.iter_mut());
            for ((sxy, syy), (&cur, &prev)) in sums.zip(self.cur_gyro.iter().zip(&self.prev_gyro)) {
                let dy = diff(cur, prev);
                *sxy = lambda * *sxy + dx * dy;
                *syy = lambda * *syy + dy * dy;
            }
            self.refresh();
        }
        self.prev_t = Some(t);
        self.prev_gps = gps;
        std::mem::swap(&mut self.prev_gyro, &mut self.cur_gyro);
    }

    fn refresh(&mut self) {
        if self.sxx < MIN_ENERGY {
            return;
        }
        let r = |k: usize| {
            let d = (self.sxx * self.syy[k]).sqrt();
            if d > 0.0 {
                self.sxy[k] / d
            } else {
                0.0
            }
        };
        // The peak of r = sxy / √(sxx·syy) is the peak of sxy·|sxy| / syy (sxx is common and r·|r|
        // rises with r): one division per lag instead of a square root and a division, on every
        // record. r itself only at the peak and either side of it.
        let (mut best, mut best_q) = (0, f64::NEG_INFINITY);
        for (k, (&sxy, &syy)) in self.sxy.iter().zip(&self.syy).enumerate() {
            let q = if syy > 0.0 {
                sxy * sxy.abs() / syy
            } else {
                0.0
            };
            if q > best_q {
                best = k;
                best_q = q;
            }
        }
        let best_r = r(best);
        if best_r < MIN_CORRELATION {
            return;
        }
        let mut lag = self.lags[best] as f64 * 1e-6;
        if best > 0 && best + 1 < self.lags.len() {
            let (a, b, c) = (r(best - 1), best_r, r(best + 1));
            let den = a - 2.0 * b + c;
            if den < 0.0 {
                lag += (0.5 * (a - c) / den).clamp(-0.5, 0.5) * GRID_S;
            }
        }
        self.estimate = Some(lag);
        self.peak = best_r;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::MICROS_PER_SEC;

    /// A yawing ship: the gyro sees the heading `lag` seconds late.
    fn run(lag: f64) -> LagEstimator {
        let heading = |t: f64| 200.0 + 2.0 * (t * 0.6).sin() + 0.7 * (t * 1.3 + 1.0).sin();
        let mut track = GyroTrack::new(20 * MICROS_PER_SEC);
        let mut est = LagEstimator::new(3.0, 1800.0);
        let mut pending = std::collections::VecDeque::new();
        for i in 0..(600 * 10) {
            let t = i as f64 / 10.0; // gyro at 10 Hz
            let tu = (t * 1e6) as Micros;
            track.push(tu, (heading(t - lag) * 100.0).round() / 100.0);
            if i % 10 == 3 {
                pending.push_back((tu, heading(t)));
            }
            while let Some(&(ta, g)) = pending.front() {
                if ta + est.reach() > tu {
                    break;
                }
                est.update(ta, g, &track, 2 * MICROS_PER_SEC);
                pending.pop_front();
            }
        }
        est
    }

    #[test]
    fn finds_a_one_second_lag() {
        let e = run(1.0);
        let l = e.estimate().unwrap();
        assert!((l - 1.0).abs() < 0.03, "{l}");
        assert!(e.peak_correlation() > 0.95);
    }

    #[test]
    fn finds_a_negative_lag_and_none() {
        assert!((run(-0.4).estimate().unwrap() + 0.4).abs() < 0.03);
        assert!(run(0.0).estimate().unwrap().abs() < 0.03);
    }

    #[test]
    fn gives_nothing_on_a_dead_steady_heading() {
        let mut track = GyroTrack::new(20 * MICROS_PER_SEC);
        let mut est = LagEstimator::new(3.0, 1800.0);
        for i in 0..3000 {
            let tu = i * MICROS_PER_SEC / 10;
            track.push(tu, 90.0);
            if i % 10 == 0 && tu > 4 * MICROS_PER_SEC {
                est.update(tu - 4 * MICROS_PER_SEC, 90.0, &track, 2 * MICROS_PER_SEC);
            }
        }
        assert_eq!(est.estimate(), None);
    }
}
