//! One task per input line: open, frame, timestamp, and reopen on loss.
//!
//! A line is a serial port (through tokio-serial, no libudev), or, for the demo and tests, any
//! `AsyncRead` or a channel of byte chunks ([`InputSource`]). Bytes are framed by our own
//! [`Framer`] (never `LinesCodec`, which ends the stream on one bad byte), so garbage, overlong
//! lines and partial lines after a reconnect are dropped and counted, never fatal.
//!
//! **Timestamps and order.** A sentence is stamped when the read that completes it returns, i.e.
//! when its last byte has arrived. Stamping and sending into the one channel the engine task reads
//! happen together under one lock ([`Inlet`]). Without the lock the gyro task could take stamp
//! t1, the attitude task t2 > t1 and send first, and the engine would see t2 before t1, while a
//! replay (which merges the two raw logs by timestamp) would feed t1 first: the replay would no
//! longer reproduce the live output. Under the lock, channel order is timestamp order. Stamps are
//! also made strictly increasing across small backward steps (ties within a microsecond, sub-second
//! slews), so the merge is never ambiguous; a real step of the clock backwards (more than
//! [`STEP_TOLERANCE`]) is passed on as it is, and logged, because freezing the stamps for the
//! length of the step would make the engine believe time had stopped. A step *forward* cannot be
//! seen in the stamps (it looks like a silence of the lines), so the inlet also keeps the
//! monotonic time of each stamp and, when more UTC than monotonic time has gone by, sends a
//! `#GYROFIX,CLOCKSTEP` marker line ahead of the line (see [`Inlet::submit`]).
//!
//! **Loss.** A read of 0 bytes is a hang-up; a read error (USB unplugged: EIO) is a loss; a line
//! silent for its `timeout` is reopened too. Opening retries with backoff (100 ms doubling to
//! 5 s) for as long as it takes. Each transition (open, lost, cannot open, silent, receiving
//! again) is logged once, not once per retry. Ports are opened non-exclusive: on a pseudo-terminal
//! exclusivity is the default and a leftover holder would lock us out; modem-line ioctls that
//! fail on ptys ("Not a typewriter") are ignored by tokio-serial; the baud rate is set and, on a
//! pty, ignored.

use super::clock::Clock;
use super::limit::RateLimit;
use super::Shutdown;
use crate::engine::Input;
use crate::sentence::framer::{Framer, FramerStats};
use crate::sentence::marker;
use crate::time::Micros;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt};
use tokio::sync::mpsc;
use tokio::time::Instant;
use tracing::{debug, info, warn};

/// A backward step of the clock up to this is absorbed (stamps kept strictly increasing).
pub const STEP_TOLERANCE: Micros = 1_000_000;
const BACKOFF_START: Duration = Duration::from_millis(100);
const BACKOFF_MAX: Duration = Duration::from_secs(5);

/// One received sentence, as the engine task and the raw log see it.
#[derive(Debug)]
pub struct Event {
    pub t: Micros,
    pub input: Input,
    /// From `$` up to, not including, CR LF.
    pub line: Vec<u8>,
    /// When the line arrived, on the monotonic clock: its heading's age is counted from here,
    /// so an engine task held up (a blocking journal or notify socket) cannot send it out as new.
    pub arrived: Instant,
}

/// Where an input line's bytes come from.
pub enum InputSource {
    /// A serial device, reopened with backoff whenever it is lost.
    Serial { path: PathBuf, baud: u32 },
    /// Any byte stream (a simulator, a socket, a file). Its end is the end of the line: there is
    /// nothing to reopen.
    Reader(Box<dyn AsyncRead + Send + Sync + Unpin>),
    /// Chunks of bytes from a channel; the channel closing ends the line.
    Bytes(mpsc::Receiver<Vec<u8>>),
}

impl std::fmt::Debug for InputSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputSource::Serial { path, baud } => write!(f, "serial {} @ {baud}", path.display()),
            InputSource::Reader(_) => write!(f, "reader"),
            InputSource::Bytes(_) => write!(f, "channel"),
        }
    }
}

/// What an input task has counted, readable at any time by the status line.
#[derive(Debug, Default)]
pub struct InputCounters {
    pub bytes: AtomicU64,
    pub sentences: AtomicU64,
    pub garbage_bytes: AtomicU64,
    pub overlong: AtomicU64,
    pub bad_bytes: AtomicU64,
    pub partial: AtomicU64,
    pub opens: AtomicU64,
    /// Sentences dropped because the engine task's queue was full.
    pub dropped: AtomicU64,
    /// The line's [`LineState`], for `gyrofix status`.
    pub state: AtomicU8,
}

