//! The engine task: owns the [`Engine`], the only place where sentences meet the correction.
//!
//! For each event (in timestamp order, see `input/mod.rs`) it asks the engine for the corrected
//! heading, formats it once per output and pushes it into each output's queue without waiting,
//! then hands the line to the raw-log writer (`try_send`: the disk never delays the heading).
//! Nothing is emitted without a fresh gyro sentence, so a stale heading is never repeated; under
//! `policy.startup = "silent"` nothing is emitted either until a correction exists (source
//! `none` is suppressed).
//!
//! A one-second monotonic tick sends `WATCHDOG=1` (only while this loop really turns), offers the
//! engine state to the state writer every `state.interval`, notices gyro silence (logged once),
//! and writes a one-line status every minute. It also publishes a [`Snapshot`] for
//! `gyrofix status` every tick and on transitions (emitting starts or stops, the source changes)
//! through a `watch` channel: a replace, never a wait (see `status.rs`). An engine panic on some line is caught, counted and
//! reported at a limited rate, so one bad line cannot stop the heading.

use super::attitude_watch::{AttitudeWatch, Notice};
use super::clock::Clock;
use super::input::{Event, InputCounters};
use super::limit::RateLimit;
use super::notify::Notifier;
use super::output::{OutputQueue, LINE_USE_NONE};
use super::rawlog::RawLog;
use super::state::StateWriter;
use super::status::{
    EngineSnapshot, InputSnapshot, ModelSnapshot, OutputSnapshot, RawLogSnapshot, Snapshot,
};
use super::Shutdown;
use crate::config::{AttitudeFormat, Config, StartupPolicy};
use crate::engine::fleet::SwitchWhy;
use crate::engine::{Corrected, Engine, Fleet, OutputFormat, Source, StepRecord};
use crate::sentence::format::SentenceBuf;
use crate::time::{iso_string, Micros};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::{mpsc, watch};
use tokio::time::{Instant, MissedTickBehavior};
use tracing::{error, info, warn};

/// Whether a corrected heading is emitted at all under the start-up policy. The replay and the
/// tests use the same rule, so that they reproduce what the daemon wrote.
pub fn emits(c: &Corrected, startup: StartupPolicy) -> bool {
    !(startup == StartupPolicy::Silent && c.source == Source::None)
}

/// One output as the engine task sees it.
pub struct OutputSlot {
    pub name: String,
    pub format: OutputFormat,
    pub queue: Arc<OutputQueue>,
}

/// What the engine task is wired to: what `run_with` starts around it. The default is wired to
/// nothing (no outputs, no writers, no status socket), for tests.
pub struct Wiring {
    pub outputs: Vec<OutputSlot>,
    pub rawlog: Option<RawLog>,
    pub state: Option<StateWriter>,
    pub notifier: Notifier,
    /// How often the status line is written.
    pub status_interval: Duration,
    /// Every emitted correction, for a scorer (`Edges::corrected`).
    pub tap: Option<mpsc::Sender<Corrected>>,
    /// Every good GPS step the engine closes (the web page's live Fig. 4).
    pub steps: Option<mpsc::Sender<StepRecord>>,
    /// Where snapshots for `gyrofix status` go (none: no status socket).
    pub status_tx: Option<watch::Sender<Arc<Snapshot>>>,
    /// Each input's port as the status shows it (empty: no such line), the gyros first, then
    /// the attitude receivers, in the fleet's order.
    pub ports: Vec<String>,
    /// Each input's counters, shared with its input task, in the same order.
    pub counters: Vec<Arc<InputCounters>>,
    /// Every engine's state writer, in the fleet's order (gyro by gyro, each receiver in turn);
    /// empty: none saved. `state` is the primary pair's, when this is empty.
    pub states: Vec<StateWriter>,
}

impl Default for Wiring {
    fn default() -> Self {
        Wiring {
            outputs: Vec::new(),
            rawlog: None,
            state: None,
            notifier: Notifier::new(false),
            status_interval: Duration::from_secs(60),
            tap: None,
            steps: None,
            status_tx: None,
            ports: Vec::new(),
            counters: Vec::new(),
            states: Vec::new(),
        }
    }
}

