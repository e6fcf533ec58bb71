//! What to simulate: the scenario, the attitude format, and [`SimConfig`] with its checks and
//! the windows derived from it (the power cut, the primary gyro's failure).

use crate::time::{days_from_civil, Micros, MICROS_PER_DAY, MICROS_PER_SEC};
use std::fmt;
use std::str::FromStr;

/// What the simulated ship does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scenario {
    /// The paper's Bellingshausen Sea grid near 67°S: north–south legs about 60 km long and 15 km
    /// apart joined by short east legs (courses 180°, 090°, 000°, 090°, ... with 90° turns).
    Box,
    /// Drake Passage: steady 165° at about 8 kn from 52°S to 61°S over three days.
    Drake,
    /// The box, with the gyro's power cut at 16:00 UTC on the first day (the paper's day 334)
    /// and its error curve changed from the cosine to the sine form after it.
    Powerfail,
    /// Moored at Stanley (52°S) heading about 270°, as for the paper's Fig. 2.
    Stationary,
}

impl Scenario {
    pub const ALL: [Scenario; 4] = [
        Scenario::Box,
        Scenario::Drake,
        Scenario::Powerfail,
        Scenario::Stationary,
    ];

    pub fn name(&self) -> &'static str {
        match self {
            Scenario::Box => "box",
            Scenario::Drake => "drake",
            Scenario::Powerfail => "powerfail",
            Scenario::Stationary => "stationary",
        }
    }
}

impl FromStr for Scenario {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Scenario::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| format!("unknown scenario {s:?} (box, drake, powerfail, stationary)"))
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which attitude sentences the simulated receiver sends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum AttitudeKind {
    /// `$PASHR,ATT,tow,heading,pitch,roll,mrms,brms,flag` (Ashtech 3DF, as in the paper).
    #[default]
    Ashtech,
    /// `$PASHR,hhmmss.sss,heading,T,roll,pitch,heave,roll_sd,pitch_sd,heading_sd,aiding,imu`.
    PosMv,
    /// `$PSXN,20,horiz,height,heading_q,rp_q` then `$PSXN,23,roll,pitch,heading,heave`.
    Seapath,
}

impl AttitudeKind {
    pub const ALL: [AttitudeKind; 3] = [
        AttitudeKind::Ashtech,
        AttitudeKind::PosMv,
        AttitudeKind::Seapath,
    ];

    pub fn name(&self) -> &'static str {
        match self {
            AttitudeKind::Ashtech => "ashtech",
            AttitudeKind::PosMv => "posmv",
            AttitudeKind::Seapath => "seapath",
        }
    }
}

impl FromStr for AttitudeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let k: String = s
            .trim()
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .collect();
        AttitudeKind::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(&k))
            .ok_or_else(|| format!("unknown attitude format {s:?} (ashtech, posmv, seapath)"))
    }
}

impl fmt::Display for AttitudeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Gyros (and receivers) the simulator can put on one ship.
pub const MAX_UNITS: usize = 2;

/// 1992-11-29T00:00:00Z, the start of the paper's day 334.
pub const PAPER_DAY_334: Micros = (8368 * 86_400) * MICROS_PER_SEC;
/// When the power fails in the `powerfail` scenario: 16:00 UTC.
pub const POWER_CUT_UTC_S: i64 = 16 * 3600;

/// What to simulate. `SimConfig { scenario: Scenario::Drake, hours: 72.0, ..Default::default() }`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    pub scenario: Scenario,
    /// Length of the run, hours of ship time.
    pub hours: f64,
    pub seed: u64,
    /// Gyro sentences per second (default 5).
    pub gyro_hz: f64,
    /// Attitude records per second (default 2); GGA and VTG come once a second regardless.
    pub attitude_hz: f64,
    pub attitude_format: AttitudeKind,
    /// UTC time of the start (default 1992-11-29T00:00:00Z, the paper's day 334).
    pub start: Micros,
    /// Bad records and damaged lines (default on). Off: the receiver is silent instead of sending
    /// flagged or empty records, and every line is well formed with a valid checksum. The ship,
    /// the gyro and the GPS coverage (`Truth::gps_available`) are the same either way.
    pub faults: bool,
    /// Time constant of the gyro's first-order response, seconds (default 0.8).
    pub gyro_lag_s: f64,
    /// The gyro's pure delay, seconds (default 0): its reading at t is the first-order-lagged
    /// heading of t − delay (a gyro's filtering and its serial output's buffering).
    pub gyro_delay_s: f64,
    /// Time constant with which the heading-dependent error settles after a course change,
    /// seconds (default 0: at once). The curve term relaxes towards `curve(gyro heading)`, as a
    /// real gyro's error takes minutes to reach its new value after a turn.
    pub gyro_settle_s: f64,
    /// Latency of the attitude records, seconds (default 0.2).
    pub attitude_latency_s: f64,
    /// Largest turn rate of a manoeuvre, degrees per second (default 1.0); turns use 70–100 % of it.
    pub max_turn_rate: f64,
    /// The gyro's internal resolution, degrees (default 0.1, as the paper's; 0.01 for a modern one).
    pub gyro_resolution: f64,
    /// How long the gyro is without power in the `powerfail` scenario, minutes (default 15).
    pub power_cut_minutes: f64,
    /// Gyrocompasses on board, 1 or 2 (default 1). The second follows its own error curve
    /// ([`super::gyro::SECOND_GYRO`]: a correction about 1° smaller) with its own noise, at the
    /// same rate and in the same sentence as the first.
    pub gyros: usize,
    /// Attitude receivers on board, 1 or 2 (default 1). The second reads the ship's heading plus
    /// [`super::gps::SECOND_ANTENNA_OFFSET`] (+0.84°, as R/V Palmer's two Seapaths on NBP1406),
    /// with its own noise and its own outages, in the same format and at the same rate.
    pub receivers: usize,
    /// `(start, duration)` in hours from the start of the run: the primary gyro (unit 0) fails
    /// and sends nothing from `start` for `duration` (default `None`). The others carry on.
    pub gyro_fail: Option<(f64, f64)>,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            scenario: Scenario::Box,
            hours: 24.0,
            seed: 1,
            gyro_hz: 5.0,
            attitude_hz: 2.0,
            attitude_format: AttitudeKind::Ashtech,
            start: PAPER_DAY_334,
            faults: true,
            gyro_lag_s: 0.8,
            gyro_delay_s: 0.0,
            gyro_settle_s: 0.0,
            attitude_latency_s: 0.2,
            max_turn_rate: 1.0,
            gyro_resolution: 0.1,
            power_cut_minutes: 15.0,
            gyros: 1,
            receivers: 1,
            gyro_fail: None,
        }
    }
}

