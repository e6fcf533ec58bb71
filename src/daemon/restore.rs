//! The engine at start-up: restored from the state of the last run when that state is good, and
//! the start-up line that says, in degrees, what was restored and what becomes of it.

use super::clock::Clock;
use super::state;
use crate::config::Config;
use crate::engine::{Engine, Fleet, FleetParams, Params};
use std::path::{Path, PathBuf};
use tracing::info;

/// Where the engine pairing gyro `g` with receiver `r` keeps its state: `[state] path` for the
/// primary pair (so a ship with one gyro and one receiver keeps today's file), and beside it
/// `<stem>-<gyro>-<receiver>.<ext>` for the others.
pub fn state_path(cfg: &Config, p: &FleetParams, g: usize, r: usize) -> PathBuf {
    pair_state_path(&cfg.state.path, p, g, r)
}

/// [`state_path`] with `base` for the primary pair's file: what `replay --state FILE` reads.
pub fn pair_state_path(base: &Path, p: &FleetParams, g: usize, r: usize) -> PathBuf {
    if (g, r) == (0, 0) {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map_or("state".into(), |s| s.to_string_lossy().into_owned());
    let name = match base.extension() {
        Some(e) => format!(
            "{stem}-{}-{}.{}",
            p.gyros[g].name,
            p.receivers[r].name,
            e.to_string_lossy()
        ),
        None => format!("{stem}-{}-{}", p.gyros[g].name, p.receivers[r].name),
    };
    base.with_file_name(name)
}

/// The fleet, each engine with the state of the last run if it is good; a state an engine
/// refuses (or panics on) is set aside, and that engine starts afresh.
pub(super) fn restored_fleet(cfg: &Config, p: &FleetParams, clock: &dyn Clock) -> Fleet {
    let mut fleet = Fleet::new(p);
    let several = fleet.gyros() * fleet.receivers() > 1;
    for g in 0..fleet.gyros() {
        for r in 0..fleet.receivers() {
            let path = state_path(cfg, p, g, r);
            let which = if several {
                format!("{}/{}: ", p.gyros[g].name, p.receivers[r].name)
            } else {
                String::new()
            };
            if let Some(e) = restored_engine(cfg, &path, &p.engine_params(g, r), clock, &which) {
                *fleet.engine_mut(g, r) = e;
            }
        }
    }
    fleet
}

/// The engine of `params`, restored from the state at `path` if it is good; `None`: no good
/// state there, the fresh engine stands.
fn restored_engine(
    cfg: &Config,
    path: &Path,
    params: &Params,
    clock: &dyn Clock,
    which: &str,
) -> Option<Engine> {
    let mut engine = Engine::new(params);
    let s = state::load(path, cfg.state.max_age.0, clock.utc())?;
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| engine.restore(&s))) {
        Ok(Ok(())) => {
            info!(
                path = %path.display(),
                saved_at = %crate::time::iso_string(s.saved_at),
                "{which}{}",
                restored_words(cfg, &s, clock.utc())
            );
            Some(engine)
        }
        Ok(Err(e)) => {
            state::set_aside(path, clock.utc(), &format!("refused by the engine: {e}"));
            None
        }
        Err(_) => {
            state::set_aside(path, clock.utc(), "the engine panicked restoring it");
            None
        }
    }
}

/// The start-up line for a restored state: the correction and the model as the file holds
/// them, in degrees, and what the engine will do with them.
pub(super) fn restored_words(
    cfg: &Config,
    s: &crate::engine::EngineState,
    now: crate::time::Micros,
) -> String {
    let mut w = String::from("state restored: ");
    match &s.anchor {
        Some(a) => {
            w += &format!(
                "correction {:+.3}° ± {:.3}° (from {} at {})",
                a.correction,
                a.gps_sigma,
                a.source.as_str(),
                crate::time::iso_string(a.gps_time)
            );
        }
        None => w += "no correction saved",
    }
    match &s.model {
        Some(m) => {
            w += &format!(
                ", model {} Θm {:+.3}° Θi {:+.3}°",
                m.form.as_str(),
                m.theta_m,
                m.theta_i
            )
        }
        None => w += ", model none yet",
    }
    match (s.lag_s, cfg.correction.lag) {
        (Some(l), crate::config::Lag::Auto) => w += &format!(", lag {l:.3} s"),
        (Some(_), _) => w += ", saved lag not used (lag fixed by the configuration)",
        (None, _) => {}
    }
    // A calibration an earlier version saved is not this one's layout: it starts again.
    if s.sigma_calibration.is_some_and(|c| c.gaps() == 0) {
        w += ", the uncertainty's calibration is an earlier version's: relearnt from the gaps";
    }
    // The engine takes the state as a whole, but a daemon that was down longer than
    // `restart_gap` may find a gyro that restarted (a ship-wide power cut): then, at the first
    // gyro heading, it treats the model as not known until refitted.
    let down = now.saturating_sub(s.saved_at);
    let gap = cfg.correction.restart_gap.0;
    if down >= gap.as_micros() as i64 {
        w += &format!(
            "; down {:.0} min, longer than correction.restart_gap ({} s): the saved model is \
             not used until refitted (the gyro may have restarted); the correction is held \
             until GPS is back",
            down as f64 / 6e7,
            gap.as_secs()
        );
    } else if s.anchor.is_some() {
        w += "; used until GPS is back";
    }
    w
}
