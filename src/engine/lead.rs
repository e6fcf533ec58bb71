//! The lead: the corrected heading carried forward from the gyro's late view of the ship to the
//! instant it is sent.
//!
//! A gyro's heading reaches the PC a second or so after the ship had it (its own response and
//! filtering, the line), and the ADCP rotates each ping by the heading it is handed now. Pairing
//! at the lag makes the correction right, but the corrected heading is still the gyro's late
//! view: wave yaw of ±1° at 10 s turns 1.15 s of lag into 0.3° RMS of heading error.
//!
//! The gyro's heading is resampled on a 0.1-s grid, and the lead is a linear predictor over the
//! differences `y[n] − y[n − k]` at taps from 0.1 to 5 s: a Wiener predictor, which follows a
//! narrow-band wave yaw (and a steady turn) where the rate times the lag overshoots at every
//! swing. Its weights are learnt by exponentially forgotten least squares (normal equations,
//! solved with a small ridge every few samples), against what the lead should have been:
//! - `auto`: the GPS heading at the true instant of its record (its receipt less the receiver's
//!   latency), less the correction, less the gyro at that same PC instant. This also learns the
//!   amplitude a first-order response takes off the yaw, which the gyro's own future never shows;
//! - `<duration>`: the gyro's own view that long later, less its view now (no GPS needed).
//!
//! With `auto` the lead is applied only while it is worth it: the gyro's lag behind real time
//! (its lag behind the attitude plus the attitude's latency) at least [`LEAD_MIN_S`], and the
//! predictor's out-of-sample error clearly below no lead at all (hysteresis `GAIN_ON`,
//! `GAIN_OFF`), so a gyro that is on time gets nothing. The weights are kept through GPS gaps
//! (the gyro's response does not change with the GPS) and are not saved: they are learnt again
//! within minutes of GPS.
//!
//! Pure: the engine passes every time in.

use super::lead_fit::{Fit, Score};
use crate::angle::wrap180;
use crate::time::Micros;

/// Spacing of the resampled gyro heading.
pub const DT: Micros = 100_000;
/// History kept, grid points (25.6 s): the taps, plus the oldest instant a GPS record refers to.
const RING: usize = 256;
/// Number of taps.
const K: usize = 12;
/// The taps, grid points: short ones read the rate, long ones the phase of a wave yaw.
const TAPS: [i64; K] = [1, 2, 3, 5, 7, 10, 14, 19, 25, 32, 40, 50];
/// The tap whose difference gives the prior's rate (0.5 s: a 0.1° gyro's steps average out).
const PRIOR_TAP: usize = 3;
/// With the GPS: the taps, the newest GPS residual, and its change carried to now.
const KG: usize = K + 2;
/// GPS residuals kept.
const RECENT: usize = 4;
/// GPS records waiting for the gyro to pass their true instant.
const WAITING: usize = 8;
/// A GPS residual older than this (from its true instant), or two further apart, say nothing
/// of the residual now, seconds.
const GPS_AGE_MAX: Micros = 1_500_000;
/// A GPS record further than this from the gyro at its instant is not the lag's doing
/// (degrees; the outlier screen's 3°): it teaches nothing and feeds nothing.
const RESIDUAL_MAX: f64 = 3.0;
/// With `auto`, no lead for a lag behind real time shorter than this, seconds: below it the
/// wave yaw's error is under the GPS's own noise.
pub const LEAD_MIN_S: f64 = 0.1;
/// The lead comes on when its out-of-sample mean square error is below this share of no
/// lead's, and goes off above [`GAIN_OFF`].
const GAIN_ON: f64 = 0.8;
const GAIN_OFF: f64 = 0.9;

/// How the lead is set (`[correction] lead`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum LeadMode {
    /// Learnt against the GPS, applied while it helps.
    Auto,
    Off,
    /// Predict the gyro's own heading this many seconds ahead.
    Fixed(f64),
}

/// The gyro heading on the grid, unwrapped.
struct Grid {
    ys: Box<[f64; RING]>,
    /// Oldest and newest grid index held (absolute: `t / DT`).
    first: i64,
    newest: i64,
    /// The last sentence: time, heading as sent, unwrapped heading.
    last: Option<(Micros, f64, f64)>,
}

impl Grid {
    fn clear(&mut self) {
        self.last = None;
        self.first = 0;
        self.newest = -1;
    }

    fn get(&self, k: i64) -> Option<f64> {
        (k >= self.first && k <= self.newest).then(|| self.ys[k.rem_euclid(RING as i64) as usize])
    }

    /// The unwrapped heading at `t`, interpolated between grid points.
    fn at(&self, t: Micros) -> Option<f64> {
        let k = t.div_euclid(DT);
        let y0 = self.get(k)?;
        if t == k * DT {
            return Some(y0);
        }
        let y1 = self.get(k + 1)?;
        Some(y0 + (y1 - y0) * (t - k * DT) as f64 / DT as f64)
    }

