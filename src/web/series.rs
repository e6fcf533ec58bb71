//! What the page plots: a bounded ring of 10-second points over the last 24 hours, and the
//! GPS steps of the live Fig. 4, fed by the sampler task from a tap of the corrected headings
//! (one `try_send` per heading from the engine task: a full tap drops, never waits) and from the
//! snapshots (the input lines' counts, the GPS age).
//!
//! Memory: [`POINTS`] points and [`STEPS`] steps, allocated in full at start, so it stays flat
//! however long the daemon runs (1.6 MB together, its pages touched as the ring fills; see
//! [`Series::bytes`]).

use crate::daemon::status::Snapshot;
use crate::engine::{Corrected, Source};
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

/// A step of `[correction] step` whose every correction came from the GPS: its mean
/// correction at its mean gyro heading, a point of the live Fig. 4.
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

    /// The memory the ring holds, bytes (its capacity, which it never grows past).
    pub fn bytes(&self) -> usize {
        self.points.capacity() * std::mem::size_of::<Point>()
            + self.steps.capacity() * std::mem::size_of::<Step>()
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

    /// A step of the live Fig. 4: only when every correction in it came from the GPS.
    pub fn step(&self, t: f64) -> Option<Step> {
        let all_gps = self.n > 0 && self.by_source[source_index(Source::Gps)] == self.n;
        all_gps.then(|| Step {
            t,
            heading: circular(self.gyro).unwrap_or(0.0),
            correction: self.correction / self.n as f64,
        })
    }
}

/// Closes buckets and steps: the sampler task's state between ticks.
#[derive(Debug)]
pub struct Sampler {
    bucket: Acc,
    step: Acc,
    /// Seconds a step lasts (`[correction] step`, at least 1).
    step_s: u64,
    ticks: u64,
    /// Emitting at every tick of the bucket so far.
    emitting: bool,
    /// Input lines at the last bucket's end, and the ticks then.
    last_lines: Option<([Option<u64>; 2], u64)>,
}

impl Sampler {
    pub fn new(step_s: u64) -> Sampler {
        Sampler {
            bucket: Acc::default(),
            step: Acc::default(),
            step_s: step_s.max(1),
            ticks: 0,
            emitting: true,
            last_lines: None,
        }
    }

    pub fn add(&mut self, c: &Corrected) {
        self.bucket.add(c);
        self.step.add(c);
    }

    /// One second has passed, with `snap` the latest snapshot and `now` the daemon's clock:
    /// closes the bucket every [`BUCKET_S`] ticks and the step every `step_s`.
    pub fn tick(&mut self, snap: &Snapshot, now: Micros, series: &mut Series) {
        self.ticks += 1;
        self.emitting &= snap.emitting;
        let t = now as f64 / 1e6;
        if self.ticks % self.step_s == 0 {
            if let Some(s) = self.step.step(t) {
                series.push_step(s);
            }
            self.step = Acc::default();
        }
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
        let mut sampler = Sampler::new(2);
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
        // Steps of 2 s: the first five all GPS, the next five from the model.
        assert_eq!(series.steps.len(), 5);
        assert!((series.steps[0].correction - 1.5).abs() < 1e-9);
    }
}
