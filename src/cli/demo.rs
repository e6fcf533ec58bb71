//! `gyrofix demo`: the whole pipeline on simulated instruments, no hardware needed. Warms the
//! engine up on the preceding day, runs a survey day (the `powerfail` box by default: course
//! changes, GPS gaps, the gyro's power cut) through the daemon on a fast simulated clock, scores
//! the corrected sentences against the simulator's truth, and writes the report of the day.
//! With `--gyros 2 --receivers 2 --gyro-fail START_H,HOURS` the ship has two of each and the
//! primary gyro falls silent: the table gains the rows of [`failover_table`]. See
//! [`crate::demo`].

use crate::demo::pairing::Failover;
use crate::demo::progress::Progress;
use crate::demo::{self, Pace, Plan, SurveyResult};
use crate::engine::Source;
use crate::sim::score::{ErrorStats, Score};
use crate::sim::Scenario;
use crate::time::iso_string;
use std::path::{Path, PathBuf};

#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct DemoArgs {
    /// box, drake, powerfail or stationary.
    #[arg(long, default_value = "powerfail")]
    pub scenario: Scenario,
    /// Hours of survey (scored). Default 24, or until Ctrl-C with --live.
    #[arg(long)]
    pub hours: Option<f64>,
    /// Hours before the survey run through the engine first and not scored (0: cold start).
    #[arg(long, default_value_t = 24.0)]
    pub warmup_hours: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The simulated gyro's first-order response (lag) time constant, seconds. At the
    /// simulator's 0.8 s, wave yaw makes a ±0.5° gyro error that no correction can remove.
    #[arg(
        long = "gyro-response",
        visible_alias = "gyro-lag",
        default_value_t = 0.0,
        value_name = "SECS"
    )]
    pub gyro_lag: f64,
    /// The simulated gyro's pure delay, seconds (0 to 5): each sentence carries the (lagged)
    /// heading of SECS before it is sent.
    #[arg(long, default_value_t = 0.0, value_name = "SECS")]
    pub gyro_delay: f64,
    /// How slowly the simulated gyro's heading-dependent error settles after a course change,
    /// a time constant (e.g. `10min`; 0s: at once), as a real gyro's takes minutes after a turn.
    #[arg(long, default_value = "0s", value_name = "DURATION", value_parser = super::simulate::parse_settle)]
    pub gyro_settle: f64,
    /// Latency of the simulated GPS attitude records, seconds (0 to 5).
    #[arg(long, default_value_t = 0.2, value_name = "SECS")]
    pub attitude_latency: f64,
    /// No damaged lines, wild headings or stray flags.
    #[arg(long)]
    pub no_faults: bool,
    /// Directory for the report, raw logs (`raw/`) and state (`state/`): a new or empty one, or
    /// one a previous demo wrote (it holds `.gyrofix-demo`), whose `raw/` and `state/` are then
    /// emptied first. Any other directory is refused. Default: a new one under the temp dir.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Real time: the corrected NMEA goes to stdout as the ADCP would receive it, until Ctrl-C
    /// or --hours.
    #[arg(long)]
    pub live: bool,
    /// Skip the report.
    #[arg(long)]
    pub no_report: bool,
    /// Gyros on board, 1 or 2: the second (gyro2) has an error curve of its own, its correction
    /// about 1° smaller. The daemon follows the first healthy one (docs/sensors.md).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub gyros: usize,
    /// Attitude receivers, 1 or 2: the second (attitude2) reads +0.84°, with gaps of its own.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub receivers: usize,
    /// The primary gyro sends nothing from START_H hours into the survey for HOURS (needs
    /// --gyros 2): the table then shows the output carried through by gyro2.
    #[arg(long, value_name = "START_H,HOURS", value_parser = super::simulate::parse_gyro_fail)]
    pub gyro_fail: Option<(f64, f64)>,
}