    /// The taps' differences at grid point `k`, in the first `K` of `x`.
    fn features(&self, k: i64, x: &mut [f64]) -> bool {
        let Some(y) = self.get(k) else { return false };
        if k - TAPS[K - 1] < self.first {
            return false;
        }
        for (xi, &tap) in x.iter_mut().zip(&TAPS) {
            *xi = y - self.ys[(k - tap).rem_euclid(RING as i64) as usize];
        }
        true
    }
}

/// One GPS record's residual: the lead it called for at its true instant.
#[derive(Clone, Copy)]
struct Residual {
    t_true: Micros,
    arrived: Micros,
    value: f64,
}

/// The lead's state for one gyro.
pub struct Lead {
    mode: LeadMode,
    grid: Grid,
    /// From the gyro alone: in GPS gaps, and with a fixed lead.
    gyro_fit: Fit<K>,
    /// With the GPS's newest residuals as well, while they are fresh (`auto`).
    gps_fit: Fit<KG>,
    /// What the output would have carried, and each predictor alone.
    score: Score,
    gyro_score: Score,
    gps_score: Score,
    recent: [Option<Residual>; RECENT],
    /// Records whose true instant the gyro's grid has not reached yet: (arrived, true
    /// instant, heading, lag), oldest first.
    waiting: Vec<(Micros, Micros, f64, Option<f64>)>,
    /// The predictor at the newest grid point, degrees.
    offset: f64,
    /// `auto`: the lead is worth applying (the hysteresis's state).
    helps: bool,
    /// The largest lead ever applied, degrees.
    bound: f64,
}

impl Lead {
    /// `bound`: the largest lead applied, degrees (a predictor gone wild in a manoeuvre
    /// never moves the heading further than the gyro can turn in the longest lag).
    pub fn new(mode: LeadMode, bound: f64) -> Lead {
        let mut grid = Grid {
            ys: Box::new([0.0; RING]),
            first: 0,
            newest: -1,
            last: None,
        };
        grid.clear();
        Lead {
            mode,
            grid,
            gyro_fit: Fit::new(),
            gps_fit: Fit::new(),
            score: Score::default(),
            gyro_score: Score::default(),
            gps_score: Score::default(),
            recent: [None; RECENT],
            waiting: Vec::with_capacity(WAITING),
            offset: 0.0,
            helps: false,
            bound,
        }
    }

    /// The gyro's history no longer joins up (a gap, a restart, a step of the clock).
    pub fn clear_history(&mut self) {
        self.grid.clear();
        self.recent = [None; RECENT];
        self.waiting.clear();
        self.offset = 0.0;
    }

    /// A gyro sentence at `t`; `max_gap` is the longest silence interpolated across.
    pub fn gyro(&mut self, t: Micros, heading: f64, max_gap: Micros) {
        let g = &mut self.grid;
        let (t0, h0, y0) = match g.last {
            Some((t0, _, _)) if t <= t0 => return,
            Some((t0, _, _)) if t - t0 > max_gap => {
                g.clear();
                g.last = Some((t, heading, heading));
                return;
            }
            Some(l) => l,
            None => {
                g.last = Some((t, heading, heading));
                return;
            }
        };
        let y = y0 + wrap180(heading - h0);
        g.last = Some((t, heading, y));
        let mut k = t0.div_euclid(DT) + 1;
        while k * DT <= t {
            let yk = y0 + (y - y0) * (k * DT - t0) as f64 / (t - t0) as f64;
            let g = &mut self.grid;
            if g.newest < g.first || k != g.newest + 1 {
                g.first = k;
            }
            g.ys[k.rem_euclid(RING as i64) as usize] = yk;
            g.newest = k;
            if g.newest - g.first >= RING as i64 {
                g.first = g.newest - RING as i64 + 1;
            }
            self.grid_point(k);
            k += 1;
        }
        while let Some(&(arrived, t_true, h, lag)) = self.waiting.first() {
            if t_true.div_euclid(DT) + 1 > self.grid.newest {
                break;
            }
            self.waiting.remove(0);
            self.learn(arrived, t_true, h, lag);
        }
    }

    /// A new grid point `k`: the fixed lead's own sample, and the prediction from it.
    fn grid_point(&mut self, k: i64) {
        let mut x = [0.0; K];
        if let LeadMode::Fixed(secs) = self.mode {
            // The gyro's own view `secs` later is what a fixed lead predicts.
            let h = (secs * 1e6 / DT as f64).round() as i64;
            if h > 0 && self.grid.features(k - h, &mut x) {
                if let (Some(y), Some(y0)) = (self.grid.get(k), self.grid.get(k - h)) {
                    self.gyro_fit.add(k * DT, &x, y - y0, &prior(secs));
                }
            }
        }
        self.offset = self.predict(k * DT, k).map_or(0.0, |(p, _, _)| p);
    }