impl SimConfig {
    /// Says what is wrong, if anything.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64, max: f64| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else {
                Err(format!("{name} must be in (0, {max}], not {v}"))
            }
        };
        if !(self.hours.is_finite() && self.hours >= 0.0 && self.hours <= 24.0 * 3660.0) {
            return Err(format!("hours must be in [0, 87840], not {}", self.hours));
        }
        pos("gyro_hz", self.gyro_hz, 100.0)?;
        pos("attitude_hz", self.attitude_hz, 50.0)?;
        pos("max_turn_rate", self.max_turn_rate, 10.0)?;
        pos("gyro_resolution", self.gyro_resolution, 1.0)?;
        pos("power_cut_minutes", self.power_cut_minutes, 24.0 * 60.0)?;
        if !(self.gyro_lag_s.is_finite() && (0.0..=10.0).contains(&self.gyro_lag_s)) {
            return Err(format!(
                "gyro_lag_s must be in [0, 10], not {}",
                self.gyro_lag_s
            ));
        }
        // The ship answers a few seconds back from the newest time asked (`Ship::state`).
        if !(self.gyro_delay_s.is_finite() && (0.0..=5.0).contains(&self.gyro_delay_s)) {
            return Err(format!(
                "gyro_delay_s must be in [0, 5], not {}",
                self.gyro_delay_s
            ));
        }
        if !(self.gyro_settle_s.is_finite() && (0.0..=86_400.0).contains(&self.gyro_settle_s)) {
            return Err(format!(
                "gyro_settle_s must be in [0, 86400] (a day), not {}",
                self.gyro_settle_s
            ));
        }
        if !(self.attitude_latency_s.is_finite() && (0.0..=5.0).contains(&self.attitude_latency_s))
        {
            return Err(format!(
                "attitude_latency_s must be in [0, 5], not {}",
                self.attitude_latency_s
            ));
        }
        // The time formats and the GPS week handle 1980..=9999.
        if self.start < days_from_civil(1980, 1, 6) * MICROS_PER_DAY
            || self.start > days_from_civil(9000, 1, 1) * MICROS_PER_DAY
        {
            return Err("start must be between 1980-01-06 and 9000-01-01".into());
        }
        for (name, n) in [("gyros", self.gyros), ("receivers", self.receivers)] {
            if !(1..=MAX_UNITS).contains(&n) {
                return Err(format!("{name} must be 1 or 2, not {n}"));
            }
        }
        if let Some((at, hours)) = self.gyro_fail {
            if !(at.is_finite() && at >= 0.0) {
                return Err(format!(
                    "gyro_fail must start at 0 h or later into the run, not {at} h"
                ));
            }
            if !(hours.is_finite() && hours > 0.0) {
                return Err(format!(
                    "gyro_fail must last a positive number of hours, not {hours}"
                ));
            }
            if at >= self.hours {
                return Err(format!(
                    "gyro_fail starts at {at} h, not before the end of the {} h run",
                    self.hours
                ));
            }
        }
        Ok(())
    }

    /// The primary gyro's failure `[off, on)`, if there is one.
    pub fn gyro_fail_window(&self) -> Option<(Micros, Micros)> {
        let us = |h: f64| (h * 3600.0 * 1e6).round() as Micros;
        self.gyro_fail
            .map(|(at, hours)| (self.start + us(at), self.start + us(at) + us(hours)))
    }

    /// End of the run.
    pub fn end(&self) -> Micros {
        self.start + (self.hours * 3600.0 * 1e6).round() as Micros
    }

    /// The power cut `[off, on)` of the `powerfail` scenario: 16:00 UTC of the first day (or of
    /// the next, if the run starts later than that).
    pub fn power_cut(&self) -> Option<(Micros, Micros)> {
        if self.scenario != Scenario::Powerfail {
            return None;
        }
        let mut off = self.start.div_euclid(MICROS_PER_DAY) * MICROS_PER_DAY
            + POWER_CUT_UTC_S * MICROS_PER_SEC;
        if off < self.start {
            off += MICROS_PER_DAY;
        }
        Some((
            off,
            off + (self.power_cut_minutes * 60.0 * 1e6).round() as Micros,
        ))
    }
}
