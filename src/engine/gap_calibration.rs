//! The hold-over σ's calibration: the scales of its growth terms, learnt each time the GPS
//! returns after a gap from how far the estimate just before was off the GPS correction just
//! after, and only from a grown engine's returns ([`GapCalibration`]). Saved in the engine's
//! state as its sums ([`GapSums`]). See docs/method.md, "The uncertainty".

use crate::time::Micros;

/// The hold-over's growth terms, in the order of [`GapCalibration::scales`]: the drift growing
/// linearly with the GPS's age (as configured, `drift_per_hour·age`), the drift as a random
/// walk (variance `drift_per_hour²·age`, in hours: the same at an hour's age, less after), the
/// drift as a bounded swing (`drift_per_hour·min(age, 1 h)`: a gyro's drift with time and its
/// diurnal term come and go, Fig. 2), the model's error as the data's weight falls, and the
/// model's staleness: the drift, at `drift_per_hour`, over the hours by which the model's data
/// at the heading are older than the GPS anchor, in the model's share (`steps::StandsAt`).
pub const GROWTH_TERMS: usize = 5;
/// The columns of the calibration's regression: the growth terms, then the fixed part (the GPS
/// corrections' own σ² at both ends), whose scale is learnt beside them but not applied to rows.
const COLUMNS: usize = GROWTH_TERMS + 1;
/// Each column's scale² before any gap: as configured, linear drift, model and staleness
/// only, and the fixed part as the GPS rows' σ² says.
const PRIOR_SCALE2: [f64; COLUMNS] = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
/// Pseudo-gap-hours of the prior, for each column (a return weighs its gap's hours). A gap's
/// equation is normalised by its predicted variance, so the prior's pseudo-gap is one whose
/// error was exactly as predicted; real gaps with much less error than predicted carry small
/// values, and a whole pseudo-gap then held the linear drift near its configured figure and
/// the terms not configured at 0 however flat the errors ran (stationary: σ 0.28° at 2–4 h for
/// errors of 0.08°). A tenth for the configured drift and the staleness (a drift too), a
/// hundredth for the others; the model's term, whose share of a gap's variance is tiny, and
/// the fixed part keep a whole one.
const PRIOR_GAPS: [f64; COLUMNS] = [0.1, 0.01, 0.01, 1.0, 0.1, 1.0];
/// The least weight of a return, hours: a gap shorter than a minute still stands for its
/// check.
const MIN_WEIGHT_H: f64 = 1.0 / 60.0;
/// The layout of the sums this version saves ([`GapSums::layout`]).
const LAYOUT: u32 = 2;
/// One gap's squared error counts at most this many times its predicted variance (a 3σ miss):
/// a wild one cannot swing the scales either.
const Z2_MAX: f64 = 9.0;
/// No scale goes above this.
const SCALE_MAX: f64 = 4.0;
/// A grown engine's returns the calibration rests on before its scales replace the young
/// ones.
const GROWN_MIN: u64 = 5;

