//! The configured gyros and attitude receivers as the daemon starts them: each one's name,
//! source, whether it is required and its silence timeout, in priority order (the order in the
//! file; see docs/sensors.md).

use crate::config::{Config, Source};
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
    let gyros = cfg
        .gyro
        .iter()
        .zip(cfg.gyro_sources())
        .map(|(g, source)| Unit {
            name: g.name.clone(),
            source,
            required: g.required,
            timeout: g.timeout.0,
        })
        .collect();
    let attitudes = cfg
        .attitude
        .iter()
        .zip(cfg.attitude_sources())
        .map(|(a, source)| Unit {
            name: a.name.clone(),
            source,
            required: a.required,
            timeout: a.timeout.0,
        })
        .collect();
    (gyros, attitudes)
}
