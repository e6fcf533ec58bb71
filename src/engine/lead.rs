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
//! predictor's out-of-sample error clearly below no lead at all (hysteresis [`GAIN_ON`],
//! [`GAIN_OFF`]), so a gyro that is on time gets nothing. The weights are kept through GPS gaps
//! (the gyro's response does not change with the GPS) and are not saved: they are learnt again
//! within minutes of GPS.
//!
//! Pure: the engine passes every time in.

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
/// Memory of the least squares and of the out-of-sample scores, seconds.
const MEMORY_S: f64 = 1800.0;
/// Samples between solves of the normal equations.
const SOLVE_EVERY: u32 = 20;
/// Samples before the first solve.
const MIN_SAMPLES: u32 = 20;
/// The weight of the prior (the rate over [`PRIOR_TAP`] times the lag), in samples: it carries
/// the first minutes, and the data outweigh it soon after.
const PRIOR_SAMPLES: f64 = 30.0;
/// The tap whose difference gives the prior's rate (0.5 s: a 0.1° gyro's steps average out).
const PRIOR_TAP: usize = 3;
/// With `auto`, no lead for a lag behind real time shorter than this, seconds: below it the
/// wave yaw's error is under the GPS's own noise.
pub const LEAD_MIN_S: f64 = 0.1;
/// The lead comes on when its out-of-sample mean square error is below this share of no
/// lead's, and goes off above [`GAIN_OFF`].
const GAIN_ON: f64 = 0.8;
const GAIN_OFF: f64 = 0.9;
/// Out-of-sample scores' weight (in samples, about) before the lead may come on.
const EVAL_MIN: f64 = 30.0;

/// How the lead is set (`[correction] lead`).
#[derive(Clone, Copy, Debug, PartialEq)]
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

    /// The taps' differences at grid point `k`.
    fn features(&self, k: i64, x: &mut [f64; K]) -> bool {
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

/// Exponentially forgotten least squares of the lead on the taps, and how it scores.
struct Fit {
    r: [[f64; K]; K],
    b: [f64; K],
    w: [f64; K],
    trained: bool,
    samples: u32,
    /// The samples' weight after forgetting.
    weight: f64,
    since_solve: u32,
    last_t: Option<Micros>,
}

/// Out-of-sample mean squares, against the GPS at the true instant, of the heading's error with
/// the lead and without it, exponentially forgotten, and their weight.
#[derive(Default)]
struct Score {
    last_t: Option<Micros>,
    mse_lead: f64,
    mse_none: f64,
    weight: f64,
}

impl Score {
    fn add(&mut self, t: Micros, led: f64, unled: f64) {
        let dt = self.last_t.map_or(0.0, |l| (t - l).max(0) as f64 * 1e-6);
        self.last_t = Some(t);
        let w = self.weight * (-dt / MEMORY_S).exp();
        self.weight = w + 1.0;
        self.mse_lead = (self.mse_lead * w + led * led) / self.weight;
        self.mse_none = (self.mse_none * w + unled * unled) / self.weight;
    }

    /// The lead's mean square error over no lead's, once there is enough to tell.
    fn gain(&self) -> Option<f64> {
        (self.weight >= EVAL_MIN && self.mse_none > 0.0).then(|| self.mse_lead / self.mse_none)
    }
}

impl Fit {
    fn new() -> Fit {
        Fit {
            r: [[0.0; K]; K],
            b: [0.0; K],
            w: [0.0; K],
            trained: false,
            samples: 0,
            weight: 0.0,
            since_solve: 0,
            last_t: None,
        }
    }

    fn predict(&self, x: &[f64; K]) -> f64 {
        self.w.iter().zip(x).map(|(w, x)| w * x).sum()
    }

    /// One sample at time `t`: features `x`, the lead it should have had `target`, for a gyro
    /// `horizon` seconds late (the prior's).
    fn add(&mut self, t: Micros, x: &[f64; K], target: f64, horizon: f64) {
        let dt = self.last_t.map_or(0.0, |l| (t - l).max(0) as f64 * 1e-6);
        self.last_t = Some(t);
        let keep = (-dt / MEMORY_S).exp();
        for i in 0..K {
            self.b[i] = self.b[i] * keep + x[i] * target;
            for j in 0..=i {
                self.r[i][j] = self.r[i][j] * keep + x[i] * x[j];
            }
        }
        self.weight = self.weight * keep + 1.0;
        self.samples = self.samples.saturating_add(1);
        self.since_solve += 1;
        if self.samples >= MIN_SAMPLES && (!self.trained || self.since_solve >= SOLVE_EVERY) {
            self.since_solve = 0;
            if let Some(w) = self.solve(horizon) {
                self.w = w;
                self.trained = true;
            }
        }
    }

    /// `(R + μI) w = b + μ·w₀` by Cholesky (R is symmetric, its lower triangle kept): least
    /// squares drawn towards the prior `w₀`, the rate over [`PRIOR_TAP`] times `horizon`, by
    /// [`PRIOR_SAMPLES`] samples' worth.
    fn solve(&self, horizon: f64) -> Option<[f64; K]> {
        let trace: f64 = (0..K).map(|i| self.r[i][i]).sum();
        let mu = PRIOR_SAMPLES * trace / (K as f64 * self.weight.max(1.0)) + 1e-12;
        let mut rhs = self.b;
        rhs[PRIOR_TAP] += mu * horizon.max(0.0) / (TAPS[PRIOR_TAP] * DT) as f64 * 1e6;
        let mut l = [[0.0; K]; K];
        for i in 0..K {
            for j in 0..=i {
                let mut s = self.r[i][j] + if i == j { mu } else { 0.0 };
                for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                    s -= a * b;
                }
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return None;
                    }
                    l[i][i] = s.sqrt();
                } else {
                    l[i][j] = s / l[j][j];
                }
            }
        }
        let mut z = [0.0; K];
        for i in 0..K {
            let s: f64 = (0..i).map(|j| l[i][j] * z[j]).sum();
            z[i] = (rhs[i] - s) / l[i][i];
        }
        let mut w = [0.0; K];
        for i in (0..K).rev() {
            let s: f64 = (i + 1..K).map(|j| l[j][i] * w[j]).sum();
            w[i] = (z[i] - s) / l[i][i];
        }
        w.iter().all(|v| v.is_finite()).then_some(w)
    }
}