/// The scales of the hold-over's growth terms ([`GROWTH_TERMS`]), learnt each time the GPS
/// returns after a gap: the estimate just before the return is off the GPS correction just
/// after by `d`, whose variance is taken as `a₀·F + Σ aᵢ·Gᵢ`: `F` the fixed part (the GPS
/// rows' σ², both sides), `Gᵢ` the growth terms as configured and `aᵢ` their squared scales.
/// `a₀` is learnt too, as the difference of two window means does not carry the rows' own
/// scatter that their σ holds (on the simulator `d` at a minute's gap is a third of `√F`); it
/// only keeps the fixed part out of the growth terms. Each gap is one equation
/// `d² = a₀·F + Σ aᵢ·Gᵢ`, divided by its predicted variance, with `d²` clamped at `Z2_MAX`
/// times it; the `aᵢ` are their non-negative least squares with a prior of `PRIOR_GAPS`
/// gap-hours at `PRIOR_SCALE2`.
///
/// Each equation weighs the hours of its gap (at least `MIN_WEIGHT_H`): a return stands for
/// the rows of its gap, and the σ is judged on rows. Counted alike, a day's dozens of
/// one-minute dropouts outvoted its few long gaps, where nearly all hold-over rows are: the
/// short gaps' excess (the gyro's short-period wander) chose the random walk, which then grew
/// too wide over hours (Drake Passage, eight seeds: 84 % of rows within 1σ; weighted, 73 %).
/// Deterministic: it
/// changes only when a gap is closed. Saved in the engine's state as its sums
/// ([`GapSums`]), so that a restart does not begin again from the prior; the scales are
/// solved from them afresh.
///
/// Only a grown engine's returns count once it has grown. While the model rests on steps from
/// before its last change of shape (its first fit, a τ chosen or given up: `young_until`), its
/// gaps miss by what the model has still to learn, and each growth term grows with the GPS's
/// age as that does: the least squares would take a young model's error for drift and keep it
/// for good. So a young engine's returns calibrate a young calibration. The first return of the
/// grown engine starts a grown one from the prior, whose scales replace the young ones once it
/// rests on five returns (`GROWN_MIN`). A grown calibration ignores the returns of a later
/// youth (a gyro restart, a new τ).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "GapSums", try_from = "GapSums")]
pub struct GapCalibration {
    /// The normal equations' sums Σ x xᵀ, Σ x y and Σ y² (normalised), the prior in.
    xx: [[f64; COLUMNS]; COLUMNS],
    xy: [f64; COLUMNS],
    yy: f64,
    gaps: u64,
    /// The sums hold only a grown engine's returns (or none).
    grown: bool,
    /// The engine is young before this time; [`Micros::MAX`] until it has seen a sentence.
    young_until: Option<Micros>,
    /// The young calibration's scales, still in use until the grown one rests on
    /// [`GROWN_MIN`] returns.
    young_scales: Option<[f64; COLUMNS]>,
    /// The scales solved from them (the growth terms', then the fixed part's).
    scales: [f64; COLUMNS],
}

impl Default for GapCalibration {
    /// No gap yet: the prior's `PRIOR_GAPS` pseudo-gaps at `PRIOR_SCALE2`, young until the
    /// first sentence.
    fn default() -> Self {
        let mut c = GapCalibration {
            xx: [[0.0; COLUMNS]; COLUMNS],
            xy: [0.0; COLUMNS],
            yy: 0.0,
            gaps: 0,
            grown: false,
            young_until: Some(Micros::MAX),
            young_scales: None,
            scales: PRIOR_SCALE2.map(f64::sqrt),
        };
        for (i, p) in PRIOR_SCALE2.iter().enumerate() {
            c.xx[i][i] = PRIOR_GAPS[i];
            c.xy[i] = PRIOR_GAPS[i] * p;
            c.yy += PRIOR_GAPS[i] * p * p;
        }
        c
    }
}

/// What the state file holds of a [`GapCalibration`]: the returns it rests on and the normal
/// equations' sums, the prior in.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GapSums {
    /// The sums' layout (2: five growth terms, each return weighted by its gap's hours).
    /// Absent in an earlier version's file (1: four, every return alike), whose sums are not
    /// this version's: restored as no sums, the prior, with the engine's age kept.
    #[serde(default = "layout_1")]
    pub layout: u32,
    pub gaps: u64,
    pub xx: Vec<Vec<f64>>,
    pub xy: Vec<f64>,
    pub yy: f64,
    /// Whether they are a grown engine's (a file of an earlier version: taken as grown, as
    /// they were used).
    #[serde(default = "yes")]
    pub grown: bool,
    /// Until when the engine that saved them was young (absent: grown).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "super::saved::iso_option"
    )]
    pub young_until: Option<Micros>,
    /// The young calibration's scales, while still in use.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub young_scales: Option<Vec<f64>>,
}

fn yes() -> bool {
    true
}

