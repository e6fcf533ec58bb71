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

/// A fixed-size ring of the most recent values, kept sorted alongside, for the outlier median:
/// one insertion and one removal per record instead of a selection over the whole window.
///
/// Both hold `order_key`s, not the values: the key's integer order is `f64::total_cmp`'s, and
/// the ring's binary search and shifts then compare integers, rather than redo `total_cmp`'s
/// bit twiddling on every comparison of every attitude record.
#[derive(Clone, Debug)]
pub struct RecentRing {
    ring: Vec<i64>,
    sorted: Vec<i64>,
    next: usize,
    cap: usize,
}

/// An integer whose order is `f64::total_cmp`'s (the transform `total_cmp` itself applies: a
/// negative value's magnitude bits are flipped). It is its own inverse.
#[inline]
fn order_key(v: f64) -> i64 {
    flip_magnitude_if_negative(v.to_bits() as i64)
}

#[inline]
fn from_key(k: i64) -> f64 {
    f64::from_bits(flip_magnitude_if_negative(k) as u64)
}

#[inline]
fn flip_magnitude_if_negative(b: i64) -> i64 {
    b ^ (((b >> 63) as u64) >> 1) as i64
}

impl RecentRing {
    pub fn new(capacity: usize) -> Self {
        let cap = capacity.max(1);
        RecentRing {
            ring: Vec::with_capacity(cap),
            sorted: Vec::with_capacity(cap),
            next: 0,
            cap,
        }
    }

    /// Adds a value; NaN is refused (it has no place in an order).
    pub fn push(&mut self, v: f64) {
        if v.is_nan() {
            return;
        }
        let k = order_key(v);
        let at = if self.ring.len() < self.cap {
            self.ring.push(k);
            self.sorted.push(k);
            self.sorted.len() - 1
        } else {
            let old = std::mem::replace(&mut self.ring[self.next], k);
            let at = self.sorted.partition_point(|&x| x < old);
            self.sorted[at] = k;
            at
        };
        self.settle(at);
        self.next += 1;
        if self.next == self.cap {
            self.next = 0;
        }
    }

    /// Moves the key at `at` to its place in `sorted`, found by binary search, shifting the
    /// keys between by one in a single block move. Not `remove` + `insert`: those move
    /// everything after either place, twice a record.
    fn settle(&mut self, at: usize) {
        let s = &mut self.sorted[..];
        let k = s[at];
        if at > 0 && s[at - 1] > k {
            // The first key above `k` and the rest up to `at` move up one.
            let p = s[..at].partition_point(|&x| x <= k);
            s.copy_within(p..at, p + 1);
            s[p] = k;
        } else if at + 1 < s.len() && s[at + 1] < k {
            // Those below `k` after `at` move down one.
            let p = at + 1 + s[at + 1..].partition_point(|&x| x < k);
            s.copy_within(at + 1..p, at);
            s[p - 1] = k;
        }
    }

    pub fn len(&self) -> usize {
        self.ring.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ring.is_empty()
    }

    pub fn clear(&mut self) {
        self.ring.clear();
        self.sorted.clear();
        self.next = 0;
    }

    /// Median of what is held.
    pub fn median(&self) -> Option<f64> {
        let n = self.sorted.len();
        match n {
            0 => None,
            _ if n % 2 == 1 => Some(from_key(self.sorted[n / 2])),
            _ => Some((from_key(self.sorted[n / 2 - 1]) + from_key(self.sorted[n / 2])) / 2.0),
        }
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
        for v in [10.0, 1.0, 2.0, 3.0] {
            r.push(v);
        }
        assert_eq!(r.len(), 3);
        assert_eq!(r.median(), Some(2.0));
    }

    proptest::proptest! {
        #[test]
        fn ring_median_is_the_median_of_the_last_values(vals in proptest::collection::vec(proptest::prop_oneof![-50f64..50.0, proptest::sample::select(vec![0.0, -0.0, 1.5, -1.5])], 1..200), cap in 1usize..40) {
            let mut r = RecentRing::new(cap);
            for &v in &vals {
                r.push(v);
            }
            let mut last: Vec<f64> = vals[vals.len().saturating_sub(cap)..].to_vec();
            proptest::prop_assert_eq!(r.median(), median(&mut last));
            last.sort_by(f64::total_cmp);
            let held: Vec<u64> = r.sorted.iter().map(|&k| from_key(k).to_bits()).collect();
            let want: Vec<u64> = last.iter().map(|v| v.to_bits()).collect();
            proptest::prop_assert_eq!(held, want);
        }

        /// The keys order as `total_cmp` does, and give back the very value (NaNs and both
        /// zeros included).
        #[test]
        fn order_keys_are_total_cmp(a in proptest::num::f64::ANY, b in proptest::num::f64::ANY) {
            proptest::prop_assert_eq!(order_key(a).cmp(&order_key(b)), a.total_cmp(&b));
            proptest::prop_assert_eq!(from_key(order_key(a)).to_bits(), a.to_bits());
        }
    }
}
