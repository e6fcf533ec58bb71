//! An output's bounded queue and its counters: the engine task pushes into it without ever
//! waiting (a full queue drops its oldest sentence), and the output's task takes from it.

use crate::sentence::format::SentenceBuf;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::Notify;
use tokio::time::Instant;

#[derive(Debug)]
pub struct OutputCounters {
    pub queued: AtomicU64,
    pub written: AtomicU64,
    /// Dropped because the queue was full (the output is slower than the gyro).
    pub dropped_full: AtomicU64,
    /// Dropped because they waited longer than `stale_after`.
    pub dropped_stale: AtomicU64,
    /// Dropped because the serial line's baud rate cannot carry them in time.
    pub dropped_line: AtomicU64,
    /// Share of the serial line the sentences used over the last minute, in thousandths;
    /// [`LINE_USE_NONE`] until a minute has passed, and on other outputs.
    pub line_use_permille: AtomicU64,
    pub errors: AtomicU64,
}

/// `line_use_permille` before there is a figure.
pub const LINE_USE_NONE: u64 = u64::MAX;
/// Longest a sentence may wait on a serial line behind earlier ones: six HDTs at 4800 baud, so
/// that a burst after a stall of a quarter second still goes out whole (the soak drill's serial
/// output is at 4800 baud), and 0.75° of heading in a 3°/s turn at most.
pub const LINE_WAIT_MAX: Duration = Duration::from_millis(250);
/// A minute's share of the line above which the output warns that it is near its limit.
pub const LINE_USE_WARN: f64 = 0.9;

impl Default for OutputCounters {
    fn default() -> Self {
        OutputCounters {
            queued: AtomicU64::new(0),
            written: AtomicU64::new(0),
            dropped_full: AtomicU64::new(0),
            dropped_stale: AtomicU64::new(0),
            dropped_line: AtomicU64::new(0),
            line_use_permille: AtomicU64::new(LINE_USE_NONE),
            errors: AtomicU64::new(0),
        }
    }
}

impl OutputCounters {
    pub fn summary(&self) -> String {
        format!(
            "written={} dropped_full={} dropped_stale={} dropped_line={} errors={}",
            self.written.load(Relaxed),
            self.dropped_full.load(Relaxed),
            self.dropped_stale.load(Relaxed),
            self.dropped_line.load(Relaxed),
            self.errors.load(Relaxed)
        )
    }
}

/// A bounded queue that drops its oldest entry when full, pushed to without ever waiting.
pub struct OutputQueue {
    items: Mutex<VecDeque<(Instant, SentenceBuf)>>,
    notify: Notify,
    cap: usize,
    pub counters: OutputCounters,
}

impl OutputQueue {
    pub fn new(cap: usize) -> Arc<OutputQueue> {
        Arc::new(OutputQueue {
            items: Mutex::new(VecDeque::with_capacity(cap.max(1))),
            notify: Notify::new(),
            cap: cap.max(1),
            counters: OutputCounters::default(),
        })
    }

    /// Queues a sentence whose heading arrived now. Returns false when the oldest sentence had
    /// to be dropped to make room.
    pub fn push(&self, s: SentenceBuf) -> bool {
        self.push_arrived(s, Instant::now())
    }

    /// Queues a sentence whose heading arrived at `arrived`: its freshness (`stale_after`)
    /// counts from then, not from when it was queued.
    pub fn push_arrived(&self, s: SentenceBuf, arrived: Instant) -> bool {
        let mut q = self.items.lock().unwrap_or_else(|p| p.into_inner());
        let mut room = true;
        if q.len() >= self.cap {
            q.pop_front();
            self.counters.dropped_full.fetch_add(1, Relaxed);
            room = false;
        }
        q.push_back((arrived, s));
        drop(q);
        self.counters.queued.fetch_add(1, Relaxed);
        self.notify.notify_one();
        room
    }

    /// Drops everything queued, counted stale: what waited for a port that was gone.
    pub(super) fn drop_all_stale(&self) {
        while let Some(_x) = self
            .items
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .pop_front()
        {
            self.counters.dropped_stale.fetch_add(1, Relaxed);
        }
    }

    pub(super) async fn pop(&self) -> (Instant, SentenceBuf) {
        loop {
            if let Some(x) = self
                .items
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .pop_front()
            {
                return x;
            }
            self.notify.notified().await;
        }
    }
}
