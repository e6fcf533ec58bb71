//! The inlet: the one entrance to the engine task's queue, where each sentence is stamped and
//! sent under one lock, so that the queue's order is the stamps' order (see [`super`]).

use super::{Event, InputCounters};
use crate::daemon::clock::Clock;
use crate::daemon::limit::RateLimit;
use crate::engine::Input;
use crate::sentence::marker;
use crate::time::Micros;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;
use tracing::warn;

/// A backward step of the clock up to this is absorbed (stamps kept strictly increasing).
pub const STEP_TOLERANCE: Micros = 1_000_000;

struct InletState {
    last: Micros,
    /// The clock's reading at the last stamp, and the monotonic time then: a step forward is
    /// more UTC gone by than monotonic time.
    read: Option<(Micros, Instant)>,
    step_warn: RateLimit,
    forward_warn: RateLimit,
    full_warn: RateLimit,
}

impl InletState {
    /// The stamp for a line read at `now`: strictly after the last one across small steps back.
    fn stamp(&mut self, now: Micros) -> Micros {
        let t = if now > self.last {
            now
        } else if self.last - now <= STEP_TOLERANCE {
            self.last + 1
        } else {
            if let Some(n) = self.step_warn.check() {
                warn!(
                    back_s = (self.last - now) as f64 * 1e-6,
                    suppressed = n,
                    "system clock stepped back; stamps follow it"
                );
            }
            now
        };
        self.last = t;
        t
    }
}

/// How far UTC may run ahead of the monotonic clock between two lines and still not be a step:
/// [`STEP_TOLERANCE`], or 1000 ppm of the time between them, twice what NTP may slew (500 ppm),
/// so that a slewing clock over an hour's silence of both lines is not taken for a step.
fn step_threshold(monotonic: Micros) -> Micros {
    STEP_TOLERANCE.max(monotonic / 1000)
}

/// The single entrance to the engine task: stamps a sentence and enqueues it in one step.
#[derive(Clone)]
pub struct Inlet {
    clock: Arc<dyn Clock>,
    tx: mpsc::Sender<Event>,
    state: Arc<Mutex<InletState>>,
}

impl Inlet {
    pub fn new(clock: Arc<dyn Clock>, tx: mpsc::Sender<Event>) -> Inlet {
        let state = InletState {
            last: Micros::MIN,
            read: None,
            step_warn: RateLimit::new(Duration::from_secs(60)),
            forward_warn: RateLimit::new(Duration::from_secs(60)),
            full_warn: RateLimit::new(Duration::from_secs(60)),
        };
        Inlet {
            clock,
            tx,
            state: Arc::new(Mutex::new(state)),
        }
    }

    /// Stamps `line` now and sends it to the engine task. Never blocks on the engine task: a full
    /// queue drops the sentence (counted in `counters.dropped`).
    ///
    /// A step of the clock forward since the last line goes first, as a marker line on the gyro
    /// input ([`marker`]): the engine then knows the gap in the stamps is no silence, and the
    /// marker reaches the gyro raw log like any line, so a replay knows it too.
    pub fn submit(&self, input: Input, unit: u8, line: &[u8], counters: &InputCounters) {
        let mut st = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let now = self.clock.utc();
        let mono = Instant::now();
        if let Some((then, then_mono)) = st.read.replace((now, mono)) {
            let monotonic = mono.saturating_duration_since(then_mono).as_micros();
            let monotonic = monotonic.min(i64::MAX as u128) as Micros;
            let ahead = now.saturating_sub(then).saturating_sub(monotonic);
            if ahead > step_threshold(monotonic) {
                let seconds = ahead as f64 * 1e-6;
                if let Some(n) = st.forward_warn.check() {
                    warn!(
                        forward_s = seconds,
                        suppressed = n,
                        "system clock stepped forward; marked in the gyro raw log"
                    );
                }
                let t = st.stamp(now);
                let marker = marker::clock_step_line(seconds).into_bytes();
                self.send(
                    &mut st,
                    Event {
                        t,
                        input: Input::Gyro,
                        unit: 0,
                        line: marker,
                        arrived: mono,
                    },
                    counters,
                );
            }
        }
        let t = st.stamp(now);
        let line = line.to_vec();
        self.send(
            &mut st,
            Event {
                t,
                input,
                unit,
                line,
                arrived: mono,
            },
            counters,
        );
    }

    /// [`Inlet::submit`], unless the engine task's queue is more than half full: then the
    /// sentence is dropped (counted in `counters.dropped`). For inputs that can flood (a network
    /// input receives as fast as anyone sends), so that the half of the queue left is always
    /// there for the gyro, whose headings must never wait or be lost for another line's flood.
    pub fn submit_or_shed(&self, input: Input, unit: u8, line: &[u8], counters: &InputCounters) {
        if self.tx.capacity() < self.tx.max_capacity() / 2 {
            counters.dropped.fetch_add(1, Relaxed);
            return;
        }
        self.submit(input, unit, line, counters);
    }