pub struct EngineTask {
    engine: Fleet,
    clock: Arc<dyn Clock>,
    outputs: Vec<OutputSlot>,
    rawlog: Option<RawLog>,
    /// Each engine's state writer, by [`Fleet::engines_mut`]'s order.
    states: Vec<StateWriter>,
    notifier: Notifier,
    startup: StartupPolicy,
    /// `attitude.format`, named in the unused-attitude warning.
    attitude_format: AttitudeFormat,
    /// What the attitude lines looked like since the last accepted pair, by kind.
    looks: Looks,
    stale_after: Duration,
    state_interval: Duration,
    status_interval: Duration,
    /// Attitude lines unused this long are warned about (`attitude.unused_warning`).
    unused_warning: Duration,
    /// Every emitted correction, for a scorer (`Edges::corrected`).
    tap: Option<mpsc::Sender<Corrected>>,
    /// Every good GPS step, offered once a second (`try_send`: a full queue drops).
    steps: Option<mpsc::Sender<StepRecord>>,
    /// Each input's counters and port: the gyros, then the receivers.
    counters: Vec<Arc<InputCounters>>,
    panics: Arc<AtomicU64>,
    /// Where snapshots for `gyrofix status` go (none: no status socket).
    status_tx: Option<watch::Sender<Arc<Snapshot>>>,
    ports: Vec<String>,
    /// Switches of the gyro followed so far.
    switches: u64,
    /// The last one, in words, for the status.
    last_switch: Option<String>,
    started: Instant,
    /// Timestamp of the last event handled, for the GPS age between events.
    last_t: Option<Micros>,
    last_source: Option<Source>,
    /// Whether headings go out, as of the last snapshot (for the status line).
    emitting: bool,
    /// A transition since the last snapshot: publish now rather than at the next tick.
    dirty: bool,
    /// Each receiver whose latency says the PC's clock is off, as last said in the journal.
    clock_off: Vec<bool>,
}

impl EngineTask {
    /// The task, wired; the status socket gets its first snapshot at once.
    pub fn new(cfg: &Config, engine: Fleet, clock: Arc<dyn Clock>, wiring: Wiring) -> EngineTask {
        let Wiring {
            outputs,
            rawlog,
            state,
            notifier,
            status_interval,
            tap,
            steps,
            status_tx,
            mut ports,
            mut counters,
            mut states,
        } = wiring;
        let mut engine = engine;
        if steps.is_some() {
            engine.record_steps(true);
        }
        // A test wired with nothing: no ports, fresh counters, the one writer it gave.
        let inputs = engine.gyros() + engine.receivers();
        ports.resize(inputs, String::new());
        counters.resize_with(inputs, Arc::default);
        if states.is_empty() {
            states.extend(state);
        }
        let mut task = EngineTask {
            engine,
            clock,
            outputs,
            rawlog,
            states,
            notifier,
            startup: cfg.policy.startup,
            attitude_format: cfg.attitude[0].format,
            looks: Looks::default(),
            stale_after: cfg.policy.stale_after.0,
            state_interval: cfg.state.interval.0.max(Duration::from_secs(1)),
            status_interval,
            unused_warning: cfg.attitude[0].unused_warning.0,
            tap,
            steps,
            counters,
            panics: Arc::default(),
            status_tx,
            ports,
            switches: 0,
            last_switch: None,
            started: Instant::now(),
            last_t: None,
            last_source: None,
            emitting: false,
            dirty: false,
            clock_off: Vec::new(),
        };
        task.publish(false);
        task
    }

