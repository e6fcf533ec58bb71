//! A deterministic simulated ship: the lines the gyro and the GPS attitude receiver send, exactly
//! as the daemon would log them, with the truth beside every gyro line.
//!
//! A ship may carry a second gyro and a second receiver (`SimConfig::gyros`, `receivers`; issue
//! 27), to exercise `engine::fleet`: each event says which unit of its kind sent it
//! ([`SimEvent::unit`], 0 the primary) and every gyro line carries its own gyro's truth. The
//! second units run in a `lane` of their own, so the primary's lines are byte for byte those of
//! a one-gyro, one-receiver ship; the primary gyro can fail for a while (`gyro_fail`).
//!
//! Pure: no clock, no files, no global state; a seed fixes everything. Streaming: [`Simulator`] is
//! an iterator of [`SimEvent`]s in non-decreasing time order whose state has a fixed size (the
//! ship keeps two plan segments, the coverage process one day's deck in a fixed array, each
//! instrument a few numbers, and at most four lines per receiver wait to be handed out), so a 30-day run takes
//! the memory of a one-hour run.
//!
//! The pieces, one module each:
//! - `config`: the scenarios, the attitude formats, [`SimConfig`] and its checks;
//! - `lane`: a gyro and a receiver on their copy of the ship, merged in time order;
//! - [`ship`]: legs and eased turns, autopilot wander, wave yaw, speed, position;
//! - [`gyro`]: the paper's heading-dependent error (Table 2), drift with latitude (Fig. 3) and time
//!   (Fig. 2), diurnal term, pure delay and first-order lag, the error's settling after turns,
//!   0.1° quantisation, the power cut; the second gyro;
//! - [`gps`]: the attitude receiver (0.05° noise, latency, three formats, GGA and VTG), and the
//!   second one's +0.84° antenna offset;
//! - [`outages`]: its coverage at 68°S (29 gaps over a minute a day, 6 over ten, 43 % good
//!   15-minute intervals); [`coverage`] measures the same figures from records;
//! - [`faults`]: damaged lines, wild headings, stray flags;
//! - [`score`]: raw and corrected heading errors against the truth.

mod config;
pub mod coverage;
pub mod faults;
#[cfg(test)]
mod golden;
pub mod gps;
pub mod gyro;
mod lane;
pub mod nmea;
pub mod outages;
mod rng;
pub mod score;
pub mod ship;
#[cfg(test)]
mod two_units;

use crate::engine::Input;
use crate::time::Micros;
#[cfg(test)]
use crate::time::{days_from_civil, MICROS_PER_DAY, MICROS_PER_SEC};
use lane::Lane;

pub use config::{AttitudeKind, Scenario, SimConfig, MAX_UNITS, PAPER_DAY_334, POWER_CUT_UTC_S};

/// What really happened at a gyro sentence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    pub t: Micros,
    /// True heading at `t` (wave yaw included), degrees in [0, 360).
    pub true_heading: f64,
    /// This gyro's heading as printed (after the 0.1° or 0.01° quantisation).
    pub gyro_heading: f64,
    /// `wrap180(true_heading − gyro_heading)`: what a perfect correction adds to the gyro.
    pub true_correction: f64,
    /// An attitude receiver (any of them, with two) is in a good period (ambiguities fixed,
    /// records flowing). Individual wild or damaged records inside a good period do not change it.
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
    /// Which instrument of its kind sent it: 0 the primary (gyro.log, attitude.log), 1 the second
    /// (gyro2.log, attitude2.log). Priority is index order, as in `engine::fleet`.
    pub unit: usize,
    /// The sentence without CR LF, exactly as the instrument sends it (damaged lines included).
    pub line: String,
    /// `Some` for every gyro line, `None` for attitude-line sentences: the truth of the gyro that
    /// sent it (its own heading and correction). A gyro line damaged by a fault (1 in 20 000 with
    /// faults on) still carries the truth of what the gyro meant to send.
    pub truth: Option<Truth>,
}

/// The simulated ship and its instruments; an iterator of events in time order.
#[derive(Debug)]
pub struct Simulator {
    cfg: SimConfig,
    /// Lane 0 (the primary gyro and receiver), and lane 1 (the second ones) if there are any.
    lanes: Vec<Lane>,
    /// Each lane's next event, once asked for (with two lanes).
    heads: [Option<SimEvent>; MAX_UNITS],
    /// Lanes that have ended.
    done: [bool; MAX_UNITS],
}

impl Simulator {
    pub fn new(cfg: SimConfig) -> Result<Simulator, String> {
        cfg.validate()?;
        let lanes = (0..cfg.gyros.max(cfg.receivers))
            .map(|u| Lane::new(&cfg, u))
            .collect();
        Ok(Simulator {
            lanes,
            heads: Default::default(),
            done: [false; MAX_UNITS],
            cfg,
        })
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The primary gyro's error model (curve, latitude, drift and diurnal terms), to compare fits
    /// with.
    pub fn gyro_model(&self) -> &gyro::GyroModel {
        self.lanes[0]
            .gyro_model()
            .expect("lane 0 always has a gyro")
    }

    /// Gyro `unit`'s error model, if there is such a gyro.
    pub fn gyro_model_of(&self, unit: usize) -> Option<&gyro::GyroModel> {
        self.lanes.get(unit)?.gyro_model()
    }

    /// The largest |d heading / dt| the true heading can show, degrees per second: the configured
    /// manoeuvring limit plus the largest rates of autopilot wander and wave yaw.
    pub fn heading_rate_bound(&self) -> f64 {
        self.lanes[0].ship.heading_rate_bound()
    }

    /// The largest rate wave yaw and autopilot wander add to a manoeuvre, degrees per second.
    pub fn yaw_rate_bound(&self) -> f64 {
        self.lanes[0].ship.yaw_rate_bound()
    }
}

impl Iterator for Simulator {
    type Item = SimEvent;

    fn next(&mut self) -> Option<SimEvent> {
        if self.lanes.len() == 1 {
            return self.lanes[0].next();
        }
        for (i, lane) in self.lanes.iter_mut().enumerate() {
            if self.heads[i].is_none() && !self.done[i] {
                self.heads[i] = lane.next();
                self.done[i] = self.heads[i].is_none();
            }
        }
        // The earliest; on a tie the lower lane (the primary) first.
        let (mut best, mut best_t) = (None, Micros::MAX);
        for (i, h) in self.heads.iter().enumerate() {
            if let Some(ev) = h {
                if best.is_none() || ev.t < best_t {
                    best = Some(i);
                    best_t = ev.t;
                }
            }
        }
        self.heads[best?].take()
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
            SimConfig {
                gyro_delay_s: -0.1,
                ..SimConfig::default()
            },
            SimConfig {
                gyro_settle_s: f64::NAN,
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
