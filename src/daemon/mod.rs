//! The daemon, `gyrofix run`: serial lines in, corrected heading out, raw logs, state across
//! restarts, systemd integration.
//!
//! Tasks (one job each, in the modules of the same names):
//! - [`input`]: one task per input line: open, frame, timestamp, reopen on loss;
//! - [`engine_task`]: owns the engine; formats the corrected sentence for every output;
//! - [`output`]: one task per output (serial, UDP, stdout) behind its own bounded queue;
//! - [`rawlog`]: a writer thread for the per-day raw logs, warning before their disk is full
//!   ([`disk_space`]);
//! - [`state`]: a writer thread for the engine state, and its loading at start;
//! - [`status`]: the read-only status socket `gyrofix status` asks; it reads the snapshot the
//!   engine task publishes every second, so no client can delay the heading;
//! - [`notify`]: systemd notifications; [`journal`]: logging to journald, never blocking;
//!   [`clock`]: the clock seam; [`limit`]: rate-limited warnings;
//!   [`line_budget`]: the wire time of a serial output.
//!
//! ```text
//!  gyro line ──┐ stamp+send under one lock          ┌─> queue ─> output task (serial)
//!              ├──────────────> engine task ────────┼─> queue ─> output task (udp)
//!  att. line ──┘                   │   │            └─> queue ─> output task (stdout)
//!                                  │   └─ try_send ─> raw-log thread (files per day)
//!                                  └─ every interval ─> state thread (atomic TOML)
//! ```
//!
//! **The seam for the demo and tests.** [`run_with`] takes [`Edges`]: the clock (the system
//! clock, or [`clock::SimClock`] following tokio's paused, auto-advancing time so hours of ship
//! time run in seconds), each input (a serial port, any `AsyncRead`, or a channel of bytes), the
//! outputs (those of the configuration, or writers and channels), an external stop signal in
//! place of SIGTERM, and a tap of every emitted [`crate::engine::Corrected`] for a scorer. The same tasks, channels and engine run either way; [`run`] is the daemon
//! with everything taken from the configuration.
//!
//! **Shutdown** (SIGTERM, SIGINT, or the stop signal): `STOPPING=1`, the inputs stop, the engine
//! task handles what was already stamped, the state is saved, the raw logs are flushed and
//! fsynced; every step has a deadline so the whole takes well under 2 s. SIGHUP reopens the raw
//! logs (for logrotate).

pub mod attitude_watch;
pub mod clock;
pub mod disk_space;
pub mod engine_task;
pub mod input;
pub mod journal;
pub mod limit;
pub mod line_budget;
pub mod notify;
pub mod output;
mod preflight;
pub mod rawlog;
pub mod restore;
pub mod state;
pub mod status;
#[cfg(test)]
pub(crate) mod test_log;
pub mod units;

use crate::config::Config;
use crate::engine::Input;
use crate::sentence::framer::Framer;
use clock::{Clock, SystemClock};
use engine_task::{EngineTask, OutputSlot, Wiring};
use input::{Inlet, InputCounters, InputSource, InputTask};
use output::{OutputQueue, OutputSpec, OutputTask};
pub use preflight::{preflight, Finding};
use preflight::{preflight_edges, Lines};
use restore::restored_fleet;
pub use restore::state_path;
use std::sync::Arc;
use std::time::Duration;
use tokio::signal::unix::{signal, Signal, SignalKind};
use tokio::sync::{mpsc, watch};
use tracing::{error, info, warn};

/// Events stamped but not yet handled by the engine task before inputs start dropping.
pub const EVENT_QUEUE: usize = 4096;

/// A handle on the shutdown signal, cloned into every task.
#[derive(Clone)]
pub struct Shutdown(watch::Receiver<bool>);

impl Shutdown {
    pub fn new(rx: watch::Receiver<bool>) -> Shutdown {
        Shutdown(rx)
    }

    pub fn is_set(&self) -> bool {
        *self.0.borrow()
    }

    /// Resolves once shutdown is asked for (or the sender is gone).
    pub async fn wait(&mut self) {
        let _ = self.0.wait_for(|s| *s).await;
    }

