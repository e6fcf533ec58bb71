//! What the page plots: a bounded ring of 10-second points over the last 24 hours, and the
//! GPS steps of the live Fig. 4, fed by the sampler task from a tap of the corrected headings
//! (one `try_send` per heading from the engine task: a full tap drops, never waits), from the
//! snapshots (the input lines' counts, the GPS age), and from the engine's own good steps (the
//! ones its fit takes, offered once a second).
//!
//! Memory: [`POINTS`] points and [`STEPS`] steps, allocated in full at start, so it stays flat
//! however long the daemon runs (1.6 MB together, its pages touched as the ring fills; see
//! [`Series::bytes`]).

use crate::daemon::status::Snapshot;
use crate::engine::{Corrected, Source, StepRecord};
use crate::report::series::source_index;
use crate::time::Micros;
use serde::Serialize;
use std::collections::VecDeque;

/// Seconds one point covers.
pub const BUCKET_S: u64 = 10;
/// Points kept: 24 h of them.
pub const POINTS: usize = (24 * 3600 / BUCKET_S) as usize;
/// GPS steps kept: 24 h of one-minute steps at most (shorter steps keep less than 24 h).
pub const STEPS: usize = 24 * 60;

/// The sources, in the order of [`source_index`].
pub const SOURCE_NAMES: [&str; 4] = ["gps", "estimator", "model", "none"];

/// One bucket of [`BUCKET_S`] seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Point {
    /// The bucket's end, Unix seconds (UTC).
    pub t: f64,
    /// Corrected headings emitted in it.
    pub n: u32,
    /// Circular means of the gyro's heading and of the corrected heading, degrees.
    pub gyro: Option<f64>,
    pub corrected: Option<f64>,
    /// Mean, least and most correction applied, degrees.
    pub correction: Option<f64>,
    pub correction_min: Option<f64>,
    pub correction_max: Option<f64>,
    /// Mean one-sigma uncertainty, degrees.
    pub uncertainty: Option<f64>,
    /// Where most of its corrections came from (gps, estimator, model, none; none when empty).
    pub source: &'static str,
    /// Share of its corrections that came from the GPS.
    pub gps_share: f64,
    /// Emitting at every second of it (the snapshots said so).
    pub emitting: bool,
    /// GPS age at its end, seconds.
    pub gps_age_s: Option<f64>,
    /// Lines a second read on the gyro and the attitude line over it (none: no such line, or
    /// the first point).
    pub gyro_rate: Option<f64>,
    pub attitude_rate: Option<f64>,
}

/// A good GPS step of the engine (`[correction] step`): the robust mean a-ghdg of its pairs at
/// their mean gyro heading, a point of the live Fig. 4, as `gyrofix fit` sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Step {
    /// Its end, Unix seconds.
    pub t: f64,
    pub heading: f64,
    pub correction: f64,
}

/// The ring.
#[derive(Debug)]
pub struct Series {
    pub points: VecDeque<Point>,
    pub steps: VecDeque<Step>,
    /// Points pushed since the start: the plots are redrawn when it changes.
    pub generation: u64,
}

impl Default for Series {
    fn default() -> Self {
        Series {
            points: VecDeque::with_capacity(POINTS),
            steps: VecDeque::with_capacity(STEPS),
            generation: 0,
        }
    }
}

impl Step {
    /// The engine's step, when it is a good one (it has a robust mean and a heading).
    pub fn from_record(r: &StepRecord) -> Option<Step> {
        Some(Step {
            t: r.end as f64 / 1e6,
            heading: r.pair_heading?,
            correction: r.observed?,
        })
    }
}

impl Series {
    pub fn push(&mut self, p: Point) {
        if self.points.len() == POINTS {
            self.points.pop_front();
        }
        self.points.push_back(p);
        self.generation += 1;
    }

    pub fn push_step(&mut self, s: Step) {
        if self.steps.len() == STEPS {
            self.steps.pop_front();
        }
        self.steps.push_back(s);
    }

    /// Points and steps from `since` (Unix seconds) on. The ring is in the order the points
    /// were made; a wall clock stepped back leaves older times after newer ones, and a filter on
    /// time keeps them all.
    pub fn since(&self, since: f64) -> (Vec<Point>, Vec<Step>) {
        (
            self.points
                .iter()
                .filter(|p| p.t >= since)
                .copied()
                .collect(),
            self.steps
                .iter()
                .filter(|s| s.t >= since)
                .copied()
                .collect(),
        )
    }