fn layout_1() -> u32 {
    1
}

impl From<GapCalibration> for GapSums {
    fn from(c: GapCalibration) -> Self {
        GapSums {
            layout: LAYOUT,
            gaps: c.gaps,
            xx: c.xx.iter().map(|r| r.to_vec()).collect(),
            xy: c.xy.to_vec(),
            yy: c.yy,
            grown: c.grown,
            // Young until a model is found, or not started: the restored engine's first sentence
            // says so again.
            young_until: c.young_until.filter(|&u| u != Micros::MAX),
            young_scales: c.young_scales.map(|k| k.to_vec()),
        }
    }
}

impl TryFrom<GapSums> for GapCalibration {
    type Error = String;

    /// Refuses sums no run of gaps could have made: not of the layout's size, not finite, or a
    /// normal matrix whose diagonal is below the prior's. An earlier layout's sums are not
    /// refused but left: the prior again, the engine's age kept, no returns
    /// ([`GapCalibration::gaps`] 0, which the start-up line reports).
    fn try_from(s: GapSums) -> Result<Self, String> {
        if s.layout < LAYOUT {
            return Ok(GapCalibration {
                young_until: s.young_until,
                ..GapCalibration::default()
            });
        }
        let sized = s.layout == LAYOUT
            && s.xx.len() == COLUMNS
            && s.xx.iter().all(|r| r.len() == COLUMNS)
            && s.xy.len() == COLUMNS
            && s.young_scales.as_ref().is_none_or(|k| k.len() == COLUMNS);
        if !sized {
            return Err(format!(
                "the uncertainty's calibration sums are not of layout {LAYOUT}'s size"
            ));
        }
        let finite = s.xx.iter().flatten().chain(&s.xy).all(|v| v.is_finite())
            && s.yy.is_finite()
            && s.young_scales
                .iter()
                .flatten()
                .all(|k| (0.0..=SCALE_MAX).contains(k));
        if !finite || (0..COLUMNS).any(|i| s.xx[i][i] < PRIOR_GAPS[i]) || s.yy < 0.0 {
            return Err("the uncertainty's calibration sums are out of range".into());
        }
        let row = |v: &[f64]| -> [f64; COLUMNS] { std::array::from_fn(|i| v[i]) };
        let mut c = GapCalibration {
            xx: std::array::from_fn(|i| row(&s.xx[i])),
            xy: row(&s.xy),
            yy: s.yy,
            gaps: s.gaps,
            grown: s.grown,
            young_until: s.young_until,
            young_scales: s.young_scales.as_deref().map(row),
            scales: [0.0; COLUMNS],
        };
        c.rescale();
        Ok(c)
    }
}

impl GapCalibration {
    /// What the model rests on changed at `t` (or the engine started, `first`): the engine is
    /// young for `youth` from then ([`Micros::MAX`]: until further notice, as without a
    /// model). A start with a model counts only for an engine that has not run before: a
    /// restart keeps the age its state says.
    pub fn changed(&mut self, t: Micros, youth: Micros, first: bool) {
        if !first || youth == Micros::MAX || self.young_until == Some(Micros::MAX) {
            self.young_until = Some(t.saturating_add(youth.max(0)));
        }
    }

    /// The clock stepped by `d`: the youth keeps what is left of it, on the new clock.
    pub fn clock_stepped(&mut self, d: Micros) {
        if let Some(u) = self.young_until.as_mut().filter(|u| **u != Micros::MAX) {
            *u = u.saturating_add(d);
        }
    }

    /// Whether the engine is young at `t`.
    pub fn young_at(&self, t: Micros) -> bool {
        self.young_until.is_some_and(|u| t < u)
    }

    /// Whether the sums hold only a grown engine's returns.
    pub fn grown(&self) -> bool {
        self.grown
    }