    /// Sleeps `d`; returns true (early) on shutdown.
    pub async fn sleep(&mut self, d: Duration) -> bool {
        if self.is_set() {
            return true;
        }
        tokio::select! {
            _ = tokio::time::sleep(d) => self.is_set(),
            _ = self.wait() => true,
        }
    }
}

/// Everything at the edge of the pipeline that the demo or a test may replace.
///
/// With [`clock::SimClock`] on paused tokio time, the tasks run as fast as the CPU allows; the
/// raw-log and state writers are plain threads on real time, so a simulation much faster than
/// real time should yield real time now and then, or the raw log drops lines (counted).
pub struct Edges {
    pub clock: Arc<dyn Clock>,
    /// `None`: the `[gyro] port` of the configuration.
    pub gyro: Option<InputSource>,
    /// `None`: the `[attitude] port` of the configuration (none configured: no attitude line).
    pub attitude: Option<InputSource>,
    /// Sources for other inputs, `(kind, place among them, source)`, in place of the
    /// configured ones (the demo's second gyro and receiver).
    pub inputs: Vec<(Input, u8, InputSource)>,
    /// `None`: the `[[output]]`s of the configuration.
    pub outputs: Option<Vec<OutputSpec>>,
    /// Listen to SIGTERM, SIGINT and SIGHUP.
    pub signals: bool,
    /// Talk to systemd (when `NOTIFY_SOCKET` is set).
    pub notify: bool,
    /// Stops the daemon when it becomes true (the demo's end, a test).
    pub stop: Option<watch::Receiver<bool>>,
    /// How often the status line is written.
    pub status_interval: Duration,
    /// Every emitted correction, for a scorer (the demo compares them with its truth). A full
    /// channel drops, never waits.
    pub corrected: Option<tokio::sync::mpsc::Sender<crate::engine::Corrected>>,
}

impl Default for Edges {
    fn default() -> Self {
        Edges {
            clock: Arc::new(SystemClock),
            gyro: None,
            attitude: None,
            inputs: Vec::new(),
            outputs: None,
            signals: true,
            notify: true,
            stop: None,
            status_interval: Duration::from_secs(60),
            corrected: None,
        }
    }
}

/// What a run ended with: the last status line, for the demo and the tests to check.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// The last status line.
    pub status: String,
    /// Why the run stopped (a panicked task ends it with an error instead).
    pub stopped: StopReason,
}

