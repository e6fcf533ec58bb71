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
use crate::config::{Config, StartupPolicy};
use crate::engine::{Corrected, Engine, OutputFormat, Source};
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
    /// Where snapshots for `gyrofix status` go (none: no status socket).
    pub status_tx: Option<watch::Sender<Arc<Snapshot>>>,
    /// The gyro's and the attitude line's ports, as the status shows them (empty: no such line).
    pub ports: [String; 2],
    /// The gyro's and the attitude line's input counters, shared with their input tasks.
    pub counters: [Arc<InputCounters>; 2],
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
            status_tx: None,
            ports: Default::default(),
            counters: Default::default(),
        }
    }
}

pub struct EngineTask {
    engine: Engine,
    clock: Arc<dyn Clock>,
    outputs: Vec<OutputSlot>,
    rawlog: Option<RawLog>,
    state: Option<StateWriter>,
    notifier: Notifier,
    startup: StartupPolicy,
    stale_after: Duration,
    state_interval: Duration,
    status_interval: Duration,
    /// Attitude lines unused this long are warned about (`attitude.unused_warning`).
    unused_warning: Duration,
    /// Every emitted correction, for a scorer (`Edges::corrected`).
    tap: Option<mpsc::Sender<Corrected>>,
    gyro: Arc<InputCounters>,
    attitude: Arc<InputCounters>,
    panics: Arc<AtomicU64>,
    /// Where snapshots for `gyrofix status` go (none: no status socket).
    status_tx: Option<watch::Sender<Arc<Snapshot>>>,
    /// The gyro's and the attitude line's ports, as the status shows them.
    ports: [String; 2],
    started: Instant,
    /// Timestamp of the last event handled, for the GPS age between events.
    last_t: Option<Micros>,
    last_source: Option<Source>,
    /// A transition since the last snapshot: publish now rather than at the next tick.
    dirty: bool,
}

