//! How good a corrected heading is against the simulator's truth: RMS and largest heading error
//! in degrees, and the cross-track velocity error it puts into ADCP currents (speed × sin error,
//! cm/s), for the raw gyro, the corrected heading (overall, with GPS, inside GPS gaps, and by the
//! engine's source), and the naive alternative of holding the last GPS correction.
//!
//! The naive baseline is computed here from the truth stream alone: while `gps_available` it
//! follows a-ghdg (the true correction, which is what GPS − gyro measures, less the GPS noise)
//! smoothed over 30 s (an exponential mean, as any system would smooth 0.05° noise and the gyro's
//! 0.1° steps), and inside gaps it holds that value. Before the first GPS it passes the gyro.
//!
//! The uncertainty's calibration: with [`Scorer::add_with_sigma`], the share of each source's
//! rows whose |error| is within their 1σ `uncertainty` (and 2σ); an honest σ has about two rows
//! in three within it.
//!
//! Streaming: [`Scorer`] keeps sums, not samples; feed it in time order.

use super::ship::KNOT;
use super::Truth;
use crate::angle::wrap180;
use crate::engine::sigma::{Coverage, CoverageBySource};
use crate::engine::Source;
use crate::time::Micros;
use std::fmt;

/// Smoothing time constant of the hold-last baseline's correction, seconds.
pub const HOLD_SMOOTHING_S: f64 = 30.0;

/// Error statistics of one heading series.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    pub n: u64,
    /// RMS heading error, degrees.
    pub rms_deg: f64,
    /// Largest |heading error|, degrees.
    pub max_deg: f64,
    /// Mean heading error (signed), degrees.
    pub mean_deg: f64,
    /// RMS cross-track velocity error, speed × sin(error), cm/s.
    pub rms_cms: f64,
    /// Largest |cross-track velocity error|, cm/s.
    pub max_cms: f64,
}

#[derive(Clone, Copy, Debug, Default)]
struct Acc {
    n: u64,
    sum: f64,
    sum2: f64,
    max: f64,
    vsum2: f64,
    vmax: f64,
}

impl Acc {
    fn add(&mut self, err_deg: f64, speed_kn: f64) {
        let v = speed_kn * KNOT * err_deg.to_radians().sin() * 100.0;
        self.n += 1;
        self.sum += err_deg;
        self.sum2 += err_deg * err_deg;
        self.max = self.max.max(err_deg.abs());
        self.vsum2 += v * v;
        self.vmax = self.vmax.max(v.abs());
    }

    fn stats(&self) -> ErrorStats {
        if self.n == 0 {
            return ErrorStats::default();
        }
        let n = self.n as f64;
        ErrorStats {
            n: self.n,
            rms_deg: (self.sum2 / n).sqrt(),
            max_deg: self.max,
            mean_deg: self.sum / n,
            rms_cms: (self.vsum2 / n).sqrt(),
            max_cms: self.vmax,
        }
    }
}

/// The whole comparison.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Score {
    pub raw: ErrorStats,
    pub corrected: ErrorStats,
    pub corrected_gps: ErrorStats,
    pub corrected_gap: ErrorStats,
    pub hold_last: ErrorStats,
    pub hold_last_gap: ErrorStats,
    /// Corrected heading by the engine's source: gps, estimator, model, none.
    pub by_source: [ErrorStats; 4],
    /// Rows within 1σ and 2σ by source (rows given a σ only).
    pub coverage: CoverageBySource,
}

const SOURCES: [Source; 4] = [Source::Gps, Source::Estimator, Source::Model, Source::None];

fn source_index(s: Source) -> usize {
    match s {
        Source::Gps => 0,
        Source::Estimator => 1,
        Source::Model => 2,
        // No gyro corrected: scored with the rows without a correction.
        Source::None | Source::Backup => 3,
    }
}

impl Score {
    /// Statistics of the corrected heading from one source.
    pub fn source(&self, s: Source) -> &ErrorStats {
        &self.by_source[source_index(s)]
    }

    /// How the rows from one source are covered by their σ.
    pub fn coverage(&self, s: Source) -> &Coverage {
        self.coverage.get(s)
    }

    /// The calibration lines: per source with rows, `n`, the share within 1σ and within 2σ.
    pub fn coverage_table(&self) -> String {
        self.coverage.table("uncertainty against the truth", 36)
    }

    /// How many times smaller the RMS error inside gaps is than holding the last correction
    /// (`None` without gap samples or with a perfect correction).
    pub fn gap_improvement(&self) -> Option<f64> {
        if self.corrected_gap.n == 0 || self.corrected_gap.rms_deg == 0.0 {
            None
        } else {
            Some(self.hold_last_gap.rms_deg / self.corrected_gap.rms_deg)
        }
    }
}