/// The daemon as `gyrofix run` runs it: everything from the configuration, refused at once
/// when [`preflight()`] finds what cannot work.
pub async fn run(cfg: Config) -> Result<(), String> {
    let refused: Vec<String> = preflight(&cfg)
        .into_iter()
        .filter(|f| f.refused)
        .map(|f| format!("[{}]: {}", f.key, f.message))
        .collect();
    if !refused.is_empty() {
        return Err(refused.join("; "));
    }
    run_with(cfg, Edges::default()).await.map(|_| ())
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// SIGTERM or SIGINT (`systemctl stop`, a Ctrl-C), by name.
    Signal(&'static str),
    /// The caller's stop ([`Edges::stop`]: the demo's end, a test).
    Requested,
    /// Every input ended (streams at their end), and with them the engine task.
    InputsEnded,
    /// A task panicked: fatal, the run ends with an error so that systemd restarts the daemon.
    TaskPanicked(String),
}

/// The daemon with its edges given: see the module documentation. Four phases: preflight
/// (what to read and write, refused before anything opens), start-up, run (until a
/// [`StopReason`]), stop.
pub async fn run_with(cfg: Config, edges: Edges) -> Result<RunSummary, String> {
    let Edges {
        clock,
        gyro,
        attitude,
        inputs,
        outputs,
        signals,
        notify,
        stop,
        status_interval,
        corrected,
    } = edges;
    // Signals first, so a SIGTERM during start-up is a clean stop, not the default death.
    let mut signals = Signals::listen(signals);
    let mut given = inputs;
    given.extend(gyro.map(|g| (Input::Gyro, 0, g)));
    given.extend(attitude.map(|a| (Input::Attitude, 0, a)));
    let lines = preflight_edges(&cfg, given, outputs)?;
    let wiring = StartWiring {
        clock,
        notifier: notify::Notifier::new(notify),
        status_interval,
        corrected,
    };
    let mut running = start_up(&cfg, lines, wiring).await;
    let reason = running.run(&mut signals, stop).await;
    running.stop(reason).await
}

/// The signals the daemon answers, when it listens to them ([`Edges::signals`]).
struct Signals {
    term: Option<Signal>,
    int: Option<Signal>,
    hup: Option<Signal>,
}

impl Signals {
    fn listen(on: bool) -> Signals {
        let sig = |k: SignalKind| if on { signal(k).ok() } else { None };
        Signals {
            term: sig(SignalKind::terminate()),
            int: sig(SignalKind::interrupt()),
            hup: sig(SignalKind::hangup()),
        }
    }
}

/// Resolves once `s` is received; never when the daemon does not listen to it.
async fn recv(s: &mut Option<Signal>) {
    match s {
        Some(s) => {
            s.recv().await;
        }
        None => std::future::pending().await,
    }
}

/// The edges the start-up hands on to the engine task.
struct StartWiring {
    clock: Arc<dyn Clock>,
    notifier: notify::Notifier,
    status_interval: Duration,
    corrected: Option<tokio::sync::mpsc::Sender<crate::engine::Corrected>>,
}

/// A daemon started: the handles the run and the stop need.
struct Running {
    notifier: notify::Notifier,
    stop_tx: watch::Sender<bool>,
    rawlog: rawlog::RawLog,
    status_task: Option<tokio::task::JoinHandle<()>>,
    /// Resolves when the web server (its own thread) has stopped.
    web_task: Option<tokio::sync::oneshot::Receiver<()>>,
    input_tasks: Vec<tokio::task::AbortHandle>,
    output_tasks: Vec<tokio::task::AbortHandle>,
    engine_task: tokio::task::JoinHandle<EngineTask>,
    /// The engine task's end when it came before the stop ([`StopReason::InputsEnded`]).
    engine_ended: Option<Result<EngineTask, tokio::task::JoinError>>,
    /// The name of each task that panicked.
    died: tokio::sync::mpsc::UnboundedReceiver<String>,
}

/// Start-up: the engine, the writer threads, the status socket, the outputs (READY=1 once they
/// are open), then the inputs and the engine task.
async fn start_up(cfg: &Config, lines: Lines, wiring: StartWiring) -> Running {
    let StartWiring {
        clock,
        notifier,
        status_interval,
        corrected,
    } = wiring;
    let params = cfg.fleet_params();
    let engine = restored_fleet(cfg, &params, clock.as_ref());
    let (gyro_units, attitude_units) = units::units(cfg);
    let names = |v: &[units::Unit]| v.iter().map(|u| u.name.clone()).collect::<Vec<_>>();
    let rawlog = rawlog::RawLog::start_named(
        cfg.log.dir.clone(),
        cfg.log.low_space_warning.0,
        &names(&gyro_units),
        &names(&attitude_units),
    );
    let mut states = Vec::new();
    for g in 0..engine.gyros() {
        for r in 0..engine.receivers() {
            states.push(state::StateWriter::start(restore::state_path(
                cfg, &params, g, r,
            )));
        }
    }
    let (stop_tx, stop_rx) = watch::channel(false);
    let shutdown = Shutdown::new(stop_rx);

    let queues: Vec<Arc<OutputQueue>> = lines
        .outputs
        .iter()
        .map(|spec| OutputQueue::new(spec.queue))
        .collect();
    let gyros = gyro_units
        .iter()
        .zip(lines.gyros)
        .map(|(u, s)| (Input::Gyro, u, Some(s)));
    let attitudes = attitude_units
        .iter()
        .zip(lines.attitudes)
        .map(|(u, s)| (Input::Attitude, u, s));
    let inputs: Vec<InputLine> = gyros
        .chain(attitudes)
        .map(|(input, u, source)| {
            let unit = match input {
                Input::Gyro => gyro_units.iter().position(|g| g.name == u.name),
                Input::Attitude => attitude_units.iter().position(|a| a.name == u.name),
            };
            (
                input,
                unit.unwrap_or(0) as u8,
                Arc::from(u.name.as_str()),
                source,
                u.timeout,
            )
        })
        .collect();
    let counters: Vec<Arc<InputCounters>> = inputs.iter().map(|_| Arc::default()).collect();
    let (status_tx, status_server) = bind_status(cfg).unzip();
    // The web page (src/web): the same snapshots (a channel of their own without a status
    // socket), and a tap of the corrected headings.
    let (status_tx, corrected, steps, web_feeds) = if cfg.web.listen.is_empty() {
        (status_tx, corrected, None, None)
    } else {
        let tx = status_tx.unwrap_or_else(|| watch::channel(Arc::default()).0);
        let (tap, rows) = crate::web::tap(corrected);
        let (steps_tx, steps) = mpsc::channel(crate::web::STEP_QUEUE);
        let feeds = crate::web::Feeds {
            snapshots: tx.subscribe(),
            rows,
            clock: clock.clone(),
            steps,
        };
        (Some(tx), Some(tap), Some(steps_tx), Some(feeds))
    };
    let task = EngineTask::new(
        cfg,
        engine,
        clock.clone(),
        Wiring {
            outputs: lines
                .outputs
                .iter()
                .zip(&queues)
                .map(|(spec, queue)| OutputSlot {
                    name: spec.name.clone(),
                    format: spec.format,
                    queue: queue.clone(),
                })
                .collect(),
            rawlog: Some(rawlog.clone()),
            state: None,
            states,
            notifier: notifier.clone(),
            status_interval,
            tap: corrected,
            steps,
            status_tx,
            ports: inputs
                .iter()
                .map(|(_, _, _, source, _)| match source {
                    Some(InputSource::Serial { path, .. }) => path.display().to_string(),
                    Some(s @ (InputSource::Udp(_) | InputSource::Tcp(_))) => format!("{s:?}"),
                    Some(_) => "(stream)".to_string(),
                    None => String::new(),
                })
                .collect(),
            counters: counters.clone(),
        },
    );
    let status_task =
        status_server.map(|(server, rx)| tokio::spawn(server.run(rx, shutdown.clone())));
    let web_task = web_feeds.and_then(|f| crate::web::start(&cfg.web.listen, f, shutdown.clone()));

    // A task that panics reports it here; the daemon then stops with an error, for systemd to
    // restart it: an input or output dead in a daemon whose engine task still feeds the watchdog
    // would never come back.
    let (died_tx, died) = tokio::sync::mpsc::unbounded_channel::<String>();
    // Outputs first: READY=1 means they are open (or known to be missing and waited for).
    let (output_tasks, readies) = spawn_outputs(
        cfg,
        lines.outputs.into_iter().zip(queues),
        &shutdown,
        &died_tx,
    );
    let _ = tokio::time::timeout(Duration::from_secs(5), futures_join(readies)).await;
    // READY=1 once the outputs are open, and before the engine task's first WATCHDOG=1.
    notifier.ready();
    notifier.status("running; waiting for the gyro");

    let (ev_tx, ev_rx) = tokio::sync::mpsc::channel(EVENT_QUEUE);
    let inlet = Inlet::new(clock.clone(), ev_tx);
    let input_tasks = spawn_inputs(inputs, counters, &inlet, &shutdown, &died_tx);
    drop(inlet);
    drop(died_tx);

    let engine_task = tokio::spawn(task.run(ev_rx, shutdown));
    info!(
        outputs = output_tasks.len(),
        inputs = input_tasks.len(),
        "running"
    );
    Running {
        notifier,
        stop_tx,
        rawlog,
        status_task,
        web_task,
        input_tasks,
        output_tasks,
        engine_task,
        engine_ended: None,
        died,
    }
}

/// The status socket, bound, and the channel of its snapshots (none configured, or it cannot be
/// bound: the daemon runs without it, warned).
fn bind_status(cfg: &Config) -> Option<(StatusTx, (status::Server, StatusRx))> {
    if cfg.status.socket.as_os_str().is_empty() {
        return None;
    }
    match status::Server::bind(&cfg.status.socket) {
        Ok(server) => {
            let (tx, rx) = watch::channel(Arc::new(status::Snapshot::default()));
            Some((tx, (server, rx)))
        }
        Err(e) => {
            warn!("no status socket (`gyrofix status` will not answer): {e}");
            None
        }
    }
}

type StatusTx = watch::Sender<Arc<status::Snapshot>>;
type StatusRx = watch::Receiver<Arc<status::Snapshot>>;

/// The output tasks, spawned and supervised; each tells its receiver once it has first tried to
/// open its output, for `READY=1`.
fn spawn_outputs(
    cfg: &Config,
    outputs: impl Iterator<Item = (OutputSpec, Arc<OutputQueue>)>,
    shutdown: &Shutdown,
    died_tx: &tokio::sync::mpsc::UnboundedSender<String>,
) -> (
    Vec<tokio::task::AbortHandle>,
    Vec<tokio::sync::oneshot::Receiver<()>>,
) {
    let mut readies = Vec::new();
    let mut output_tasks = Vec::new();
    for (spec, queue) in outputs {
        let (ready, ready_rx) = tokio::sync::oneshot::channel();
        readies.push(ready_rx);
        let task = OutputTask {
            name: spec.name,
            sink: spec.sink,
            queue,
            stale_after: cfg.policy.stale_after.0,
            ready: Some(ready),
        };
        let what = format!("output {}", task.name);
        output_tasks.push(supervise(
            what,
            tokio::spawn(task.run(shutdown.clone())),
            died_tx,
        ));
    }
    (output_tasks, readies)
}

/// One input: which kind, its place among them, its name, its source (none: not configured)
/// and its timeout.
type InputLine = (Input, u8, Arc<str>, Option<InputSource>, Duration);

/// The input tasks, spawned and supervised, each with its counters.
fn spawn_inputs(
    inputs: Vec<InputLine>,
    counters: Vec<Arc<InputCounters>>,
    inlet: &Inlet,
    shutdown: &Shutdown,
    died_tx: &tokio::sync::mpsc::UnboundedSender<String>,
) -> Vec<tokio::task::AbortHandle> {
    let mut input_tasks = Vec::new();
    for ((input, unit, name, source, timeout), counters) in inputs.into_iter().zip(counters) {
        let Some(source) = source else { continue };
        info!(line = %name, source = ?source, "input");
        let task = InputTask {
            input,
            unit,
            name: name.clone(),
            source,
            timeout: timeout.max(Duration::from_millis(100)),
            max_len: Framer::DEFAULT_MAX_LEN,
            inlet: inlet.clone(),
            counters,
        };
        input_tasks.push(supervise(
            format!("{name} input"),
            tokio::spawn(task.run(shutdown.clone())),
            died_tx,
        ));
    }
    input_tasks
}

impl Running {
    /// The run: waits for a reason to stop, reopening the raw logs on SIGHUP meanwhile.
    async fn run(
        &mut self,
        signals: &mut Signals,
        mut stop: Option<watch::Receiver<bool>>,
    ) -> StopReason {
        let stop_wait = async {
            match &mut stop {
                Some(s) => {
                    let _ = s.wait_for(|v| *v).await;
                }
                None => std::future::pending().await,
            }
        };
        tokio::pin!(stop_wait);
        loop {
            tokio::select! {
                _ = recv(&mut signals.term) => { info!("SIGTERM: shutting down"); return StopReason::Signal("SIGTERM") }
                _ = recv(&mut signals.int) => { info!("SIGINT: shutting down"); return StopReason::Signal("SIGINT") }
                _ = recv(&mut signals.hup) => { info!("SIGHUP: reopening the raw logs"); self.rawlog.reopen(); }
                _ = &mut stop_wait => { info!("stop requested: shutting down"); return StopReason::Requested }
                r = &mut self.engine_task => {
                    self.engine_ended = Some(r);
                    info!("every input has ended: shutting down");
                    return StopReason::InputsEnded
                }
                Some(what) = self.died.recv() => {
                    error!(task = %what, "a task panicked: stopping, for systemd to restart the daemon");
                    return StopReason::TaskPanicked(what)
                }
            }
        }
    }

    /// The stop: `STOPPING=1`, the inputs stop, the engine task handles what was stamped, the
    /// state is saved and the raw logs flushed, each within its deadline.
    async fn stop(self, reason: StopReason) -> Result<RunSummary, String> {
        self.notifier.stopping();
        let _ = self.stop_tx.send(true);
        let task = match self.engine_ended {
            Some(r) => r.ok(),
            None => tokio::time::timeout(Duration::from_millis(800), self.engine_task)
                .await
                .ok()
                .and_then(|r| r.ok()),
        };
        let status = match task {
            Some(mut t) => {
                let line = t.status_line();
                info!("final status: {line}");
                if !t.save_state(Some(Duration::from_millis(500))).await {
                    error!("the state did not reach the disk in time");
                }
                line
            }
            None => {
                error!("the fusion task did not stop in time: state not saved");
                String::new()
            }
        };
        if !self.rawlog.shutdown(Duration::from_millis(500)).await {
            error!("the raw logs were not flushed in time");
        }
        if let Some(t) = self.status_task {
            // It removes its socket file on shutdown; give it a moment to.
            let _ = tokio::time::timeout(Duration::from_millis(100), t).await;
        }
        if let Some(t) = self.web_task {
            let _ = tokio::time::timeout(Duration::from_millis(100), t).await;
        }
        for t in self.input_tasks.into_iter().chain(self.output_tasks) {
            t.abort();
        }
        info!("stopped");
        match reason {
            StopReason::TaskPanicked(what) => Err(format!("the {what} task panicked")),
            stopped => Ok(RunSummary { status, stopped }),
        }
    }
}

/// Watches a task: its panic is sent to `died`. The handle returned aborts it.
fn supervise(
    what: String,
    task: tokio::task::JoinHandle<()>,
    died: &tokio::sync::mpsc::UnboundedSender<String>,
) -> tokio::task::AbortHandle {
    let abort = task.abort_handle();
    let died = died.clone();
    tokio::spawn(async move {
        if let Err(e) = task.await {
            if e.is_panic() {
                let _ = died.send(what);
            }
        }
    });
    abort
}

/// Sends the message `make(ack)` to a writer thread and waits for its ack, all within `deadline`
/// of real time (the writers are plain threads: tokio's paused time would not wait for them).
/// Blocking: call it from `spawn_blocking`, which also keeps paused time from auto-advancing.
pub(crate) fn send_and_wait<M>(
    tx: &std::sync::mpsc::SyncSender<M>,
    make: impl FnOnce(std::sync::mpsc::SyncSender<()>) -> M,
    deadline: Duration,
) -> bool {
    use std::sync::mpsc::TrySendError;
    let end = std::time::Instant::now() + deadline;
    let (ack_tx, ack_rx) = std::sync::mpsc::sync_channel(1);
    let mut msg = make(ack_tx);
    loop {
        match tx.try_send(msg) {
            Ok(()) => break,
            Err(TrySendError::Full(m)) if std::time::Instant::now() < end => {
                msg = m;
                std::thread::sleep(Duration::from_millis(1));
            }
            Err(_) => return false,
        }
    }
    ack_rx
        .recv_timeout(end.saturating_duration_since(std::time::Instant::now()))
        .is_ok()
}

async fn futures_join(rxs: Vec<tokio::sync::oneshot::Receiver<()>>) {
    for r in rxs {
        let _ = r.await;
    }
}

/// A panic hook that reports through tracing at a limited rate: the engine task catches engine
/// panics and carries on, and a panic on every sentence must not flood the journal.
pub fn install_panic_hook() {
    use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let n = COUNT.fetch_add(1, Relaxed);
        if n < 5 || n.is_power_of_two() {
            error!(count = n + 1, "panic: {info}");
            if n == 0 {
                default(info);
            }
        }
    }));
}

#[cfg(test)]
mod tests;
