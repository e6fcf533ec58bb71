//! Shared helpers for the integration tests: sentences built with an independent checksum, and
//! a driver that feeds timed lines through the engine.
#![allow(dead_code)]

pub mod alloc;

use gyrofix::config::Config;
use gyrofix::engine::{Corrected, Engine, Input};
use gyrofix::time::Micros;

/// `$` + body + `*hh`, the checksum computed here, not by the crate under test.
pub fn nmea(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

pub fn hdt(talker: &str, h: f64) -> String {
    nmea(&format!("{talker}HDT,{h:.2},T"))
}

/// A good Ashtech attitude record.
pub fn att(h: f64) -> String {
    nmea(&format!(
        "PASHR,ATT,100000.0,{:.4},0.5000,-1.2000,0.0020,0.0150,0",
        gyrofix::angle::wrap360(h)
    ))
}

/// An Ashtech record with the reacquisition flag set.
pub fn att_bad(h: f64) -> String {
    nmea(&format!(
        "PASHR,ATT,100000.0,{h:.4},0.5000,-1.2000,0.0020,5.0000,1"
    ))
}

pub const S: Micros = 1_000_000;
/// 1992-11-29T00:00:00Z, the paper's day 334.
pub const DAY334: Micros = 722_995_200 * S;

pub struct Drive {
    pub engine: Engine,
    pub out: Vec<Corrected>,
}

impl Drive {
    pub fn new(cfg: &Config) -> Self {
        Drive {
            engine: Engine::new(&cfg.engine_params()),
            out: Vec::new(),
        }
    }

    pub fn gyro(&mut self, t: Micros, line: &str) -> Option<Corrected> {
        let c = self.engine.handle(t, Input::Gyro, line.as_bytes());
        if let Some(c) = c {
            self.out.push(c);
        }
        c
    }

    pub fn attitude(&mut self, t: Micros, line: &str) {
        assert!(self
            .engine
            .handle(t, Input::Attitude, line.as_bytes())
            .is_none());
    }

    pub fn last(&self) -> Corrected {
        *self.out.last().expect("a corrected heading")
    }
}

/// Runs a ship for `secs` seconds from `t0`: gyro at 10 Hz reading `true − correction(true)`
/// (so that GPS − gyro is `correction`), GPS at 2 Hz reading the true heading while `gps(t)` says
/// it is there.
pub fn sail(
    d: &mut Drive,
    t0: Micros,
    secs: f64,
    heading: &dyn Fn(f64) -> f64,
    correction: &dyn Fn(f64) -> f64,
    gps: &dyn Fn(f64) -> bool,
) -> Micros {
    let n = (secs * 10.0) as i64;
    for i in 0..n {
        let ts = i as f64 / 10.0;
        let t = t0 + i * S / 10;
        let truth = heading(ts);
        let g = gyrofix::angle::wrap360(truth - correction(truth));
        d.gyro(t, &hdt("HE", (g * 100.0).round() / 100.0));
        if i % 5 == 2 && gps(ts) {
            d.attitude(t + 30_000, &att(truth));
        }
    }
    t0 + n * S / 10
}

/// Runs `cmd` to the end and returns its output, failing the test with the command's stderr if
/// it did not succeed.
pub fn run_ok(cmd: &mut std::process::Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
