//! The heading-dependent error model of Griffiths (1994), eq. 2, in both forms.
//!
//! Parametrised by Θm (the correction at heading 0°) and Θi (the correction at 180°):
//! - cosine form: `model(h) = (Θm − Θi)·|cos(h/2)| + Θi` (cusp at 180°, the gyro before the
//!   paper's power failure);
//! - sine form: `model(h) = (Θi − Θm)·|sin(h/2)| + Θm` (cusp at 0°, after it).
//!
//! Both are linear in (Θm, Θi): `model(h) = Θm·wm(h) + Θi·wi(h)` with `wm + wi = 1`, which is
//! what makes the least-squares refit in `fit.rs` a 2×2 solve.

use serde::{Deserialize, Serialize};

/// Which of the two curves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    Cos,
    Sin,
}

impl Form {
    pub fn as_str(&self) -> &'static str {
        match self {
            Form::Cos => "cos",
            Form::Sin => "sin",
        }
    }

    /// The weights `(wm, wi)` of Θm and Θi at heading `h` (degrees).
    #[inline]
    pub fn weights(&self, h: f64) -> (f64, f64) {
        let half = (h.to_radians() / 2.0).abs();
        match self {
            Form::Cos => {
                let c = half.cos().abs();
                (c, 1.0 - c)
            }
            Form::Sin => {
                let s = half.sin().abs();
                (1.0 - s, s)
            }
        }
    }
}

/// A tuned error model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorModel {
    pub form: Form,
    /// Correction at heading 0°, degrees.
    pub theta_m: f64,
    /// Correction at heading 180°, degrees.
    pub theta_i: f64,
}

impl ErrorModel {
    /// The correction (a-ghdg, GPS − gyro) the model predicts at gyro heading `h`.
    #[inline]
    pub fn value(&self, h: f64) -> f64 {
        let (wm, wi) = self.form.weights(h);
        self.theta_m * wm + self.theta_i * wi
    }

    /// [`ErrorModel::value`] at the heading whose cosine is `cos_h`: |cos(h/2)| and |sin(h/2)|
    /// are √((1 ± cos h)/2), so a caller holding the heading as a unit vector needs no
    /// trigonometry.
    #[inline]
    pub fn value_unit(&self, cos_h: f64) -> f64 {
        let half = |x: f64| (0.5 * x).max(0.0).sqrt();
        let (wm, wi) = match self.form {
            Form::Cos => {
                let c = half(1.0 + cos_h);
                (c, 1.0 - c)
            }
            Form::Sin => {
                let s = half(1.0 - cos_h);
                (1.0 - s, s)
            }
        };
        self.theta_m * wm + self.theta_i * wi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's day 334 (Table 2): Θm −1.11°, Θi −2.89°.
    const DAY334_COS: ErrorModel = ErrorModel {
        form: Form::Cos,
        theta_m: -1.11,
        theta_i: -2.89,
    };
    const DAY334_SIN: ErrorModel = ErrorModel {
        form: Form::Sin,
        theta_m: -1.11,
        theta_i: -2.89,
    };

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn cos_form_day_334() {
        // The curve passes through Θm at 0° and Θi at 180° by construction of eq. 2.
        assert!(close(DAY334_COS.value(0.0), -1.11));
        assert!(close(DAY334_COS.value(180.0), -2.89));
        // At 90° and 270°: (Θm − Θi)·cos 45° + Θi = 1.78·0.7071 − 2.89 = −1.6313.
        let at90 = 1.78 * std::f64::consts::FRAC_1_SQRT_2 - 2.89;
        assert!(close(DAY334_COS.value(90.0), at90));
        assert!(close(DAY334_COS.value(270.0), at90));
        assert!((at90 - -1.6313).abs() < 1e-4);
        assert!(close(DAY334_COS.value(360.0), -1.11));
    }

    #[test]
    fn sin_form_day_334() {
        assert!(close(DAY334_SIN.value(0.0), -1.11));
        assert!(close(DAY334_SIN.value(180.0), -2.89));
        // (Θi − Θm)·sin 45° + Θm = −1.78·0.7071 − 1.11 = −2.3687.
        let at90 = -1.78 * std::f64::consts::FRAC_1_SQRT_2 - 1.11;
        assert!(close(DAY334_SIN.value(90.0), at90));
        assert!(close(DAY334_SIN.value(270.0), at90));
        assert!((at90 - -2.3687).abs() < 1e-4);
    }

    #[test]
    fn cusps_are_where_the_paper_puts_them() {
        // Cos form: cusp (kink) at 180°, smooth at 0°. Sin form: the reverse.
        let slope = |m: &ErrorModel, h: f64, d: f64| (m.value(h + d) - m.value(h)) / d;
        let kink = |m: &ErrorModel, h: f64| (slope(m, h, 1e-4) - slope(m, h, -1e-4)).abs();
        assert!(kink(&DAY334_COS, 180.0) > 1e-3 && kink(&DAY334_COS, 0.0) < 1e-5);
        assert!(kink(&DAY334_SIN, 0.0) > 1e-3 && kink(&DAY334_SIN, 180.0) < 1e-5);
    }

    proptest::proptest! {
        #[test]
        fn value_from_the_cosine_is_value(h in -720f64..720.0) {
            for m in [DAY334_COS, ErrorModel { form: Form::Sin, ..DAY334_COS }] {
                let v = m.value_unit(h.to_radians().cos());
                proptest::prop_assert!((v - m.value(h)).abs() < 1e-7, "{} {}", v, m.value(h));
            }
        }
    }

    #[test]
    fn weights_sum_to_one_and_wrap() {
        for h in [-720.0, -90.0, 0.0, 45.0, 179.0, 180.0, 359.9, 725.0] {
            for f in [Form::Cos, Form::Sin] {
                let (a, b) = f.weights(h);
                assert!(close(a + b, 1.0));
                let (c, d) = f.weights(crate::angle::wrap360(h));
                assert!(close(a, c) && close(b, d), "{h} {f:?}");
            }
        }
    }
}
