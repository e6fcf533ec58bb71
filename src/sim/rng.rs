//! The simulator's random numbers: PCG-64 (`rand_pcg`), seeded explicitly, one independent
//! stream per concern so that, for one seed, switching faults off leaves the ship, the gyro and
//! the GPS coverage exactly as they were. A second gyro or receiver draws from streams of its own
//! ([`Rng::for_unit`]), so adding it leaves the first one's numbers exactly as they were.

use rand_core::RngCore;
use rand_pcg::Pcg64;

/// Which part of the simulation a stream feeds. The discriminant is the PCG stream number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stream {
    /// Legs, speeds, turn rates, wave yaw, autopilot wander.
    Ship = 1,
    /// Gyro drift phases, high-frequency jitter, sentence timing.
    Gyro = 2,
    /// Attitude noise and timing.
    Attitude = 3,
    /// The outage process (coverage deck).
    Outages = 4,
    /// Which lines are corrupted, truncated, wild, empty.
    Faults = 5,
}

/// A seeded generator with the few distributions the simulator needs.
#[derive(Clone, Debug)]
pub(crate) struct Rng(Pcg64);

/// SplitMix64: spreads a user seed (often 0, 1, 2...) over the 128-bit PCG state.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    pub(crate) fn new(seed: u64, stream: Stream) -> Rng {
        Rng::for_unit(seed, stream, 0)
    }

    /// The stream of `stream` for instrument `unit` (0 = the primary, whose numbers are those of
    /// [`Rng::new`]); other units take PCG stream numbers of their own, 16 apart.
    pub(crate) fn for_unit(seed: u64, stream: Stream, unit: usize) -> Rng {
        let hi = splitmix(seed ^ 0x005E_ED0F_6790_F1C5);
        let lo = splitmix(hi ^ seed);
        let state = ((hi as u128) << 64) | lo as u128;
        Rng(Pcg64::new(state, stream as u128 + 16 * unit as u128))
    }

    pub(crate) fn u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1).
    pub(crate) fn f64(&mut self) -> f64 {
        (self.u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    /// Log-uniform in [lo, hi) (both > 0): as many durations per octave.
    pub(crate) fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.f64()).exp()
    }

    /// Uniform integer in [0, n) (n > 0), by Lemire's multiply-shift (bias < 2^-32 for small n).
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        ((self.u64() as u128 * n as u128) >> 64) as u64
    }

    /// True with probability p.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.f64() < p
    }

    /// Standard normal by Box–Muller (one of the pair is discarded: simplicity over speed).
    pub(crate) fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.f64(); // (0, 1]
        let u2 = self.f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Exponential with mean 1.
    pub(crate) fn exp1(&mut self) -> f64 {
        -(1.0 - self.f64()).ln()
    }

    /// A random phase in [0, 2π).
    pub(crate) fn phase(&mut self) -> f64 {
        self.range(0.0, std::f64::consts::TAU)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_numbers_and_streams_differ() {
        let mut a = Rng::new(7, Stream::Ship);
        let mut b = Rng::new(7, Stream::Ship);
        let mut c = Rng::new(7, Stream::Gyro);
        let mut d = Rng::new(8, Stream::Ship);
        let xa: Vec<u64> = (0..8).map(|_| a.u64()).collect();
        let xb: Vec<u64> = (0..8).map(|_| b.u64()).collect();
        let xc: Vec<u64> = (0..8).map(|_| c.u64()).collect();
        let xd: Vec<u64> = (0..8).map(|_| d.u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
        assert_ne!(xa, xd);
        let mut e = Rng::for_unit(7, Stream::Ship, 0);
        let mut f = Rng::for_unit(7, Stream::Ship, 1);
        let xe: Vec<u64> = (0..8).map(|_| e.u64()).collect();
        let xf: Vec<u64> = (0..8).map(|_| f.u64()).collect();
        assert_eq!(xa, xe);
        assert_ne!(xa, xf);
        assert_ne!(xc, xf);
    }

    #[test]
    fn distributions_have_the_right_moments() {
        let mut r = Rng::new(1, Stream::Attitude);
        let n = 200_000;
        let (mut s, mut s2, mut e, mut u) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            s += x;
            s2 += x * x;
            e += r.exp1();
            let v = r.f64();
            assert!((0.0..1.0).contains(&v));
            u += v;
        }
        let n = n as f64;
        assert!((s / n).abs() < 0.01);
        assert!((s2 / n - 1.0).abs() < 0.02);
        assert!((e / n - 1.0).abs() < 0.02);
        assert!((u / n - 0.5).abs() < 0.005);
        for _ in 0..1000 {
            assert!(r.below(7) < 7);
            let l = r.log_range(60.0, 600.0);
            assert!((60.0..600.0).contains(&l));
        }
    }
}
