//! Time series decimated into buckets of ship time, with a bounded number of buckets: when a log
//! would need more than [`MAX_BUCKETS`], neighbouring buckets are merged in pairs and the bucket
//! width doubles. A day at one-minute buckets is 1440 of them; a month is 43 200 minutes, kept as
//! 2 700 sixteen-minute buckets. Memory does not grow with the length of the log.

use crate::angle::wrap360;
use crate::engine::Source;
use crate::time::Micros;

/// Buckets kept at most (after a merge there are half as many).
pub const MAX_BUCKETS: usize = 4096;
/// The narrowest bucket: one minute.
pub const MIN_WIDTH: Micros = 60 * 1_000_000;

/// One bucket's aggregates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bucket {
    /// Gyro rows (corrected headings).
    pub n: u32,
    pub sum_corr: f64,
    pub min_corr: f64,
    pub max_corr: f64,
    /// Rows per source: gps, estimator, model, none.
    pub by_source: [u32; 4],
    /// Sum of sin and cos of the gyro heading.
    pub gyro_sin: f64,
    pub gyro_cos: f64,
    /// Rows with a speed, and the sum of speed × sin(correction), cm/s.
    pub n_speed: u32,
    pub sum_xtrack: f64,
    pub min_xtrack: f64,
    pub max_xtrack: f64,
    /// Good GPS steps whose middle falls in the bucket, and the sum of their observed a-ghdg.
    pub n_obs: u32,
    pub sum_obs: f64,
}

pub fn source_index(s: Source) -> usize {
    match s {
        Source::Gps => 0,
        Source::Estimator => 1,
        Source::Model => 2,
        // A backup heading (no gyro healthy) carries no correction: drawn and counted as none.
        Source::None | Source::Backup => 3,
    }
}

pub const SOURCES: [Source; 4] = [Source::Gps, Source::Estimator, Source::Model, Source::None];

impl Bucket {
    fn merge(&mut self, o: &Bucket) {
        if o.n > 0 {
            if self.n == 0 {
                self.min_corr = o.min_corr;
                self.max_corr = o.max_corr;
            } else {
                self.min_corr = self.min_corr.min(o.min_corr);
                self.max_corr = self.max_corr.max(o.max_corr);
            }
        }
        if o.n_speed > 0 {
            if self.n_speed == 0 {
                self.min_xtrack = o.min_xtrack;
                self.max_xtrack = o.max_xtrack;
            } else {
                self.min_xtrack = self.min_xtrack.min(o.min_xtrack);
                self.max_xtrack = self.max_xtrack.max(o.max_xtrack);
            }
        }
        self.n += o.n;
        self.sum_corr += o.sum_corr;
        for (a, b) in self.by_source.iter_mut().zip(o.by_source) {
            *a += b;
        }
        self.gyro_sin += o.gyro_sin;
        self.gyro_cos += o.gyro_cos;
        self.n_speed += o.n_speed;
        self.sum_xtrack += o.sum_xtrack;
        self.n_obs += o.n_obs;
        self.sum_obs += o.sum_obs;
    }

    pub fn mean_corr(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum_corr / self.n as f64)
    }

    pub fn mean_obs(&self) -> Option<f64> {
        (self.n_obs > 0).then(|| self.sum_obs / self.n_obs as f64)
    }

    pub fn mean_xtrack(&self) -> Option<f64> {
        (self.n_speed > 0).then(|| self.sum_xtrack / self.n_speed as f64)
    }

    pub fn gyro_heading(&self) -> Option<f64> {
        (self.n > 0 && (self.gyro_sin != 0.0 || self.gyro_cos != 0.0))
            .then(|| wrap360(self.gyro_sin.atan2(self.gyro_cos).to_degrees()))
    }

    /// The source of most rows.
    pub fn main_source(&self) -> Source {
        let (i, _) = self
            .by_source
            .iter()
            .enumerate()
            .max_by_key(|(_, n)| **n)
            .unwrap_or((3, &0));
        SOURCES[i]
    }
}

/// The decimated series.
#[derive(Clone, Debug)]
pub struct Series {
    origin: Option<Micros>,
    width: Micros,
    buckets: Vec<Bucket>,
}

