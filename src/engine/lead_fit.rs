//! The lead's arithmetic: exponentially forgotten least squares drawn towards a prior (the
//! normal equations, solved by Cholesky with a ridge every few samples), and the out-of-sample
//! score that decides whether a lead is worth applying and what a late gyro's rows' σ carries.
//! Written here rather than taken from a crate: a dozen unknowns, no allocation, and the same
//! bits on every machine, which the replay's byte-for-byte match with the daemon needs.

use crate::time::Micros;

/// Memory of the least squares and of the scores, seconds.
pub const MEMORY_S: f64 = 1800.0;
/// Memory of the scores the rows' σ is read from, seconds: short enough to let go of a turn
/// within minutes of it, long enough to hold a few hundred records of a 1-Hz receiver.
pub const RECENT_MEMORY_S: f64 = 300.0;
/// Samples between solves of the normal equations.
const SOLVE_EVERY: u32 = 20;
/// Samples before the first solve.
const MIN_SAMPLES: u32 = 20;
/// The prior's weight, in samples: it carries the first minutes, and the data outweigh it soon
/// after.
const PRIOR_SAMPLES: f64 = 30.0;
/// Scores' weight (about, in samples) before they are trusted.
const EVAL_MIN: f64 = 30.0;

/// Seconds since `last`, which becomes `t`.
fn since(last: &mut Option<Micros>, t: Micros) -> f64 {
    let dt = last.map_or(0.0, |l| (t - l).max(0) as f64 * 1e-6);
    *last = Some(t);
    dt
}

/// `e^(−Δt/MEMORY_S)` since `last`, which becomes `t`.
fn keep(last: &mut Option<Micros>, t: Micros) -> f64 {
    (-since(last, t) / MEMORY_S).exp()
}

/// Least squares of a target on `N` features.
pub struct Fit<const N: usize> {
    r: [[f64; N]; N],
    b: [f64; N],
    w: [f64; N],
    pub trained: bool,
    samples: u32,
    /// The samples' weight after forgetting.
    weight: f64,
    since_solve: u32,
    last_t: Option<Micros>,
}

impl<const N: usize> Fit<N> {
    pub fn new() -> Self {
        Fit {
            r: [[0.0; N]; N],
            b: [0.0; N],
            w: [0.0; N],
            trained: false,
            samples: 0,
            weight: 0.0,
            since_solve: 0,
            last_t: None,
        }
    }

    pub fn predict(&self, x: &[f64; N]) -> f64 {
        self.w.iter().zip(x).map(|(w, x)| w * x).sum()
    }

    /// One sample at `t`: features `x` and the value they should have given, `target`; `prior`
    /// the weights the fit is drawn towards.
    pub fn add(&mut self, t: Micros, x: &[f64; N], target: f64, prior: &[f64; N]) {
        let keep = keep(&mut self.last_t, t);
        for i in 0..N {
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
            if let Some(w) = self.solve(prior) {
                self.w = w;
                self.trained = true;
            }
        }
    }

    /// `(R + μI) w = b + μ·w₀` by Cholesky (R is symmetric, its lower triangle kept), μ worth
    /// [`PRIOR_SAMPLES`] samples.
    fn solve(&self, prior: &[f64; N]) -> Option<[f64; N]> {
        let trace: f64 = (0..N).map(|i| self.r[i][i]).sum();
        let mu = PRIOR_SAMPLES * trace / (N as f64 * self.weight.max(1.0)) + 1e-12;
        let mut rhs = self.b;
        for (r, p) in rhs.iter_mut().zip(prior) {
            *r += mu * p;
        }
        let mut l = [[0.0; N]; N];
        for i in 0..N {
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
        let mut z = [0.0; N];
        for i in 0..N {
            let s: f64 = (0..i).map(|j| l[i][j] * z[j]).sum();
            z[i] = (rhs[i] - s) / l[i][i];
        }
        let mut w = [0.0; N];
        for i in (0..N).rev() {
            let s: f64 = (i + 1..N).map(|j| l[j][i] * w[j]).sum();
            w[i] = (z[i] - s) / l[i][i];
        }
        w.iter().all(|v| v.is_finite()).then_some(w)
    }
}

/// Exponentially forgotten mean squares of the heading's error with a lead and without it,
/// and the samples' weight after forgetting.
#[derive(Clone, Copy, Debug, Default)]
pub struct MeanSquares {
    pub lead: f64,
    pub none: f64,
    weight: f64,
}

impl MeanSquares {
    /// One sample, the earlier ones kept by `keep`.
    fn add(&mut self, keep: f64, led: f64, unled: f64) {
        let w = self.weight * keep;
        self.weight = w + 1.0;
        self.lead = (self.lead * w + led * led) / self.weight;
        self.none = (self.none * w + unled * unled) / self.weight;
    }
}

/// Out-of-sample mean squares, against the GPS at the true instant, of the heading's error with
/// a lead and without it, forgotten over [`MEMORY_S`] (`long`: whether the lead is worth it)
/// and over [`RECENT_MEMORY_S`] (`recent`: what a row's σ carries now).
#[derive(Default)]
pub struct Score {
    last_t: Option<Micros>,
    pub long: MeanSquares,
    pub recent: MeanSquares,
}

impl Score {
    pub fn add(&mut self, t: Micros, led: f64, unled: f64) {
        let dt = since(&mut self.last_t, t);
        self.long.add((-dt / MEMORY_S).exp(), led, unled);
        self.recent.add((-dt / RECENT_MEMORY_S).exp(), led, unled);
    }

    /// The lead's mean square error over no lead's, once there is enough to tell.
    pub fn gain(&self) -> Option<f64> {
        let l = &self.long;
        (l.weight >= EVAL_MIN && l.none > 0.0).then(|| l.lead / l.none)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_known_weights() {
        let mut f = Fit::<3>::new();
        let w = [0.5, -1.25, 2.0];
        // Many samples against the prior's 30: the data rule.
        for i in 0..6000 {
            let x = [
                (i as f64 * 0.37).sin(),
                (i as f64 * 0.11).cos(),
                ((i * i) % 7) as f64 - 3.0,
            ];
            let y: f64 = w.iter().zip(&x).map(|(a, b)| a * b).sum();
            f.add(i * 100_000, &x, y, &[0.0; 3]);
        }
        let got = f.predict(&[1.0, 0.0, 0.0]);
        assert!((got - 0.5).abs() < 0.02, "{got}");
        assert!((f.predict(&[0.0, 0.0, 1.0]) - 2.0).abs() < 0.02);
    }

    #[test]
    fn with_few_samples_the_prior_holds() {
        let mut f = Fit::<1>::new();
        for i in 0..20 {
            f.add(i, &[1.0], 0.0, &[1.0]);
        }
        // 20 samples of 0 against 30 samples' worth of 1.
        assert!(
            (f.predict(&[1.0]) - 0.6).abs() < 1e-6,
            "{}",
            f.predict(&[1.0])
        );
    }
}