/// Accumulates a [`Score`] from (truth, corrected heading, source) in time order.
#[derive(Clone, Debug, Default)]
pub struct Scorer {
    raw: Acc,
    corrected: Acc,
    corrected_gps: Acc,
    corrected_gap: Acc,
    hold_last: Acc,
    hold_last_gap: Acc,
    by_source: [Acc; 4],
    coverage: CoverageBySource,
    hold: Option<(Micros, f64)>,
}

impl Scorer {
    pub fn new() -> Scorer {
        Scorer::default()
    }

    /// One gyro sentence: its truth, the corrected heading emitted for it, and where the
    /// correction came from (no σ: not counted in the coverage).
    pub fn add(&mut self, truth: &Truth, corrected_heading: f64, source: Source) {
        self.add_with_sigma(truth, corrected_heading, source, f64::NAN);
    }

    /// [`Scorer::add`] with the row's 1σ `uncertainty`, degrees, which the coverage counts
    /// (NaN: not counted).
    pub fn add_with_sigma(
        &mut self,
        truth: &Truth,
        corrected_heading: f64,
        source: Source,
        sigma: f64,
    ) {
        let v = truth.speed_kn;
        let raw = wrap180(truth.gyro_heading - truth.true_heading);
        let err = wrap180(corrected_heading - truth.true_heading);
        self.raw.add(raw, v);
        self.corrected.add(err, v);
        if truth.gps_available {
            self.corrected_gps.add(err, v);
        } else {
            self.corrected_gap.add(err, v);
        }
        self.by_source[source_index(source)].add(err, v);
        if !sigma.is_nan() {
            self.coverage.add(source, err, sigma);
        }

        // The naive system: smooth a-ghdg while GPS is there, hold it while it is not.
        if truth.gps_available {
            self.hold = Some(match self.hold {
                Some((t0, c)) if truth.t >= t0 => {
                    let a = 1.0 - (-((truth.t - t0) as f64 / 1e6) / HOLD_SMOOTHING_S).exp();
                    (truth.t, c + a * wrap180(truth.true_correction - c))
                }
                _ => (truth.t, truth.true_correction),
            });
        }
        let hold = self.hold.map_or(0.0, |h| h.1);
        let herr = wrap180(truth.gyro_heading + hold - truth.true_heading);
        self.hold_last.add(herr, v);
        if !truth.gps_available {
            self.hold_last_gap.add(herr, v);
        }
    }

    pub fn score(&self) -> Score {
        let mut by_source = [ErrorStats::default(); 4];
        for (o, a) in by_source.iter_mut().zip(&self.by_source) {
            *o = a.stats();
        }
        Score {
            raw: self.raw.stats(),
            corrected: self.corrected.stats(),
            corrected_gps: self.corrected_gps.stats(),
            corrected_gap: self.corrected_gap.stats(),
            hold_last: self.hold_last.stats(),
            hold_last_gap: self.hold_last_gap.stats(),
            by_source,
            coverage: self.coverage,
        }
    }
}

/// Scores a whole series of (truth, corrected heading, source) in time order.
pub fn score<I: IntoIterator<Item = (Truth, f64, Source)>>(pairs: I) -> Score {
    let mut s = Scorer::new();
    for (t, h, src) in pairs {
        s.add(&t, h, src);
    }
    s.score()
}

