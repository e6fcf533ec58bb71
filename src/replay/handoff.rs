//! A bounded queue of batches from one thread to another that wakes the other side once per
//! half a queue, not once per batch.
//!
//! The replay's stages run on more threads than this machine has cores, at different speeds: a
//! fast stage fills its queue and waits for the slow one. With a channel that wakes a waiting
//! sender as soon as one slot is free (std's `sync_channel`), the fast stage then sleeps and
//! wakes once per batch, and every wake-up takes the core from the slow stage it waits for, the
//! engine, cold caches and all. Here a waiting sender is woken only when the queue has drained
//! to half, and a waiting receiver only when it has filled to half (or the sender is gone): the
//! same memory, far fewer sleeps, less CPU. The cost: a receiver waiting on an input that
//! trickles in (a pipe held open) gets it half a queue at a time; the end always flushes.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

/// A queue of at most `depth` items; see the module's comment.
pub fn handoff<T>(depth: usize) -> (Sender<T>, Receiver<T>) {
    let depth = depth.max(1);
    let shared = Arc::new(Shared {
        state: Mutex::new(State {
            queue: VecDeque::with_capacity(depth),
            sender: true,
            receiver: true,
            sender_waits: false,
            receiver_waits: false,
        }),
        room: Condvar::new(),
        ready: Condvar::new(),
        depth,
        half: depth.div_ceil(2),
    });
    (Sender(shared.clone()), Receiver(shared))
}

struct Shared<T> {
    state: Mutex<State<T>>,
    /// The sender waits here for the queue to drain to `half`.
    room: Condvar,
    /// The receiver waits here for the queue to fill to `half`.
    ready: Condvar,
    depth: usize,
    half: usize,
}

struct State<T> {
    queue: VecDeque<T>,
    sender: bool,
    receiver: bool,
    sender_waits: bool,
    receiver_waits: bool,
}

impl<T> Shared<T> {
    /// The state, even if the other side panicked while holding it: the queue is only ever
    /// pushed to and popped from, so it is whole, and the panic goes on where it is joined.
    fn lock(&self) -> MutexGuard<'_, State<T>> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits on `cv`, with the state back as [`Shared::lock`] gives it.
    fn wait<'a>(&self, cv: &Condvar, st: MutexGuard<'a, State<T>>) -> MutexGuard<'a, State<T>> {
        cv.wait(st).unwrap_or_else(|p| p.into_inner())
    }
}

/// The sending end; dropping it ends the queue once the receiver has taken what is in it.
pub struct Sender<T>(Arc<Shared<T>>);

/// The receiving end; dropping it makes every send fail, which stops the sender.
pub struct Receiver<T>(Arc<Shared<T>>);

impl<T> Sender<T> {
    /// Queues `item`, waiting while the queue is full; `Err(item)` once the receiver is gone.
    pub fn send(&self, item: T) -> Result<(), T> {
        let s = &*self.0;
        let mut st = s.lock();
        while st.queue.len() >= s.depth && st.receiver {
            st.sender_waits = true;
            st = s.wait(&s.room, st);
        }
        if !st.receiver {
            return Err(item);
        }
        st.queue.push_back(item);
        if st.receiver_waits && st.queue.len() >= s.half {
            st.receiver_waits = false;
            s.ready.notify_one();
        }
        Ok(())
    }
}

impl<T> Receiver<T> {
    /// The next item, waiting while there is none; `None` once the queue is empty and the
    /// sender is gone.
    pub fn recv(&self) -> Option<T> {
        let s = &*self.0;
        let mut st = s.lock();
        loop {
            if let Some(item) = st.queue.pop_front() {
                if st.sender_waits && st.queue.len() <= s.half {
                    st.sender_waits = false;
                    s.room.notify_one();
                }
                return Some(item);
            }
            if !st.sender {
                return None;
            }
            st.receiver_waits = true;
            st = s.wait(&s.ready, st);
        }
    }
}

impl<T> Iterator for Receiver<T> {
    type Item = T;
    fn next(&mut self) -> Option<T> {
        self.recv()
    }
}

impl<T> Drop for Sender<T> {
    fn drop(&mut self) {
        let mut st = self.0.lock();
        st.sender = false;
        st.receiver_waits = false;
        self.0.ready.notify_one();
    }
}

impl<T> Drop for Receiver<T> {
    fn drop(&mut self) {
        let mut st = self.0.lock();
        st.receiver = false;
        st.sender_waits = false;
        self.0.room.notify_one();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering::SeqCst};
    use std::thread;
    use std::time::{Duration, Instant};

    #[test]
    fn items_arrive_in_order_and_the_end_is_seen() {
        let (tx, rx) = handoff(3);
        let h = thread::spawn(move || {
            for i in 0..10_000u32 {
                tx.send(i).unwrap();
            }
        });
        let got: Vec<u32> = rx.collect();
        h.join().unwrap();
        assert_eq!(got, (0..10_000).collect::<Vec<_>>());
    }

    /// Waits (up to 10 s, for a loaded machine) until `count` reaches `n`.
    fn wait_for(count: &AtomicUsize, n: usize) {
        let start = Instant::now();
        while count.load(SeqCst) < n {
            assert!(start.elapsed() < Duration::from_secs(10), "stuck below {n}");
            thread::sleep(Duration::from_millis(1));
        }
    }

    #[test]
    fn a_slow_receiver_holds_the_sender_at_the_depth() {
        let (tx, rx) = handoff(4);
        let sent = Arc::new(AtomicUsize::new(0));
        let n = sent.clone();
        let h = thread::spawn(move || {
            for i in 0..100u32 {
                tx.send(i).unwrap();
                n.fetch_add(1, SeqCst);
            }
        });
        // Nothing is taken yet: the sender gets to the depth and no further.
        wait_for(&sent, 4);
        thread::sleep(Duration::from_millis(50));
        assert_eq!(sent.load(SeqCst), 4);
        assert_eq!(rx.recv(), Some(0));
        let rest: Vec<u32> = rx.collect();
        h.join().unwrap();
        assert_eq!(rest, (1..100).collect::<Vec<_>>());
    }

    #[test]
    fn a_dropped_receiver_stops_a_waiting_sender() {
        let (tx, rx) = handoff(2);
        let tried = Arc::new(AtomicUsize::new(0));
        let n = tried.clone();
        let h = thread::spawn(move || {
            let mut i = 0u32;
            loop {
                n.fetch_add(1, SeqCst);
                if tx.send(i).is_err() {
                    return i;
                }
                i += 1;
            }
        });
        // Two items fill the queue; the third send waits (or is about to) when the receiver goes.
        wait_for(&tried, 3);
        thread::sleep(Duration::from_millis(20));
        drop(rx);
        assert_eq!(h.join().unwrap(), 2);
    }

    #[test]
    fn a_receiver_waiting_for_half_a_queue_gets_the_last_items_of_a_short_stream() {
        let (tx, rx) = handoff(12);
        let h = thread::spawn(move || rx.collect::<Vec<u8>>());
        // Fewer items than half the depth, then the end: the receiver must not wait for more.
        thread::sleep(Duration::from_millis(50));
        tx.send(1).unwrap();
        tx.send(2).unwrap();
        drop(tx);
        assert_eq!(h.join().unwrap(), vec![1, 2]);
    }
}