    /// A gap from `start` to the GPS's return at `end`: [`GapCalibration::gap`], in the
    /// calibration of the engine's age over it, young if it was young at either end (see the
    /// type's note).
    pub fn gap_over(
        &mut self,
        (start, end): (Micros, Micros),
        d: f64,
        fixed2: f64,
        growth: [f64; GROWTH_TERMS],
    ) {
        if self.young_at(start) || self.young_at(end) {
            if self.grown {
                return;
            }
        } else if !self.grown {
            *self = GapCalibration {
                grown: true,
                young_until: self.young_until,
                young_scales: Some(self.scales),
                ..GapCalibration::default()
            };
        }
        let hours = ((end - start) as f64 / 3.6e9).max(MIN_WEIGHT_H);
        self.gap(d, fixed2, growth, hours);
    }

    /// One gap closed: the estimate was off by `d` against the GPS just after; the fixed part
    /// of its variance `fixed2`, the growth terms' (unscaled) `growth`, and the equation's
    /// weight `w` (its gap's hours).
    pub fn gap(&mut self, d: f64, fixed2: f64, growth: [f64; GROWTH_TERMS], w: f64) {
        let g = growth.map(|x| x.max(0.0));
        let f = fixed2.max(0.0);
        let v = f + g.iter().sum::<f64>();
        if !(d.is_finite() && v.is_finite() && g.iter().sum::<f64>() > 0.0 && w > 0.0) {
            return;
        }
        let mut x = [f / v; COLUMNS];
        for i in 0..GROWTH_TERMS {
            x[i] = g[i] / v;
        }
        let y = (d * d / v).min(Z2_MAX);
        for i in 0..COLUMNS {
            for j in 0..COLUMNS {
                self.xx[i][j] += w * x[i] * x[j];
            }
            self.xy[i] += w * x[i] * y;
        }
        self.yy += w * y * y;
        self.gaps += 1;
        self.rescale();
    }

    /// The scales from the sums as they stand (kept, as every hold-over row reads them).
    fn rescale(&mut self) {
        if self.gaps >= GROWN_MIN {
            self.young_scales = None;
        }
        self.scales = match self.young_scales {
            Some(k) => k,
            None => self.solve().map(|a| a.sqrt().min(SCALE_MAX)),
        };
    }

    /// The non-negative least squares of the sums: of every subset of the terms, the solution
    /// with no negative scale² whose residual is least (the 63 subsets of six).
    fn solve(&self) -> [f64; COLUMNS] {
        let mut best = ([0.0; COLUMNS], self.yy);
        for mask in 1u32..(1 << COLUMNS) {
            let keep = std::array::from_fn(|i| mask & (1 << i) != 0);
            let Some(a) = super::normal::solve(&self.xx, &self.xy, keep) else {
                continue;
            };
            if a.iter().any(|&a| a < 0.0) {
                continue;
            }
            // Σ (y − a·x)² = Σy² − 2 a·Σxy + aᵀ Σxxᵀ a.
            let mut rss = self.yy;
            for i in 0..COLUMNS {
                rss -= 2.0 * a[i] * self.xy[i];
                for j in 0..COLUMNS {
                    rss += a[i] * self.xx[i][j] * a[j];
                }
            }
            if rss < best.1 {
                best = (a, rss);
            }
        }
        best.0
    }

    /// The factors the growth terms' σ are multiplied by, in [`GROWTH_TERMS`]' order.
    pub fn scales(&self) -> [f64; GROWTH_TERMS] {
        let mut k = [0.0; GROWTH_TERMS];
        k.copy_from_slice(&self.scales[..GROWTH_TERMS]);
        k
    }

    /// The factor the fixed part's σ at a return was seen to be (not applied to rows).
    pub fn fixed_scale(&self) -> f64 {
        self.scales[GROWTH_TERMS]
    }