impl fmt::Display for Score {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<26} {:>9} {:>8} {:>8} {:>8} {:>10} {:>10}",
            "heading error", "n", "mean °", "RMS °", "max °", "RMS cm/s", "max cm/s"
        )?;
        let row = |f: &mut fmt::Formatter<'_>, name: &str, s: &ErrorStats| {
            if s.n == 0 {
                writeln!(
                    f,
                    "{name:<26} {:>9} {:>8} {:>8} {:>8} {:>10} {:>10}",
                    0, "-", "-", "-", "-", "-"
                )
            } else {
                writeln!(
                    f,
                    "{name:<26} {:>9} {:>8.3} {:>8.3} {:>8.3} {:>10.2} {:>10.2}",
                    s.n, s.mean_deg, s.rms_deg, s.max_deg, s.rms_cms, s.max_cms
                )
            }
        };
        row(f, "raw gyro", &self.raw)?;
        row(f, "corrected", &self.corrected)?;
        row(f, "  with GPS", &self.corrected_gps)?;
        row(f, "  in GPS gaps", &self.corrected_gap)?;
        for (s, st) in SOURCES.iter().zip(&self.by_source) {
            if st.n > 0 {
                row(f, &format!("  source {}", s.as_str()), st)?;
            }
        }
        row(f, "hold last GPS correction", &self.hold_last)?;
        row(f, "  in GPS gaps", &self.hold_last_gap)?;
        if let Some(k) = self.gap_improvement() {
            writeln!(f, "in GPS gaps the corrected heading is {k:.1}× better than holding the last correction")?;
        }
        if self.coverage.any() {
            f.write_str(&self.coverage_table())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(t: Micros, true_heading: f64, gyro: f64, gps: bool, speed: f64) -> Truth {
        Truth {
            t,
            true_heading,
            gyro_heading: gyro,
            true_correction: wrap180(true_heading - gyro),
            gps_available: gps,
            speed_kn: speed,
            latitude: -67.0,
        }
    }

    #[test]
    fn perfect_correction_scores_zero() {
        let pairs = (0..1000).map(|i| {
            let th = (i as f64 * 0.7) % 360.0;
            let g = (th + 2.0) % 360.0;
            (truth(i * 200_000, th, g, i % 3 != 0, 9.0), th, Source::Gps)
        });
        let s = score(pairs);
        assert_eq!(s.corrected.n, 1000);
        assert_eq!(s.corrected.rms_deg, 0.0);
        assert_eq!(s.corrected.max_deg, 0.0);
        assert_eq!(s.corrected_gap.rms_cms, 0.0);
        assert!((s.raw.rms_deg - 2.0).abs() < 1e-9);
        assert!((s.raw.mean_deg - 2.0).abs() < 1e-9);
    }

    #[test]
    fn constant_error_gives_its_rms_and_cross_track_velocity() {
        // Corrected heading 0.5° to the right at 10 kn, across north: 10 kn × 0.5144 m/s ×
        // sin 0.5° = 4.489 cm/s.
        let pairs = (0..500).map(|i| {
            let th = if i % 2 == 0 { 359.9 } else { 0.1 };
            (
                truth(i * 200_000, th, th, true, 10.0),
                (th + 0.5) % 360.0,
                Source::Estimator,
            )
        });
        let s = score(pairs);
        assert!(
            (s.corrected.rms_deg - 0.5).abs() < 1e-9,
            "{}",
            s.corrected.rms_deg
        );
        assert!((s.corrected.max_deg - 0.5).abs() < 1e-9);
        let v = 10.0 * 1852.0 / 3600.0 * 0.5f64.to_radians().sin() * 100.0;
        assert!(
            (s.corrected.rms_cms - v).abs() < 1e-9 && (v - 4.489).abs() < 1e-3,
            "{v}"
        );
        assert_eq!(s.source(Source::Estimator).n, 500);
        assert_eq!(s.corrected_gap.n, 0);
    }

    #[test]
    fn hold_last_freezes_the_correction_in_gaps() {
        // Correction 1.0° with GPS, then 2.0° in a gap: holding makes the gap error 1.0°.
        let mut sc = Scorer::new();
        for i in 0..3000 {
            sc.add(
                &truth(i * 200_000, 100.0, 99.0, true, 8.0),
                100.0,
                Source::Gps,
            );
        }
        for i in 3000..4000 {
            sc.add(
                &truth(i * 200_000, 100.0, 98.0, false, 8.0),
                100.1,
                Source::Model,
            );
        }
        let s = sc.score();
        assert!(
            (s.hold_last_gap.rms_deg - 1.0).abs() < 1e-6,
            "{}",
            s.hold_last_gap.rms_deg
        );
        assert!((s.corrected_gap.rms_deg - 0.1).abs() < 1e-9);
        assert!((s.gap_improvement().unwrap() - 10.0).abs() < 1e-4);
        let table = s.to_string();
        assert!(table.contains("hold last GPS correction"), "{table}");
        assert!(table.contains("10.0× better"), "{table}");
        // No σ given: no coverage.
        assert!(!s.coverage.any() && !table.contains("within 1σ"));
    }

    #[test]
    fn coverage_is_the_share_of_each_source_s_rows_within_their_sigma() {
        // Errors 0.00, 0.01, ..., 0.09° against σ 0.05° (gps): 0.00–0.05 within 1σ (6 of 10),
        // all within 2σ; the estimator rows 0.2° off with σ 0.1°: on the 2σ line, inside.
        let mut sc = Scorer::new();
        for i in 0..10 {
            let e = i as f64 * 0.01;
            sc.add_with_sigma(
                &truth(i, 100.0, 99.0, true, 8.0),
                100.0 + e,
                Source::Gps,
                0.05 + 1e-9,
            );
        }
        for i in 10..14 {
            sc.add_with_sigma(
                &truth(i, 100.0, 99.0, false, 8.0),
                99.8,
                Source::Estimator,
                0.1 + 1e-9,
            );
        }
        sc.add(&truth(20, 100.0, 99.0, false, 8.0), 99.0, Source::Model);
        let s = sc.score();
        let g = s.coverage(Source::Gps);
        assert_eq!((g.n, g.within_1, g.within_2), (10, 6, 10));
        let e = s.coverage(Source::Estimator);
        assert_eq!((e.n, e.within_1, e.within_2), (4, 0, 4));
        assert_eq!(s.coverage(Source::Model).n, 0);
        let table = s.coverage_table();
        assert!(table.contains("correction from gps"), "{table}");
        assert!(
            table.contains("60 %") && table.contains("100 %") && table.contains("0 %"),
            "{table}"
        );
        assert!(!table.contains("from model"), "{table}");
    }
}