    /// Runs until shutdown (or until every input is gone); returns the engine for a last look.
    pub async fn run(
        mut self,
        mut rx: mpsc::Receiver<Event>,
        mut shutdown: Shutdown,
    ) -> EngineTask {
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        tick.set_missed_tick_behavior(MissedTickBehavior::Delay);
        let mut last_state = Instant::now();
        let mut last_status = Instant::now();
        let mut last_gyro: Option<Instant> = None;
        let mut emitting = false;
        let mut panic_limit = RateLimit::new(Duration::from_secs(60));
        let mut drop_limit = RateLimit::new(Duration::from_secs(60));
        let mut attitude_watch =
            AttitudeWatch::new(self.unused_warning, Instant::now(), &self.engine().stats());
        loop {
            tokio::select! {
                // The tick first: it fires once a second and takes microseconds, and a flood of
                // input can then never starve the watchdog.
                biased;
                _ = tick.tick() => {
                    self.notifier.watchdog();
                    if emitting && last_gyro.is_some_and(|t| t.elapsed() > self.stale_after) {
                        warn!(stale_after_s = self.stale_after.as_secs_f64(), "no fresh gyro heading: output stopped (never repeats a stale heading)");
                        emitting = false;
                        self.dirty = true;
                        self.notifier.status("no fresh gyro heading: output stopped");
                    }
                    if last_state.elapsed() >= self.state_interval {
                        last_state = Instant::now();
                        self.save_state(None).await;
                    }
                    if last_status.elapsed() >= self.status_interval {
                        last_status = Instant::now();
                        self.log_status(emitting);
                    }
                    self.watch_attitude(&mut attitude_watch);
                    self.watch_clock();
                    self.offer_steps();
                    self.publish(emitting);
                }
                ev = rx.recv() => match ev {
                    Some(ev) => {
                        let arrived = ev.arrived;
                        if self.handle(ev, &mut panic_limit, &mut drop_limit) {
                            last_gyro = Some(arrived);
                            if !emitting {
                                if self.uncorrected_now(true) {
                                    warn!("gyro heading: emitting UNCORRECTED (pass-through: no correction yet)");
                                } else {
                                    info!("gyro heading: emitting");
                                }
                                emitting = true;
                                self.dirty = true;
                                self.notifier.status("emitting the corrected heading");
                            }
                        }
                        if self.dirty {
                            self.publish(emitting);
                        }
                    }
                    None => break,
                },
                _ = shutdown.wait() => break,
            }
        }
        // What the inputs stamped before the shutdown still goes to the log and the engine.
        while let Ok(ev) = rx.try_recv() {
            self.handle(ev, &mut panic_limit, &mut drop_limit);
        }
        self
    }

    /// One event. Returns true when a corrected heading was emitted.
    fn handle(
        &mut self,
        ev: Event,
        panic_limit: &mut RateLimit,
        drop_limit: &mut RateLimit,
    ) -> bool {
        let Event {
            t,
            input,
            unit,
            line,
            arrived,
        } = ev;
        self.last_t = Some(t);
        if input == crate::engine::Input::Attitude {
            self.looks.count(&line);
        }
        let engine = &mut self.engine;
        let unit_i = (unit as usize).min(match input {
            crate::engine::Input::Gyro => engine.gyros() - 1,
            crate::engine::Input::Attitude => engine.receivers() - 1,
        });
        let out = match catch_unwind(AssertUnwindSafe(|| engine.handle(t, input, unit_i, &line))) {
            Ok(c) => c.map(|o| o.corrected),
            Err(p) => {
                self.panics.fetch_add(1, Relaxed);
                if let Some(n) = panic_limit.check() {
                    error!(?input, line = %String::from_utf8_lossy(&line), panic = panic_message(&p), suppressed = n, "engine panicked on a line; line skipped");
                }
                None
            }
        };
        self.log_switches();
        let mut emitted = false;
        if let Some(c) = out {
            if self.last_source != Some(c.source) {
                // The start is `none`: a first sentence without a correction is no change.
                let was = self.last_source.unwrap_or(Source::None);
                if was != c.source {
                    self.log_source_change(was, &c);
                }
                self.last_source = Some(c.source);
                self.dirty = true;
            }
            if emits(&c, self.startup) {
                emitted = true;
                if let Some(t) = &self.tap {
                    let _ = t.try_send(c);
                }
                let mut buf = SentenceBuf::default();
                for o in &self.outputs {
                    let ok =
                        catch_unwind(AssertUnwindSafe(|| c.format(&o.format, &mut buf))).is_ok();
                    if !ok || buf.is_empty() {
                        self.panics.fetch_add(1, Relaxed);
                        continue;
                    }
                    if !o.queue.push_arrived(buf, arrived) {
                        if let Some(n) = drop_limit.check() {
                            warn!(output = %o.name, suppressed = n, "output queue full: oldest sentence dropped");
                        }
                    }
                }
            }
        }
        if let Some(r) = &self.rawlog {
            r.submit_unit(t, input, unit, line);
        }
        emitted
    }

