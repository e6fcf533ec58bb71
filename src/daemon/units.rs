//! The configured gyros and attitude receivers as the daemon starts them: each one's name,
//! source, whether it is required, its silence timeout, and the fleet they make, in priority
//! order (the order in the file).

use crate::config::{Config, Source};
use crate::engine::FleetParams;
use std::time::Duration;

/// One input as the daemon starts it.
pub struct Unit {
    pub name: String,
    pub source: Option<Source>,
    pub required: bool,
    pub timeout: Duration,
}

/// The gyros, then the attitude receivers.
pub fn units(cfg: &Config) -> (Vec<Unit>, Vec<Unit>) {
    let [g, a] = cfg.sources();
    (
        vec![Unit {
            name: "gyro".into(),
            source: g,
            required: cfg.gyro.required,
            timeout: cfg.gyro.timeout.0,
        }],
        vec![Unit {
            name: "attitude".into(),
            source: a,
            required: cfg.attitude.required,
            timeout: cfg.attitude.timeout.0,
        }],
    )
}

/// The fleet the configuration describes.
pub fn fleet_params(cfg: &Config) -> FleetParams {
    let mut p = FleetParams::single(cfg.engine_params());
    p.stale_after = cfg.policy.stale_after.micros();
    p
}
