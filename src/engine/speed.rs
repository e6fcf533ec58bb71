//! The gyro speed error of paper eq. 1 (Bowditch 1977): `Δ = 0.0635·S·cos C·sec L` degrees,
//! S in knots, C the course, L the latitude. A correctly set gyro compensates it; gyrofix reports
//! it, and applies it only where the operator says the gyro's compensation is off.

/// Degrees, or `None` where sec L blows up (within 0.5° of a pole) or inputs are not finite.
pub fn speed_error(speed_kn: f64, course: f64, latitude: f64) -> Option<f64> {
    let c = latitude.to_radians().cos();
    if !(speed_kn.is_finite() && course.is_finite() && latitude.is_finite())
        || c < 0.5f64.to_radians().sin()
    {
        return None;
    }
    Some(0.0635 * speed_kn * course.to_radians().cos() / c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drake_passage_figures() {
        // Paper §4b: "−1.00° for 165°/8 kt at 61°S" (the formula gives −1.012).
        let at61 = speed_error(8.0, 165.0, -61.0).unwrap();
        assert!((at61 - -1.00).abs() < 0.015, "{at61}");
        // "and −0.77° at 52°S": the formula gives −0.797, about −0.8.
        let at52 = speed_error(8.0, 165.0, -52.0).unwrap();
        assert!((at52 - -0.80).abs() < 0.01, "{at52}");
        // The predicted change over the section, which the paper puts at 0.23°.
        assert!(((at52 - at61) - 0.215).abs() < 0.01);
    }

    #[test]
    fn zero_on_east_west_courses_and_undefined_at_the_pole() {
        assert!(speed_error(10.0, 90.0, 45.0).unwrap().abs() < 1e-12);
        assert_eq!(speed_error(10.0, 0.0, 90.0), None);
        assert_eq!(speed_error(f64::NAN, 0.0, 10.0), None);
    }
}
