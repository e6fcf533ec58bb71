//! `gyrofix demo`: the real pipeline on simulated instruments.
//!
//! Two phases, both on the simulator of [`crate::sim`]:
//! 1. **Warm-up** ([`warm_up_fleet`]): the day before the survey runs through a [`Fleet`] of the
//!    daemon's own parameters at full speed, as a ship's earlier days would have, and every
//!    gyro×receiver engine's [`EngineState`] is saved where the daemon restores it (`[state] path`
//!    for the primary pair, `<stem>-<gyro>-<receiver>.<ext>` beside it for the others). Without it
//!    the engine holds the last GPS correction in gaps until courses near 0° and near 180° have
//!    constrained both Θm and Θi, which on a box survey takes hours; a real ship starts from its
//!    saved state. The power cut of `powerfail` and the primary gyro's failure belong to the
//!    survey day, so the warm-up day is the plain box with every instrument healthy.
//! 2. **Survey** ([`run_pipeline`]): the daemon itself ([`crate::daemon::run_with`]: the same input
//!    tasks, engine task, fleet, output queues, raw logs and state writers as `gyrofix run`)
//!    restores those states and reads the simulator's lines as byte streams, one per instrument
//!    (one gyro and one receiver, or with `--gyros 2 --receivers 2` four), each line sent when
//!    the simulated clock reaches its arrival time. The clock is [`SimClock`] on tokio's paused,
//!    auto-advancing time (a day in seconds) or, for `--live`, the system clock. The corrected
//!    sentences come back on a channel output, are parsed, and are paired with the truth of the
//!    gyro line each answers, whichever gyro that was ([`pairing`]: by the daemon's tap of the
//!    line's stamp and heading), and scored with [`crate::sim::score::Scorer`]. With one gyro
//!    every well-formed gyro line must get one sentence; with two, every line of the gyro the
//!    output follows, and [`pairing::Failover`] says how the output was carried through the
//!    primary's failure.
//!
//! [`warm_up`] and [`replay_score`] do the same with the pure engine of one gyro and one
//! receiver over the simulator's lines (no tasks, no clock), for the scenario tests.

use crate::config::Config;
use crate::daemon::clock::{Clock, SimClock, SystemClock};
use crate::daemon::input::InputSource;
use crate::daemon::output::{OutputSink, OutputSpec};
use crate::daemon::{run_with, Edges};
use crate::engine::{Corrected, Engine, EngineState, Fleet, Input, OutputFormat};
use crate::sentence::{self, ParseOptions, Sentence};
use crate::sim::score::{Score, Scorer};
use crate::sim::{Scenario, SimConfig, Simulator, Truth, PAPER_DAY_334};
use crate::time::{Micros, MICROS_PER_SEC};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub mod pairing;
pub mod progress;

use progress::Progress;

/// What to simulate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    pub scenario: Scenario,
    /// Survey hours (scored).
    pub hours: f64,
    /// Hours of the preceding day run through the engine first (not scored); 0: cold start.
    pub warmup_hours: f64,
    pub seed: u64,
    /// The gyro's first-order lag, seconds. The simulator's default 0.8 s turns wave yaw into a
    /// ±0.5° gyro error no correction can remove; the demo's figures use 0.
    pub gyro_lag_s: f64,
    /// The gyro's pure delay, seconds (the simulator's `gyro_delay_s`; default 0).
    pub gyro_delay_s: f64,
    /// Time constant with which the gyro's heading-dependent error settles after a turn,
    /// seconds (the simulator's `gyro_settle_s`; default 0, at once).
    pub gyro_settle_s: f64,
    /// Latency of the attitude records, seconds (the simulator's default 0.2).
    pub attitude_latency_s: f64,
    /// Damaged lines, wild headings, stray flags (the simulator's faults).
    pub faults: bool,
    /// Start of the survey (UTC). The paper's day 334 by default.
    pub start: Micros,
    /// Gyros and attitude receivers on board, 1 or 2 each (the simulator's `gyros`,
    /// `receivers`): the daemon then runs the fleet of `engine::fleet` on four lines.
    pub gyros: usize,
    pub receivers: usize,
    /// `(start, hours)` into the survey: the primary gyro sends nothing (the simulator's
    /// `gyro_fail`); the output should carry on from the second gyro.
    pub gyro_fail: Option<(f64, f64)>,
}

