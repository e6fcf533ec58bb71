//! `gyrofix replay` as a pipeline over the machine's cores, with the same result as feeding the
//! lines to [`Fleet::handle`] one by one (one gyro and one receiver: to [`Engine::handle`]):
//!
//! - one reader thread per log file: reads, splits off the timestamp and parses the sentence
//!   (parsing is pure: [`sentence::parse`] with its unit's [`Fleet::parse_options`]);
//! - the engine thread: merges the files' records in time order (ties as [`super::LogMerge`])
//!   and runs the fleet on them, in order, with [`Fleet::handle_parsed`] (a gyro heading with
//!   [`Fleet::handle_gyro_heading`]), each with its file's unit;
//! - the caller's thread: formats the corrected headings as CSV and writes them.
//!
//! Records travel in batches over bounded queues ([`super::handoff`], which wakes a waiting
//! thread once per half a queue rather than once per batch), and emptied batches go back to be
//! refilled, so memory stays the same however long the logs are. A failed write ends the
//! replay: the engine thread and the readers stop when their queue closes. A failed read ends
//! its file only: the replay goes on with the others, and fails once the CSV of what it read is
//! out.

use super::handoff::{self, handoff};
use super::{open_all, FileCounts, LogLines, Logs, ReplayCounts, StepOrder, Talkers};
use crate::engine::{Corrected, Engine, Fleet, FleetParams, Input};
use crate::sentence::{self, HeadingKind, ParseOptions, Reject, Sentence, Talker, ThsMode};
use crate::time::Micros;
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::thread;

/// Records per batch: large enough that a hand-over is rare next to the parsing.
const BATCH: usize = 2048;
/// Batches in flight per queue: deep enough that a reader runs well ahead of the engine. The
/// attitude file is the slow one to parse, and a shallow queue leaves the gyro reader and the
/// writer blocked while the engine waits for it, a core idle; the memory it costs is the same
/// for any length of log.
const DEPTH: usize = 12;

/// A parsed raw-log line; its timestamp text is `stamp` (offset, length) in its batch.
#[derive(Clone, Copy)]
struct Rec {
    t: Micros,
    stamp: (u32, u16),
    parsed: PackedParse,
}

/// A record's parse result, small: gyro headings (two lines in three) inline, anything else in
/// its batch's `others`. A whole `Result<Sentence, Reject>` is 120 bytes, and records cross from
/// one core to another: kept small, they cost that much less memory traffic.
#[derive(Clone, Copy)]
enum PackedParse {
    Hdt {
        talker: Talker,
        heading: f64,
    },
    Ths {
        talker: Talker,
        heading: f64,
        mode: ThsMode,
    },
    Other(u32),
}

impl PackedParse {
    fn of(
        parsed: Result<Sentence, Reject>,
        others: &mut Vec<Result<Sentence, Reject>>,
    ) -> PackedParse {
        match parsed {
            Ok(Sentence::Hdt { talker, heading }) => PackedParse::Hdt { talker, heading },
            Ok(Sentence::Ths {
                talker,
                heading,
                mode,
            }) => PackedParse::Ths {
                talker,
                heading,
                mode,
            },
            other => {
                others.push(other);
                PackedParse::Other(others.len() as u32 - 1)
            }
        }
    }

    /// The parse result again, as [`sentence::parse`] gave it.
    #[inline]
    fn parsed(self, others: &[Result<Sentence, Reject>]) -> Result<Sentence, Reject> {
        match self {
            PackedParse::Hdt { talker, heading } => Ok(Sentence::Hdt { talker, heading }),
            PackedParse::Ths {
                talker,
                heading,
                mode,
            } => Ok(Sentence::Ths {
                talker,
                heading,
                mode,
            }),
            PackedParse::Other(i) => others[i as usize],
        }
    }
}

#[derive(Default)]
struct Batch {
    recs: Vec<Rec>,
    /// Parse results that are not gyro headings, in order ([`PackedParse::Other`]).
    others: Vec<Result<Sentence, Reject>>,
    /// Timestamp texts (the CSV's time column).
    stamps: Vec<u8>,
}