impl DemoArgs {
    pub fn plan(&self) -> Plan {
        let hours = self
            .hours
            .unwrap_or(if self.live { 24.0 * 365.0 } else { 24.0 });
        Plan {
            scenario: self.scenario,
            hours,
            warmup_hours: self.warmup_hours,
            seed: self.seed,
            gyro_lag_s: self.gyro_lag,
            gyro_delay_s: self.gyro_delay,
            gyro_settle_s: self.gyro_settle,
            attitude_latency_s: self.attitude_latency,
            faults: !self.no_faults,
            start: if self.live {
                // Whole seconds, so the stamps look like a ship's.
                let now = crate::daemon::clock::Clock::utc(&crate::daemon::clock::SystemClock);
                now - now.rem_euclid(1_000_000)
            } else {
                crate::sim::PAPER_DAY_334
            },
            gyros: self.gyros,
            receivers: self.receivers,
            gyro_fail: self.gyro_fail,
        }
    }
}

/// The file that marks a directory as a demo's own, written before anything else in it: only a
/// directory holding it has its `raw/` and `state/` emptied, so `--out ~` can never wipe ~/raw.
pub const MARKER: &str = ".gyrofix-demo";

fn out_dir(args: &DemoArgs) -> Result<PathBuf, String> {
    let dir = match &args.out {
        Some(d) => d.clone(),
        None => {
            let stamp = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_millis())
                .unwrap_or(0);
            std::env::temp_dir().join(format!("gyrofix-demo-{}-{stamp}", std::process::id()))
        }
    };
    prepare_out_dir(&dir)?;
    Ok(dir)
}

/// Makes `dir` ready for a demo: created if missing, marked with [`MARKER`], `raw/` and
/// `state/` new and empty (the daemon appends to raw logs and restores a state it finds, which
/// would mix runs). A directory that has content but no marker is someone else's: refused,
/// untouched.
fn prepare_out_dir(dir: &Path) -> Result<(), String> {
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let marker = dir.join(MARKER);
    match std::fs::read_dir(dir) {
        Ok(mut entries) => {
            // Not followed if a symlink: a link planted in the directory is no demo's mark.
            let marked = std::fs::symlink_metadata(&marker).is_ok_and(|m| m.is_file());
            if !marked && entries.next().is_some() {
                return Err(format!(
                    "{}: not empty and not written by gyrofix demo (no {MARKER} in it); \
                     give --out a new or empty directory",
                    dir.display()
                ));
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        }
        Err(e) => return Err(io(dir, e)),
    }
    std::fs::write(
        &marker,
        "This directory was written by `gyrofix demo`; a later demo may empty its raw/ and state/.\n",
    )
    .map_err(|e| io(&marker, e))?;
    for sub in ["raw", "state"] {
        let p = dir.join(sub);
        match std::fs::symlink_metadata(&p) {
            // remove_dir_all does not follow symlinks inside; a symlink itself is unlinked.
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(&p).map_err(|e| io(&p, e))?,
            Ok(_) => std::fs::remove_file(&p).map_err(|e| io(&p, e))?,
            Err(_) => {}
        }
        std::fs::create_dir(&p).map_err(|e| io(&p, e))?;
    }
    Ok(())
}

/// Warnings and errors only (the daemon's info lines would bury the progress); `RUST_LOG` wins.
fn init_logging() {
    use tracing_subscriber::filter::{LevelFilter, Targets};
    use tracing_subscriber::prelude::*;
    let filter: Targets = std::env::var("RUST_LOG")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| Targets::new().with_default(LevelFilter::WARN));
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(demo::stderr_is_terminal());
    let _ = tracing_subscriber::registry()
        .with(fmt.with_filter(filter))
        .try_init();
}

/// One row of the demo's table: `name`, n, RMS and largest error in degrees and in cm/s.
fn row(out: &mut String, name: &str, e: &ErrorStats) {
    use std::fmt::Write;
    if e.n == 0 {
        let _ = writeln!(
            out,
            "{name:<36} {:>8} {:>8} {:>8} {:>10} {:>10}",
            0, "-", "-", "-", "-"
        );
    } else {
        let _ = writeln!(
            out,
            "{name:<36} {:>8} {:>8.3} {:>8.3} {:>10.2} {:>10.2}",
            e.n, e.rms_deg, e.max_deg, e.rms_cms, e.max_cms
        );
    }
}