impl Default for Plan {
    fn default() -> Self {
        Plan {
            scenario: Scenario::Powerfail,
            hours: 24.0,
            warmup_hours: 24.0,
            seed: 1,
            gyro_lag_s: 0.0,
            gyro_delay_s: 0.0,
            gyro_settle_s: 0.0,
            attitude_latency_s: SimConfig::default().attitude_latency_s,
            faults: true,
            start: PAPER_DAY_334,
            gyros: 1,
            receivers: 1,
            gyro_fail: None,
        }
    }
}

impl Plan {
    /// The survey's simulator.
    pub fn survey(&self) -> SimConfig {
        SimConfig {
            scenario: self.scenario,
            hours: self.hours,
            seed: self.seed,
            start: self.start,
            faults: self.faults,
            gyro_lag_s: self.gyro_lag_s,
            gyro_delay_s: self.gyro_delay_s,
            gyro_settle_s: self.gyro_settle_s,
            attitude_latency_s: self.attitude_latency_s,
            gyros: self.gyros,
            receivers: self.receivers,
            gyro_fail: self.gyro_fail,
            ..SimConfig::default()
        }
    }

    /// More than one gyro or receiver: the fleet's demo (issue 27).
    pub fn several(&self) -> bool {
        self.gyros > 1 || self.receivers > 1
    }

    /// The warm-up's simulator: the hours before the survey, the same ship type (the box for
    /// `powerfail`, whose power cut is the survey day's event), another seed for its weather.
    pub fn warmup(&self) -> SimConfig {
        let scenario = match self.scenario {
            Scenario::Powerfail => Scenario::Box,
            s => s,
        };
        SimConfig {
            scenario,
            hours: self.warmup_hours,
            seed: self.seed.wrapping_add(1000),
            start: self.start - (self.warmup_hours * 3600.0 * 1e6).round() as Micros,
            faults: self.faults,
            gyro_lag_s: self.gyro_lag_s,
            gyro_delay_s: self.gyro_delay_s,
            gyro_settle_s: self.gyro_settle_s,
            attitude_latency_s: self.attitude_latency_s,
            // The same instruments, all healthy: the failure is the survey's event.
            gyros: self.gyros,
            receivers: self.receivers,
            ..SimConfig::default()
        }
    }

    /// The simulator's name for the warm-up scenario, for the output.
    pub fn warmup_scenario(&self) -> Scenario {
        self.warmup().scenario
    }
}

/// What the warm-up left.
#[derive(Clone, Debug, PartialEq)]
pub struct Warmup {
    pub state: EngineState,
    pub gyro_lines: u64,
    pub wall: Duration,
}

/// Runs the warm-up hours through a fresh engine at full speed and returns the engine and its
/// state at the end (one gyro and one receiver: the scenario tests' [`replay_score`]).
pub fn warm_up(
    cfg: &Config,
    plan: &Plan,
    progress: &mut Progress,
) -> Result<(Engine, Warmup), String> {
    let wall = Instant::now();
    let sim_cfg = plan.warmup();
    let mut engine = Engine::new(&cfg.engine_params());
    let end = sim_cfg.end();
    let mut gyro_lines = 0;
    for ev in Simulator::new(sim_cfg)? {
        engine.handle(ev.t, ev.input, ev.line.as_bytes());
        if ev.input == Input::Gyro {
            gyro_lines += 1;
        }
        progress.update(ev.t);
    }
    let state = engine.state(end);
    Ok((
        engine,
        Warmup {
            state,
            gyro_lines,
            wall: wall.elapsed(),
        },
    ))
}

/// What the fleet's warm-up left: every gyro×receiver engine's state, and where the daemon
/// will look for it.
#[derive(Clone, Debug, PartialEq)]
pub struct FleetWarmup {
    /// `(gyro, receiver, path, state)` in the fleet's order; `(0, 0)` is at `[state] path`, the
    /// others at `<stem>-<gyro>-<receiver>.<ext>` beside it ([`crate::daemon::state_path`]).
    pub states: Vec<(usize, usize, PathBuf, EngineState)>,
    /// Gyro lines of every gyro.
    pub gyro_lines: u64,
    pub wall: Duration,
}