/// Where an input line is, as `gyrofix status` shows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum LineState {
    /// Not opened yet.
    Starting = 0,
    /// Open, and the last read delivered data.
    Open = 1,
    /// Open but nothing arrived for the line's `timeout` (reopened, still nothing).
    Silent = 2,
    /// Lost (hang-up, read error) or cannot be opened: retrying with backoff.
    Reconnecting = 3,
    /// A test or demo stream that has ended.
    Ended = 4,
}

impl LineState {
    pub fn as_str(self) -> &'static str {
        match self {
            LineState::Starting => "starting",
            LineState::Open => "open",
            LineState::Silent => "silent",
            LineState::Reconnecting => "reconnecting",
            LineState::Ended => "ended",
        }
    }
}

impl InputCounters {
    pub fn line_state(&self) -> LineState {
        match self.state.load(Relaxed) {
            1 => LineState::Open,
            2 => LineState::Silent,
            3 => LineState::Reconnecting,
            4 => LineState::Ended,
            _ => LineState::Starting,
        }
    }

    fn set_state(&self, s: LineState) {
        self.state.store(s as u8, Relaxed);
    }

    fn publish(&self, now: &FramerStats) {
        self.sentences.store(now.sentences, Relaxed);
        self.garbage_bytes.store(now.garbage_bytes, Relaxed);
        self.overlong.store(now.overlong, Relaxed);
        self.bad_bytes.store(now.bad_bytes, Relaxed);
        self.partial.store(now.partial, Relaxed);
    }

    /// `sentences=.. garbage=.. overlong=.. bad_bytes=.. partial=..`
    pub fn summary(&self) -> String {
        format!(
            "sentences={} garbage_bytes={} overlong={} bad_bytes={} partial={} opens={} dropped={}",
            self.sentences.load(Relaxed),
            self.garbage_bytes.load(Relaxed),
            self.overlong.load(Relaxed),
            self.bad_bytes.load(Relaxed),
            self.partial.load(Relaxed),
            self.opens.load(Relaxed),
            self.dropped.load(Relaxed),
        )
    }
}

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
    pub fn submit(&self, input: Input, line: &[u8], counters: &InputCounters) {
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
                line,
                arrived: mono,
            },
            counters,
        );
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

/// One input line's task.
pub struct InputTask {
    pub input: Input,
    pub name: &'static str,
    pub source: InputSource,
    /// Silence longer than this reopens the line.
    pub timeout: Duration,
    pub max_len: usize,
    pub inlet: Inlet,
    pub counters: Arc<InputCounters>,
}

enum Port {
    Serial(tokio_serial::SerialStream),
    Reader(Box<dyn AsyncRead + Send + Sync + Unpin>),
}

/// Why reading stopped.
enum End {
    Shutdown,
    HangUp,
    Error(std::io::Error),
    Silent,
}

/// Opens a serial port for reading or writing: non-exclusive, raw, at `baud` (ignored on ptys).
pub fn open_serial(
    path: &std::path::Path,
    baud: u32,
) -> std::io::Result<tokio_serial::SerialStream> {
    use tokio_serial::SerialPortBuilderExt;
    tokio_serial::new(path.to_string_lossy(), baud)
        .exclusive(false)
        .timeout(Duration::from_secs(1))
        .open_native_async()
        .map_err(std::io::Error::from)
}