/// `a, b and c`.
fn names(v: &[&str]) -> String {
    match v {
        [] => String::new(),
        [a] => a.to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The rows the table gains with two gyros: the primary's failure carried through (sentences
/// during it and from which gyro, their error), every switch of the gyro followed with the
/// output's step beyond the ship's own turn, and the longest silences of the output.
pub fn failover_table(f: &Failover, cfg: &crate::config::Config) -> String {
    use std::fmt::Write;
    let gyro = |g: usize| cfg.gyro.get(g).map_or("?", |u| u.name.as_str());
    let count = |v: &[u64]| {
        v.iter()
            .enumerate()
            .map(|(g, n)| format!("{n} from {}", gyro(g)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "with {} gyros: sentences out {} ({})",
        f.by_gyro.len(),
        f.by_gyro.iter().sum::<u64>(),
        count(&f.by_gyro)
    );
    if let Some((off, on)) = f.window {
        let hours = (on - off) as f64 / 3.6e9;
        row(
            &mut out,
            &format!("primary gyro failed ({hours} h)"),
            &f.during,
        );
        let _ = writeln!(
            out,
            "  {} to {}: sentences out {} ({})",
            &iso_string(off)[11..19],
            &iso_string(on)[11..19],
            f.during_total(),
            count(&f.during_by_gyro)
        );
    }
    let _ = writeln!(
        out,
        "switches of the gyro followed: {} (largest step beyond the ship's turn {:.3}°)",
        f.switches.len(),
        f.largest_step_deg()
    );
    for s in &f.switches {
        let _ = writeln!(
            out,
            "  {} {} -> {} ({}): {:.1} s since the last sentence, step beyond the ship's turn {:.3}°",
            &iso_string(s.t)[11..19],
            gyro(s.from),
            gyro(s.to),
            if s.to < s.from { "returned after the hold" } else { "failed" },
            s.gap_s,
            s.step_deg
        );
    }
    let _ = writeln!(
        out,
        "longest time without a sentence: {:.1} s at a switch (policy.stale_after {:.1} s), {:.1} s elsewhere",
        f.longest_gap_at_switch_s,
        cfg.policy.stale_after.0.as_secs_f64(),
        f.longest_gap_elsewhere_s
    );
    let _ = writeln!(
        out,
        "lines of a gyro the output did not follow: {}",
        f.not_followed
            .iter()
            .enumerate()
            .map(|(g, n)| format!("{} {n}", gyro(g)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    out
}

/// The demo's table: raw gyro, gyrofix and holding the last correction against the truth, and
/// how the uncertainty of each source's rows covers their error.
pub fn table(s: &Score) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<36} {:>8} {:>8} {:>8} {:>10} {:>10}",
        "heading error against the truth", "n", "RMS °", "max °", "RMS cm/s", "max cm/s"
    );
    row(&mut out, "raw gyro", &s.raw);
    row(&mut out, "gyrofix", &s.corrected);
    row(&mut out, "  GPS present", &s.corrected_gps);
    row(&mut out, "  inside GPS gaps", &s.corrected_gap);
    for src in [Source::Gps, Source::Estimator, Source::Model, Source::None] {
        let e = s.source(src);
        if e.n > 0 {
            row(&mut out, &format!("  correction from {}", src.as_str()), e);
        }
    }
    row(&mut out, "holding the last correction", &s.hold_last);
    row(&mut out, "  inside GPS gaps", &s.hold_last_gap);
    let _ = writeln!(
        out,
        "(cm/s: the cross-track velocity error, ship speed × sin error, that the heading puts into ADCP currents)"
    );
    if let Some(k) = s.gap_improvement() {
        let _ = writeln!(
            out,
            "inside GPS gaps gyrofix is {k:.1}× better (RMS) than holding the last correction; the raw gyro is {:.0}× worse than gyrofix overall",
            s.raw.rms_deg / s.corrected.rms_deg.max(1e-9)
        );
    }
    // The σ each sentence carries (status, replay CSV), against the error it had.
    if s.coverage.any() {
        out += &s.coverage_table();
        let _ = writeln!(
            out,
            "(an honest 1σ has about two rows in three within it, 68 % for a normal error, and 95 % within 2σ)"
        );
    }
    out
}

fn survey_lines(r: &SurveyResult) -> String {
    let speed = if r.wall.as_secs_f64() > 0.0 {
        r.ship_s / r.wall.as_secs_f64()
    } else {
        f64::INFINITY
    };
    let damaged = r.gyro_lines - r.gyro_expected;
    format!(
        "survey: {:.1} h of ship time in {:.1} s ({speed:.0}× real time): {} gyro lines ({damaged} damaged by the simulator's faults), {} attitude lines, {} corrected sentences",
        r.ship_s / 3600.0,
        r.wall.as_secs_f64(),
        r.gyro_lines,
        r.attitude_lines,
        r.outputs,
    )
}

/// `gyrofix demo`. Long because it is the demo's script, step by step, each step's output
/// printed where it happens.
pub fn run(args: &DemoArgs) -> Result<(), String> {
    init_logging();
    let plan = args.plan();
    if !(plan.warmup_hours.is_finite() && plan.warmup_hours >= 0.0) {
        return Err(format!(
            "--warmup-hours must be ≥ 0, not {}",
            plan.warmup_hours
        ));
    }
    plan.survey().validate()?;
    if plan.gyro_fail.is_some() && plan.gyros < 2 {
        return Err(
            "--gyro-fail needs --gyros 2: with one gyro the output would simply stop".into(),
        );
    }
    let dir = out_dir(args)?;
    let pace = if args.live {
        Pace::Live
    } else {
        Pace::Simulated
    };
    let cfg = demo::plan_config(&dir, pace, &plan);
    let tty = demo::stderr_is_terminal();
    say!(
        "gyrofix demo: scenario {}, seed {}, simulated gyro lag {} s{}",
        plan.scenario,
        plan.seed,
        plan.gyro_lag_s,
        if plan.gyro_lag_s == 0.0 {
            " (the simulator's default 0.8 s turns wave yaw into a ±0.5° gyro error no correction can remove: --gyro-lag 0.8 to see it)"
        } else {
            ""
        }
    );
    if plan.gyro_delay_s > 0.0 || plan.gyro_settle_s > 0.0 {
        say!(
            "  simulated gyro delay {} s; its heading-dependent error settles after turns {}",
            plan.gyro_delay_s,
            if plan.gyro_settle_s > 0.0 {
                format!("with a {} s time constant", plan.gyro_settle_s)
            } else {
                "at once".to_string()
            }
        );
    }

    let mut warm_state = None;
    let mut notes = Vec::new();
    if plan.warmup_hours > 0.0 {
        let w = plan.warmup();
        let mut progress = Progress::new("warm-up", w.start, w.end(), tty);
        let warm = demo::warm_up_fleet(&cfg, &plan, &mut progress)?;
        progress.finish();
        warm.save()?;
        let model = match warm.primary().model {
            Some(m) => format!(
                "{} model Θm {:.2}°, Θi {:.2}°",
                m.form.as_str(),
                m.theta_m,
                m.theta_i
            ),
            None => "no model yet (Θm and Θi not both constrained)".into(),
        };
        let note = format!(
            "warm-up (not scored): {} h of {} before the survey ({} to {}), {} gyro lines through the engine at full speed in {:.1} s: {model}; state saved to {}",
            plan.warmup_hours,
            plan.warmup_scenario(),
            &iso_string(w.start)[..16],
            &iso_string(w.end())[..16],
            warm.gyro_lines,
            warm.wall.as_secs_f64(),
            cfg.state.path.display()
        );
        say!("{note}");
        notes.push(note);
        if warm.states.len() > 1 {
            let note = format!(
                "  every gyro × receiver engine warmed up the same way, {} states beside it: {}",
                warm.states.len() - 1,
                warm.states[1..]
                    .iter()
                    .map(|(_, _, p, _)| p.file_name().unwrap_or_default().to_string_lossy())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            say!("{note}");
            notes.push(note);
        }
        warm_state = Some(warm.primary().clone());
    } else {
        let note = "no warm-up: the engine starts cold (it holds the last GPS correction in gaps until Θm and Θi are both known)";
        say!("{note}");
        notes.push(note.to_string());
    }

    let s = plan.survey();
    say!(
        "survey (scored): {} h of {} from {} through the daemon's pipeline (input tasks, fusion, engine, outputs, raw logs, state) on {}",
        plan.hours,
        plan.scenario,
        &iso_string(s.start)[..16],
        if args.live {
            "the system clock, in real time; corrected NMEA on stdout"
        } else {
            "a simulated clock"
        }
    );
    if let Some((off, on)) = s.power_cut() {
        if on <= s.end() {
            say!(
                "  the gyro loses power {} to {} and comes back with another error curve",
                &iso_string(off)[11..16],
                &iso_string(on)[11..16]
            );
        }
    }
    if plan.several() {
        say!(
            "  {} gyros ({}) and {} attitude receivers ({}), in priority order; the output follows the first healthy gyro and returns to a preferred one after it has been healthy for {} s",
            plan.gyros,
            names(&cfg.gyro.iter().map(|g| g.name.as_str()).collect::<Vec<_>>()),
            plan.receivers,
            names(&cfg.attitude.iter().map(|a| a.name.as_str()).collect::<Vec<_>>()),
            cfg.policy.hold.0.as_secs()
        );
    }
    if let Some((off, on)) = s.gyro_fail_window() {
        say!(
            "  the primary gyro sends nothing from {} to {}",
            &iso_string(off)[11..19],
            &iso_string(on.min(s.end()))[11..19]
        );
    }
    let progress = Progress::new("survey", s.start, s.end(), tty);
    let r = demo::run_pipeline(cfg.clone(), &plan, pace, progress)?;
    let line = survey_lines(&r);
    say!("{line}");
    notes.push(line);
    say!("daemon: {}", r.status);

    let mut table = table(&r.score);
    if let Some(f) = &r.failover {
        table += &failover_table(f, &cfg);
    }
    // The file first, so that a failing stdout still leaves the table on disk. A closed stdout
    // (`| head`) does not end the demo: the summary and the report are its products too.
    std::fs::write(dir.join("summary.txt"), &table)
        .map_err(|e| format!("{}: {e}", dir.join("summary.txt").display()))?;
    super::print(format!("{table}\n").as_bytes())?;
    if !args.no_report {
        let title = format!(
            "gyrofix demo: {} h of {} (seed {}, simulated gyro lag {} s)",
            plan.hours, plan.scenario, plan.seed, plan.gyro_lag_s
        );
        let text = format!("{table}\n{}", notes.join("\n"));
        let index = write_report(&cfg, &dir, warm_state.as_ref(), title, text)?;
        say!("report: {}", index.display());
    }
    say!("demo: files in {}", dir.display());
    if !r.interrupted && (r.missing_outputs > 0 || r.unmatched_outputs > 0) {
        return Err(format!(
            "{} well-formed lines of the gyro followed got no corrected sentence and {} sentences matched no gyro line",
            r.missing_outputs, r.unmatched_outputs
        ));
    }
    if r.failover.is_some() {
        say!(
            "every well-formed line of the gyro followed got exactly one corrected sentence ({})",
            r.outputs
        );
    } else {
        say!(
            "every well-formed gyro line got exactly one corrected sentence ({})",
            r.outputs
        );
    }
    Ok(())
}

/// The report of the survey day from the daemon's own raw logs, the engine starting from the
/// warm-up's state as the daemon did (so the replay reproduces what the daemon emitted).
fn write_report(
    cfg: &crate::config::Config,
    dir: &Path,
    warm: Option<&crate::engine::EngineState>,
    title: String,
    scored: String,
) -> Result<PathBuf, String> {
    let mut engine = crate::engine::Engine::new(&cfg.engine_params());
    if let Some(s) = warm {
        engine.restore(s)?;
    }
    let logs = |prefix: &str| -> Result<Vec<PathBuf>, String> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(&cfg.log.dir)
            .map_err(|e| format!("{}: {e}", cfg.log.dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with(prefix) && n.ends_with(".log"))
            })
            .collect();
        v.sort();
        Ok(v)
    };
    let extra = crate::report::Extra {
        title: Some(title),
        sections: vec![("Scored against the simulator's truth".into(), scored)],
        ..Default::default()
    };
    let w = crate::report::build(
        cfg,
        engine,
        &logs("gyro-")?,
        &logs("attitude-")?,
        dir,
        &extra,
    )?;
    Ok(w.index)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: DemoArgs,
    }

    #[test]
    fn the_gyro_response_flags_reach_the_plan_and_the_defaults_are_the_demo_s() {
        assert_eq!(Cli::parse_from(["gyrofix"]).args.plan(), Plan::default());
        let p = Cli::parse_from([
            "gyrofix",
            "--gyro-lag",
            "0.8",
            "--gyro-delay",
            "0.4",
            "--gyro-settle",
            "10min",
            "--attitude-latency",
            "0.3",
        ])
        .args
        .plan();
        let want = (0.8, 0.4, 600.0, 0.3);
        assert_eq!(
            (
                p.gyro_lag_s,
                p.gyro_delay_s,
                p.gyro_settle_s,
                p.attitude_latency_s
            ),
            want
        );
        // The survey and the warm-up day simulate the same gyro and receiver.
        for s in [p.survey(), p.warmup()] {
            assert_eq!(
                (
                    s.gyro_lag_s,
                    s.gyro_delay_s,
                    s.gyro_settle_s,
                    s.attitude_latency_s
                ),
                want
            );
        }
        let r = Cli::parse_from(["gyrofix", "--gyro-response", "0.5"]).args;
        assert_eq!(r.plan().gyro_lag_s, 0.5);
    }

    fn scratch(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("gyrofix-demo-out-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn out_dir_is_created_marked_and_reused_but_a_stranger_s_is_refused() {
        // New: created and marked.
        let d = scratch("new");
        prepare_out_dir(&d).unwrap();
        assert!(d.join(MARKER).is_file() && d.join("raw").is_dir() && d.join("state").is_dir());
        // The demo's own: raw/ and state/ emptied, nothing else touched.
        std::fs::write(d.join("raw/gyro-old.log"), "x").unwrap();
        std::fs::write(d.join("state/state.toml"), "x").unwrap();
        std::fs::write(d.join("summary.txt"), "kept").unwrap();
        prepare_out_dir(&d).unwrap();
        assert_eq!(std::fs::read_dir(d.join("raw")).unwrap().count(), 0);
        assert_eq!(std::fs::read_dir(d.join("state")).unwrap().count(), 0);
        assert!(d.join("summary.txt").exists());
        std::fs::remove_dir_all(&d).unwrap();

        // Empty: used.
        let e = scratch("empty");
        std::fs::create_dir_all(&e).unwrap();
        prepare_out_dir(&e).unwrap();
        assert!(e.join(MARKER).is_file());
        std::fs::remove_dir_all(&e).unwrap();

        // Someone's home: refused, untouched, even with a marker that is only a symlink.
        let h = scratch("home");
        std::fs::create_dir_all(h.join("raw")).unwrap();
        std::fs::write(h.join("raw/cruise.log"), "x").unwrap();
        std::os::unix::fs::symlink("/etc/hostname", h.join(MARKER)).unwrap();
        let err = prepare_out_dir(&h).unwrap_err();
        assert!(
            err.starts_with(&format!("{}: not empty", h.display())),
            "{err}"
        );
        assert!(h.join("raw/cruise.log").exists());
        std::fs::remove_dir_all(&h).unwrap();

        // A file: refused.
        let f = scratch("file");
        std::fs::write(&f, "x").unwrap();
        assert!(prepare_out_dir(&f).is_err());
        std::fs::remove_file(&f).unwrap();
    }
}