impl FleetWarmup {
    /// The primary pair's state (gyro 0 with receiver 0), which the report restores.
    pub fn primary(&self) -> &EngineState {
        &self.states[0].3
    }

    /// Writes every state where the daemon restores it, as its own state writer does (TOML,
    /// written atomically).
    pub fn save(&self) -> Result<(), String> {
        for (_, _, path, state) in &self.states {
            let text = toml::to_string(state).map_err(|e| format!("the warm-up state: {e}"))?;
            crate::daemon::state::write_atomic(path, text.as_bytes())
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(())
    }
}

/// Runs the warm-up hours through a [`Fleet`] of the daemon's own parameters
/// (`cfg.fleet_params()`) at full speed, every line of every unit to its engines, as a ship's
/// earlier days would; each engine's state at the end is what the daemon restores. With one gyro
/// and one receiver the fleet is the one engine of [`warm_up`], bit for bit.
pub fn warm_up_fleet(
    cfg: &Config,
    plan: &Plan,
    progress: &mut Progress,
) -> Result<FleetWarmup, String> {
    let wall = Instant::now();
    let sim_cfg = plan.warmup();
    let params = cfg.fleet_params();
    if params.gyros.len() != sim_cfg.gyros || params.receivers.len() != sim_cfg.receivers {
        return Err(format!(
            "the demo's configuration has {} gyros and {} receivers, its simulator {} and {}",
            params.gyros.len(),
            params.receivers.len(),
            sim_cfg.gyros,
            sim_cfg.receivers
        ));
    }
    let mut fleet = Fleet::new(&params);
    let end = sim_cfg.end();
    let mut gyro_lines = 0;
    for ev in Simulator::new(sim_cfg)? {
        fleet.handle(ev.t, ev.input, ev.unit, ev.line.as_bytes());
        if ev.input == Input::Gyro {
            gyro_lines += 1;
        }
        progress.update(ev.t);
    }
    let mut states = Vec::new();
    for g in 0..fleet.gyros() {
        for r in 0..fleet.receivers() {
            let path = crate::daemon::state_path(cfg, &params, g, r);
            states.push((g, r, path, fleet.engine(g, r).state(end)));
        }
    }
    Ok(FleetWarmup {
        states,
        gyro_lines,
        wall: wall.elapsed(),
    })
}

/// True when the engine will accept this gyro line (and so emit one corrected sentence for it):
/// the simulator damages about one gyro line in 20 000 with faults on.
pub fn gyro_line_ok(line: &str) -> bool {
    matches!(
        sentence::parse(line.as_bytes(), ParseOptions::default()),
        Ok(Sentence::Hdt { .. } | Sentence::Ths { .. })
    )
}

/// The heading of a corrected `$--HDT` or `$--THS` sentence (with or without CR LF).
pub fn parse_heading(s: &[u8]) -> Option<f64> {
    match sentence::parse(s, ParseOptions::default()) {
        Ok(Sentence::Hdt { heading, .. } | Sentence::Ths { heading, .. }) => Some(heading),
        _ => None,
    }
}

/// The pure engine over the survey's lines, scored against the truth.
pub fn replay_score(engine: &mut Engine, sim_cfg: SimConfig) -> Result<Score, String> {
    let mut scorer = Scorer::new();
    for ev in Simulator::new(sim_cfg)? {
        let out = engine.handle(ev.t, ev.input, ev.line.as_bytes());
        if let (Some(c), Some(truth)) = (out, &ev.truth) {
            scorer.add_with_sigma(truth, c.corrected_heading, c.source, c.uncertainty);
        }
    }
    Ok(scorer.score())
}

/// How the survey is paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// tokio's paused clock, advanced as soon as every task is idle.
    Simulated,
    /// Real time; the corrected sentences also go to stdout, as the ADCP would receive them.
    Live,
}