    /// The points from `t0` on, merged into columns of at least `width_s` seconds (a whole
    /// number of buckets) for a plot: a plot [`COLUMNS`] wide then draws the same amount
    /// however long its window, so its memory and time do not grow with the window. Written
    /// into `out` (cleared first); returns the columns' width, seconds. Columns start on whole
    /// multiples of the width, so a redraw merges the same buckets.
    pub fn columns(&self, t0: f64, width_s: f64, out: &mut Vec<Point>) -> f64 {
        out.clear();
        let per = (width_s / BUCKET_S as f64).ceil().max(1.0);
        let w = per * BUCKET_S as f64;
        let mut acc = Column::default();
        let mut key = None;
        for p in self.points.iter().filter(|p| p.t >= t0) {
            // The bucket's end is its `t`: the column of its start.
            let k = ((p.t - BUCKET_S as f64) / w).floor() as i64;
            if key.is_some_and(|q| q != k) {
                out.push(acc.point());
                acc = Column::default();
            }
            key = Some(k);
            acc.add(p);
        }
        if key.is_some() {
            out.push(acc.point());
        }
        w
    }

    /// The steps from `t0` on, into `out` (cleared first).
    pub fn steps_since(&self, t0: f64, out: &mut Vec<Step>) {
        out.clear();
        out.extend(self.steps.iter().filter(|s| s.t >= t0).copied());
    }

    /// Fills the ring with the busiest day it can hold, ending at `now` (Unix seconds): every
    /// point with values, the source changing at every point, a gap every third, and the full
    /// count of steps. The server draws every plot from it once at start, then [`Series::clear`]s
    /// it: the ring's pages and the largest drawings are then behind it, and its memory does
    /// not grow as the real series fills.
    pub fn fill_busiest(&mut self, now: f64) {
        self.clear();
        for k in 0..POINTS {
            let t = now - (POINTS - k) as f64 * BUCKET_S as f64;
            let x = k as f64;
            self.points.push_back(Point {
                t,
                n: if k % 3 == 0 { 0 } else { 200 },
                gyro: Some((x * 7.3) % 360.0),
                corrected: Some((x * 7.3 + 181.0) % 360.0),
                correction: Some((x * 0.37).sin() * 3.0),
                correction_min: Some(-3.5),
                correction_max: Some(3.5),
                uncertainty: Some(0.5 + (x * 0.11).cos().abs()),
                source: SOURCE_NAMES[k % 4],
                gps_share: (k % 2) as f64,
                emitting: k % 5 != 0,
                gps_age_s: Some(x),
                gyro_rate: Some(20.0 + (x * 0.3).sin()),
                attitude_rate: Some(10.0 + (x * 0.2).cos()),
            });
        }
        for k in 0..STEPS {
            self.steps.push_back(Step {
                t: now - (STEPS - k) as f64 * 60.0,
                heading: (k as f64 * 11.7) % 360.0,
                correction: (k as f64 * 0.21).sin() * 3.0,
            });
        }
    }

    /// Empties the ring, keeping its memory.
    pub fn clear(&mut self) {
        self.points.clear();
        self.steps.clear();
    }

    /// The memory the ring holds, bytes (its capacity, which it never grows past).
    pub fn bytes(&self) -> usize {
        self.points.capacity() * std::mem::size_of::<Point>()
            + self.steps.capacity() * std::mem::size_of::<Step>()
    }
}

/// Columns a plot draws at most: about one per pixel of its width.
pub const COLUMNS: usize = 720;

/// Sums over the points of one column.
#[derive(Default)]
struct Column {
    last: Point,
    n: u32,
    gyro: (f64, f64),
    corrected: (f64, f64),
    correction: (f64, u32),
    min: Option<f64>,
    max: Option<f64>,
    uncertainty: (f64, u32),
    gps: f64,
    by_source: [u32; 4],
    emitting: bool,
    rates: [(f64, u32); 2],
    points: u32,
}