    /// One journal line for a change of the correction's source, with the correction and its
    /// uncertainty: what the ADCP gets from now on.
    fn log_source_change(&self, was: Source, c: &Corrected) {
        let (from, to) = (was.as_str(), c.source.as_str());
        if c.source == Source::Backup {
            warn!(
                from,
                to,
                "source {from} -> backup: no gyro is healthy; the GPS heading goes out instead, \
                 aligned to the primary receiver ([policy] backup = \"attitude\"), until a gyro \
                 is back"
            );
        } else if c.source == Source::None {
            let what = match self.startup {
                StartupPolicy::PassThrough => {
                    "the gyro heading goes out UNCORRECTED (pass-through)"
                }
                StartupPolicy::Silent => "nothing goes out (startup = silent)",
            };
            warn!(from, to, "source {from} -> {to}: no correction; {what}");
        } else {
            info!(
                from,
                to,
                correction = c.correction,
                uncertainty = c.uncertainty,
                "source {from} -> {to}: correction {:+.3}° ± {:.3}°",
                c.correction,
                c.uncertainty
            );
        }
    }

    /// True when what goes out now is the gyro's own heading: emitting, no correction, and the
    /// start-up policy passes it through.
    fn uncorrected_now(&self, emitting: bool) -> bool {
        emitting
            && self.startup == StartupPolicy::PassThrough
            && self.source_now() == Some(Source::None)
    }

    /// The source as it is now (see [`Engine::source_at`]); `None` when the engine panicked.
    fn source_now(&self) -> Option<Source> {
        let now = self.clock.utc();
        catch_unwind(AssertUnwindSafe(|| self.engine.source_at(now))).ok()
    }

    /// What the correction comes from now, in words, for the unused-attitude warning.
    fn source_words(&self) -> String {
        match self.source_now() {
            Some(Source::Gps) => "the GPS".into(),
            Some(Source::Estimator) => "the estimator (the last GPS value carried on)".into(),
            Some(Source::Model) => "the model".into(),
            Some(Source::Backup) => {
                "nowhere: no gyro is healthy, and the GPS heading goes out instead (backup)".into()
            }
            Some(Source::None) => match self.startup {
                StartupPolicy::PassThrough => {
                    "nowhere: there is none, and the gyro heading goes out UNCORRECTED".into()
                }
                StartupPolicy::Silent => {
                    "nowhere: there is none, and nothing goes out (startup = silent)".into()
                }
            },
            None => "an engine that panicked".into(),
        }
    }

    /// Offers the good GPS steps closed since the last tick to the web page: the steps the fit
    /// itself takes (a robust mean of the pairs, at the pairs' mean gyro heading).
    fn offer_steps(&mut self) {
        let Some(tx) = &self.steps else { return };
        for s in self.engine.take_steps() {
            if s.observed.is_some() && s.pair_heading.is_some() {
                let _ = tx.try_send(s);
            }
        }
    }