    /// The lead at `t` from the grid point `k`: what the output carries (the GPS's predictor
    /// where it has fresh residuals and scores the better, else the gyro's), then each alone.
    fn predict(&self, t: Micros, k: i64) -> Option<(f64, Option<f64>, Option<f64>)> {
        let mut x = [0.0; KG];
        if !self.grid.features(k, &mut x) {
            return None;
        }
        let xa: &[f64; K] = x[..K].try_into().expect("K of KG");
        let a = self
            .gyro_fit
            .trained
            .then(|| self.gyro_fit.predict(xa).clamp(-self.bound, self.bound));
        let b = (self.gps_fit.trained && self.gps_features(t, &mut x))
            .then(|| self.gps_fit.predict(&x).clamp(-self.bound, self.bound));
        let better = match (self.gps_score.gain(), self.gyro_score.gain()) {
            (Some(_), Some(_)) => self.gps_score.long.lead < self.gyro_score.long.lead,
            _ => false,
        };
        let out = if better { b.or(a) } else { a };
        Some((out.unwrap_or(0.0), a, b))
    }

    /// The GPS's part of the features at `t`, in the last two of `x`: the newest residual known
    /// by then, and its change since the one before carried on to `t`.
    fn gps_features(&self, t: Micros, x: &mut [f64; KG]) -> bool {
        let mut known = self
            .recent
            .iter()
            .flatten()
            .filter(|r| r.arrived <= t && r.t_true < t);
        let (Some(r0), Some(r1)) = (known.next(), known.next()) else {
            return false;
        };
        let (age, span) = (t - r0.t_true, r0.t_true - r1.t_true);
        if age > GPS_AGE_MAX || span <= 0 || span > GPS_AGE_MAX {
            return false;
        }
        x[K] = r0.value;
        x[K + 1] = (r0.value - r1.value) * age as f64 / span as f64;
        true
    }

    /// A screened GPS heading that arrived at `arrived`, for the true instant `t_true` (its
    /// receipt less the receiver's latency), already in the gyro's frame: less the correction
    /// and the speed term; for a gyro `lag_s` behind real time. The sample the predictors learn
    /// from and are scored on, and, with `auto`, the residual the GPS's predictor reads.
    pub fn gps(&mut self, arrived: Micros, t_true: Micros, heading: f64, lag_s: Option<f64>) {
        if t_true.div_euclid(DT) + 1 > self.grid.newest {
            // The gyro has not passed that instant yet (a 5-Hz gyro, a GPS 0.1 s late).
            if self.waiting.len() == WAITING {
                self.waiting.remove(0);
            }
            self.waiting.push((arrived, t_true, heading, lag_s));
            return;
        }
        self.learn(arrived, t_true, heading, lag_s);
    }

    fn learn(&mut self, arrived: Micros, t_true: Micros, heading: f64, lag_s: Option<f64>) {
        let Some(y) = self.grid.at(t_true) else {
            return;
        };
        let target = wrap180(heading - y);
        if target.abs() > RESIDUAL_MAX {
            return;
        }
        let k = t_true.div_euclid(DT);
        // Scored before they learn from it: out of sample.
        if let Some((out, a, b)) = self.predict(t_true, k) {
            let out = if self.mode == LeadMode::Off { 0.0 } else { out };
            if self.gyro_fit.trained || self.mode == LeadMode::Off {
                self.score.add(t_true, target - out, target);
            }
            if let Some(a) = a {
                self.gyro_score.add(t_true, target - a, target);
            }
            if let Some(b) = b {
                self.gps_score.add(t_true, target - b, target);
            }
        }
        if self.mode == LeadMode::Auto {
            let mut x = [0.0; KG];
            if self.grid.features(k, &mut x) {
                let p = prior(lag_s.unwrap_or(0.0));
                let xa: &[f64; K] = x[..K].try_into().expect("K of KG");
                self.gyro_fit.add(t_true, xa, target, &p);
                if self.gps_features(t_true, &mut x) {
                    let mut pg = [0.0; KG];
                    pg[..K].copy_from_slice(&p);
                    self.gps_fit.add(t_true, &x, target, &pg);
                }
            }
            if let Some(g) = self.score.gain() {
                self.helps = if self.helps {
                    g < GAIN_OFF
                } else {
                    g < GAIN_ON
                };
            }
            self.recent.rotate_right(1);
            self.recent[0] = Some(Residual {
                t_true,
                arrived,
                value: target,
            });
        }
    }