impl EngineTask {
    /// The task, wired; the status socket gets its first snapshot at once.
    pub fn new(cfg: &Config, engine: Engine, clock: Arc<dyn Clock>, wiring: Wiring) -> EngineTask {
        let Wiring {
            outputs,
            rawlog,
            state,
            notifier,
            status_interval,
            tap,
            status_tx,
            ports,
            counters: [gyro, attitude],
        } = wiring;
        let mut task = EngineTask {
            engine,
            clock,
            outputs,
            rawlog,
            state,
            notifier,
            startup: cfg.policy.startup,
            stale_after: cfg.policy.stale_after.0,
            state_interval: cfg.state.interval.0.max(Duration::from_secs(1)),
            status_interval,
            unused_warning: cfg.attitude.unused_warning.0,
            tap,
            gyro,
            attitude,
            panics: Arc::default(),
            status_tx,
            ports,
            started: Instant::now(),
            last_t: None,
            last_source: None,
            dirty: false,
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
            AttitudeWatch::new(self.unused_warning, Instant::now(), &self.engine.stats());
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
                    self.publish(emitting);
                }
                ev = rx.recv() => match ev {
                    Some(ev) => {
                        let arrived = ev.arrived;
                        if self.handle(ev, &mut panic_limit, &mut drop_limit) {
                            last_gyro = Some(arrived);
                            if !emitting {
                                info!("gyro heading: emitting");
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
            line,
            arrived,
        } = ev;
        self.last_t = Some(t);
        let engine = &mut self.engine;
        let out = match catch_unwind(AssertUnwindSafe(|| engine.handle(t, input, &line))) {
            Ok(c) => c,
            Err(p) => {
                self.panics.fetch_add(1, Relaxed);
                if let Some(n) = panic_limit.check() {
                    error!(?input, line = %String::from_utf8_lossy(&line), panic = panic_message(&p), suppressed = n, "engine panicked on a line; line skipped");
                }
                None
            }
        };
        let mut emitted = false;
        if let Some(c) = out {
            if self.last_source != Some(c.source) {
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
            r.submit(t, input, line);
        }
        emitted
    }

    /// Says once when attitude lines keep coming and none is used, and once when they are again.
    fn watch_attitude(&self, watch: &mut AttitudeWatch) {
        let Ok(stats) = catch_unwind(AssertUnwindSafe(|| self.engine.stats())) else {
            return;
        };
        match watch.check(Instant::now(), &stats) {
            Some(Notice::Unused {
                quiet,
                lines,
                records,
                reasons,
            }) => warn!(
                for_s = (quiet.as_secs_f64() * 10.0).round() / 10.0,
                lines,
                records,
                what_became_of_them = %Notice::reasons_text(records, &reasons),
                "attitude lines arriving but none used: the correction comes from the estimator and the model"
            ),
            Some(Notice::Used { after }) => info!(
                after_s = (after.as_secs_f64() * 10.0).round() / 10.0,
                "attitude used again: the correction comes from the GPS"
            ),
            None => {}
        }
    }

    /// Hands a snapshot to the state writer. The last one (at shutdown) is waited for, at most
    /// `last` of real time; returns false if it did not reach the disk by then.
    pub async fn save_state(&self, last: Option<Duration>) -> bool {
        let Some(w) = &self.state else { return true };
        let now = self.clock.utc();
        let s = match catch_unwind(AssertUnwindSafe(|| self.engine.state(now))) {
            Ok(s) => s,
            Err(p) => {
                error!(
                    panic = panic_message(&p),
                    "engine state() panicked: state not saved"
                );
                return false;
            }
        };
        match last {
            Some(deadline) => w.save_and_stop(s, deadline).await,
            None => {
                w.offer(s);
                true
            }
        }
    }

    /// The one-line status: source, correction, uncertainty, GPS age, lines read, rejects, drops.
    pub fn status_line(&self) -> String {
        let mut s = String::new();
        match catch_unwind(AssertUnwindSafe(|| {
            (self.engine.status(), self.engine.stats())
        })) {
            Ok((st, stats)) => {
                let f =
                    |v: Option<f64>, d: usize| v.map_or("-".to_string(), |x| format!("{x:+.d$}"));
                s += &format!(
                    "source={} correction={} uncertainty={} gps_age_s={} form={} theta_m={} theta_i={} ",
                    st.source.as_str(),
                    f(st.correction, 3),
                    st.uncertainty.map_or("-".into(), |x| format!("{x:.3}")),
                    self.gps_age_now(st.gps_age_s)
                        .map_or("-".into(), |x| format!("{x:.1}")),
                    st.form,
                    f(st.theta_m, 2),
                    f(st.theta_i, 2),
                );
                s += &format!(
                    "gyro_lines={} attitude_lines={} gyro_accepted={} pairs={} accepted={} ignored={} rejected={{",
                    stats.gyro_lines, stats.attitude_lines, stats.gyro_accepted, stats.pairs, stats.pairs_accepted, stats.ignored
                );
                let r: Vec<String> = stats
                    .rejected
                    .iter()
                    .map(|(k, v)| format!("{k}: {v}"))
                    .collect();
                s += &r.join(", ");
                s += "} ";
            }
            Err(_) => s += "engine status unavailable ",
        }
        s += &format!(
            "gyro_in{{{}}} attitude_in{{{}}} ",
            self.gyro.summary(),
            self.attitude.summary()
        );
        for (i, o) in self.outputs.iter().enumerate() {
            s += &format!("out{i}{{{}}} ", o.queue.counters.summary());
        }
        if let Some(r) = &self.rawlog {
            let c = &r.counters;
            s += &format!(
                "rawlog{{written={} dropped={}",
                c.written.load(Relaxed),
                c.dropped.load(Relaxed)
            );
            if let Some(a) = c.available() {
                s += &format!(" free_gb={:.1}", a as f64 / 1e9);
            }
            if let Some(l) = c.left() {
                s += &format!(" days_left={:.1}", l.as_secs_f64() / 86_400.0);
            }
            s += "} ";
        }
        s += &format!("engine_panics={}", self.panics.load(Relaxed));
        s
    }

    /// Publishes a fresh [`Snapshot`] (when there is a status socket).
    fn publish(&mut self, emitting: bool) {
        self.dirty = false;
        if self.status_tx.is_none() {
            return;
        }
        let snap = self.snapshot(emitting);
        if let Some(tx) = &self.status_tx {
            tx.send_replace(Arc::new(snap));
        }
    }

    /// What `gyrofix status` shows, now.
    pub fn snapshot(&self, emitting: bool) -> Snapshot {
        let now = self.clock.utc();
        let engine = catch_unwind(AssertUnwindSafe(|| {
            (self.engine.status(), self.engine.stats())
        }))
        .ok();
        let owned = |m: &std::collections::BTreeMap<&'static str, u64>| {
            m.iter().map(|(k, v)| (k.to_string(), *v)).collect()
        };
        let mut snap = Snapshot {
            version: env!("CARGO_PKG_VERSION").to_string(),
            at: iso_string(now),
            uptime_s: self.started.elapsed().as_secs_f64(),
            emitting,
            source: "none".into(),
            engine_panics: self.panics.load(Relaxed),
            ..Snapshot::default()
        };
        let empty = crate::engine::Stats::default();
        let stats = engine.as_ref().map_or(&empty, |e| &e.1);
        if let Some((st, _)) = &engine {
            snap.source = st.source.as_str().into();
            snap.correction = st.correction;
            snap.uncertainty = st.uncertainty;
            snap.gps_age_s = self.gps_age_now(st.gps_age_s);
            snap.lag_s = st.lag_s;
            snap.model = ModelSnapshot {
                form: st.form.into(),
                theta_m: st.theta_m,
                theta_i: st.theta_i,
                fitted_at: st.fitted_at.map(iso_string),
            };
        }
        for (i, (name, c, lines, rejected)) in [
            ("gyro", &self.gyro, stats.gyro_lines, &stats.gyro_rejected),
            (
                "attitude",
                &self.attitude,
                stats.attitude_lines,
                &stats.attitude_rejected,
            ),
        ]
        .into_iter()
        .enumerate()
        {
            if self.ports[i].is_empty() {
                continue;
            }
            snap.inputs.push(InputSnapshot {
                name: name.into(),
                port: self.ports[i].clone(),
                state: c.line_state().as_str().into(),
                opens: c.opens.load(Relaxed),
                bytes: c.bytes.load(Relaxed),
                lines,
                rejected: owned(rejected),
                garbage_bytes: c.garbage_bytes.load(Relaxed),
                overlong: c.overlong.load(Relaxed),
                bad_bytes: c.bad_bytes.load(Relaxed),
                partial: c.partial.load(Relaxed),
                dropped: c.dropped.load(Relaxed),
            });
        }
        snap.outputs = self
            .outputs
            .iter()
            .map(|o| {
                let c = &o.queue.counters;
                OutputSnapshot {
                    name: o.name.clone(),
                    written: c.written.load(Relaxed),
                    dropped_full: c.dropped_full.load(Relaxed),
                    dropped_stale: c.dropped_stale.load(Relaxed),
                    dropped_line: c.dropped_line.load(Relaxed),
                    line_use: match c.line_use_permille.load(Relaxed) {
                        LINE_USE_NONE => None,
                        p => Some(p as f64 / 1000.0),
                    },
                    errors: c.errors.load(Relaxed),
                }
            })
            .collect();
        snap.engine = EngineSnapshot {
            gyro_lines: stats.gyro_lines,
            gyro_accepted: stats.gyro_accepted,
            attitude_lines: stats.attitude_lines,
            attitude_records: stats.attitude_records,
            pairs: stats.pairs,
            accepted: stats.pairs_accepted,
            ignored: stats.ignored,
            rejected: owned(&stats.rejected),
        };
        snap.rawlog = self.rawlog.as_ref().map(|r| RawLogSnapshot {
            written: r.counters.written.load(Relaxed),
            dropped: r.counters.dropped.load(Relaxed),
            available: r.counters.available(),
            left_s: r.counters.left().map(|l| l.as_secs()),
        });
        snap
    }

    /// The engine's GPS age is as of its last event: the time since is added, so the age keeps
    /// growing when every line has gone quiet.
    fn gps_age_now(&self, engine_age: Option<f64>) -> Option<f64> {
        let since = self
            .last_t
            .map_or(0.0, |t| (self.clock.utc() - t).max(0) as f64 * 1e-6);
        engine_age.map(|a| a + since)
    }

    /// The periodic status, to the journal and to systemd (`systemctl status`). Both say when
    /// no heading goes out: the engine's last correction alone would read as a healthy daemon.
    pub fn log_status(&self, emitting: bool) {
        let line = self.status_line();
        info!(emitting, "status: {line}");
        self.notifier.status(&self.notify_status(emitting));
    }

    /// The short status for `systemctl status`.
    fn notify_status(&self, emitting: bool) -> String {
        match catch_unwind(AssertUnwindSafe(|| self.engine.status())) {
            Ok(st) => format!(
                "{}{} correction {} ±{}, GPS {} ago; gyro {} attitude {} sentences",
                if emitting {
                    ""
                } else {
                    "NOT EMITTING (no fresh gyro heading); last: "
                },
                st.source.as_str(),
                st.correction.map_or("-".into(), |x| format!("{x:+.2}°")),
                st.uncertainty.map_or("-".into(), |x| format!("{x:.2}°")),
                self.gps_age_now(st.gps_age_s)
                    .map_or("never".into(), |x| format!("{x:.0} s")),
                self.gyro.sentences.load(Relaxed),
                self.attitude.sentences.load(Relaxed)
            ),
            Err(_) => "engine status unavailable".into(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::clock::{OffsetClock, SystemClock};
    use crate::engine::Input;
    use crate::time::MICROS_PER_SEC;

    /// Hands `line` to the engine task as the inlet would: stamped `t`, arrived at `arrived`.
    fn feed(f: &mut EngineTask, t: Micros, input: Input, line: &[u8], arrived: Instant) -> bool {
        let limit = || RateLimit::new(Duration::from_secs(60));
        let line = line.to_vec();
        let ev = Event {
            t,
            input,
            line,
            arrived,
        };
        f.handle(ev, &mut limit(), &mut limit())
    }

    /// `systemctl status` must not read as healthy while nothing goes out, and the GPS age it
    /// shows keeps growing when every line has gone quiet.
    #[test]
    fn the_short_status_says_not_emitting_and_the_gps_age_grows() {
        let clock = OffsetClock::new(SystemClock);
        let cfg = Config::default();
        let mut f = EngineTask::new(
            &cfg,
            Engine::new(&cfg.engine_params()),
            Arc::new(clock.clone()),
            Wiring::default(),
        );
        let t = clock.utc();
        for k in 0..40 {
            let at = t + k * MICROS_PER_SEC / 10;
            feed(
                &mut f,
                at,
                Input::Gyro,
                b"$HEHDT,100.00,T*1E",
                Instant::now(),
            );
            if k % 5 == 2 {
                let att = b"$PASHR,ATT,100000.0,101.5000,0.5000,-1.2000,0.0020,0.0150,0*00";
                feed(&mut f, at + 30_000, Input::Attitude, att, Instant::now());
            }
        }
        let live = f.notify_status(true);
        assert!(live.starts_with("gps correction +1.50°"), "{live}");
        clock.step(90 * MICROS_PER_SEC); // every line silent for a minute and a half
        let quiet = f.notify_status(false);
        assert!(quiet.starts_with("NOT EMITTING"), "{quiet}");
        let age: f64 = quiet
            .split("GPS ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        // The last GPS record was 3.7 s after `t`, the step 90 s: about 86 s.
        assert!((84.0..=90.0).contains(&age), "{quiet}");
    }

    /// A line handled late (the engine task held up by a blocking journal or notify socket)
    /// goes out only while its heading is fresh, counted from its arrival, not from when it was
    /// queued: otherwise a heading seconds old goes out as new.
    #[tokio::test(start_paused = true)]
    async fn a_line_handled_late_is_not_sent_as_fresh() {
        use crate::daemon::output::{OutputQueue, OutputSink, OutputTask};
        use crate::daemon::Shutdown;
        let cfg = Config::default();
        let queue = OutputQueue::new(64);
        let adcp = OutputSlot {
            name: "adcp".into(),
            format: crate::daemon::output::output_format(
                &Config::parse("[[output]]\nkind = \"stdout\"\n", std::path::Path::new("t"))
                    .unwrap()
                    .output[0],
            ),
            queue: queue.clone(),
        };
        let wiring = Wiring {
            outputs: vec![adcp],
            ..Wiring::default()
        };
        let mut f = EngineTask::new(
            &cfg,
            Engine::new(&cfg.engine_params()),
            Arc::new(SystemClock),
            wiring,
        );
        let (tx, mut rx) = mpsc::channel(64);
        let (stop_tx, stop_rx) = watch::channel(false);
        let task = OutputTask {
            name: "adcp".into(),
            sink: OutputSink::Channel(tx),
            queue: queue.clone(),
            stale_after: cfg.policy.stale_after.0,
            ready: None,
        };
        let h = tokio::spawn(task.run(Shutdown::new(stop_rx)));
        let t = SystemClock.utc();
        let arrived = Instant::now();
        // The engine task was held up: the first line came 3 s ago, the second just now.
        tokio::time::sleep(Duration::from_secs(3)).await;
        assert!(feed(&mut f, t, Input::Gyro, b"$HEHDT,100.00,T*1E", arrived));
        let now = Instant::now();
        assert!(feed(&mut f, t + 1, Input::Gyro, b"$HEHDT,100.10,T*1F", now));
        tokio::time::sleep(Duration::from_millis(100)).await;
        stop_tx.send(true).unwrap();
        h.await.unwrap();
        let sent: Vec<String> = std::iter::from_fn(|| rx.try_recv().ok())
            .map(|b| String::from_utf8(b).unwrap())
            .collect();
        assert_eq!(sent.len(), 1, "{sent:?}");
        assert!(sent[0].starts_with("$HEHDT,100.1"), "{sent:?}");
        assert_eq!(queue.counters.dropped_stale.load(Relaxed), 1);
    }
}