impl Default for Series {
    fn default() -> Self {
        Series::new()
    }
}

impl Series {
    pub fn new() -> Series {
        Series {
            origin: None,
            width: MIN_WIDTH,
            buckets: Vec::new(),
        }
    }

    pub fn width(&self) -> Micros {
        self.width
    }

    /// The buckets with their start times.
    pub fn iter(&self) -> impl Iterator<Item = (Micros, &Bucket)> {
        let o = self.origin.unwrap_or(0);
        let w = self.width;
        self.buckets
            .iter()
            .enumerate()
            .map(move |(i, b)| (o + i as Micros * w, b))
    }

    pub fn len(&self) -> usize {
        self.buckets.len()
    }

    pub fn is_empty(&self) -> bool {
        self.buckets.is_empty()
    }

    /// The bucket for time `t` (None before the origin: a clock step backwards in the log).
    fn at(&mut self, t: Micros) -> Option<&mut Bucket> {
        let o = *self.origin.get_or_insert(t - t.rem_euclid(MIN_WIDTH));
        if t < o {
            return None;
        }
        let mut i = ((t - o) / self.width) as usize;
        while i >= MAX_BUCKETS {
            self.halve();
            i = ((t - o) / self.width) as usize;
        }
        if i >= self.buckets.len() {
            self.buckets.resize(i + 1, Bucket::default());
        }
        Some(&mut self.buckets[i])
    }

    fn halve(&mut self) {
        let merged: Vec<Bucket> = self
            .buckets
            .chunks(2)
            .map(|c| {
                let mut b = c[0];
                if let Some(o) = c.get(1) {
                    b.merge(o);
                }
                b
            })
            .collect();
        self.buckets = merged;
        self.width *= 2;
    }

    /// One corrected gyro row; `xtrack_cms` when the speed is known.
    pub fn add_row(
        &mut self,
        t: Micros,
        correction: f64,
        source: Source,
        gyro_heading: f64,
        xtrack_cms: Option<f64>,
    ) {
        let Some(b) = self.at(t) else { return };
        let one = Bucket {
            n: 1,
            sum_corr: correction,
            min_corr: correction,
            max_corr: correction,
            by_source: {
                let mut s = [0; 4];
                s[source_index(source)] = 1;
                s
            },
            gyro_sin: gyro_heading.to_radians().sin(),
            gyro_cos: gyro_heading.to_radians().cos(),
            n_speed: xtrack_cms.is_some() as u32,
            sum_xtrack: xtrack_cms.unwrap_or(0.0),
            min_xtrack: xtrack_cms.unwrap_or(0.0),
            max_xtrack: xtrack_cms.unwrap_or(0.0),
            n_obs: 0,
            sum_obs: 0.0,
        };
        b.merge(&one);
    }

    /// One good GPS step's observed correction at its middle time.
    pub fn add_observation(&mut self, t: Micros, observed: f64) {
        if let Some(b) = self.at(t) {
            b.n_obs += 1;
            b.sum_obs += observed;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_month_of_minutes_stays_bounded_and_keeps_its_sums() {
        let mut s = Series::new();
        let start = 723_000_000_000_000;
        let mut n = 0u64;
        for m in 0..(30 * 1440) {
            for k in 0..3 {
                let t = start + m * MIN_WIDTH + k * 20_000_000;
                s.add_row(t, -1.0 - (m % 7) as f64 * 0.1, Source::Gps, 90.0, Some(2.0));
                n += 1;
            }
        }
        assert!(s.len() <= MAX_BUCKETS, "{}", s.len());
        assert_eq!(s.width(), 16 * MIN_WIDTH);
        let total: u64 = s.iter().map(|(_, b)| b.n as u64).sum();
        assert_eq!(total, n);
        let b = s.iter().next().unwrap().1;
        assert_eq!(b.main_source(), Source::Gps);
        assert!((b.gyro_heading().unwrap() - 90.0).abs() < 1e-9);
        assert_eq!(b.mean_xtrack(), Some(2.0));
        assert!(b.min_corr <= b.mean_corr().unwrap() && b.mean_corr().unwrap() <= b.max_corr);
    }
}