/// Corrected headings with their gyro line's timestamp text (offset, length) in `stamps`, and
/// their gyro.
#[derive(Default)]
struct RowBatch {
    rows: Vec<(Corrected, u32, u16, u8)>,
    stamps: Vec<u8>,
}

fn slice(stamps: &[u8], (at, len): (u32, u16)) -> &[u8] {
    &stamps[at as usize..at as usize + len as usize]
}

/// The last gyro heading sentence parsed, by its text: a gyro repeats its sentence line after
/// line (a heading of 0.1° resolution sent at 20 Hz changes a few times a second), and parsing
/// is pure, so the same bytes give the same result without the checksum and the number being
/// worked again.
#[derive(Default)]
struct Repeat {
    len: usize,
    text: [u8; REPEAT_MAX],
    parsed: Option<PackedParse>,
}

/// Longest sentence remembered: an HDT or THS with room to spare.
const REPEAT_MAX: usize = 32;

impl Repeat {
    #[inline]
    fn parse(
        &mut self,
        line: &[u8],
        opts: ParseOptions,
        others: &mut Vec<Result<Sentence, Reject>>,
    ) -> PackedParse {
        if let Some(packed) = self.parsed {
            if line.len() == self.len && line == &self.text[..self.len] {
                return packed;
            }
        }
        let packed = PackedParse::of(sentence::parse(line, opts), others);
        // Only the inline results are kept: anything else has its place in `others`.
        self.parsed = match packed {
            PackedParse::Hdt { .. } | PackedParse::Ths { .. } if line.len() <= REPEAT_MAX => {
                self.len = line.len();
                self.text[..line.len()].copy_from_slice(line);
                Some(packed)
            }
            _ => None,
        };
        packed
    }
}

/// A reader thread: one file into batches of parsed records. Returns what it read; its lines
/// are counted a batch at a time.
fn read_file(
    mut lines: LogLines<File>,
    mut counts: FileCounts,
    opts: ParseOptions,
    tx: handoff::Sender<Batch>,
    free: Receiver<Batch>,
) -> FileCounts {
    let mut repeat = Repeat::default();
    // Each line's stamp text is kept (the CSV's time column); an attitude line is looked at
    // for a compass's heading (the gyro's log given as the GPS's).
    let gyro = counts.input == Input::Gyro;
    loop {
        let mut b = free.try_recv().unwrap_or_default();
        b.recs.clear();
        b.others.clear();
        b.stamps.clear();
        while b.recs.len() < BATCH {
            let Some(l) = lines.next_line() else { break };
            if !gyro {
                counts.note_attitude(lines.bytes(l.sentence.clone()));
            }
            // Every line's: a backup heading's row is an attitude line's.
            let stamp = {
                let s = lines.stamp_text(&l);
                let at = b.stamps.len();
                b.stamps.extend_from_slice(s);
                (at as u32, s.len() as u16)
            };
            let parsed = repeat.parse(lines.bytes(l.sentence), opts, &mut b.others);
            b.recs.push(Rec {
                t: l.t,
                stamp,
                parsed,
            });
        }
        let last = b.recs.len() < BATCH;
        counts.lines += b.recs.len() as u64;
        if (!b.recs.is_empty() && tx.send(b).is_err()) || last {
            counts.read_from(&lines);
            return counts;
        }
    }
}

/// The engine thread's view of one file: the batch being consumed.
struct Stream {
    input: Input,
    /// The unit of `input` the file is from.
    unit: usize,
    rx: handoff::Receiver<Batch>,
    free: Sender<Batch>,
    cur: Batch,
    at: usize,
    ended: bool,
    /// The gyro headings' talkers (a gyro file of `$GPHDT` is a GPS's file under `--gyro`).
    talkers: Talkers,
}

impl Stream {
    /// Time of the next record, waiting for the reader if the batch is used up.
    #[inline]
    fn head(&mut self) -> Option<Micros> {
        if self.at >= self.cur.recs.len() && !self.next_batch() {
            return None;
        }
        Some(self.cur.recs[self.at].t)
    }

