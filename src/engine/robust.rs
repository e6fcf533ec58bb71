//! Robust statistics for a-ghdg: the median of recent values (for the outlier screen) and the
//! robust mean of a step (ambiguity errors give records that claim to be good and are tens of
//! degrees off; one of them must not move a step's mean).

/// Median of `values` (reordered in place). `None` when empty.
pub fn median(values: &mut [f64]) -> Option<f64> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let (_, m, _) = values.select_nth_unstable_by(n / 2, f64::total_cmp);
    let upper = *m;
    if n % 2 == 1 {
        return Some(upper);
    }
    let lower = values[..n / 2]
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    Some((lower + upper) / 2.0)
}

/// Mean of the values within 3 scaled MADs of the median (at least `floor` degrees), with the
/// number kept and their standard deviation. `values` is reordered.
pub fn robust_mean(values: &mut [f64], floor: f64) -> Option<(f64, usize, f64)> {
    let med = median(values)?;
    let mut dev: Vec<f64> = values.iter().map(|v| (v - med).abs()).collect();
    let mad = median(&mut dev).unwrap_or(0.0) * 1.4826;
    let lim = (3.0 * mad).max(floor);
    let (mut s, mut ss, mut n) = (0.0, 0.0, 0usize);
    for &v in values.iter() {
        if (v - med).abs() <= lim {
            s += v;
            ss += v * v;
            n += 1;
        }
    }
    let mean = s / n as f64;
    let var = (ss / n as f64 - mean * mean).max(0.0);
    Some((mean, n, var.sqrt()))
}

/// A fixed-size ring of the most recent values, for the outlier median.
#[derive(Clone, Debug)]
pub struct RecentRing {
    buf: Vec<f64>,
    next: usize,
    full: bool,
}

impl RecentRing {
    pub fn new(capacity: usize) -> Self {
        RecentRing {
            buf: Vec::with_capacity(capacity.max(1)),
            next: 0,
            full: false,
        }
    }

    pub fn push(&mut self, v: f64) {
        let cap = self.buf.capacity();
        if self.buf.len() < cap {
            self.buf.push(v);
        } else {
            self.buf[self.next] = v;
            self.full = true;
        }
        self.next = (self.next + 1) % cap;
    }

    pub fn len(&self) -> usize {
        self.buf.len()
    }

    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    pub fn clear(&mut self) {
        self.buf.clear();
        self.next = 0;
        self.full = false;
    }

    /// Median of what is held, using `scratch` (no allocation once it has grown).
    pub fn median(&self, scratch: &mut Vec<f64>) -> Option<f64> {
        scratch.clear();
        scratch.extend_from_slice(&self.buf);
        median(scratch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

    #[test]
    fn one_ambiguity_error_does_not_move_the_mean() {
        let mut v: Vec<f64> = (0..30).map(|i| -1.5 + 0.01 * (i % 5) as f64).collect();
        v.push(35.0);
        let (m, n, _) = robust_mean(&mut v, 0.2).unwrap();
        assert_eq!(n, 30);
        assert!((m - -1.48).abs() < 1e-9, "{m}");
    }

    #[test]
    fn ring_keeps_the_latest() {
        let mut r = RecentRing::new(3);
        let mut s = Vec::new();
        for v in [10.0, 1.0, 2.0, 3.0] {
            r.push(v);
        }
        assert_eq!(r.len(), 3);
        assert_eq!(r.median(&mut s), Some(2.0));
    }
}