impl Column {
    fn add(&mut self, p: &Point) {
        let w = p.n as f64;
        if self.points == 0 {
            self.emitting = true;
        }
        self.points += 1;
        self.last = *p;
        self.n += p.n;
        for (sum, v) in [(&mut self.gyro, p.gyro), (&mut self.corrected, p.corrected)] {
            if let Some(v) = v {
                let (s, c) = unit(v);
                sum.0 += w * s;
                sum.1 += w * c;
            }
        }
        for (sum, v) in [
            (&mut self.correction, p.correction),
            (&mut self.uncertainty, p.uncertainty),
        ] {
            if let Some(v) = v {
                sum.0 += w * v;
                sum.1 += p.n;
            }
        }
        self.min = opt_fold(self.min, p.correction_min, f64::min);
        self.max = opt_fold(self.max, p.correction_max, f64::max);
        self.gps += w * p.gps_share;
        if let Some(i) = SOURCE_NAMES.iter().position(|s| *s == p.source) {
            self.by_source[i] += p.n;
        }
        self.emitting &= p.emitting;
        for (sum, v) in self.rates.iter_mut().zip([p.gyro_rate, p.attitude_rate]) {
            if let Some(v) = v {
                sum.0 += v;
                sum.1 += 1;
            }
        }
    }

    fn point(&self) -> Point {
        let mean = |(s, n): (f64, u32)| (n > 0).then(|| s / n as f64);
        let main = (0..4)
            .max_by_key(|&i| (self.by_source[i], 4 - i))
            .unwrap_or(3);
        let some = self.n > 0;
        Point {
            t: self.last.t,
            n: self.n,
            gyro: circular(self.gyro).filter(|_| some),
            corrected: circular(self.corrected).filter(|_| some),
            correction: mean(self.correction),
            correction_min: self.min,
            correction_max: self.max,
            uncertainty: mean(self.uncertainty),
            source: if some { SOURCE_NAMES[main] } else { "none" },
            gps_share: if some { self.gps / self.n as f64 } else { 0.0 },
            emitting: self.emitting,
            gps_age_s: self.last.gps_age_s,
            gyro_rate: mean(self.rates[0]),
            attitude_rate: mean(self.rates[1]),
        }
    }
}

fn opt_fold(a: Option<f64>, b: Option<f64>, f: fn(f64, f64) -> f64) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(f(a, b)),
        (a, b) => a.or(b),
    }
}

/// Sums over corrected headings.
#[derive(Clone, Copy, Debug, Default)]
pub struct Acc {
    n: u32,
    gyro: (f64, f64),
    corrected: (f64, f64),
    correction: f64,
    min: f64,
    max: f64,
    uncertainty: f64,
    by_source: [u32; 4],
}

fn unit(deg: f64) -> (f64, f64) {
    deg.to_radians().sin_cos()
}

fn circular((s, c): (f64, f64)) -> Option<f64> {
    (s.hypot(c) > 1e-9).then(|| s.atan2(c).to_degrees().rem_euclid(360.0))
}

impl Acc {
    pub fn add(&mut self, c: &Corrected) {
        if !(c.gyro_heading.is_finite() && c.correction.is_finite()) {
            return;
        }
        let (gs, gc) = unit(c.gyro_heading);
        let (cs, cc) = unit(c.corrected_heading);
        if self.n == 0 {
            self.min = c.correction;
            self.max = c.correction;
        }
        self.n += 1;
        self.gyro.0 += gs;
        self.gyro.1 += gc;
        self.corrected.0 += cs;
        self.corrected.1 += cc;
        self.correction += c.correction;
        self.min = self.min.min(c.correction);
        self.max = self.max.max(c.correction);
        if c.uncertainty.is_finite() {
            self.uncertainty += c.uncertainty;
        }
        self.by_source[source_index(c.source)] += 1;
    }

    fn mean(&self, sum: f64) -> Option<f64> {
        (self.n > 0).then(|| sum / self.n as f64)
    }

