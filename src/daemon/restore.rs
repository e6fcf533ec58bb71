//! The engine at start-up: restored from the state of the last run when that state is good, and
//! the start-up line that says, in degrees, what was restored and what becomes of it.

use super::clock::Clock;
use super::state;
use crate::config::Config;
use crate::engine::Engine;
use tracing::info;

/// The engine, with the state of the last run if it is good; a state it refuses (or panics on)
/// is set aside, and the engine starts afresh.
pub(super) fn restored_engine(cfg: &Config, clock: &dyn Clock) -> Engine {
    let fresh = || Engine::new(&cfg.engine_params());
    let mut engine = fresh();
    let Some(s) = state::load(&cfg.state.path, cfg.state.max_age.0, clock.utc()) else {
        return engine;
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| engine.restore(&s))) {
        Ok(Ok(())) => {
            info!(
                path = %cfg.state.path.display(),
                saved_at = %crate::time::iso_string(s.saved_at),
                "{}",
                restored_words(cfg, &s, clock.utc())
            );
            engine
        }
        Ok(Err(e)) => {
            state::set_aside(
                &cfg.state.path,
                clock.utc(),
                &format!("refused by the engine: {e}"),
            );
            fresh()
        }
        Err(_) => {
            state::set_aside(
                &cfg.state.path,
                clock.utc(),
                "the engine panicked restoring it",
            );
            fresh()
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
