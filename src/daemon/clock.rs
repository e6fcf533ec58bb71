//! The clock seam: where the daemon reads the time of day.
//!
//! Two kinds of time are used, on purpose:
//! - **UTC wall time** ([`Clock::utc`]) stamps every received sentence. The same stamp goes into
//!   the raw log and into the engine, so a replay of the logs reproduces the output exactly.
//! - **Monotonic time** (`tokio::time::Instant`) drives every timer: the raw-log flush, the state
//!   interval, the status line, line timeouts, reopen backoff, staleness of queued sentences.
//!   A step of the system clock (NTP, an operator) therefore moves the stamps, never the timers.
//!
//! [`SystemClock`] is the real one. [`SimClock`] derives UTC from tokio's clock, so that a demo
//! or test that pauses tokio time (`tokio::time::pause`, auto-advance) runs hours of ship time in
//! seconds with every timer and stamp consistent. [`OffsetClock`] adds an adjustable offset to
//! another clock, to step "the system clock" in tests.

use crate::time::Micros;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;

/// Where UTC comes from.
pub trait Clock: Send + Sync + 'static {
    /// Now, UTC microseconds since the epoch. May jump (forwards or back) between calls.
    fn utc(&self) -> Micros;
}

/// The system's wall clock (`CLOCK_REALTIME`).
#[derive(Clone, Copy, Debug, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn utc(&self) -> Micros {
        match std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            Ok(d) => d.as_micros().min(i64::MAX as u128) as Micros,
            Err(e) => -(e.duration().as_micros().min(i64::MAX as u128) as Micros),
        }
    }
}

/// UTC that follows tokio's (possibly paused, possibly auto-advancing) clock from a start time.
#[derive(Clone, Copy, Debug)]
pub struct SimClock {
    start_utc: Micros,
    start: tokio::time::Instant,
}

impl SimClock {
    /// Must be created inside a tokio runtime when time is paused, so that `start` is virtual.
    pub fn new(start_utc: Micros) -> SimClock {
        SimClock {
            start_utc,
            start: tokio::time::Instant::now(),
        }
    }
}

impl Clock for SimClock {
    fn utc(&self) -> Micros {
        let e = tokio::time::Instant::now().saturating_duration_since(self.start);
        self.start_utc + e.as_micros().min(i64::MAX as u128) as Micros
    }
}

/// Another clock plus an offset that can be changed at any time: a stepped system clock.
#[derive(Clone)]
pub struct OffsetClock<C> {
    inner: C,
    offset: Arc<AtomicI64>,
}

impl<C: Clock> OffsetClock<C> {
    pub fn new(inner: C) -> Self {
        OffsetClock {
            inner,
            offset: Arc::new(AtomicI64::new(0)),
        }
    }
    /// Steps the clock by `delta` microseconds (negative: back).
    pub fn step(&self, delta: Micros) {
        self.offset.fetch_add(delta, Ordering::SeqCst);
    }
}

impl<C: Clock> Clock for OffsetClock<C> {
    fn utc(&self) -> Micros {
        self.inner.utc() + self.offset.load(Ordering::SeqCst)
    }
}
