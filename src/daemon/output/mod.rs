//! One task per output: serial line, UDP (unicast or multicast), stdout, or a channel (demo,
//! tests), each fed by its own bounded queue.
//!
//! The engine task formats the corrected sentence for every output (each with its own
//! [`OutputFormat`]) and pushes it into that output's [`OutputQueue`] without waiting: a full
//! queue drops its oldest sentence (counted), so a slow, blocked or missing output never delays
//! the engine or the other outputs. An output writes a sentence as soon as it is queued; one that
//! has waited longer than `policy.stale_after` (the port was blocked) is dropped instead of being
//! written late, since a stale heading is worse than none.
//!
//! **A port that blocks mid-write.** Ageing a sentence when it leaves the queue is not enough: the
//! one whose write had begun when the port blocked (flow control, a stalled USB adapter, a hung
//! reader on a virtual port) would go out whenever the port unblocks, seconds late. So each write
//! is bounded by what is left of its sentence's freshness (`stale_after` from when its gyro line
//! arrived, not from when it was queued: an engine task held up would otherwise queue old headings
//! as new). A write that runs out is abandoned and counted in `dropped_stale`; on a tty, the kernel's output
//! buffer, all of it older still, is discarded (`tcflush(TCOFLUSH)`); and the next write starts
//! with CR LF, because the abandoned one, or the discarded buffer, may have left half a sentence
//! on the wire, which the ADCP's parser would otherwise glue to the next one. On the normal path a
//! write completes at its first poll, so the bound costs neither a syscall nor a timer.
//!
//! That "start on a fresh line" flag belongs to the serial output's task, not to one open port:
//! a blocked port often ends in a write error (the adapter pulled, the line hung up) and a reopen,
//! and the first sentence on the reopened line must still start with CR LF, or it is glued to the
//! torn one at the ADCP. A write error on a serial port sets the flag too, since the far end may
//! hold part of a sentence whatever the error (bytes the adapter sent before it went away).
//!
//! What the bound cannot see: bytes the kernel accepted but has not sent yet. A write blocks only
//! once the tty's output buffer (on a pty, the reader's input buffer, tens of KB) is full; what is
//! in it goes out late when the port drains, unless a later write times out and discards it.
//!
//! **A line too slow for the sentences.** The commonest way for bytes to pile up in that buffer
//! is a baud rate that cannot carry the sentence rate (a 25 Hz gyro's HDT at 4800 baud), and then
//! nothing ever blocks: every sentence just waits longer behind the others. So a serial output
//! keeps a [`LineBudget`], the wire time of what it wrote at its baud rate, and drops
//! (`dropped_line`) a sentence that would wait more than [`LINE_WAIT_MAX`] behind earlier ones, or
//! leave the wire after it is stale: the ADCP gets the newest headings the line can carry, never a
//! growing backlog. It warns when that happens, and when a minute's sentences used more than
//! [`LINE_USE_WARN`] of the line, before anything is dropped.
//!
//! UDP sends one plain NMEA sentence per datagram (IEC 61162-450 style, without its header); a
//! send error (unreachable network) is counted and reported at a limited rate, never retried.
//!
//! [`LineBudget`]: crate::daemon::line_budget::LineBudget

mod queue;
mod task;

pub use queue::{OutputCounters, OutputQueue, LINE_USE_NONE, LINE_USE_WARN, LINE_WAIT_MAX};
pub use task::OutputTask;

use crate::config::{OutputConfig, OutputKind, OutputSentence};
use crate::engine::{OutputFormat, SentenceChoice};
use crate::sentence::Talker;
use std::path::PathBuf;
use tokio::io::AsyncWrite;
use tokio::sync::mpsc;

/// The engine's format for one configured output.
pub fn output_format(o: &OutputConfig) -> OutputFormat {
    OutputFormat {
        sentence: match o.sentence {
            OutputSentence::Mirror => None,
            OutputSentence::Hdt => Some(SentenceChoice::Hdt),
            OutputSentence::Ths => Some(SentenceChoice::Ths),
        },
        talker: match o.talker.as_bytes() {
            [a, b] if o.talker != "mirror" => Some(Talker([*a, *b])),
            _ => None,
        },
        decimals: o.decimals,
    }
}

/// Where an output's sentences go.
pub enum OutputSink {
    Serial {
        path: PathBuf,
        baud: u32,
    },
    Udp {
        addr: std::net::SocketAddr,
    },
    Stdout,
    /// Any writer (a simulator's instrument, a file).
    Writer(Box<dyn AsyncWrite + Send + Sync + Unpin>),
    /// Whole sentences (with CR LF) into a channel; a full channel drops.
    Channel(mpsc::Sender<Vec<u8>>),
}

impl std::fmt::Debug for OutputSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OutputSink::Serial { path, baud } => write!(f, "serial {} @ {baud}", path.display()),
            OutputSink::Udp { addr } => write!(f, "udp {addr}"),
            OutputSink::Stdout => write!(f, "stdout"),
            OutputSink::Writer(_) => write!(f, "writer"),
            OutputSink::Channel(_) => write!(f, "channel"),
        }
    }
}

/// One output as the daemon runs it.
pub struct OutputSpec {
    pub name: String,
    pub sink: OutputSink,
    pub format: OutputFormat,
    pub queue: usize,
}

impl OutputSpec {
    pub fn from_config(i: usize, o: &OutputConfig) -> Result<OutputSpec, String> {
        let sink = match o.kind {
            OutputKind::Serial => OutputSink::Serial {
                path: o
                    .port
                    .clone()
                    .ok_or_else(|| format!("output[{i}]: a serial output needs a port"))?,
                baud: o.baud,
            },
            OutputKind::Udp => {
                let a = o
                    .addr
                    .as_deref()
                    .ok_or_else(|| format!("output[{i}]: a udp output needs addr"))?;
                OutputSink::Udp {
                    addr: a
                        .parse()
                        .map_err(|e| format!("output[{i}].addr `{a}`: {e}"))?,
                }
            }
            OutputKind::Stdout => OutputSink::Stdout,
        };
        let name = format!("output[{i}] {sink:?}");
        Ok(OutputSpec {
            name,
            sink,
            format: output_format(o),
            queue: o.queue,
        })
    }
}
