//! What the two engine test files share: the paper's day-334 curve, a fixed-lag configuration, a
//! minute of lines at 10 Hz.
#![allow(dead_code)]

use crate::common::*;
use gyrofix::config::{Config, Lag};
use gyrofix::engine::model::{ErrorModel, Form};

pub const CURVE334: ErrorModel = ErrorModel {
    form: Form::Cos,
    theta_m: -1.11,
    theta_i: -2.89,
};

pub fn fixed_lag_cfg() -> Config {
    let mut c = Config::default();
    c.correction.lag = Lag::Fixed(0.0);
    c
}

/// A minute from `DAY334`: the gyro line `gyro` ten times a second and, 30 ms after every fifth
/// one (sentence `i`), the attitude line `attitude(i)`: 600 gyro sentences, 120 records.
pub fn a_minute_at_10_hz(d: &mut Drive, gyro: &str, attitude: impl Fn(i64) -> String) {
    for i in 0..600i64 {
        let t = DAY334 + i * S / 10;
        d.gyro(t, gyro);
        if i % 5 == 2 {
            d.attitude(t + 30_000, &attitude(i));
        }
    }
}

/// A gyro whose correction (GPS − gyro) follows the model exactly.
pub fn err_of(m: ErrorModel) -> impl Fn(f64) -> f64 {
    move |h| m.value(h)
}