/// The lead's state for one gyro.
pub struct Lead {
    mode: LeadMode,
    grid: Grid,
    fit: Fit,
    score: Score,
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
            fit: Fit::new(),
            score: Score::default(),
            offset: 0.0,
            helps: false,
            bound,
        }
    }

    /// The gyro's history no longer joins up (a gap, a restart, a step of the clock).
    pub fn clear_history(&mut self) {
        self.grid.clear();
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
    }

    /// A new grid point `k`: the fixed lead's own sample, and the prediction from it.
    fn grid_point(&mut self, k: i64) {
        let mut x = [0.0; K];
        if let LeadMode::Fixed(secs) = self.mode {
            // The gyro's own view `secs` later is what a fixed lead predicts.
            let h = (secs * 1e6 / DT as f64).round() as i64;
            if h > 0 {
                if let (true, Some(y)) = (self.grid.features(k - h, &mut x), self.grid.get(k)) {
                    let target = y - self.grid.get(k - h).expect("features read it");
                    self.fit.add(k * DT, &x, target, secs);
                }
            }
        }
        self.offset = if self.fit.trained && self.grid.features(k, &mut x) {
            self.fit.predict(&x).clamp(-self.bound, self.bound)
        } else {
            0.0
        };
    }

    /// A good GPS heading for the true instant `t_true` (its receipt less the receiver's
    /// latency), already in the gyro's frame: less the correction and the speed term, for a
    /// gyro `lag_s` behind real time. With `auto`, the sample the predictor learns from.
    pub fn gps(&mut self, t_true: Micros, heading: f64, lag_s: Option<f64>) {
        let mut x = [0.0; K];
        let (Some(y), true) = (
            self.grid.at(t_true),
            self.grid.features(t_true.div_euclid(DT), &mut x),
        ) else {
            return;
        };
        let target = wrap180(heading - y);
        // Scored before it is learnt from: out of sample.
        if self.fit.trained || self.mode == LeadMode::Off {
            let predicted = if self.fit.trained {
                self.fit.predict(&x).clamp(-self.bound, self.bound)
            } else {
                0.0
            };
            self.score.add(t_true, target - predicted, target);
        }
        if self.mode == LeadMode::Auto {
            self.fit.add(t_true, &x, target, lag_s.unwrap_or(0.0));
            if let Some(g) = self.score.gain() {
                self.helps = if self.helps {
                    g < GAIN_OFF
                } else {
                    g < GAIN_ON
                };
            }
        }
    }

    /// The lead to add to a corrected heading now, degrees, for a gyro `lag_s` behind real time
    /// (`None` while that is unknown).
    pub fn now(&self, lag_s: Option<f64>) -> f64 {
        if self.applies(lag_s) {
            self.offset
        } else {
            0.0
        }
    }

    /// Whether a lead is applied now (it may still be 0.000 on a dead-steady heading).
    pub fn applies(&self, lag_s: Option<f64>) -> bool {
        match self.mode {
            LeadMode::Off => false,
            LeadMode::Fixed(_) => self.fit.trained,
            LeadMode::Auto => lag_s.is_some_and(|l| l >= LEAD_MIN_S) && self.helps,
        }
    }

    /// Root mean square of the lead's out-of-sample error against the GPS (`auto`, once
    /// scored), degrees: the GPS's own noise included.
    pub fn error_rms(&self) -> Option<f64> {
        self.score.gain().map(|_| self.score.mse_lead.sqrt())
    }

    /// The same for no lead at all.
    pub fn unled_rms(&self) -> Option<f64> {
        self.score.gain().map(|_| self.score.mse_none.sqrt())
    }

    pub fn mode(&self) -> LeadMode {
        self.mode
    }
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
                lead.gps(t, truth(ts), Some(delay));
            }
            if ts > (hours - 1.0) * 3600.0 {
                let e = g + lead.now(Some(delay)) - truth(ts);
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