impl InputTask {
    pub async fn run(self, mut shutdown: Shutdown) {
        let InputTask {
            input,
            name,
            source,
            timeout,
            max_len,
            inlet,
            counters,
        } = self;
        let line = Line {
            input,
            name,
            timeout,
            inlet: &inlet,
            counters: &counters,
        };
        let mut framer = Framer::new(max_len);
        let mut buf = vec![0u8; 4096];
        match source {
            InputSource::Serial { path, baud } => {
                let mut backoff = BACKOFF_START;
                // Log state, so each transition is told once: `missing` while opening fails,
                // `problem` from a loss or silence until data flows again.
                let mut missing = false;
                let mut problem = false;
                let mut ever_open = false;
                loop {
                    if shutdown.is_set() {
                        return;
                    }
                    let port = match open_serial(&path, baud) {
                        Ok(p) => p,
                        Err(e) => {
                            counters.set_state(LineState::Reconnecting);
                            if !missing {
                                warn!(line = name, port = %path.display(), error = %e, "cannot open; retrying with backoff up to 5s");
                                missing = true;
                            } else {
                                debug!(line = name, error = %e, "still cannot open");
                            }
                            match wait_backoff(&path, backoff, &mut shutdown).await {
                                Waited::Shutdown => return,
                                // Start the backoff again: udev may still be setting the new
                                // node's group, and the first open can fail for that alone.
                                Waited::Appeared => backoff = BACKOFF_START,
                                Waited::Elapsed => backoff = (backoff * 2).min(BACKOFF_MAX),
                            }
                            continue;
                        }
                    };
                    // What waited on the line before the open (in a pty, a USB adapter's FIFO)
                    // has no arrival time: stamped now it would go out as a fresh heading.
                    {
                        use tokio_serial::SerialPort;
                        if let Err(e) = port.clear(tokio_serial::ClearBuffer::Input) {
                            debug!(line = name, error = %e, "cannot discard input waiting before the open");
                        }
                    }
                    counters.opens.fetch_add(1, Relaxed);
                    // Reopened after a silence: still silent until bytes arrive.
                    if counters.line_state() != LineState::Silent {
                        counters.set_state(LineState::Open);
                    }
                    if missing || !ever_open {
                        info!(line = name, port = %path.display(), baud, "open");
                    }
                    missing = false;
                    ever_open = true;
                    // A partial line from before the reopen must not be glued to the next bytes;
                    // it is counted `partial`, as the status documents.
                    framer.reset();
                    counters.publish(framer.stats());
                    let mut port = Port::Serial(port);
                    let before = counters.bytes.load(Relaxed);
                    let end = read_loop(
                        &line,
                        &mut port,
                        &mut framer,
                        &mut buf,
                        &mut shutdown,
                        &mut problem,
                    )
                    .await;
                    drop(port);
                    // The backoff starts again only once the line has really delivered data, so a
                    // port that opens and hangs up at once is not reopened in a tight loop.
                    if counters.bytes.load(Relaxed) != before {
                        backoff = BACKOFF_START;
                    }
                    counters.set_state(match end {
                        End::Silent => LineState::Silent,
                        _ => LineState::Reconnecting,
                    });
                    let pause = match end {
                        End::Shutdown => return,
                        End::Silent => {
                            if !problem {
                                warn!(
                                    line = name,
                                    timeout_s = timeout.as_secs_f64(),
                                    "silent; reopening"
                                );
                                problem = true;
                            }
                            Duration::ZERO
                        }
                        End::HangUp => {
                            if !problem {
                                warn!(line = name, port = %path.display(), "hang-up (read 0 bytes); reopening");
                                problem = true;
                            }
                            backoff
                        }
                        End::Error(e) => {
                            if !problem {
                                warn!(line = name, port = %path.display(), error = %e, "lost; reopening");
                                problem = true;
                            }
                            backoff
                        }
                    };
                    match wait_backoff(&path, pause, &mut shutdown).await {
                        Waited::Shutdown => return,
                        Waited::Appeared => backoff = BACKOFF_START,
                        Waited::Elapsed if pause > Duration::ZERO => {
                            backoff = (backoff * 2).min(BACKOFF_MAX)
                        }
                        Waited::Elapsed => {}
                    }
                }
            }
            InputSource::Reader(r) => {
                counters.set_state(LineState::Open);
                let mut port = Port::Reader(r);
                let mut problem = false;
                loop {
                    let end = read_loop(
                        &line,
                        &mut port,
                        &mut framer,
                        &mut buf,
                        &mut shutdown,
                        &mut problem,
                    )
                    .await;
                    counters.set_state(match end {
                        End::Silent => LineState::Silent,
                        _ => LineState::Ended,
                    });
                    match end {
                        End::Silent => {
                            if !problem {
                                warn!(line = name, "silent");
                                problem = true;
                            }
                        }
                        End::Shutdown => return,
                        End::HangUp | End::Error(_) => {
                            info!(line = name, "stream ended");
                            return;
                        }
                    }
                }
            }
            InputSource::Bytes(mut rx) => loop {
                tokio::select! {
                    chunk = rx.recv() => match chunk {
                        Some(c) => {
                            counters.set_state(LineState::Open);
                            counters.bytes.fetch_add(c.len() as u64, Relaxed);
                            framer.push(&c, |s| inlet.submit(input, s, &counters));
                            counters.publish(framer.stats());
                        }
                        None => {
                            counters.set_state(LineState::Ended);
                            info!(line = name, "channel closed");
                            return;
                        }
                    },
                    _ = shutdown.wait() => return,
                }
            },
        }
    }
}

