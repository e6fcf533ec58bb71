//! The daemon, `gyrofix run`: serial lines in, corrected heading out, raw logs, state across
//! restarts, systemd integration.
//!
//! Tasks (one job each, in the modules of the same names):
//! - [`input`]: one task per input line: open, frame, timestamp, reopen on loss;
//! - [`fusion`]: owns the engine; formats the corrected sentence for every output;
//! - [`output`]: one task per output (serial, UDP, stdout) behind its own bounded queue;
//! - [`rawlog`]: a writer thread for the per-day raw logs, warning before their disk is full
//!   ([`disk_space`]);
//! - [`state`]: a writer thread for the engine state, and its loading at start;
//! - [`status`]: the read-only status socket `gyrofix status` asks; it reads the snapshot the
//!   fusion task publishes every second, so no client can delay the heading;
//! - [`notify`]: systemd notifications; [`journal`]: logging to journald, never blocking;
//!   [`clock`]: the clock seam; [`limit`]: rate-limited warnings;
//!   [`line_budget`]: the wire time of a serial output.
//!
//! ```text
//!  gyro line ──┐ stamp+send under one lock          ┌─> queue ─> output task (serial)
//!              ├──────────────> fusion (Engine) ────┼─> queue ─> output task (udp)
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
//! **Shutdown** (SIGTERM, SIGINT, or the stop signal): `STOPPING=1`, the inputs stop, the fusion
//! task handles what was already stamped, the state is saved, the raw logs are flushed and
//! fsynced; every step has a deadline so the whole takes well under 2 s. SIGHUP reopens the raw
//! logs (for logrotate).

pub mod attitude_watch;
pub mod clock;
pub mod disk_space;
pub mod fusion;
pub mod input;
pub mod journal;
pub mod limit;
pub mod line_budget;
pub mod notify;
pub mod output;
pub mod rawlog;
pub mod state;
pub mod status;

use crate::config::Config;
use crate::engine::{Engine, Input};
use crate::sentence::framer::Framer;
use clock::{Clock, SystemClock};
use input::{Inlet, InputSource, InputTask};
use output::{OutputQueue, OutputSpec, OutputTask};
use std::os::unix::fs::FileTypeExt;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;
use tracing::{error, info, warn};

/// Events stamped but not yet handled by the fusion task before inputs start dropping.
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
            outputs: None,
            signals: true,
            notify: true,
            stop: None,
            status_interval: Duration::from_secs(60),
            corrected: None,
        }
    }
}

/// What a run ended with.
#[derive(Debug, Clone)]
pub struct Report {
    /// The last status line.
    pub status: String,
}

/// The daemon as `gyrofix run` runs it: everything from the configuration, refused at once
/// when [`preflight`] finds what cannot work.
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

/// What [`run`] would refuse, or warn about, in a configuration before it opens anything: for
/// `gyrofix check-config`, so that a file it passes is one the daemon starts with (under
/// `Restart=always` a refused one restarts every second).
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// The key it is about, dotted (`gyro.port`, `output[1]`).
    pub key: String,
    /// The daemon refuses to start; otherwise it starts and warns.
    pub refused: bool,
    pub message: String,
}

