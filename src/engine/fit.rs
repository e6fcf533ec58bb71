//! Refitting Θm and Θi of the error model from good steps, by least squares, with the paper's
//! coverage rule: a parameter the step headings do not constrain keeps its previous (or nominal)
//! value, and the fit says so ("Θi nominal as no courses near 180°", Table 2, days 344–346).

use super::model::{ErrorModel, Form};
use crate::angle::diff;
use crate::time::Micros;
use serde::{Deserialize, Serialize};

/// One good step: its time, the gyro's mean heading and the step's robust mean a-ghdg.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepObs {
    pub t: Micros,
    pub heading: f64,
    pub correction: f64,
}

/// Which headings count as constraining Θm (near 0°) and Θi (near 180°).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coverage {
    /// Degrees either side of 0° / 180°.
    pub within: f64,
    /// Steps needed in that sector.
    pub steps: usize,
}

/// The outcome of a fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    pub model: ErrorModel,
    /// Θm came from the data (not the prior).
    pub m_fitted: bool,
    pub i_fitted: bool,
    pub steps: usize,
    /// RMS of the steps about the fitted curve, degrees.
    pub rms: f64,
    /// Empty, or what was held and why, in the paper's words.
    pub comment: String,
}

/// Fits one form. `prior` supplies the values a parameter keeps when the headings do not
/// constrain it; without a prior such a parameter takes the flat (constant) fit.
pub fn fit(steps: &[StepObs], form: Form, prior: Option<ErrorModel>, cov: Coverage) -> Option<Fit> {
    if steps.is_empty() {
        return None;
    }
    let near = |target: f64| {
        steps
            .iter()
            .filter(|s| diff(s.heading, target).abs() <= cov.within)
            .count()
            >= cov.steps
    };
    let (m_cov, i_cov) = (near(0.0), near(180.0));
    let (mut smm, mut smi, mut sii, mut sym, mut syi, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for s in steps {
        let (wm, wi) = form.weights(s.heading);
        smm += wm * wm;
        smi += wm * wi;
        sii += wi * wi;
        sym += s.correction * wm;
        syi += s.correction * wi;
        sy += s.correction;
    }
    let mean = sy / steps.len() as f64;
    let mut comment = String::new();
    let (theta_m, theta_i, m_fitted, i_fitted) = match (m_cov, i_cov) {
        (true, true) => {
            let det = smm * sii - smi * smi;
            if det.abs() < 1e-9 * (smm * sii).max(1e-300) {
                comment.push_str("flat: headings do not separate Θm and Θi");
                (mean, mean, true, true)
            } else {
                (
                    (sym * sii - syi * smi) / det,
                    (syi * smm - sym * smi) / det,
                    true,
                    true,
                )
            }
        }
        (true, false) => match prior {
            Some(p) => {
                comment.push_str("Θi nominal as no courses near 180°");
                ((sym - p.theta_i * smi) / smm, p.theta_i, true, false)
            }
            None => {
                comment.push_str("Θi = Θm (flat) as no courses near 180°");
                (mean, mean, true, false)
            }
        },
        (false, true) => match prior {
            Some(p) => {
                comment.push_str("Θm nominal as no courses near 0°");
                (p.theta_m, (syi - p.theta_m * smi) / sii, false, true)
            }
            None => {
                comment.push_str("Θm = Θi (flat) as no courses near 0°");
                (mean, mean, false, true)
            }
        },
        (false, false) => match prior {
            Some(p) => {
                comment.push_str("Θm, Θi nominal as no courses near 0° or 180°");
                (p.theta_m, p.theta_i, false, false)
            }
            None => {
                comment.push_str("flat as no courses near 0° or 180°");
                (mean, mean, false, false)
            }
        },
    };
    let model = ErrorModel {
        form,
        theta_m,
        theta_i,
    };
    let rms = rms_about(steps, &model);
    Some(Fit {
        model,
        m_fitted,
        i_fitted,
        steps: steps.len(),
        rms,
        comment,
    })
}

/// RMS of the steps about a model.
pub fn rms_about(steps: &[StepObs], model: &ErrorModel) -> f64 {
    if steps.is_empty() {
        return 0.0;
    }
    let ss: f64 = steps
        .iter()
        .map(|s| (s.correction - model.value(s.heading)).powi(2))
        .sum();
    (ss / steps.len() as f64).sqrt()
}

/// Fits both forms and keeps `current` unless the other fits clearly better (RMS under 0.8× and
/// both fits constrained by the data), so that `auto` does not flap between near-equal curves.
pub fn fit_auto(
    steps: &[StepObs],
    current: Form,
    prior: Option<ErrorModel>,
    cov: Coverage,
) -> Option<Fit> {
    let other = match current {
        Form::Cos => Form::Sin,
        Form::Sin => Form::Cos,
    };
    let prior_for = |f: Form| prior.map(|p| ErrorModel { form: f, ..p });
    let a = fit(steps, current, prior_for(current), cov)?;
    let b = fit(steps, other, prior_for(other), cov)?;
    let informative = b.m_fitted && b.i_fitted;
    if informative && b.rms < 0.8 * a.rms - 0.01 {
        Some(b)
    } else {
        Some(a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const COV: Coverage = Coverage {
        within: 45.0,
        steps: 3,
    };

    /// Deterministic noise (a small LCG) so the test does not depend on a RNG crate.
    fn noise(seed: &mut u64) -> f64 {
        let mut sum = 0.0;
        for _ in 0..12 {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            sum += (*seed >> 11) as f64 / (1u64 << 53) as f64;
        }
        sum - 6.0 // approximately N(0, 1)
    }

    fn synthetic(truth: &ErrorModel, headings: &[f64], sd: f64, seed: u64) -> Vec<StepObs> {
        let mut s = seed;
        headings
            .iter()
            .enumerate()
            .map(|(i, &h)| StepObs {
                t: i as i64,
                heading: h,
                correction: truth.value(h) + sd * noise(&mut s),
            })
            .collect()
    }

    fn box_headings() -> Vec<f64> {
        // The paper's box survey: north and south legs with east joining legs, plus yaw.
        (0..96)
            .map(|i| [0.0, 90.0, 180.0, 90.0][i % 4] + ((i * 7) % 11) as f64 - 5.0)
            .collect()
    }

    #[test]
    fn recovers_day_334_in_the_cos_form() {
        let truth = ErrorModel {
            form: Form::Cos,
            theta_m: -1.11,
            theta_i: -2.89,
        };
        let f = fit(
            &synthetic(&truth, &box_headings(), 0.1, 1),
            Form::Cos,
            None,
            COV,
        )
        .unwrap();
        assert!((f.model.theta_m - -1.11).abs() < 0.05, "{f:?}");
        assert!((f.model.theta_i - -2.89).abs() < 0.05, "{f:?}");
        assert!(f.m_fitted && f.i_fitted && f.comment.is_empty());
        assert!((f.rms - 0.1).abs() < 0.03, "rms {}", f.rms);
    }

    #[test]
    fn recovers_day_335_in_the_sin_form() {
        let truth = ErrorModel {
            form: Form::Sin,
            theta_m: -2.77,
            theta_i: -1.34,
        };
        let f = fit(
            &synthetic(&truth, &box_headings(), 0.1, 2),
            Form::Sin,
            None,
            COV,
        )
        .unwrap();
        assert!((f.model.theta_m - -2.77).abs() < 0.05, "{f:?}");
        assert!((f.model.theta_i - -1.34).abs() < 0.05, "{f:?}");
    }

    #[test]
    fn auto_picks_the_form_that_generated_the_data() {
        let sin = ErrorModel {
            form: Form::Sin,
            theta_m: -2.77,
            theta_i: -1.34,
        };
        let f = fit_auto(
            &synthetic(&sin, &box_headings(), 0.1, 3),
            Form::Cos,
            None,
            COV,
        )
        .unwrap();
        assert_eq!(f.model.form, Form::Sin);
        let cos = ErrorModel {
            form: Form::Cos,
            theta_m: -1.11,
            theta_i: -2.89,
        };
        let f = fit_auto(
            &synthetic(&cos, &box_headings(), 0.1, 4),
            Form::Sin,
            None,
            COV,
        )
        .unwrap();
        assert_eq!(f.model.form, Form::Cos);
    }

    #[test]
    fn holds_theta_i_when_no_course_is_near_180() {
        // Table 2, day 344: "Θi nominal as no courses near 180°".
        let truth = ErrorModel {
            form: Form::Cos,
            theta_m: -3.77,
            theta_i: -1.80,
        };
        let headings: Vec<f64> = (0..40).map(|i| [350.0, 10.0, 60.0, 300.0][i % 4]).collect();
        let prior = ErrorModel {
            form: Form::Cos,
            theta_m: -4.00,
            theta_i: -1.80,
        };
        let f = fit(
            &synthetic(&truth, &headings, 0.05, 5),
            Form::Cos,
            Some(prior),
            COV,
        )
        .unwrap();
        assert_eq!(f.model.theta_i, -1.80);
        assert!(!f.i_fitted && f.m_fitted);
        assert_eq!(f.comment, "Θi nominal as no courses near 180°");
        assert!((f.model.theta_m - -3.77).abs() < 0.05, "{f:?}");
    }

    #[test]
    fn holds_both_without_coverage_and_says_so() {
        let headings: Vec<f64> = (0..20).map(|i| 85.0 + i as f64).collect();
        let prior = ErrorModel {
            form: Form::Cos,
            theta_m: -1.0,
            theta_i: -2.0,
        };
        let truth = ErrorModel {
            form: Form::Cos,
            theta_m: 3.0,
            theta_i: 3.0,
        };
        let f = fit(
            &synthetic(&truth, &headings, 0.05, 6),
            Form::Cos,
            Some(prior),
            COV,
        )
        .unwrap();
        assert_eq!((f.model.theta_m, f.model.theta_i), (-1.0, -2.0));
        assert!(f.comment.contains("no courses near 0° or 180°"));
        let flat = fit(&synthetic(&truth, &headings, 0.05, 6), Form::Cos, None, COV).unwrap();
        assert!(
            (flat.model.theta_m - 3.0).abs() < 0.05 && flat.model.theta_m == flat.model.theta_i
        );
    }

    #[test]
    fn empty_is_no_fit() {
        assert!(fit(&[], Form::Cos, None, COV).is_none());
    }
}