    /// Says once when attitude lines keep coming and none is used, and once when they are again.
    fn watch_attitude(&mut self, watch: &mut AttitudeWatch) {
        let Ok(stats) = catch_unwind(AssertUnwindSafe(|| self.engine().stats())) else {
            return;
        };
        if stats.pairs_accepted != self.looks.pairs_accepted {
            self.looks = Looks {
                pairs_accepted: stats.pairs_accepted,
                ..Looks::default()
            };
        }
        match watch.check(Instant::now(), &stats) {
            Some(Notice::Unused {
                quiet,
                lines,
                records,
                reasons,
            }) => {
                let format = format!("{:?}", self.attitude_format).to_lowercase();
                let looks = self.looks.most();
                let mismatch = match looks {
                    Some(k) if !k.fits(self.attitude_format) => format!(
                        "; the lines look like {} but attitude.format is \"{format}\"",
                        k.words()
                    ),
                    _ => String::new(),
                };
                warn!(
                    for_s = (quiet.as_secs_f64() * 10.0).round() / 10.0,
                    lines,
                    records,
                    what_became_of_them = %Notice::reasons_text(records, &reasons),
                    looks_like = looks.map_or("nothing parsable", |k| k.words()),
                    format = %format,
                    "attitude lines arriving but none used: the correction comes from {}{mismatch}",
                    self.source_words()
                )
            }
            Some(Notice::Used { after }) => info!(
                after_s = (after.as_secs_f64() * 10.0).round() / 10.0,
                "attitude used again: the correction comes from the GPS"
            ),
            None => {}
        }
    }

    /// Hands each engine's snapshot to its state writer. The last ones (at shutdown) are waited
    /// for, at most `last` of real time; returns false if one did not reach the disk by then.
    pub async fn save_state(&mut self, last: Option<Duration>) -> bool {
        let now = self.clock.utc();
        let mut all = true;
        let mut states = Vec::new();
        for (_, _, e) in self.engine.engines_mut() {
            states.push(catch_unwind(AssertUnwindSafe(|| e.state(now))));
        }
        let mut saving = Vec::new();
        for (w, s) in self.states.iter().zip(states) {
            let s = match s {
                Ok(s) => s,
                Err(p) => {
                    error!(
                        panic = panic_message(&p),
                        "engine state() panicked: state not saved"
                    );
                    all = false;
                    continue;
                }
            };
            match last {
                Some(deadline) => {
                    saving.push((w.path().display().to_string(), w.save_and_stop(s, deadline)))
                }
                None => w.offer(s),
            }
        }
        for (path, saved) in saving {
            if saved.await {
                info!(path = %path, "state saved to {path}");
            } else {
                all = false;
            }
        }
        all
    }

    /// The engine behind the output now: the gyro followed, with the receiver its correction
    /// comes from (the primary pair before the first sentence).
    pub fn engine(&self) -> &Engine {
        let g = self.engine.active().unwrap_or(0);
        self.engine.engine(g, self.engine.chosen(g))
    }

    /// The whole fleet.
    pub fn fleet(&self) -> &Fleet {
        &self.engine
    }

    /// Says once, in the journal, each switch of the gyro the output follows.
    fn log_switches(&mut self) {
        for s in self.engine.take_switches() {
            let name = |g: usize| self.engine.params().gyros[g].name.clone();
            let to = name(s.to);
            let words = match (s.why, s.from) {
                (SwitchWhy::Start, _) => format!("output follows {to}"),
                (SwitchWhy::Failed, Some(f)) => format!(
                    "gyro {} failed (no accepted sentence for {:.1} s): output follows {to}",
                    name(f),
                    self.stale_after.as_secs_f64()
                ),
                (SwitchWhy::Returned, Some(f)) => format!(
                    "gyro {to} healthy for {:.0} s: output returns to it from {}",
                    self.engine.params().hold as f64 / 1e6,
                    name(f)
                ),
                (_, None) => format!("output follows {to}"),
            };
            if self.engine.gyros() > 1 || s.why != SwitchWhy::Start {
                if s.why == SwitchWhy::Failed {
                    warn!(from = s.from.map(name), to = %to, "{words}");
                } else {
                    info!(from = s.from.map(name), to = %to, "{words}");
                }
            }
            if s.why != SwitchWhy::Start {
                self.switches += 1;
            }
            self.last_switch = Some(format!("{} {words}", iso_string(s.t)));
            self.dirty = true;
        }
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "?".into()
    }
}

mod clock_watch;
mod looks;
mod snapshot;

use looks::Looks;

#[cfg(test)]
mod tests;