pub fn preflight(cfg: &Config) -> Vec<Finding> {
    let mut out = Vec::new();
    if cfg.gyro.port.is_none() {
        out.push(Finding {
            key: "gyro.port".into(),
            refused: true,
            message: "not set: `gyrofix run` refuses to start, there is no heading to correct \
                      (replay, fit and report need no port)"
                .into(),
        });
    }
    for (name, key, port, required) in [
        ("gyro", "gyro.port", &cfg.gyro.port, cfg.gyro.required),
        (
            "attitude",
            "attitude.port",
            &cfg.attitude.port,
            cfg.attitude.required,
        ),
    ] {
        match port.as_ref().map(|p| (p, std::fs::metadata(p))) {
            Some((p, Err(_))) => out.push(Finding {
                key: key.into(),
                refused: required,
                message: if required {
                    missing_required(name, p)
                } else {
                    format!(
                        "{} does not exist (yet): the daemon waits for it",
                        p.display()
                    )
                },
            }),
            // A regular file or a directory never opens as a serial line: the daemon would retry
            // it every 5 s for as long as it runs.
            Some((p, Ok(m))) if !m.file_type().is_char_device() => out.push(Finding {
                key: key.into(),
                refused: true,
                message: format!("{} is not a serial device", p.display()),
            }),
            _ => {}
        }
    }
    // Two readers of one line split its sentences between them, and two writers send every
    // sentence twice. One line read and written is a split cable (RX from the instrument, TX to
    // the ADCP) and works, at one baud rate: the second open sets the line for both.
    let mut ports: Vec<(String, std::path::PathBuf, bool, u32)> = Vec::new();
    let named = [
        (
            "gyro.port".to_string(),
            cfg.gyro.port.as_ref(),
            true,
            cfg.gyro.baud,
        ),
        (
            "attitude.port".to_string(),
            cfg.attitude.port.as_ref(),
            true,
            cfg.attitude.baud,
        ),
    ]
    .into_iter()
    .chain(cfg.output.iter().enumerate().map(|(i, o)| {
        let serial = o.kind == crate::config::OutputKind::Serial;
        (
            format!("output[{i}].port"),
            o.port.as_ref().filter(|_| serial),
            false,
            o.baud,
        )
    }));
    for (key, port, input, baud) in named {
        let Some(p) = port else { continue };
        let real = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        for (first, _, first_input, first_baud) in ports.iter().filter(|(_, q, _, _)| *q == real) {
            let (refused, why) = if *first_input == input {
                let what = if input {
                    "two readers would split its sentences"
                } else {
                    "every sentence would go out twice"
                };
                (
                    true,
                    format!("one line per instrument and per output: {what}"),
                )
            } else if *first_baud != baud {
                (
                    true,
                    format!(
                        "read and written at {first_baud} and {baud} baud: one line has one rate"
                    ),
                )
            } else {
                (
                    false,
                    "read and written: right for a split cable (RX from the instrument, TX to \
                     the ADCP)"
                        .to_string(),
                )
            };
            out.push(Finding {
                key: key.clone(),
                refused,
                message: format!("{} is the same line as {first}, {why}", p.display()),
            });
        }
        ports.push((key, real, input, baud));
    }
    if cfg.log.dir.exists() && !cfg.log.dir.is_dir() {
        out.push(Finding {
            key: "log.dir".into(),
            refused: true,
            message: format!("{} is not a directory", cfg.log.dir.display()),
        });
    }
    if cfg.state.path.is_dir() {
        out.push(Finding {
            key: "state.path".into(),
            refused: true,
            message: format!(
                "{} is a directory: name the state file in it (state.toml)",
                cfg.state.path.display()
            ),
        });
    }
    if cfg.attitude.port.is_none() {
        out.push(Finding {
            key: "attitude.port".into(),
            refused: false,
            message: NO_ATTITUDE.into(),
        });
    }
    for (i, o) in cfg.output.iter().enumerate() {
        if let Err(e) = OutputSpec::from_config(i, o) {
            out.push(Finding {
                key: format!("output[{i}]"),
                refused: true,
                message: e,
            });
        }
    }
    if cfg.output.is_empty() {
        out.push(Finding {
            key: "output".into(),
            refused: false,
            message: NO_OUTPUT.into(),
        });
    }
    out
}

const NO_GYRO: &str = "[gyro] port is not set: there is no heading to correct";
const NO_ATTITUDE: &str = "no [attitude] port: the correction comes from the model alone";
const NO_OUTPUT: &str =
    "no [[output]] configured: the corrected heading goes nowhere (raw logs only)";

fn missing_required(name: &str, path: &std::path::Path) -> String {
    format!(
        "[{name}] port {} does not exist (required = true)",
        path.display()
    )
}

fn serial_source(
    name: &str,
    port: &Option<std::path::PathBuf>,
    baud: u32,
    required: bool,
) -> Result<Option<InputSource>, String> {
    let Some(path) = port else { return Ok(None) };
    if !path.exists() {
        if required {
            return Err(missing_required(name, path));
        }
        warn!(line = name, port = %path.display(), "port does not exist yet: waiting for it");
    }
    Ok(Some(InputSource::Serial {
        path: path.clone(),
        baud,
    }))
}