    fn send(&self, st: &mut InletState, ev: Event, counters: &InputCounters) {
        let input = ev.input;
        if self.tx.try_send(ev).is_err() {
            counters.dropped.fetch_add(1, Relaxed);
            if let Some(n) = st.full_warn.check() {
                warn!(
                    ?input,
                    suppressed = n,
                    "fusion queue full or closed: sentence dropped"
                );
            }
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::clock::{OffsetClock, SimClock};

    /// A clock that stands still unless stepped.
    #[derive(Clone, Copy)]
    struct Fixed;
    impl Clock for Fixed {
        fn utc(&self) -> Micros {
            1_000_000_000_000
        }
    }

    #[test]
    fn stamps_increase_through_ties_and_small_steps_and_follow_big_ones() {
        let clock = OffsetClock::new(Fixed);
        let (tx, mut rx) = mpsc::channel(16);
        let inlet = Inlet::new(Arc::new(clock.clone()), tx);
        let c = InputCounters::default();
        inlet.submit(Input::Gyro, 0, b"$A", &c);
        inlet.submit(Input::Attitude, 0, b"$B", &c); // same instant: one microsecond later
        clock.step(-500_000); // a sub-second step back: absorbed
        inlet.submit(Input::Gyro, 0, b"$C", &c);
        clock.step(-3_600_000_000); // an hour back: followed
        inlet.submit(Input::Gyro, 0, b"$D", &c);
        let t: Vec<Micros> = std::iter::from_fn(|| rx.try_recv().ok())
            .map(|e| e.t)
            .collect();
        let t0 = 1_000_000_000_000;
        assert_eq!(t, vec![t0, t0 + 1, t0 + 2, t0 - 3_600_000_000 - 500_000]);
    }

    /// Lines through an inlet on a clock that follows tokio's paused one, `step`ped at will.
    fn sim_inlet() -> (OffsetClock<SimClock>, Inlet, mpsc::Receiver<Event>) {
        let clock = OffsetClock::new(SimClock::new(1_000_000_000_000));
        let (tx, rx) = mpsc::channel(64);
        (clock.clone(), Inlet::new(Arc::new(clock), tx), rx)
    }

    fn events(rx: &mut mpsc::Receiver<Event>) -> Vec<(Micros, Input, String)> {
        std::iter::from_fn(|| rx.try_recv().ok())
            .map(|e| (e.t, e.input, String::from_utf8(e.line).unwrap()))
            .collect()
    }

    #[tokio::test(start_paused = true)]
    async fn a_step_forward_goes_first_as_a_marker_on_the_gyro_input() {
        let (clock, inlet, mut rx) = sim_inlet();
        let c = InputCounters::default();
        let tick = Duration::from_millis(50);
        inlet.submit(Input::Gyro, 0, b"$A", &c);
        tokio::time::advance(tick).await;
        clock.step(600_000_000);
        // The attitude line is the first after the step: the marker still goes to the gyro.
        inlet.submit(Input::Attitude, 0, b"$B", &c);
        tokio::time::advance(tick).await;
        inlet.submit(Input::Gyro, 0, b"$C", &c);
        let t0 = 1_000_000_000_000;
        let t1 = t0 + 50_000 + 600_000_000;
        assert_eq!(
            events(&mut rx),
            vec![
                (t0, Input::Gyro, "$A".into()),
                (t1, Input::Gyro, "#GYROFIX,CLOCKSTEP,+600.000000".into()),
                (t1 + 1, Input::Attitude, "$B".into()),
                (t1 + 50_000, Input::Gyro, "$C".into()),
            ]
        );
    }

    #[tokio::test(start_paused = true)]
    async fn steps_back_jitter_and_a_slewing_clock_are_not_marked() {
        let (clock, inlet, mut rx) = sim_inlet();
        let c = InputCounters::default();
        inlet.submit(Input::Gyro, 0, b"$A", &c);
        // Forward by less than STEP_TOLERANCE, back by an hour: no marker.
        tokio::time::advance(Duration::from_millis(50)).await;
        clock.step(900_000);
        inlet.submit(Input::Gyro, 0, b"$B", &c);
        tokio::time::advance(Duration::from_millis(50)).await;
        clock.step(-3_600_000_000);
        inlet.submit(Input::Gyro, 0, b"$C", &c);
        // An hour's silence of both lines with the clock slewed 2.5 s ahead (700 ppm, more than
        // NTP's 500): no step. 5 s ahead is one.
        tokio::time::advance(Duration::from_secs(3600)).await;
        clock.step(2_500_000);
        inlet.submit(Input::Gyro, 0, b"$D", &c);
        tokio::time::advance(Duration::from_secs(3600)).await;
        clock.step(5_000_000);
        inlet.submit(Input::Gyro, 0, b"$E", &c);
        let lines: Vec<String> = events(&mut rx).into_iter().map(|e| e.2).collect();
        assert_eq!(
            lines,
            ["$A", "$B", "$C", "$D", "#GYROFIX,CLOCKSTEP,+5.000000", "$E"]
        );
    }

    #[test]
    fn a_full_fusion_queue_drops_and_counts_without_blocking() {
        let (tx, _rx) = mpsc::channel(2);
        let inlet = Inlet::new(Arc::new(Fixed), tx);
        let c = InputCounters::default();
        for _ in 0..5 {
            inlet.submit(Input::Gyro, 0, b"$X", &c);
        }
        assert_eq!(c.dropped.load(Relaxed), 3);
    }
}
