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
//!
//! [`Framer`]: crate::sentence::framer::Framer

mod cap;
mod inlet;
mod task;
mod tcp;
mod udp;

pub use cap::{RECORDS_PER_S, SENTENCES_PER_S};
pub use inlet::{Inlet, STEP_TOLERANCE};
pub use task::InputTask;
pub(crate) use task::{open_serial, wait_backoff, Waited};
pub use udp::{bind as bind_udp, MAX_DATAGRAM};

use crate::engine::Input;
use crate::sentence::framer::FramerStats;
use crate::time::Micros;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering::Relaxed};
use tokio::io::AsyncRead;
use tokio::sync::mpsc;
use tokio::time::Instant;

/// One received sentence, as the engine task and the raw log see it.
#[derive(Debug)]
pub struct Event {
    pub t: Micros,
    pub input: Input,
    /// Which of the inputs of that kind (0: the primary; a clock-step marker is the primary
    /// gyro's).
    pub unit: u8,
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
    /// NMEA datagrams, plain or IEC 61162-450, received on a socket (src/daemon/input/udp.rs).
    Udp(crate::config::UdpSource),
    /// A connection to an NMEA server, `HOST:PORT`, reconnected with backoff (tcp.rs).
    Tcp(String),
}

impl std::fmt::Debug for InputSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputSource::Serial { path, baud } => write!(f, "serial {} @ {baud}", path.display()),
            InputSource::Reader(_) => write!(f, "reader"),
            InputSource::Bytes(_) => write!(f, "channel"),
            InputSource::Udp(u) => {
                write!(f, "{}", crate::config::Source::Udp(u.clone()).describe())
            }
            InputSource::Tcp(a) => write!(f, "tcp {a}"),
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
    /// Sentences dropped because the engine task's queue was full (for a network input: half
    /// full, so that a flood on it never takes the gyro's room).
    pub dropped: AtomicU64,
    /// Datagrams from a sender not in a udp input's `allow` list, dropped.
    pub not_allowed: AtomicU64,
    /// Datagrams longer than [`MAX_DATAGRAM`], dropped whole.
    pub oversize: AtomicU64,
    /// 61162-450 lines whose tag block was damaged (checksum, cut short), dropped.
    pub bad_tag: AtomicU64,
    /// A network attitude input's sentences over its rate cap ([`RECORDS_PER_S`],
    /// [`SENTENCES_PER_S`]), dropped before they were stamped.
    pub over_rate: AtomicU64,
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

    /// `sentences=.. garbage=.. overlong=.. bad_bytes=.. partial=..`, and for a network input
    /// what it dropped of its datagrams, when it dropped any.
    pub fn summary(&self) -> String {
        let mut s = self.line_summary();
        for (name, n) in [
            ("not_allowed", &self.not_allowed),
            ("oversize", &self.oversize),
            ("bad_tag", &self.bad_tag),
            ("over_rate", &self.over_rate),
        ] {
            let n = n.load(Relaxed);
            if n > 0 {
                s += &format!(" {name}={n}");
            }
        }
        s
    }

    fn line_summary(&self) -> String {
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