    /// The point these sums make, ending at `t` (Unix seconds).
    pub fn point(&self, t: f64) -> Point {
        let main = (0..4)
            .max_by_key(|&i| (self.by_source[i], 4 - i))
            .unwrap_or(3);
        Point {
            t,
            n: self.n,
            gyro: circular(self.gyro).filter(|_| self.n > 0),
            corrected: circular(self.corrected).filter(|_| self.n > 0),
            correction: self.mean(self.correction),
            correction_min: (self.n > 0).then_some(self.min),
            correction_max: (self.n > 0).then_some(self.max),
            uncertainty: self.mean(self.uncertainty),
            source: if self.n > 0 {
                SOURCE_NAMES[main]
            } else {
                "none"
            },
            gps_share: if self.n > 0 {
                self.by_source[source_index(Source::Gps)] as f64 / self.n as f64
            } else {
                0.0
            },
            ..Point::default()
        }
    }
}

/// Closes buckets: the sampler task's state between ticks.
#[derive(Debug)]
pub struct Sampler {
    bucket: Acc,
    ticks: u64,
    /// Emitting at every tick of the bucket so far.
    emitting: bool,
    /// Input lines at the last bucket's end, and the ticks then.
    last_lines: Option<([Option<u64>; 2], u64)>,
}

impl Default for Sampler {
    fn default() -> Sampler {
        Sampler {
            bucket: Acc::default(),
            ticks: 0,
            emitting: true,
            last_lines: None,
        }
    }
}

impl Sampler {
    pub fn add(&mut self, c: &Corrected) {
        self.bucket.add(c);
    }

