//! The estimator of Griffiths (1994, §5b) for steps without GPS: the previous observed (or
//! estimated) correction blended with the error model, weighted by the change of heading.
//!
//! ```text
//! Δh = wrap180(heading(n) − heading(n−1))
//! |Δh| < 90°:  datafrac = (1 − |sin Δh|)²
//!              correction(n) = datafrac·correction(n−1) + (1 − datafrac)·model(heading(n))
//! otherwise:   correction(n) = model(heading(n))
//! ```
//! The paper prints `[1 − sin(Δh)]²`; with a negative Δh that would exceed 1 and extrapolate
//! away from both data and model, so `|sin|` is what is meant.

use crate::angle::wrap180;

/// The weight kept on the previous correction after a heading change of `dh` degrees.
/// 0 for |Δh| ≥ 90° (model only).
#[inline]
pub fn datafrac(dh: f64) -> f64 {
    let dh = wrap180(dh);
    if dh.abs() >= 90.0 {
        return 0.0;
    }
    let k = 1.0 - dh.to_radians().sin().abs();
    k * k
}

/// [`datafrac`] of the heading change whose sine and cosine are `sin_dh` and `cos_dh`: the same
/// function, for callers that hold headings as unit vectors (the real-time estimator, on every
/// gyro sentence in a gap), without trigonometry. Beyond 90° either way the cosine is negative.
#[inline]
pub fn datafrac_unit(sin_dh: f64, cos_dh: f64) -> f64 {
    if cos_dh <= 0.0 {
        return 0.0;
    }
    let k = 1.0 - sin_dh.abs().min(1.0);
    k * k
}

/// One step of the estimator: the correction at a heading `dh` degrees from the previous one.
#[inline]
pub fn estimate(previous: f64, dh: f64, model_here: f64) -> f64 {
    blend(datafrac(dh), previous, model_here)
}

/// [`estimate`] with its `datafrac` already worked out: `f` of the previous value, the rest of
/// the model's.
#[inline]
pub fn blend(f: f64, previous: f64, model_here: f64) -> f64 {
    f * previous + (1.0 - f) * model_here
}

/// The e-folding time constant, in steps, of repeated steps with the same heading change:
/// after n steps the previous value keeps `datafrac^n` of its weight.
pub fn time_constant_steps(dh: f64) -> f64 {
    let f = datafrac(dh);
    if f <= 0.0 {
        0.0
    } else {
        -1.0 / f.ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn datafrac_for_the_papers_heading_changes() {
        // Δh = 25°: (1 − sin 25°)² = (1 − 0.42262)² = 0.33337.
        assert!((datafrac(25.0) - 0.333_37).abs() < 1e-5);
        // Δh = 3.8°: (1 − sin 3.8°)² = (1 − 0.066274)² = 0.871845.
        assert!((datafrac(3.8) - 0.871_845).abs() < 1e-5);
        assert_eq!(datafrac(0.0), 1.0);
    }

    #[test]
    fn time_constants_match_the_paper_at_15_minute_steps() {
        // "varying from 15 min (one time step) for a change of 25°, to 120 min for 3.8°".
        // The e-folding constants are 0.91 step (13.7 min) and 7.3 steps (109 min): the paper's
        // figures are rounded ("about"), so hold them to within a tenth.
        let step_min = 15.0;
        let t25 = time_constant_steps(25.0) * step_min;
        let t38 = time_constant_steps(3.8) * step_min;
        assert!((t25 - 15.0).abs() < 2.0, "25°: {t25} min");
        assert!((t38 - 120.0).abs() < 12.0, "3.8°: {t38} min");
    }

    #[test]
    fn model_only_at_and_beyond_90_degrees() {
        for dh in [90.0, -90.0, 120.0, -179.0, 180.0] {
            assert_eq!(datafrac(dh), 0.0, "{dh}");
            assert_eq!(estimate(5.0, dh, -2.0), -2.0);
        }
        assert!(datafrac(89.9) > 0.0);
    }

    #[test]
    fn steady_course_stays_with_the_data() {
        assert_eq!(estimate(-1.5, 0.0, -3.0), -1.5);
    }

    proptest! {
        #[test]
        fn datafrac_from_unit_vectors_is_datafrac(a in 0f64..360.0, b in 0f64..360.0) {
            let (sa, ca) = a.to_radians().sin_cos();
            let (sb, cb) = b.to_radians().sin_cos();
            // sin and cos of a − b from the two unit vectors.
            let f = datafrac_unit(sa * cb - ca * sb, ca * cb + sa * sb);
            prop_assert!((f - datafrac(a - b)).abs() < 1e-12, "{} {}", f, datafrac(a - b));
        }

        #[test]
        fn datafrac_never_above_one_nor_below_zero(dh in -1000f64..1000.0) {
            let f = datafrac(dh);
            prop_assert!((0.0..=1.0).contains(&f));
            // Symmetric: a turn to port weighs like one to starboard.
            prop_assert!((f - datafrac(-dh)).abs() < 1e-12);
        }

        #[test]
        fn estimate_lies_between_data_and_model(prev in -5f64..5.0, dh in -180f64..180.0, m in -5f64..5.0) {
            let e = estimate(prev, dh, m);
            prop_assert!(e >= prev.min(m) - 1e-12 && e <= prev.max(m) + 1e-12);
        }
    }
}