/// What the survey through the daemon gave.
#[derive(Clone, Debug)]
pub struct SurveyResult {
    pub score: Score,
    /// Gyro lines sent, and of them those well formed (each must get one sentence back).
    pub gyro_lines: u64,
    pub gyro_expected: u64,
    pub attitude_lines: u64,
    /// Corrected sentences received on the scoring output.
    pub outputs: u64,
    /// Sentences that would not parse, came without a gyro line waiting for them, or disagree
    /// with the daemon's tap of the correction.
    pub unmatched_outputs: u64,
    /// Well-formed lines of the gyro the output followed that got no sentence.
    pub missing_outputs: u64,
    /// With two gyros: how the output was carried through the primary's failure.
    pub failover: Option<pairing::Failover>,
    /// Ship time covered, seconds.
    pub ship_s: f64,
    pub wall: Duration,
    /// The daemon's last status line.
    pub status: String,
    /// The simulation was stopped early (Ctrl-C in `--live`).
    pub interrupted: bool,
}

/// Runs the survey through the daemon. `cfg` must have `[state] path` pointing at the warm-up's
/// state (or nowhere, for a cold start) and `[log] dir` at a directory of the caller's.
pub fn run_pipeline(
    cfg: Config,
    plan: &Plan,
    pace: Pace,
    progress: Progress,
) -> Result<SurveyResult, String> {
    let mut builder = match pace {
        Pace::Simulated => {
            let mut b = tokio::runtime::Builder::new_current_thread();
            b.start_paused(true);
            b
        }
        Pace::Live => {
            let mut b = tokio::runtime::Builder::new_multi_thread();
            b.worker_threads(2);
            b
        }
    };
    let rt = builder
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the runtime: {e}"))?;
    let plan = *plan;
    let r = rt.block_on(survey(cfg, plan, pace, progress));
    rt.shutdown_timeout(Duration::from_millis(200));
    r
}

/// What the feeder has sent, readable after it is stopped.
#[derive(Default)]
struct Fed {
    gyro_lines: std::sync::atomic::AtomicU64,
    gyro_expected: std::sync::atomic::AtomicU64,
    attitude_lines: std::sync::atomic::AtomicU64,
    last_t: std::sync::atomic::AtomicI64,
}

/// Lines queued towards each input before the feeder waits (lines, not bytes).
const INPUT_CHANNEL: usize = 256;
/// Corrected sentences held for the scorer; it reads them as they come, so this never fills.
const OUTPUT_CHANNEL: usize = 1 << 16;