/// How a wait before reopening ended.
pub(crate) enum Waited {
    Shutdown,
    /// The device path was missing and has appeared.
    Appeared,
    Elapsed,
}

/// Waits `backoff` before the next open, but comes back as soon as a device path that is missing
/// appears (a stat every 100 ms costs nothing), so a replugged adapter is read again at once
/// however long it was gone.
pub(crate) async fn wait_backoff(
    path: &std::path::Path,
    backoff: Duration,
    shutdown: &mut Shutdown,
) -> Waited {
    let deadline = tokio::time::Instant::now() + backoff;
    let was_missing = !path.exists();
    loop {
        let now = tokio::time::Instant::now();
        if now >= deadline {
            return if shutdown.is_set() {
                Waited::Shutdown
            } else {
                Waited::Elapsed
            };
        }
        let step = (deadline - now).min(Duration::from_millis(100));
        if shutdown.sleep(step).await {
            return Waited::Shutdown;
        }
        if was_missing && path.exists() {
            return Waited::Appeared;
        }
    }
}

/// What every read of one input's task shares, whichever port it reads.
struct Line<'a> {
    input: Input,
    name: &'static str,
    /// Silence longer than this ends the read (the line is reopened).
    timeout: Duration,
    inlet: &'a Inlet,
    counters: &'a InputCounters,
}

/// Reads `port` until it hangs up, fails, falls silent or shutdown comes; framed sentences go
/// to the inlet. `problem` is the task's "a loss or silence was reported" flag, cleared (and
/// "receiving again" said) when data flows.
async fn read_loop(
    line: &Line<'_>,
    port: &mut Port,
    framer: &mut Framer,
    buf: &mut [u8],
    shutdown: &mut Shutdown,
    problem: &mut bool,
) -> End {
    let Line {
        input,
        name,
        timeout,
        inlet,
        counters,
    } = *line;
    loop {
        let read = async {
            match port {
                Port::Serial(p) => p.read(buf).await,
                Port::Reader(r) => r.read(buf).await,
            }
        };
        let r = tokio::select! {
            r = tokio::time::timeout(timeout, read) => r,
            _ = shutdown.wait() => return End::Shutdown,
        };
        match r {
            Err(_) => return End::Silent,
            Ok(Ok(0)) => return End::HangUp,
            Ok(Ok(n)) => {
                if *problem {
                    info!(line = name, "receiving again");
                    *problem = false;
                }
                counters.set_state(LineState::Open);
                counters.bytes.fetch_add(n as u64, Relaxed);
                framer.push(&buf[..n], |s| inlet.submit(input, s, counters));
                counters.publish(framer.stats());
            }
            Ok(Err(e)) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Ok(Err(e)) => return End::Error(e),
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
        inlet.submit(Input::Gyro, b"$A", &c);
        inlet.submit(Input::Attitude, b"$B", &c); // same instant: one microsecond later
        clock.step(-500_000); // a sub-second step back: absorbed
        inlet.submit(Input::Gyro, b"$C", &c);
        clock.step(-3_600_000_000); // an hour back: followed
        inlet.submit(Input::Gyro, b"$D", &c);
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
        inlet.submit(Input::Gyro, b"$A", &c);
        tokio::time::advance(tick).await;
        clock.step(600_000_000);
        // The attitude line is the first after the step: the marker still goes to the gyro.
        inlet.submit(Input::Attitude, b"$B", &c);
        tokio::time::advance(tick).await;
        inlet.submit(Input::Gyro, b"$C", &c);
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
        inlet.submit(Input::Gyro, b"$A", &c);
        // Forward by less than STEP_TOLERANCE, back by an hour: no marker.
        tokio::time::advance(Duration::from_millis(50)).await;
        clock.step(900_000);
        inlet.submit(Input::Gyro, b"$B", &c);
        tokio::time::advance(Duration::from_millis(50)).await;
        clock.step(-3_600_000_000);
        inlet.submit(Input::Gyro, b"$C", &c);
        // An hour's silence of both lines with the clock slewed 2.5 s ahead (700 ppm, more than
        // NTP's 500): no step. 5 s ahead is one.
        tokio::time::advance(Duration::from_secs(3600)).await;
        clock.step(2_500_000);
        inlet.submit(Input::Gyro, b"$D", &c);
        tokio::time::advance(Duration::from_secs(3600)).await;
        clock.step(5_000_000);
        inlet.submit(Input::Gyro, b"$E", &c);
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
            inlet.submit(Input::Gyro, b"$X", &c);
        }
        assert_eq!(c.dropped.load(Relaxed), 3);
    }
}
