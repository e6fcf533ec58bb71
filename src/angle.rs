//! Angle arithmetic for headings in degrees. Wrap-around at 0/360 is where heading code breaks,
//! so every difference, mean and interpolation of headings goes through here.

/// Maps any angle to [-180, 180).
#[inline]
pub fn wrap180(x: f64) -> f64 {
    // Nearly every call is the difference of two headings in [0, 360): one turn at most to undo,
    // without a call to floor (a libm function on baseline x86-64).
    if (-180.0..180.0).contains(&x) {
        return x;
    }
    if (180.0..540.0).contains(&x) {
        return x - 360.0;
    }
    if (-540.0..-180.0).contains(&x) {
        return x + 360.0;
    }
    // floor is much cheaper than fmod.
    let r = x - 360.0 * ((x + 180.0) * (1.0 / 360.0)).floor();
    // Rounding can land exactly on the open end for tiny inputs.
    if r >= 180.0 {
        r - 360.0
    } else if r < -180.0 {
        r + 360.0
    } else {
        r
    }
}

/// Maps any angle to [0, 360).
#[inline]
pub fn wrap360(x: f64) -> f64 {
    if (0.0..360.0).contains(&x) {
        return x;
    }
    if (360.0..720.0).contains(&x) {
        return x - 360.0;
    }
    if (-360.0..0.0).contains(&x) {
        let r = x + 360.0;
        // -1e-17 + 360 rounds to 360 itself.
        return if r < 360.0 { r } else { 0.0 };
    }
    let r = x - 360.0 * (x * (1.0 / 360.0)).floor();
    if (0.0..360.0).contains(&r) {
        r
    } else {
        0.0
    }
}

/// The signed difference `a − b`, in [-180, 180).
#[inline]
pub fn diff(a: f64, b: f64) -> f64 {
    wrap180(a - b)
}

/// Interpolates between headings `a` (at fraction 0) and `b` (at 1) the short way round.
#[inline]
pub fn lerp(a: f64, b: f64, frac: f64) -> f64 {
    wrap360(a + diff(b, a) * frac)
}

/// Accumulates a circular mean of headings (unit vectors), so 359° and 1° average to 0°.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CircularMean {
    s: f64,
    c: f64,
    n: u32,
}

impl CircularMean {
    pub fn add(&mut self, deg: f64) {
        self.add_unit(deg.to_radians().sin_cos());
    }

    /// Adds a heading given as its unit vector `(sin, cos)`, already worked out by the caller.
    pub fn add_unit(&mut self, (s, c): (f64, f64)) {
        self.s += s;
        self.c += c;
        self.n += 1;
    }

    pub fn count(&self) -> u32 {
        self.n
    }

    /// The mean heading in [0, 360), or `None` with no samples or no defined direction.
    pub fn mean(&self) -> Option<f64> {
        if self.n == 0 || (self.s.abs() < 1e-12 && self.c.abs() < 1e-12) {
            return None;
        }
        Some(wrap360(self.s.atan2(self.c).to_degrees()))
    }

    /// Mean resultant length in [0, 1]: 1 when all headings agree.
    pub fn resultant(&self) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        (self.s * self.s + self.c * self.c).sqrt() / self.n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wraps_known_values() {
        assert_eq!(wrap180(180.0), -180.0);
        assert_eq!(wrap180(-180.0), -180.0);
        assert_eq!(wrap180(359.0), -1.0);
        assert_eq!(wrap360(-0.5), 359.5);
        assert_eq!(wrap360(360.0), 0.0);
        assert_eq!(wrap360(-1e-17), 0.0);
        assert_eq!(wrap360(719.5), 359.5);
        assert_eq!(wrap180(539.0), 179.0);
        assert_eq!(wrap180(-540.0), -180.0);
        assert_eq!(diff(1.0, 359.0), 2.0);
        assert_eq!(diff(359.0, 1.0), -2.0);
        assert!((lerp(359.0, 1.0, 0.5) - 0.0).abs() < 1e-12);
        assert!((lerp(350.0, 10.0, 0.25) - 355.0).abs() < 1e-12);
    }

    #[test]
    fn circular_mean_across_north() {
        let mut m = CircularMean::default();
        for h in [358.0, 359.0, 1.0, 2.0] {
            m.add(h);
        }
        let mean = m.mean().unwrap();
        assert!(diff(mean, 0.0).abs() < 1e-9, "{mean}");
        assert!(m.resultant() > 0.99);
    }

    proptest! {
        #[test]
        fn wrap180_in_range_and_congruent(x in -1e6f64..1e6) {
            let w = wrap180(x);
            prop_assert!((-180.0..180.0).contains(&w));
            let k = (x - w) / 360.0;
            prop_assert!((k - k.round()).abs() < 1e-6);
        }

        /// The one-turn fast paths agree with the general formula's contract.
        #[test]
        fn one_turn_wraps_in_range_and_congruent(x in -720f64..720.0) {
            let w = wrap180(x);
            prop_assert!((-180.0..180.0).contains(&w));
            prop_assert!(((x - w) / 360.0 - ((x - w) / 360.0).round()).abs() < 1e-12);
            let v = wrap360(x);
            prop_assert!((0.0..360.0).contains(&v));
            let k = (x - v) / 360.0;
            prop_assert!((k - k.round()).abs() < 1e-12 || v == 0.0);
        }

        #[test]
        fn wrap360_in_range(x in -1e6f64..1e6) {
            let w = wrap360(x);
            prop_assert!((0.0..360.0).contains(&w));
        }

        #[test]
        fn diff_is_antisymmetric_and_recovers(a in 0f64..360.0, d in -179.9f64..179.9) {
            let b = wrap360(a + d);
            prop_assert!((diff(b, a) - d).abs() < 1e-9);
            prop_assert!((diff(a, b) + d).abs() < 1e-9);
        }

        #[test]
        fn lerp_stays_on_the_short_arc(a in 0f64..360.0, d in -179.0f64..179.0, f in 0f64..=1.0) {
            let b = wrap360(a + d);
            let m = lerp(a, b, f);
            prop_assert!((0.0..360.0).contains(&m));
            prop_assert!((diff(m, a) - d * f).abs() < 1e-9);
        }

        #[test]
        fn circular_mean_of_a_tight_cluster(c in 0f64..360.0, offs in proptest::collection::vec(-5f64..5.0, 1..50)) {
            let mut m = CircularMean::default();
            for o in &offs { m.add(c + o); }
            let lin: f64 = offs.iter().sum::<f64>() / offs.len() as f64;
            prop_assert!(diff(m.mean().unwrap(), wrap360(c + lin)).abs() < 0.05);
        }
    }
}