    /// Swaps the used batch for the reader's next; `false` at the end of the file.
    #[cold]
    fn next_batch(&mut self) -> bool {
        if self.ended {
            return false;
        }
        match self.rx.recv() {
            Some(b) => {
                let used = std::mem::replace(&mut self.cur, b);
                let _ = self.free.send(used);
                self.at = 0;
                true
            }
            None => {
                self.ended = true;
                false
            }
        }
    }
}

/// The engine thread: records in time order through the fleet, the corrected headings it
/// carries out. Returns each file's talkers and the fleet's switches.
fn run_engine(
    fleet: &mut Fleet,
    mut streams: Vec<Stream>,
    tx: handoff::Sender<RowBatch>,
    free: Receiver<RowBatch>,
) -> (Vec<Talkers>, u64) {
    let mut out = RowBatch::default();
    let mut order = StepOrder::new(streams.len());
    for (i, s) in streams.iter_mut().enumerate() {
        order.set_head(i, s.head());
    }
    while let Some(i) = order.first() {
        let s = &mut streams[i];
        let rec = &s.cur.recs[s.at];
        // A gyro heading goes in as it is (no `Sentence` built to be taken apart again);
        // an attitude file's HDT (a Seapath's `$INHDT`) is attitude, through `handle_parsed`.
        let corrected = match (s.input, rec.parsed) {
            (Input::Gyro, PackedParse::Hdt { talker, heading }) => {
                s.talkers.note(talker);
                fleet.handle_gyro_heading(rec.t, s.unit, heading, HeadingKind::Hdt, talker)
            }
            (
                Input::Gyro,
                PackedParse::Ths {
                    talker,
                    heading,
                    mode,
                },
            ) => {
                s.talkers.note(talker);
                let kind = HeadingKind::Ths(mode);
                fleet.handle_gyro_heading(rec.t, s.unit, heading, kind, talker)
            }
            (input, packed) => {
                fleet.handle_parsed(rec.t, input, s.unit, packed.parsed(&s.cur.others))
            }
        };
        if let Some(o) = corrected {
            let text = slice(&s.cur.stamps, rec.stamp);
            let at = out.stamps.len() as u32;
            out.stamps.extend_from_slice(text);
            out.rows.push((o.corrected, at, rec.stamp.1, o.gyro as u8));
            if out.rows.len() >= BATCH {
                let mut next = free.try_recv().unwrap_or_default();
                next.rows.clear();
                next.stamps.clear();
                if tx.send(std::mem::replace(&mut out, next)).is_err() {
                    break;
                }
            }
        }
        s.at += 1;
        order.take(i);
        order.set_head(i, s.head());
    }
    if !out.rows.is_empty() {
        let _ = tx.send(out);
    }
    let switches = fleet
        .take_switches()
        .iter()
        .filter(|s| s.why != crate::engine::fleet::SwitchWhy::Start)
        .count() as u64;
    (streams.into_iter().map(|s| s.talkers).collect(), switches)
}

/// A thread's result; its panic goes on in the caller.
fn join<T>(h: thread::ScopedJoinHandle<'_, T>) -> T {
    h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))
}

/// Replays the logs through `engine`, writing CSV to `out`. A file that a read error ended
/// early fails the replay with [`ReplayCounts::read_error`], once the CSV of everything read
/// (of it and of the other files) is written.
pub fn replay(
    engine: &mut Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    out: &mut dyn Write,
) -> Result<ReplayCounts, String> {
    let counts = replay_all(engine, gyro, attitude, out)?;
    match counts.read_error() {
        Some(e) => Err(e),
        None => Ok(counts),
    }
}

/// [`replay`] that also returns the counts of a replay a read error cut short: the caller
/// checks [`ReplayCounts::read_error`] (`gyrofix replay` prints its summary first).
pub fn replay_all(
    engine: &mut Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    out: &mut dyn Write,
) -> Result<ReplayCounts, String> {
    replay_all_with(engine, gyro, attitude, &super::ReadOptions::default(), out)
}

/// [`replay_all`] with `--time-format` and `--year`.
pub fn replay_all_with(
    engine: &mut Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    read: &super::ReadOptions,
    out: &mut dyn Write,
) -> Result<ReplayCounts, String> {
    replay_into(
        engine,
        gyro,
        attitude,
        read,
        &mut super::sink::Csv::new(out),
    )
}

