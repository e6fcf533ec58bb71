//! A first-in first-out queue kept in a `Vec` read from a head index: the attitude records
//! waiting for the gyro to pass them, and the gyro track's samples.
//!
//! The engine looks at the front of its two queues on every gyro line, and searches the gyro
//! samples a hundred times per attitude record: a `VecDeque` works out the wrap of its ring on
//! each access, where this is a contiguous slice. The
//! taken front is dropped in one move once it is as long as what is left (and at least
//! [`COMPACT`] records), so the `Vec` stays within twice the longest the queue has been plus
//! that.

/// Taken records that are dropped at once, at the least.
pub(super) const COMPACT: usize = 256;

#[derive(Clone, Debug, Default)]
pub struct Fifo<T> {
    buf: Vec<T>,
    head: usize,
}

impl<T: Copy> Fifo<T> {
    pub fn with_capacity(n: usize) -> Self {
        Fifo {
            buf: Vec::with_capacity(n),
            head: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.buf.len() - self.head
    }

    /// What is held, oldest first.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        &self.buf[self.head..]
    }

    /// Records in the buffer, taken ones not yet dropped included: what the memory bound is on.
    #[cfg(test)]
    pub(super) fn buffered(&self) -> usize {
        self.buf.len()
    }

    #[inline]
    pub fn front(&self) -> Option<&T> {
        self.buf.get(self.head)
    }

    #[inline]
    pub fn push_back(&mut self, v: T) {
        if self.head >= COMPACT && 2 * self.head >= self.buf.len() {
            self.buf.drain(..self.head);
            self.head = 0;
        }
        self.buf.push(v);
    }

    #[inline]
    pub fn pop_front(&mut self) -> Option<T> {
        let v = *self.buf.get(self.head)?;
        self.head += 1;
        if self.head == self.buf.len() {
            // Empty: start again at the front, for free.
            self.buf.clear();
            self.head = 0;
        }
        Some(v)
    }

    pub fn clear(&mut self) {
        self.buf.clear();
        self.head = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::VecDeque;

    proptest! {
        /// Any sequence of pushes, pops and clears gives what a `VecDeque` gives, and the
        /// buffer stays within twice the longest queue plus the compaction threshold.
        #[test]
        fn behaves_as_a_vecdeque(ops in proptest::collection::vec(0u8..10, 0..3000)) {
            let mut ours = Fifo::with_capacity(4);
            let mut theirs = VecDeque::new();
            let mut longest = 0;
            for (i, op) in ops.into_iter().enumerate() {
                match op {
                    0..=4 => {
                        ours.push_back(i);
                        theirs.push_back(i);
                    }
                    5..=8 => prop_assert_eq!(ours.pop_front(), theirs.pop_front()),
                    _ => {
                        if i % 7 == 0 {
                            ours.clear();
                            theirs.clear();
                        }
                    }
                }
                longest = longest.max(theirs.len());
                prop_assert_eq!(ours.front(), theirs.front());
                prop_assert_eq!(ours.len(), theirs.len());
                let held: Vec<usize> = theirs.iter().copied().collect();
                prop_assert_eq!(ours.as_slice(), held.as_slice());
                prop_assert!(ours.buf.len() <= 2 * longest + COMPACT + 1, "{} for {}", ours.buf.len(), longest);
            }
        }
    }

    #[test]
    fn a_queue_that_never_empties_stays_bounded() {
        let mut q = Fifo::with_capacity(4);
        for i in 0..100_000u32 {
            q.push_back(i);
            if i >= 30 {
                assert_eq!(q.pop_front(), Some(i - 30));
            }
            assert!(q.buf.len() <= 2 * 31 + COMPACT + 1, "{}", q.buf.len());
        }
        assert_eq!(q.len(), 30);
    }
}
