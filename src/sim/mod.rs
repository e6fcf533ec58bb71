//! A deterministic simulated ship: the lines the gyro and the GPS attitude receiver send, exactly
//! as the daemon would log them, with the truth beside every gyro line.
//!
//! Pure: no clock, no files, no global state; a seed fixes everything. Streaming: [`Simulator`] is
//! an iterator of [`SimEvent`]s in non-decreasing time order whose state has a fixed size (the
//! ship keeps two plan segments, the coverage process one day's deck in a fixed array, each
//! instrument a few numbers, and at most four lines wait to be handed out), so a 30-day run takes
//! the memory of a one-hour run.
//!
//! The pieces, one module each:
//! - [`ship`]: legs and eased turns, autopilot wander, wave yaw, speed, position;
//! - [`gyro`]: the paper's heading-dependent error (Table 2), drift with latitude (Fig. 3) and time
//!   (Fig. 2), diurnal term, first-order lag, 0.1° quantisation, the power cut;
//! - [`gps`]: the attitude receiver (0.05° noise, latency, three formats, GGA and VTG);
//! - [`outages`]: its coverage at 68°S (29 gaps over a minute a day, 6 over ten, 43 % good
//!   15-minute intervals); [`coverage`] measures the same figures from records;
//! - [`faults`]: damaged lines, wild headings, stray flags;
//! - [`score`]: raw and corrected heading errors against the truth.

pub mod coverage;
pub mod faults;
#[cfg(test)]
mod golden;
pub mod gps;
pub mod gyro;
pub mod nmea;
pub mod outages;
mod rng;
pub mod score;
pub mod ship;

use crate::angle::wrap180;
use crate::engine::Input;
use crate::time::{days_from_civil, Micros, MICROS_PER_DAY, MICROS_PER_SEC};
use std::fmt;
use std::str::FromStr;

use faults::Faults;
use gps::Receiver;
use gyro::Gyro;
use outages::{GpsState, Outages};
use ship::Ship;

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
    /// Latency of the attitude records, seconds (default 0.2).
    pub attitude_latency_s: f64,
    /// Largest turn rate of a manoeuvre, degrees per second (default 1.0); turns use 70–100 % of it.
    pub max_turn_rate: f64,
    /// The gyro's internal resolution, degrees (default 0.1, as the paper's; 0.01 for a modern one).
    pub gyro_resolution: f64,
    /// How long the gyro is without power in the `powerfail` scenario, minutes (default 15).
    pub power_cut_minutes: f64,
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
            attitude_latency_s: 0.2,
            max_turn_rate: 1.0,
            gyro_resolution: 0.1,
            power_cut_minutes: 15.0,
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
        Ok(())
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

/// What really happened at a gyro sentence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    pub t: Micros,
    /// True heading at `t` (wave yaw included), degrees in [0, 360).
    pub true_heading: f64,
    /// The gyro's heading as printed (after the 0.1° or 0.01° quantisation).
    pub gyro_heading: f64,
    /// `wrap180(true_heading − gyro_heading)`: what a perfect correction adds to the gyro.
    pub true_correction: f64,
    /// The attitude receiver is in a good period (ambiguities fixed, records flowing). Individual
    /// wild or damaged records inside a good period do not change it.
    pub gps_available: bool,
    /// Speed over ground, knots.
    pub speed_kn: f64,
    /// Degrees, north positive (the box is near −67).
    pub latitude: f64,
}

/// One line from one instrument.
#[derive(Clone, Debug, PartialEq)]
pub struct SimEvent {
    /// Arrival time of the line's last byte: the time the daemon would stamp it with.
    pub t: Micros,
    pub input: Input,
    /// The sentence without CR LF, exactly as the instrument sends it (damaged lines included).
    pub line: String,
    /// `Some` for every gyro line, `None` for attitude-line sentences. A gyro line damaged by a
    /// fault (1 in 20 000 with faults on) still carries the truth of what the gyro meant to send.
    pub truth: Option<Truth>,
}

/// The simulated ship and its instruments; an iterator of events in time order.
#[derive(Debug)]
pub struct Simulator {
    cfg: SimConfig,
    end: Micros,
    ship: Ship,
    gyro: Gyro,
    receiver: Receiver,
    outages: Outages,
    faults: Faults,
    /// Lines of the current attitude epoch not yet handed out, in order.
    pending: gps::Burst,
    next_pending: usize,
    /// The merged stream's latest time: nothing before it is handed out.
    last_t: Micros,
}