/// The survey through the daemon's own `run_with`. Long because it is the wiring of one run
/// (feeders, daemon, scorer, progress, stop) whose channels and tasks only make sense together.
async fn survey(
    cfg: Config,
    plan: Plan,
    pace: Pace,
    mut progress: Progress,
) -> Result<SurveyResult, String> {
    use tokio::sync::{mpsc, watch};
    let wall = Instant::now();
    let sim_cfg = plan.survey();
    let sim = Simulator::new(sim_cfg)?;
    let start = sim_cfg.start;
    let clock: Arc<dyn Clock> = match pace {
        Pace::Simulated => Arc::new(SimClock::new(start)),
        Pace::Live => Arc::new(SystemClock),
    };
    let base = tokio::time::Instant::now();
    // One byte stream per instrument: unit 0 of each kind on `Edges.gyro` and
    // `Edges.attitude`, the second ones on `Edges.inputs`.
    let channel = |_| mpsc::channel::<Vec<u8>>(INPUT_CHANNEL);
    let (gtxs, mut grxs): (Vec<_>, Vec<_>) = (0..sim_cfg.gyros).map(channel).unzip();
    let (atxs, mut arxs): (Vec<_>, Vec<_>) = (0..sim_cfg.receivers).map(channel).unzip();
    let mut inputs = Vec::new();
    for (input, rxs) in [(Input::Gyro, &mut grxs), (Input::Attitude, &mut arxs)] {
        for (u, rx) in rxs.split_off(1).into_iter().enumerate() {
            inputs.push((input, u as u8 + 1, InputSource::Bytes(rx)));
        }
    }
    let (grx, arx) = (grxs.pop(), arxs.pop());
    let (otx, mut orx) = mpsc::channel::<Vec<u8>>(OUTPUT_CHANNEL);
    // The truth of every well-formed gyro line and its gyro, queued before the line is sent, so
    // that it is always there when the sentence answering it comes back.
    let (ttx, mut trx) = mpsc::unbounded_channel::<(usize, Truth)>();
    // The daemon's tap of every emitted correction: the source, which HDT does not carry.
    let (ctx, mut crx) = mpsc::channel::<Corrected>(OUTPUT_CHANNEL);
    let (stop_tx, stop_rx) = watch::channel(false);

    let mut outputs = vec![OutputSpec {
        name: "demo scorer".into(),
        sink: OutputSink::Channel(otx),
        format: OutputFormat::default(),
        queue: 4096,
    }];
    if pace == Pace::Live {
        // The corrected NMEA on stdout is the live demo's product: when its reader goes away
        // (`| head`), the demo ends as on Ctrl-C. The daemon's own stdout output would only
        // count the failed writes and run on for the rest of the year.
        let (stx, mut srx) = mpsc::channel::<Vec<u8>>(64);
        outputs.push(OutputSpec {
            name: "stdout".into(),
            sink: OutputSink::Channel(stx),
            format: OutputFormat::default(),
            queue: 64,
        });
        let stop = stop_tx.clone();
        tokio::spawn(async move {
            use tokio::io::AsyncWriteExt;
            let mut out = tokio::io::stdout();
            while let Some(s) = srx.recv().await {
                if out.write_all(&s).await.is_err() || out.flush().await.is_err() {
                    let _ = stop.send(true);
                    break;
                }
            }
        });
    }
    let edges = Edges {
        clock,
        gyro: grx.map(InputSource::Bytes),
        attitude: arx.map(InputSource::Bytes),
        inputs,
        outputs: Some(outputs),
        signals: pace == Pace::Live,
        notify: false,
        stop: Some(stop_rx),
        status_interval: Duration::from_secs(3600),
        corrected: Some(ctx),
    };
    let mut pairing = pairing::Pairing::new(
        sim_cfg.gyros,
        sim_cfg.gyro_fail_window(),
        cfg.policy.stale_after.micros(),
    );
    let daemon = tokio::spawn(run_with(cfg, edges));

    let scorer = tokio::spawn(async move {
        while let Some(s) = orx.recv().await {
            // Every line sent so far has its truth queued; the tap is fed before the outputs,
            // so its entry for this sentence is waiting.
            while let Ok((unit, t)) = trx.try_recv() {
                pairing.line(unit, t);
            }
            // Scored on the sentence as the ADCP gets it (two decimals); the tap says which
            // line it answers and where the correction came from, and must agree with the wire.
            pairing.sentence(parse_heading(&s), crx.try_recv().ok());
        }
        while let Ok((unit, t)) = trx.try_recv() {
            pairing.line(unit, t);
        }
        pairing.finish()
    });

    let fed = Arc::new(Fed::default());
    let counts = fed.clone();
    let feeder = tokio::spawn(async move {
        use std::sync::atomic::Ordering::Relaxed;
        for ev in sim {
            let at = base + Duration::from_micros((ev.t - start).max(0) as u64);
            tokio::time::sleep_until(at).await;
            let mut bytes = ev.line.into_bytes();
            let ok = match ev.input {
                Input::Gyro => {
                    counts.gyro_lines.fetch_add(1, Relaxed);
                    if gyro_line_ok(std::str::from_utf8(&bytes).unwrap_or("")) {
                        if let Some(t) = ev.truth {
                            counts.gyro_expected.fetch_add(1, Relaxed);
                            let _ = ttx.send((ev.unit, t));
                        }
                    }
                    bytes.extend_from_slice(b"\r\n");
                    gtxs[ev.unit].send(bytes).await.is_ok()
                }
                Input::Attitude => {
                    counts.attitude_lines.fetch_add(1, Relaxed);
                    bytes.extend_from_slice(b"\r\n");
                    atxs[ev.unit].send(bytes).await.is_ok()
                }
            };
            counts.last_t.store(ev.t, Relaxed);
            progress.update(ev.t);
            if !ok {
                break;
            }
        }
        progress.finish();
        // The lines stay open: their end would stop the daemon before the clock is real again.
        (gtxs, atxs)
    });

    // The feeder ends with the simulation; the daemon ends first on Ctrl-C (--live).
    let mut daemon = daemon;
    let mut feeder = feeder;
    let (report, interrupted) = tokio::select! {
        f = &mut feeder => {
            let lines = f.map_err(|e| format!("the simulator task failed: {e}"))?;
            // Let the last sentences through, then stop the daemon as SIGTERM would.
            tokio::time::sleep(Duration::from_millis(500)).await;
            // The shutdown waits (with deadlines) for the raw-log and state writer threads.
            // Those threads are outside tokio, so on paused time the runtime looks idle, the
            // clock jumps and every deadline passes at once: the last state and the end of the
            // raw logs would be lost. Real time from here on.
            if pace == Pace::Simulated {
                tokio::time::resume();
            }
            let _ = stop_tx.send(true);
            let r = daemon.await.map_err(|e| format!("the daemon task failed: {e}"))??;
            drop(lines);
            (r, false)
        }
        r = &mut daemon => {
            let r = r.map_err(|e| format!("the daemon task failed: {e}"))??;
            feeder.abort();
            (r, true)
        }
    };
    let paired = scorer
        .await
        .map_err(|e| format!("the scoring task failed: {e}"))?;
    use std::sync::atomic::Ordering::Relaxed;
    let last_t = fed.last_t.load(Relaxed).max(start);
    Ok(SurveyResult {
        score: paired.score,
        gyro_lines: fed.gyro_lines.load(Relaxed),
        gyro_expected: fed.gyro_expected.load(Relaxed),
        attitude_lines: fed.attitude_lines.load(Relaxed),
        outputs: paired.outputs,
        unmatched_outputs: paired.unmatched,
        missing_outputs: paired.missing,
        failover: (sim_cfg.gyros > 1).then_some(paired.failover),
        ship_s: (last_t - start) as f64 / MICROS_PER_SEC as f64,
        wall: wall.elapsed(),
        status: report.status,
        interrupted,
    })
}