    /// Gaps that have calibrated it.
    pub fn gaps(&self) -> u64 {
        self.gaps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gap_scales_move_with_the_gaps_and_a_wild_one_is_clamped() {
        let mut g = GapCalibration::default();
        assert_eq!(g.scales(), [1.0, 0.0, 0.0, 1.0, 1.0]);
        // One wild gap, all linear drift: d² clamped at 9 times its variance; with the prior of
        // a tenth of a gap at 1: a = (0.1 + 9) / (0.1 + 1).
        g.gap(50.0, 0.0, [1.0, 0.0, 0.0, 0.0, 0.0], 1.0);
        let k = g.scales();
        assert!((k[0] - (9.1f64 / 1.1).sqrt()).abs() < 1e-12, "{k:?}");
        assert_eq!((k[1], k[2], k[3], k[4]), (0.0, 0.0, 1.0, 1.0));
        // Many gaps whose linear drift is twice what the figure says and whose model is right:
        // the drift's scale towards 2, the model's stays at 1 (each gap's d² its expected value).
        let mut g = GapCalibration::default();
        for i in 0..400 {
            let growth = if i % 2 == 0 {
                [0.01, 0.0, 0.0, 0.0, 0.0]
            } else {
                [0.0, 0.0, 0.0, 0.02, 0.0]
            };
            let d2: f64 = 0.001 + 4.0 * growth[0] + growth[3];
            g.gap(d2.sqrt(), 0.001, growth, 1.0);
        }
        let k = g.scales();
        let near = |a: f64, b: f64| (a - b).abs() < 0.02;
        assert!(near(k[0], 2.0) && near(k[3], 1.0), "{k:?}");
        assert_eq!(g.gaps(), 400);
        // A drift that grows as a random walk, not linearly: long gaps show less than the
        // linear term says, short ones more; the walk's term takes it over.
        let mut g = GapCalibration::default();
        for i in 0..400 {
            let age_h = [0.1, 0.5, 2.0, 5.0][i % 4];
            let age_h: f64 = age_h;
            let bounded = (0.2 * age_h.min(1.0)).powi(2);
            let growth = [(0.2 * age_h).powi(2), 0.04 * age_h, bounded, 0.0, 0.0];
            let d2: f64 = 0.001 + growth[1];
            g.gap(d2.sqrt(), 0.001, growth, 1.0);
        }
        let k = g.scales();
        assert!(k[0] < 0.15 && (k[1] - 1.0).abs() < 0.05, "{k:?}");
        // Errors far smaller than even the fixed part: every scale down to a quarter or less
        // (the model's, whose prior is a whole gap, the slowest).
        let mut g = GapCalibration::default();
        for _ in 0..400 {
            g.gap(0.01, 0.01, [0.01; GROWTH_TERMS], 1.0);
        }
        assert!(g.scales().iter().all(|&k| k < 0.25), "{:?}", g.scales());
        assert!(g.fixed_scale() < 0.25, "{}", g.fixed_scale());
        // Returns a third of the fixed part's σ off, the same short gap each time: the variance
        // predicted at it comes to what was seen, most of it the fixed part's (the two columns
        // are alike at one gap length; the priors split them).
        let mut g = GapCalibration::default();
        for i in 0..400 {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            g.gap(sign * 0.05 / 3.0, 0.0025, [1e-4, 0.0, 0.0, 0.0, 0.0], 1.0);
        }
        let k = g.scales();
        let predicted = g.fixed_scale().powi(2) * 0.0025 + k[0] * k[0] * 1e-4;
        let seen = (0.05f64 / 3.0).powi(2);
        assert!(
            (predicted / seen - 1.0).abs() < 0.05,
            "{predicted} {seen} {k:?}"
        );
        assert!(
            g.fixed_scale() < 0.34 && k[0] < 1.0,
            "{} {k:?}",
            g.fixed_scale()
        );
    }

    #[test]
    fn a_young_engine_s_returns_give_way_to_a_grown_one_s() {
        const H: Micros = 3_600_000_000;
        // Half-hour gaps of linear drift (variance 0.01 unscaled), the fixed part 0.001.
        let gap = |g: &mut GapCalibration, start: Micros, d: f64| {
            g.gap_over((start, start + H / 2), d, 0.001, [0.01, 0.0, 0.0, 0.0, 0.0]);
        };
        let mut g = GapCalibration::default();
        // The first sentence, with no model yet: young until there is one.
        g.changed(0, Micros::MAX, true);
        assert!(g.young_at(100 * H));
        // A young model's returns, each 2.5 times the predicted σ off: the young calibration
        // takes them.
        for i in 0..8 {
            gap(&mut g, i * H, 2.5 * 0.011f64.sqrt());
        }
        assert!(
            !g.grown() && g.gaps() == 8 && g.scales()[0] > 2.0,
            "{:?}",
            g.scales()
        );
        // The model found at 10 h: young half a fit window (3 h) longer. A gap begun at 12 h
        // is young; so is one begun before and ended after the 13th hour.
        g.changed(10 * H, 3 * H, false);
        gap(&mut g, 12 * H, 0.0);
        g.gap_over((12 * H, 14 * H), 0.0, 0.001, [0.04, 0.0, 0.0, 0.0, 0.0]);
        assert!(!g.grown() && g.gaps() == 10);
        let young = g.scales();
        // A restart's first sentence with a model is not a change; without one it is.
        g.changed(13 * H, 3 * H, true);
        assert!(!g.young_at(13 * H + 1));
        // The clock stepped back a day at 12.5 h: half an hour of youth left, on the new clock.
        let mut stepped = g;
        stepped.clock_stepped(-24 * H);
        assert!(stepped.young_at(-12 * H + H / 2 - 1) && !stepped.young_at(-11 * H));
        // The grown engine's returns, a tenth of the σ predicted off: the young scales stay in
        // use until GROWN_MIN of them, then theirs alone.
        for i in 0..GROWN_MIN {
            assert_eq!(g.scales(), young);
            gap(&mut g, (14 + i as Micros) * H, 0.1 * 0.011f64.sqrt());
            assert!(g.grown() && g.gaps() == i + 1);
        }
        let grown = g.scales();
        assert!(grown[0] < 0.5, "{grown:?}");
        // A later youth (the gyro restarted, the model lost): its returns are not the grown
        // engine's, and do not move it.
        g.changed(30 * H, Micros::MAX, false);
        gap(&mut g, 31 * H, 10.0);
        assert_eq!((g.scales(), g.gaps()), (grown, GROWN_MIN));
    }

    #[test]
    fn the_calibration_comes_back_from_the_state_file_as_it_was() {
        let mut g = GapCalibration::default();
        g.changed(0, 0, true);
        for i in 0..40 {
            let age_h = [0.1, 0.5, 2.0, 5.0][i % 4];
            g.gap(
                0.08 * (1.0 + i as f64 % 3.0),
                0.001,
                [0.01 * age_h, 0.0, 0.0, 0.004, 0.002],
                1.0,
            );
        }
        #[derive(serde::Serialize, serde::Deserialize)]
        struct File {
            c: GapCalibration,
        }
        let text = toml::to_string(&File { c: g }).unwrap();
        let back: File = toml::from_str(&text).unwrap();
        assert_eq!(back.c, g, "{text}");
        assert_eq!(back.c.gaps(), 40);
        // Young, and just grown with the young scales still in use: the same.
        let mut y = GapCalibration::default();
        y.changed(1_000_000, 3_600_000_000, false);
        y.gap_over((0, 1), 0.3, 0.001, [0.01, 0.0, 0.0, 0.0, 0.0]);
        let young_text = toml::to_string(&File { c: y }).unwrap();
        assert!(
            young_text.contains("young_until = \"1970-01-01T01:00:01"),
            "{young_text}"
        );
        assert_eq!(toml::from_str::<File>(&young_text).unwrap().c, y);
        y.gap_over(
            (3_700_000_000, 3_800_000_000),
            0.01,
            0.001,
            [0.01, 0.0, 0.0, 0.0, 0.0],
        );
        assert!(y.grown() && y.young_scales.is_some());
        let grown_text = toml::to_string(&File { c: y }).unwrap();
        assert_eq!(toml::from_str::<File>(&grown_text).unwrap().c, y);
        // A file of an earlier version, without the flag: its sums were a grown engine's.
        let old = text
            .replace("grown = true\n", "")
            .replace("grown = false\n", "");
        assert!(!old.contains("grown"), "{old}");
        assert!(toml::from_str::<File>(&old).unwrap().c.grown());
        // Sums no run of gaps makes are refused, with the reason.
        let bad = text.replacen("yy = ", "yy = -", 1);
        let e = toml::from_str::<File>(&bad).err().unwrap().to_string();
        assert!(e.contains("calibration sums are out of range"), "{e}");
    }

    #[test]
    fn a_return_weighs_the_hours_of_its_gap() {
        const H: Micros = 3_600_000_000;
        let growth = |age_h: f64| {
            let r: f64 = 0.2;
            [
                (r * age_h).powi(2),
                r * r * age_h,
                (r * age_h.min(1.0)).powi(2),
                0.0,
                0.0,
            ]
        };
        // Sixty one-minute dropouts and one four-hour gap, as the engine closes them...
        let mut g = GapCalibration::default();
        g.changed(0, 0, true);
        for i in 0..60 {
            let start = i * H / 10;
            g.gap_over((start, start + H / 60), 0.02, 1e-4, growth(1.0 / 60.0));
        }
        g.gap_over((8 * H, 12 * H), 0.4, 1e-4, growth(4.0));
        // ... weigh as if the long gap's return had been seen 240 times at a minute's weight;
        // and a return seconds after its gap began still weighs a minute.
        let mut by_hand = GapCalibration::default();
        for _ in 0..60 {
            by_hand.gap(0.02, 1e-4, growth(1.0 / 60.0), 1.0 / 60.0);
        }
        for _ in 0..240 {
            by_hand.gap(0.4, 1e-4, growth(4.0), 1.0 / 60.0);
        }
        let (a, b) = (g.scales(), by_hand.scales());
        assert!(
            (0..GROWTH_TERMS).all(|i| (a[i] - b[i]).abs() < 1e-9),
            "{a:?} {b:?}"
        );
        let mut brief = GapCalibration::default();
        brief.changed(0, 0, true);
        brief.gap_over((0, 5_000_000), 0.02, 1e-4, growth(1.0 / 60.0));
        let mut minute = GapCalibration::default();
        minute.changed(0, 0, true);
        minute.gap_over((0, H / 60), 0.02, 1e-4, growth(1.0 / 60.0));
        assert_eq!(
            (brief.xx, brief.xy, brief.yy),
            (minute.xx, minute.xy, minute.yy)
        );
    }

    #[test]
    fn an_earlier_layout_s_sums_come_back_as_the_prior_with_the_engine_s_age() {
        // An earlier version's state (four growth terms, no layout key): not refused, which
        // would set the whole state aside, but relearnt from the prior; the youth kept.
        let old = r#"
[c]
gaps = 93
xx = [[1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0, 2.0]]
xy = [0.1, 0.0, 0.0, 1.0, 1.0]
yy = 2.5
grown = true
young_until = "1970-01-01T02:00:00Z"
"#;
        #[derive(serde::Deserialize)]
        struct File {
            c: GapCalibration,
        }
        let c = toml::from_str::<File>(old).unwrap().c;
        assert_eq!(c.gaps(), 0);
        assert_eq!(c.scales(), GapCalibration::default().scales());
        assert!(c.young_at(3_600_000_000) && !c.young_at(7_200_000_000));
        // This layout's key with the old size is a damaged file: refused, with the reason.
        let damaged = old.replace("gaps = 93", "layout = 2\ngaps = 93");
        let e = toml::from_str::<File>(&damaged).err().unwrap().to_string();
        assert!(e.contains("not of layout 2's size"), "{e}");
    }
}