/// The daemon with its edges given: see the module documentation.
pub async fn run_with(cfg: Config, edges: Edges) -> Result<Report, String> {
    let Edges {
        clock,
        gyro,
        attitude,
        outputs,
        signals,
        notify,
        stop,
        status_interval,
        corrected,
    } = edges;
    // Signals first, so a SIGTERM during start-up is a clean stop, not the default death.
    use tokio::signal::unix::{signal, SignalKind};
    let sig = |k: SignalKind| if signals { signal(k).ok() } else { None };
    let (mut term, mut int, mut hup) = (
        sig(SignalKind::terminate()),
        sig(SignalKind::interrupt()),
        sig(SignalKind::hangup()),
    );
    let gyro = match gyro {
        Some(g) => g,
        None => serial_source("gyro", &cfg.gyro.port, cfg.gyro.baud, cfg.gyro.required)?
            .ok_or(NO_GYRO)?,
    };
    let attitude = match attitude {
        Some(a) => Some(a),
        None => serial_source(
            "attitude",
            &cfg.attitude.port,
            cfg.attitude.baud,
            cfg.attitude.required,
        )?,
    };
    if attitude.is_none() {
        warn!("{NO_ATTITUDE}");
    }
    let outputs = match outputs {
        Some(o) => o,
        None => cfg
            .output
            .iter()
            .enumerate()
            .map(|(i, o)| OutputSpec::from_config(i, o))
            .collect::<Result<_, _>>()?,
    };
    if outputs.is_empty() {
        warn!("{NO_OUTPUT}");
    }
    let notifier = notify::Notifier::new(notify);

    // The engine, with the state of the last run if it is good.
    let mut engine = Engine::new(&cfg);
    if let Some(s) = state::load(&cfg.state.path, cfg.state.max_age.0, clock.utc()) {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| engine.restore(&s))) {
            Ok(Ok(())) => {
                let st = engine.status();
                info!(
                    saved_at = %crate::time::iso_string(s.saved_at),
                    correction = ?st.correction,
                    form = st.form,
                    theta_m = ?st.theta_m,
                    theta_i = ?st.theta_i,
                    "state restored"
                )
            }
            Ok(Err(e)) => {
                state::set_aside(
                    &cfg.state.path,
                    clock.utc(),
                    &format!("refused by the engine: {e}"),
                );
                engine = Engine::new(&cfg);
            }
            Err(_) => {
                state::set_aside(
                    &cfg.state.path,
                    clock.utc(),
                    "the engine panicked restoring it",
                );
                engine = Engine::new(&cfg);
            }
        }
    }

    let rawlog = rawlog::RawLog::start(cfg.log.dir.clone(), cfg.log.low_space_warning.0);
    let state_writer = state::StateWriter::start(cfg.state.path.clone());
    let (stop_tx, stop_rx) = watch::channel(false);
    let shutdown = Shutdown::new(stop_rx);

    // Outputs first: READY=1 means they are open (or known to be missing and waited for).
    let mut fusion = fusion::Fusion::new(&cfg, engine, clock.clone());
    fusion.status_interval = status_interval;
    fusion.tap = corrected;
    let mut status_task = None;
    if !cfg.status.socket.as_os_str().is_empty() {
        match status::Server::bind(&cfg.status.socket) {
            Ok(server) => {
                let (tx, rx) = watch::channel(Arc::new(fusion.snapshot(false)));
                fusion.status_tx = Some(tx);
                status_task = Some(tokio::spawn(server.run(rx, shutdown.clone())));
            }
            Err(e) => warn!("no status socket (`gyrofix status` will not answer): {e}"),
        }
    }
    // The web page (src/web): the same snapshots, and a tap of the corrected headings.
    let web_task = if cfg.web.listen.is_empty() {
        None
    } else {
        let snapshots = match &fusion.status_tx {
            Some(tx) => tx.subscribe(),
            None => {
                let (tx, rx) = watch::channel(Arc::new(fusion.snapshot(false)));
                fusion.status_tx = Some(tx);
                rx
            }
        };
        let (tap, rows) = crate::web::tap(fusion.tap.take());
        fusion.tap = Some(tap);
        let feeds = crate::web::Feeds {
            snapshots,
            rows,
            clock: clock.clone(),
            step: cfg.correction.step.0,
        };
        crate::web::start(&cfg.web.listen, feeds, shutdown.clone())
    };
    // A task that panics reports it here; the daemon then stops with an error, for systemd to
    // restart it: an input or output dead in a daemon whose fusion task still feeds the watchdog
    // would never come back.
    let (died_tx, mut died_rx) = tokio::sync::mpsc::unbounded_channel::<String>();
    let mut readies = Vec::new();
    let mut output_tasks = Vec::new();
    for spec in outputs {
        let queue = OutputQueue::new(spec.queue);
        let (ready, ready_rx) = tokio::sync::oneshot::channel();
        readies.push(ready_rx);
        fusion.outputs.push(fusion::OutputSlot {
            name: spec.name.clone(),
            format: spec.format,
            queue: queue.clone(),
        });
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
            &died_tx,
        ));
    }
    let _ = tokio::time::timeout(Duration::from_secs(5), futures_join(readies)).await;
    // READY=1 once the outputs are open, and before the fusion task's first WATCHDOG=1.
    notifier.ready();
    notifier.status("running; waiting for the gyro");

    let (ev_tx, ev_rx) = tokio::sync::mpsc::channel(EVENT_QUEUE);
    let inlet = Inlet::new(clock.clone(), ev_tx);
    let mut input_tasks = Vec::new();
    for (input, name, source, timeout) in [
        (Input::Gyro, "gyro", Some(gyro), cfg.gyro.timeout.0),
        (
            Input::Attitude,
            "attitude",
            attitude,
            cfg.attitude.timeout.0,
        ),
    ] {
        let Some(source) = source else { continue };
        fusion.ports[input as usize] = match &source {
            InputSource::Serial { path, .. } => path.display().to_string(),
            _ => "(stream)".to_string(),
        };
        let counters = match input {
            Input::Gyro => fusion.gyro.clone(),
            Input::Attitude => fusion.attitude.clone(),
        };
        info!(line = name, source = ?source, "input");
        let task = InputTask {
            input,
            name,
            source,
            timeout: timeout.max(Duration::from_millis(100)),
            max_len: Framer::DEFAULT_MAX_LEN,
            inlet: inlet.clone(),
            counters,
        };
        input_tasks.push(supervise(
            format!("{name} input"),
            tokio::spawn(task.run(shutdown.clone())),
            &died_tx,
        ));
    }
    drop(inlet);
    drop(died_tx);

    fusion.rawlog = Some(rawlog.clone());
    fusion.state = Some(state_writer);
    fusion.notifier = notifier.clone();
    let mut fusion_task = tokio::spawn(fusion.run(ev_rx, shutdown.clone()));

    info!(
        outputs = output_tasks.len(),
        inputs = input_tasks.len(),
        "running"
    );

    // Wait for a reason to stop.
    let mut ended_early = None;
    let mut died = None;
    {
        async fn recv(s: &mut Option<tokio::signal::unix::Signal>) {
            match s {
                Some(s) => {
                    s.recv().await;
                }
                None => std::future::pending().await,
            }
        }
        let mut stop = stop;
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
                _ = recv(&mut term) => { info!("SIGTERM: shutting down"); break }
                _ = recv(&mut int) => { info!("SIGINT: shutting down"); break }
                _ = recv(&mut hup) => { info!("SIGHUP: reopening the raw logs"); rawlog.reopen(); }
                _ = &mut stop_wait => { info!("stop requested: shutting down"); break }
                r = &mut fusion_task => { ended_early = Some(r); info!("every input has ended: shutting down"); break }
                Some(what) = died_rx.recv() => {
                    error!(task = %what, "a task panicked: stopping, for systemd to restart the daemon");
                    died = Some(what);
                    break
                }
            }
        }
    }

    notifier.stopping();
    let _ = stop_tx.send(true);
    let fusion = match ended_early {
        Some(r) => r.ok(),
        None => tokio::time::timeout(Duration::from_millis(800), fusion_task)
            .await
            .ok()
            .and_then(|r| r.ok()),
    };
    let status = match fusion {
        Some(f) => {
            let line = f.status_line();
            info!("final status: {line}");
            if !f.save_state(Some(Duration::from_millis(500))).await {
                error!("the state did not reach the disk in time");
            }
            line
        }
        None => {
            error!("the fusion task did not stop in time: state not saved");
            String::new()
        }
    };
    if !rawlog.shutdown(Duration::from_millis(500)).await {
        error!("the raw logs were not flushed in time");
    }
    if let Some(t) = status_task {
        // It removes its socket file on shutdown; give it a moment to.
        let _ = tokio::time::timeout(Duration::from_millis(100), t).await;
    }
    if let Some(t) = web_task {
        let _ = tokio::time::timeout(Duration::from_millis(100), t).await;
    }
    for t in input_tasks.into_iter().chain(output_tasks) {
        t.abort();
    }
    info!("stopped");
    match died {
        Some(what) => Err(format!("the {what} task panicked")),
        None => Ok(Report { status }),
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

/// A panic hook that reports through tracing at a limited rate: the fusion task catches engine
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