impl Simulator {
    pub fn new(cfg: SimConfig) -> Result<Simulator, String> {
        cfg.validate()?;
        Ok(Simulator {
            end: cfg.end(),
            ship: Ship::new(&cfg),
            gyro: Gyro::new(&cfg),
            receiver: Receiver::new(&cfg),
            outages: Outages::new(cfg.seed, cfg.start, cfg.power_cut()),
            faults: Faults::new(cfg.seed, cfg.faults),
            pending: gps::Burst::default(),
            next_pending: 0,
            last_t: cfg.start,
            cfg,
        })
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The gyro's error model (curve, latitude, drift and diurnal terms), to compare fits with.
    pub fn gyro_model(&self) -> &gyro::GyroModel {
        &self.gyro.model
    }

    /// The largest |d heading / dt| the true heading can show, degrees per second: the configured
    /// manoeuvring limit plus the largest rates of autopilot wander and wave yaw.
    pub fn heading_rate_bound(&self) -> f64 {
        self.ship.heading_rate_bound()
    }

    /// The largest rate wave yaw and autopilot wander add to a manoeuvre, degrees per second.
    pub fn yaw_rate_bound(&self) -> f64 {
        self.ship.yaw_rate_bound()
    }

    fn secs(&self, t: Micros) -> f64 {
        (t - self.cfg.start) as f64 / 1e6
    }

    fn gyro_event(&mut self, t: Micros) -> SimEvent {
        self.gyro.advance();
        let s = self.ship.state(self.secs(t));
        let r = self.gyro.read(t, s.heading, s.latitude);
        let (state, _) = self.outages.at(t);
        let truth = Truth {
            t,
            true_heading: s.heading,
            gyro_heading: r.printed,
            true_correction: wrap180(s.heading - r.printed),
            gps_available: state == GpsState::Good,
            speed_kn: s.speed_kn,
            latitude: s.latitude,
        };
        let mut line = gyro::hdt_line(&r);
        self.faults.mangle(&mut line, true);
        SimEvent {
            t,
            input: Input::Gyro,
            line,
            truth: Some(truth),
        }
    }

    fn take_pending(&mut self) -> Option<(Micros, String)> {
        while self.next_pending < self.pending.lines.len() {
            let i = self.next_pending;
            self.next_pending += 1;
            if let Some(p) = self.pending.lines[i].take() {
                return Some(p);
            }
        }
        None
    }

    fn peek_pending(&self) -> Option<Micros> {
        self.pending.lines[self.next_pending.min(self.pending.lines.len())..]
            .iter()
            .flatten()
            .map(|p| p.0)
            .next()
    }
}

impl Iterator for Simulator {
    type Item = SimEvent;

    fn next(&mut self) -> Option<SimEvent> {
        loop {
            let tg = self.gyro.next_time();
            // The attitude line: what is waiting, else the arrival of the next epoch.
            let (ta, waiting) = match self.peek_pending() {
                Some(t) => (t, true),
                None => (self.receiver.next_arrival(), false),
            };
            let t = tg.min(ta).max(self.last_t);
            if t >= self.end {
                return None;
            }
            if tg <= ta {
                self.last_t = t;
                return Some(self.gyro_event(tg.max(self.last_t)));
            }
            if waiting {
                let (tl, line) = self.take_pending()?;
                let tl = tl.max(self.last_t);
                self.last_t = tl;
                return Some(SimEvent {
                    t: tl,
                    input: Input::Attitude,
                    line,
                    truth: None,
                });
            }
            // Build the next epoch's lines from the ship at the measurement epoch.
            let epoch = self.receiver.next_epoch();
            let ship = self.ship.state(self.secs(epoch));
            let (state, empty) = self.outages.at(epoch);
            self.pending = self.receiver.burst(&ship, state, empty, &mut self.faults);
            self.next_pending = 0;
        }
    }
}

/// Once the run's end is reached, `next` keeps returning `None`.
impl std::iter::FusedIterator for Simulator {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Scenario::ALL {
            assert_eq!(s.name().parse::<Scenario>().unwrap(), s);
            assert_eq!(s.to_string().to_uppercase().parse::<Scenario>().unwrap(), s);
        }
        for a in AttitudeKind::ALL {
            assert_eq!(a.name().parse::<AttitudeKind>().unwrap(), a);
        }
        assert_eq!(
            "POS-MV".parse::<AttitudeKind>().unwrap(),
            AttitudeKind::PosMv
        );
        assert!("grid".parse::<Scenario>().is_err());
    }

    #[test]
    fn default_start_is_the_papers_day_334() {
        assert_eq!(
            PAPER_DAY_334,
            days_from_civil(1992, 11, 29) * MICROS_PER_DAY
        );
        assert_eq!(crate::time::day_of_year(PAPER_DAY_334), 334);
        let cut = SimConfig {
            scenario: Scenario::Powerfail,
            ..SimConfig::default()
        }
        .power_cut()
        .unwrap();
        assert_eq!(
            crate::time::iso_string(cut.0),
            "1992-11-29T16:00:00.000000Z"
        );
        assert_eq!(cut.1 - cut.0, 15 * 60 * MICROS_PER_SEC);
        assert_eq!(SimConfig::default().power_cut(), None);
    }

    #[test]
    fn bad_configurations_are_refused() {
        for c in [
            SimConfig {
                gyro_hz: 0.0,
                ..SimConfig::default()
            },
            SimConfig {
                attitude_hz: f64::NAN,
                ..SimConfig::default()
            },
            SimConfig {
                hours: -1.0,
                ..SimConfig::default()
            },
            SimConfig {
                gyro_lag_s: -0.1,
                ..SimConfig::default()
            },
            SimConfig {
                start: 0,
                ..SimConfig::default()
            },
        ] {
            assert!(Simulator::new(c).is_err(), "{c:?}");
        }
    }

    #[test]
    fn an_hour_in_order_with_truth_on_every_gyro_line() {
        let sim = Simulator::new(SimConfig {
            hours: 1.0,
            ..SimConfig::default()
        })
        .unwrap();
        let mut last = 0;
        let (mut gyro, mut att) = (0, 0);
        for ev in sim {
            assert!(ev.t >= last);
            last = ev.t;
            match ev.input {
                Input::Gyro => {
                    gyro += 1;
                    assert!(ev.truth.is_some());
                }
                Input::Attitude => {
                    att += 1;
                    assert!(ev.truth.is_none());
                }
            }
        }
        assert!((17_990..=18_000).contains(&gyro), "{gyro}");
        assert!(att > 3600 * 2, "{att}");
        let mut sim = Simulator::new(SimConfig {
            hours: 0.001,
            ..SimConfig::default()
        })
        .unwrap();
        // 3.6 s: 18 gyro lines, 7 records, 4 × GGA + VTG.
        assert_eq!(sim.by_ref().count(), 33);
        assert!(sim.next().is_none());
    }
}