    /// One second has passed, with `snap` the latest snapshot and `now` the daemon's clock:
    /// closes the bucket every [`BUCKET_S`] ticks.
    pub fn tick(&mut self, snap: &Snapshot, now: Micros, series: &mut Series) {
        self.ticks += 1;
        self.emitting &= snap.emitting;
        let t = now as f64 / 1e6;
        if self.ticks % BUCKET_S == 0 {
            let mut p = self.bucket.point(t);
            p.emitting = self.emitting;
            p.gps_age_s = snap.gps_age_s;
            let lines = ["gyro", "attitude"]
                .map(|name| snap.inputs.iter().find(|i| i.name == name).map(|i| i.lines));
            if let Some((before, at)) = self.last_lines {
                let secs = (self.ticks - at) as f64;
                let rate = |k: usize| match (before[k], lines[k]) {
                    (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 / secs),
                    _ => None,
                };
                p.gyro_rate = rate(0);
                p.attitude_rate = rate(1);
            }
            self.last_lines = Some((lines, self.ticks));
            series.push(p);
            self.bucket = Acc::default();
            self.emitting = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::status::InputSnapshot;
    use crate::sentence::{HeadingKind, Talker};

    fn row(gyro: f64, correction: f64, source: Source) -> Corrected {
        Corrected {
            t: 0,
            gyro_heading: gyro,
            correction,
            corrected_heading: (gyro + correction).rem_euclid(360.0),
            source,
            uncertainty: 0.1,
            speed_error: None,
            lead: 0.0,
            gyro_kind: HeadingKind::Hdt,
            gyro_talker: Talker::HE,
        }
    }

    #[test]
    fn the_ring_is_bounded_and_allocated_at_start() {
        let mut s = Series::default();
        let bytes = s.bytes();
        for i in 0..POINTS + 100 {
            s.push(Point {
                t: i as f64,
                ..Point::default()
            });
        }
        for i in 0..STEPS + 5 {
            s.push_step(Step {
                t: i as f64,
                ..Step::default()
            });
        }
        assert_eq!(s.points.len(), POINTS);
        assert_eq!(s.steps.len(), STEPS);
        assert_eq!(s.points.front().unwrap().t, 100.0);
        assert_eq!(s.bytes(), bytes, "the ring grew");
        assert!(bytes < 2 << 20, "{bytes} bytes");
    }

    #[test]
    fn a_bucket_averages_headings_across_north_and_counts_its_sources_and_rates() {
        let mut sampler = Sampler::default();
        let mut series = Series::default();
        let snap = |lines: u64| Snapshot {
            emitting: true,
            gps_age_s: Some(0.5),
            inputs: vec![InputSnapshot {
                name: "gyro".into(),
                lines,
                ..Default::default()
            }],
            ..Default::default()
        };
        for k in 0..BUCKET_S {
            sampler.add(&row(359.0, 1.0, Source::Gps));
            sampler.add(&row(1.0, 2.0, Source::Gps));
            sampler.tick(&snap(20 * k), 1_000_000 * (k as i64 + 1), &mut series);
        }
        for k in BUCKET_S..2 * BUCKET_S {
            sampler.add(&row(90.0, 1.0, Source::Model));
            sampler.tick(&snap(20 * k), 1_000_000 * (k as i64 + 1), &mut series);
        }
        let p = series.points[0];
        assert_eq!(p.n, 20);
        assert!(
            p.gyro.unwrap() < 1e-6 || p.gyro.unwrap() > 360.0 - 1e-6,
            "{p:?}"
        );
        assert!((p.correction.unwrap() - 1.5).abs() < 1e-9);
        assert_eq!((p.correction_min, p.correction_max), (Some(1.0), Some(2.0)));
        assert_eq!(p.source, "gps");
        assert_eq!(p.gps_share, 1.0);
        assert!(p.emitting);
        assert_eq!(p.gyro_rate, None, "no rate before a second point");
        let q = series.points[1];
        assert_eq!((q.source, q.gps_share), ("model", 0.0));
        assert_eq!(q.gyro_rate, Some(20.0));
        assert_eq!(q.attitude_rate, None);
        assert!(
            series.steps.is_empty(),
            "steps come from the engine, not the sampler"
        );
    }

    #[test]
    fn a_window_is_merged_into_at_most_a_plots_columns_with_weighted_means() {
        let mut s = Series::default();
        s.fill_busiest(1_000_000.0);
        let mut out = Vec::new();
        let t0 = 1_000_000.0 - 24.0 * 3600.0;
        let w = s.columns(t0, 24.0 * 3600.0 / COLUMNS as f64, &mut out);
        assert_eq!(w, 120.0);
        assert!(out.len() <= COLUMNS + 1, "{}", out.len());
        assert_eq!(
            out.iter().map(|p| p.n).sum::<u32>(),
            s.points.iter().map(|p| p.n).sum::<u32>()
        );
        // Three buckets by hand: 10 corrections of 1.0 (gps), 30 of 2.0 (model), and an empty one.
        let mut s = Series::default();
        for (k, (n, c, src)) in [(10, 1.0, "gps"), (30, 2.0, "model"), (0, 0.0, "none")]
            .into_iter()
            .enumerate()
        {
            s.push(Point {
                t: 40.0 + 10.0 * k as f64,
                n,
                correction: (n > 0).then_some(c),
                correction_min: (n > 0).then_some(c),
                correction_max: (n > 0).then_some(c),
                gyro: (n > 0).then_some(if k == 0 { 359.0 } else { 1.0 }),
                source: src,
                gps_share: if src == "gps" { 1.0 } else { 0.0 },
                emitting: true,
                gyro_rate: Some(20.0 + k as f64),
                ..Point::default()
            });
        }
        assert_eq!(s.columns(0.0, 30.0, &mut out), 30.0);
        assert_eq!(out.len(), 1, "{out:?}");
        let c = out[0];
        assert_eq!((c.t, c.n, c.source), (60.0, 40, "model"));
        assert!((c.correction.unwrap() - 1.75).abs() < 1e-12);
        assert_eq!((c.correction_min, c.correction_max), (Some(1.0), Some(2.0)));
        assert!((c.gps_share - 0.25).abs() < 1e-12);
        let g = c.gyro.unwrap();
        assert!(
            !(0.6..359.4).contains(&g),
            "the mean of 359° and 1° is near north: {g}"
        );
        assert_eq!(c.gyro_rate, Some(21.0));
    }

    #[test]
    fn only_the_engines_good_steps_go_on_fig4() {
        let good = StepRecord {
            start: 0,
            end: 60_000_000,
            gyro_heading: Some(10.0),
            pair_heading: Some(10.5),
            pairs: 600,
            observed: Some(1.25),
            fitted: true,
            correction: Some(1.2),
            source: Source::Gps,
            latitude: None,
        };
        assert_eq!(
            Step::from_record(&good),
            Some(Step {
                t: 60.0,
                heading: 10.5,
                correction: 1.25
            })
        );
        let bad = StepRecord {
            observed: None,
            ..good
        };
        assert_eq!(Step::from_record(&bad), None);
    }
}
