//! The correction's one-sigma uncertainty: what a row's σ is made of, in one place, and how
//! well it covers the error ([`Coverage`], which the simulator's scorer and the held-back
//! scoring of real logs both fill). See docs/method.md, "The uncertainty".
//!
//! - GPS rows ([`gps_row`]): the scatter of the accepted a-ghdg in the window, less the GPS's own
//!   noise, is what varies from one gyro row to the next (the gyro's noise and quantisation, the
//!   pairing's timing); the window mean's standard error is what the correction itself is off by.
//! - A gyro late enough for timing to matter ([`RowPart::Measured`]): the pairs are aligned at
//!   the lag, so their scatter is not what the heading handed on carries (the lead takes most of
//!   the wave yaw the pairs still show, or, without one, the lag leaves more). The row-to-row
//!   part is then the heading's own error against the GPS at the same instant, as the lead's
//!   out-of-sample score measures it, less the GPS's noise.
//! - Estimator and model rows: that, plus the hold-over's growth terms, scaled by what the
//!   estimate's error was seen to be each time GPS came back after a gap ([`GapCalibration`]).

pub use super::gap_calibration::{GapCalibration, GapSums, GROWTH_TERMS};
use super::Source;

/// What a row's error holds beyond the correction's own: one gyro row's part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowPart {
    /// From the pairs: `row2`, the long-run variance of one accepted a-ghdg about the
    /// correction, and the gyro's `resolution` (its step).
    Pairs { row2: f64, resolution: f64 },
    /// Measured on the heading as it is handed on: `v`, its mean square error against the truth
    /// at the same instant, degrees² (the lead's score against the GPS less the GPS's own
    /// noise), which holds the correction's error as well; and the gyro's `resolution`.
    Measured { v: f64, resolution: f64 },
}

/// σ of a GPS row, from its row part and the window: `window2` over `n` is the window mean's
/// standard error (at least the GPS's own), what the correction itself is off by.
///
/// - [`RowPart::Pairs`]: `row2` less the GPS's own `gps_sd²` (never below zero: a GPS better
///   than configured leaves the gyro's part only, not less) is what varies from one gyro row to
///   the next (the gyro's noise and quantisation as the pairs see them, the pairing's timing).
/// - [`RowPart::Measured`]: `v` is already the whole of it but the quantisation's last third,
///   never below the standard error.
///
/// The quantisation, uniform over a step (variance `resolution²/12`), is in every row whole but
/// only two thirds of it in a pair or a score, which interpolate the gyro between two readings
/// (`f² + (1 − f)²`, averaged over the instant `f`), so the last third is added.
///
/// Before the window holds two pairs there is no scatter: `gps_sd` alone, as one GPS heading
/// would have.
pub fn gps_row(part: RowPart, window2: f64, n: usize, gps_sd: f64) -> f64 {
    if n < 2 || !window2.is_finite() {
        return gps_sd;
    }
    let g2 = gps_sd * gps_sd;
    let se2 = window2.max(g2) / n as f64;
    match part {
        RowPart::Pairs { row2, resolution } if row2.is_finite() => {
            ((row2 - g2).max(0.0) + resolution * resolution / 36.0 + se2).sqrt()
        }
        RowPart::Measured { v, resolution } if v.is_finite() => {
            (v.max(se2) + resolution * resolution / 36.0).sqrt()
        }
        _ => gps_sd,
    }
}

/// How many of a source's rows lie within 1σ and 2σ of the truth (or of a held-back GPS
/// heading).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coverage {
    pub n: u64,
    pub within_1: u64,
    pub within_2: u64,
}

impl Coverage {
    /// One row whose error is `err` and whose σ is `sigma`.
    pub fn add(&mut self, err: f64, sigma: f64) {
        self.n += 1;
        let e = err.abs();
        if e <= sigma {
            self.within_1 += 1;
        }
        if e <= 2.0 * sigma {
            self.within_2 += 1;
        }
    }

    /// Share within 1σ, or `None` without rows.
    pub fn share_1(&self) -> Option<f64> {
        (self.n > 0).then(|| self.within_1 as f64 / self.n as f64)
    }

    /// Share within 2σ.
    pub fn share_2(&self) -> Option<f64> {
        (self.n > 0).then(|| self.within_2 as f64 / self.n as f64)
    }
}

/// Pools another run's counts into these (several seeds of a scenario, say).
impl std::ops::AddAssign for Coverage {
    fn add_assign(&mut self, o: Coverage) {
        self.n += o.n;
        self.within_1 += o.within_1;
        self.within_2 += o.within_2;
    }
}

/// The sources coverage is counted for, in the order the tables print them.
pub const COVERAGE_SOURCES: [Source; 5] = [
    Source::Gps,
    Source::Estimator,
    Source::Model,
    Source::Backup,
    Source::None,
];