    /// The predictor's lead at the newest grid point, degrees, applied or not.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Whether a lead is applied now (it may still be 0.000 on a dead-steady heading).
    pub fn applies(&self, lag_s: Option<f64>) -> bool {
        match self.mode {
            LeadMode::Off => false,
            LeadMode::Fixed(_) => self.gyro_fit.trained,
            LeadMode::Auto => late(lag_s) && self.helps,
        }
    }

    /// Root mean square of the heading's out-of-sample error against the GPS with the lead it
    /// carries, once scored, degrees: the GPS's own noise included.
    pub fn error_rms(&self) -> Option<f64> {
        self.score.gain().map(|_| self.score.long.lead.sqrt())
    }

    /// The mean square of the output heading's own error against the truth at the same
    /// instant, degrees², with the lead as it is applied now (`applied`) or without: its score
    /// against the GPS over the last minutes less the GPS's own noise `gps_sd²` (independent of
    /// it), once scored. In a GPS gap (`gap`) the lead is the gyro's predictor alone, so its own
    /// score is the one.
    pub fn error_var(&self, applied: bool, gap: bool, gps_sd: f64) -> Option<f64> {
        self.score.gain()?;
        let mse = match (applied, gap, self.gyro_score.gain()) {
            (false, _, _) => self.score.recent.none,
            (true, true, Some(_)) => self.gyro_score.recent.lead,
            (true, _, _) => self.score.recent.lead,
        };
        Some((mse - gps_sd * gps_sd).max(0.0))
    }

    /// The same for no lead at all.
    pub fn unled_rms(&self) -> Option<f64> {
        self.score.gain().map(|_| self.score.long.none.sqrt())
    }

    pub fn mode(&self) -> LeadMode {
        self.mode
    }
}

/// Whether a gyro `lag_s` behind real time is late enough for its timing to matter
/// ([`LEAD_MIN_S`]); not while the lag is unknown.
pub fn late(lag_s: Option<f64>) -> bool {
    lag_s.is_some_and(|l| l >= LEAD_MIN_S)
}

/// The gyro predictor's prior: the rate over [`PRIOR_TAP`] times the lag.
fn prior(lag_s: f64) -> [f64; K] {
    let mut p = [0.0; K];
    p[PRIOR_TAP] = lag_s.max(0.0) / (TAPS[PRIOR_TAP] * DT) as f64 * 1e6;
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::MICROS_PER_SEC;

    /// A gyro that reports the ship's heading `delay` late, 5 Hz, the ship yawing ±1.2° at
    /// 10 s and ±0.4° at 8 s; the GPS on time at 1 Hz. Returns the RMS of (the gyro plus the
    /// lead) minus the truth over the last hour, and the same without the lead.
    fn run(mode: LeadMode, delay: f64, hours: f64) -> (f64, f64) {
        let truth = |t: f64| {
            200.0
                + 1.2 * (std::f64::consts::TAU * t / 10.0).sin()
                + 0.4 * (std::f64::consts::TAU * t / 8.0 + 1.0).sin()
        };
        let mut lead = Lead::new(mode, 9.0);
        let (mut led, mut raw, mut n) = (0.0, 0.0, 0.0);
        let end = (hours * 3600.0 * 5.0) as i64;
        for i in 0..end {
            let t = i * 200_000;
            let ts = t as f64 * 1e-6;
            let g = (truth(ts - delay) * 100.0).round() / 100.0;
            lead.gyro(t, g, 2 * MICROS_PER_SEC);
            if i % 5 == 0 {
                lead.gps(t, t, truth(ts), Some(delay));
            }
            if ts > (hours - 1.0) * 3600.0 {
                let applied = lead.applies(Some(delay));
                let e = g + if applied { lead.offset() } else { 0.0 } - truth(ts);
                led += e * e;
                raw += (g - truth(ts)).powi(2);
                n += 1.0;
            }
        }
        ((led / n).sqrt(), (raw / n).sqrt())
    }

    #[test]
    fn a_late_gyro_is_brought_to_the_present() {
        let (led, raw) = run(LeadMode::Auto, 1.15, 2.0);
        // 2A·sin(ωd/2) for each sine, in quadrature: 0.65° RMS.
        assert!((raw - 0.65).abs() < 0.01, "{raw}");
        assert!(led < 0.08, "led {led} raw {raw}");
    }

    #[test]
    fn a_gyro_on_time_gets_no_lead() {
        let (led, raw) = run(LeadMode::Auto, 0.0, 1.5);
        assert!(raw < 0.01, "{raw}");
        assert_eq!(led, raw);
    }

    #[test]
    fn a_fixed_lead_predicts_the_gyro_itself() {
        let (led, raw) = run(LeadMode::Fixed(1.15), 1.15, 1.5);
        assert!(led < 0.08 && raw > 0.6, "led {led} raw {raw}");
    }

    #[test]
    fn off_is_off() {
        let (led, raw) = run(LeadMode::Off, 1.15, 0.5);
        assert_eq!(led, raw);
    }
}