/// The replay with its rows into `sink` (the CSV, a NetCDF file, the ensembles), on the caller's
/// thread, in order; [`super::sink::RowSink::finish`]'s error fails it. One gyro and one
/// receiver: `engine` runs as the fleet of one engine, as [`replay_fleet_into`] runs any.
pub fn replay_into<S: super::sink::RowSink>(
    engine: &mut Engine,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    read: &super::ReadOptions,
    sink: &mut S,
) -> Result<ReplayCounts, String> {
    let mut fleet = Fleet::new(&FleetParams::single_of(engine));
    std::mem::swap(engine, fleet.engine_mut(0, 0));
    let r = replay_fleet_into(&mut fleet, &Logs::single(gyro, attitude), read, sink);
    std::mem::swap(engine, fleet.engine_mut(0, 0));
    r
}

/// [`replay_into`] of several units: each file's lines go to the fleet with its unit (`logs`'
/// units are the fleet's, in the same order), the rows are the gyro's the output follows.
pub fn replay_fleet_into<S: super::sink::RowSink>(
    fleet: &mut Fleet,
    logs: &Logs,
    read: &super::ReadOptions,
    sink: &mut S,
) -> Result<ReplayCounts, String> {
    if logs.gyros.len() > fleet.gyros() || logs.receivers.len() > fleet.receivers() {
        return Err(format!(
            "{} gyros and {} receivers in the logs, {} and {} in the fleet",
            logs.gyros.len(),
            logs.receivers.len(),
            fleet.gyros(),
            fleet.receivers()
        ));
    }
    // Every file opens before anything runs: a missing one is an error, not a shorter replay.
    let files = open_all(logs, read)?;
    let names: Vec<String> = fleet
        .params()
        .gyros
        .iter()
        .map(|g| g.name.clone())
        .collect();
    sink.start(&names);
    thread::scope(|scope| {
        let mut readers = Vec::new();
        let mut streams = Vec::new();
        for super::Opened {
            lines,
            input,
            unit,
            path,
        } in files
        {
            let (tx, rx) = handoff(DEPTH);
            let (free_tx, free_rx) = channel();
            let o = fleet.parse_options(input, unit);
            let counts = FileCounts {
                unit,
                ..FileCounts::new(&path, input)
            };
            readers.push(
                thread::Builder::new()
                    .name("replay-read".into())
                    .spawn_scoped(scope, move || read_file(lines, counts, o, tx, free_rx))
                    .map_err(|e| format!("starting a reader thread: {e}"))?,
            );
            streams.push(Stream {
                input,
                unit,
                rx,
                free: free_tx,
                cur: Batch::default(),
                at: 0,
                ended: false,
                talkers: Talkers::default(),
            });
        }
        let (row_tx, row_rx) = handoff(DEPTH);
        let (row_free_tx, row_free_rx) = channel();
        let engine_thread = thread::Builder::new()
            .name("replay-engine".into())
            .spawn_scoped(scope, move || {
                run_engine(fleet, streams, row_tx, row_free_rx)
            })
            .map_err(|e| format!("starting the engine thread: {e}"))?;

        let mut rows = 0u64;
        let mut gyro_rows = vec![0u64; names.len()];
        let mut row_correction = super::counts::Welford::default();
        for batch in row_rx {
            if !sink.ok() {
                break; // dropping the receiver stops the engine thread
            }
            for &(ref c, at, len, g) in &batch.rows {
                sink.push(slice(&batch.stamps, (at, len)), g as usize, c);
                row_correction.push(c.correction);
                gyro_rows[g as usize] += 1;
            }
            rows += batch.rows.len() as u64;
            let _ = row_free_tx.send(batch);
        }
        let (talkers, switches) = join(engine_thread);
        let files: Vec<FileCounts> = readers
            .into_iter()
            .map(join)
            .zip(talkers)
            .map(|(f, talkers)| FileCounts { talkers, ..f })
            .collect();
        let counts = ReplayCounts {
            row_correction,
            gyro_rows,
            switches,
            ..ReplayCounts::of(files, rows)
        };
        sink.finish(&counts)?;
        Ok(counts)
    })
}