/// [`Coverage`] of each source's rows: what the simulator's scorer counts against its truth and
/// the held-back scoring of real logs against GPS records, printed alike.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoverageBySource([Coverage; COVERAGE_SOURCES.len()]);

impl CoverageBySource {
    fn index(s: Source) -> usize {
        COVERAGE_SOURCES
            .iter()
            .position(|&c| c == s)
            .expect("every source is listed")
    }

    /// One row of `source` whose error is `err` and whose σ is `sigma`.
    pub fn add(&mut self, source: Source, err: f64, sigma: f64) {
        self.0[Self::index(source)].add(err, sigma);
    }

    pub fn get(&self, s: Source) -> &Coverage {
        &self.0[Self::index(s)]
    }

    /// Whether any row was counted.
    pub fn any(&self) -> bool {
        self.0.iter().any(|c| c.n > 0)
    }

    /// The table's lines: `head` over the columns, then per source with rows `n`, the share
    /// within 1σ and within 2σ; the first column `width` wide.
    pub fn table(&self, head: &str, width: usize) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{head:<width$} {:>8} {:>10} {:>10}",
            "n", "within 1σ", "within 2σ"
        );
        for (s, c) in COVERAGE_SOURCES.iter().zip(&self.0) {
            if c.n > 0 {
                let _ = writeln!(
                    out,
                    "{:<width$} {:>8} {:>10} {:>10}",
                    format!("  correction from {}", s.as_str()),
                    c.n,
                    percent(c.share_1()),
                    percent(c.share_2())
                );
            }
        }
        out
    }
}

/// A share as a percentage for the tables (`-` without rows).
pub fn percent(share: Option<f64>) -> String {
    share.map_or("-".into(), |s| format!("{:.0} %", 100.0 * s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gps_row_is_the_scatter_less_the_gps_plus_the_standard_error() {
        // Scatter 0.062° (0.05° GPS, 0.0367° of gyro), 60 pairs, a gyro of 0.01° steps:
        // √(0.0367² + 0.01²/36 + 0.062²/60).
        let s = gps_row(pairs(0.062 * 0.062, 0.01), 0.062 * 0.062, 60, 0.05);
        let want = (0.062f64.powi(2) - 0.0025 + 1e-4 / 36.0 + 0.062f64.powi(2) / 60.0).sqrt();
        assert!((s - want).abs() < 1e-12 && (s - 0.0378).abs() < 5e-4, "{s}");
        // The simulator's 0.1° gyro: a third of its quantisation, 0.1/√36 = 0.0167°, on top.
        let q = gps_row(pairs(0.0025, 0.1), 0.0025, 60, 0.05);
        assert!(
            (q - (0.01f64 / 36.0 + 0.0025 / 60.0).sqrt()).abs() < 1e-12,
            "{q}"
        );
        // A GPS quieter than configured: only the standard error is left, at the GPS's own.
        assert!((gps_row(pairs(0.0004, 0.0), 0.0004, 25, 0.05) - 0.01).abs() < 1e-12);
        assert_eq!(gps_row(pairs(0.0, 0.1), 0.0, 1, 0.05), 0.05);
    }

    fn pairs(row2: f64, resolution: f64) -> RowPart {
        RowPart::Pairs { row2, resolution }
    }

    #[test]
    fn a_late_gyro_s_gps_row_is_its_measured_error() {
        // The lead's score says the heading is off by 0.08° RMS: that is the row's σ, whatever
        // the pairs' scatter; never below the window mean's standard error.
        let measured = |v| RowPart::Measured { v, resolution: 0.0 };
        let m = gps_row(measured(0.0064), 0.0025, 60, 0.05);
        assert!((m - 0.08).abs() < 1e-12, "{m}");
        let floor = gps_row(measured(0.0), 0.0036, 9, 0.05);
        assert!((floor - 0.02).abs() < 1e-12, "{floor}");
        assert_eq!(gps_row(measured(f64::NAN), 0.0025, 60, 0.05), 0.05);
        // A 0.1° gyro: the third of its quantisation the score's interpolation hides.
        let q = gps_row(
            RowPart::Measured {
                v: 0.0064,
                resolution: 0.1,
            },
            0.0025,
            60,
            0.05,
        );
        assert!((q - (0.0064f64 + 0.01 / 36.0).sqrt()).abs() < 1e-12, "{q}");
    }

    #[test]
    fn coverage_counts_within_one_and_two_sigma() {
        let mut c = Coverage::default();
        for e in [0.5, -1.0, 1.5, -2.5] {
            c.add(e, 1.0);
        }
        assert_eq!((c.n, c.within_1, c.within_2), (4, 2, 3));
        assert_eq!(c.share_1(), Some(0.5));
        assert_eq!(percent(c.share_2()), "75 %");
        assert_eq!(Coverage::default().share_1(), None);
        let mut pooled = c;
        pooled += c;
        assert_eq!((pooled.n, pooled.within_1, pooled.within_2), (8, 4, 6));
    }
}