/// The configuration the demo runs with: the built-in defaults, with the raw logs and the state
/// file in `dir`. On the simulated clock the state is saved every hour of ship time rather than
/// every minute: at thousands of times real time a minute of ship time is milliseconds, and an
/// fsynced save that often would keep the state writer's queue full, so that the last save at
/// shutdown misses its deadline.
pub fn demo_config(dir: &Path, pace: Pace) -> Config {
    let mut cfg = Config::default();
    cfg.log.dir = dir.join("raw");
    cfg.state.path = dir.join("state").join("state.toml");
    // The demo's daemon is private: a status socket beside its files, not the system's.
    cfg.status.socket = dir.join("status.sock");
    // No backup heading: it goes out only while no gyro is healthy, when no gyro line is sent,
    // and the simulator gives its truth only with gyro lines, so such a sentence would have
    // nothing to be scored against (and with one gyro, its gaps would hide the power cut).
    cfg.policy.backup = crate::config::BackupPolicy::None;
    if pace == Pace::Simulated {
        cfg.state.interval = crate::config::Dur(Duration::from_secs(3600));
    }
    cfg
}

/// [`demo_config`] with the plan's instruments: `plan.gyros` gyros named `gyro`, `gyro2` and
/// `plan.receivers` receivers named `attitude`, `attitude2` (the names of the simulator's files,
/// and so of the daemon's raw logs), in priority order. One of each: `demo_config` unchanged.
pub fn plan_config(dir: &Path, pace: Pace, plan: &Plan) -> Config {
    let mut cfg = demo_config(dir, pace);
    let name = |kind: &str, i: usize| match i {
        0 => kind.to_string(),
        _ => format!("{kind}{}", i + 1),
    };
    let (gyro, attitude) = (cfg.gyro[0].clone(), cfg.attitude[0].clone());
    cfg.gyro = (0..plan.gyros.max(1))
        .map(|i| crate::config::GyroConfig {
            name: name("gyro", i),
            ..gyro.clone()
        })
        .collect();
    cfg.attitude = (0..plan.receivers.max(1))
        .map(|i| crate::config::AttitudeConfig {
            name: name("attitude", i),
            ..attitude.clone()
        })
        .collect();
    cfg
}

/// Whether progress goes to a terminal (a redrawn line) or a log (a line now and then).
pub fn stderr_is_terminal() -> bool {
    std::io::stderr().is_terminal()
}
