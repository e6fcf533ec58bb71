//! One lane of instruments: a gyro and an attitude receiver (either may be absent in the second
//! lane) on their own copy of the ship, with their own faults and pending lines, merged into one
//! stream in time order. Lane 0 holds the primary gyro and receiver and is exactly the simulator
//! of one gyro and one receiver; lane 1 holds the second gyro and the second receiver.
//!
//! Why lanes: everything an instrument's lines depend on (the ship's integrated position, the
//! faults generator, the coverage process, the order in which they are asked) lives in its
//! lane, so lane 0's lines are the same, byte for byte, whether or not lane 1 exists. The only
//! thing a lane reads about the other receiver is its coverage, for `Truth::gps_available`,
//! from a copy of that receiver's [`Outages`] of its own.

use super::faults::Faults;
use super::gps::{self, Receiver};
use super::gyro::{Gyro, GyroModel};
use super::outages::{GpsState, Outages};
use super::ship::Ship;
use super::{SimConfig, SimEvent, Truth};
use crate::angle::wrap180;
use crate::engine::Input;
use crate::time::Micros;

#[derive(Debug)]
pub(crate) struct Lane {
    /// Unit index of this lane's gyro and receiver within their kinds.
    unit: usize,
    start: Micros,
    end: Micros,
    pub ship: Ship,
    gyro: Option<Gyro>,
    receiver: Option<Receiver>,
    /// The coverage of every receiver on board, by unit: this lane's receiver uses its own, and
    /// the gyro's truth asks all of them.
    coverage: Vec<Outages>,
    faults: Faults,
    /// Lines of the current attitude epoch not yet handed out, in order.
    pending: gps::Burst,
    next_pending: usize,
    /// The lane's latest time: nothing before it is handed out.
    last_t: Micros,
}

impl Lane {
    /// Lane `unit` of a configuration that has been validated.
    pub fn new(cfg: &SimConfig, unit: usize) -> Lane {
        Lane {
            unit,
            start: cfg.start,
            end: cfg.end(),
            ship: Ship::new(cfg),
            gyro: (unit < cfg.gyros).then(|| Gyro::unit(cfg, unit)),
            receiver: (unit < cfg.receivers).then(|| Receiver::unit(cfg, unit)),
            coverage: (0..cfg.receivers)
                .map(|r| Outages::for_unit(cfg.seed, r, cfg.start, cfg.power_cut()))
                .collect(),
            faults: Faults::for_unit(cfg.seed, unit, cfg.faults),
            pending: gps::Burst::default(),
            next_pending: 0,
            last_t: cfg.start,
        }
    }

    pub fn gyro_model(&self) -> Option<&GyroModel> {
        self.gyro.as_ref().map(|g| &g.model)
    }

    fn secs(&self, t: Micros) -> f64 {
        (t - self.start) as f64 / 1e6
    }

    fn gyro_event(&mut self, t: Micros) -> Option<SimEvent> {
        let secs = self.secs(t);
        let gyro = self.gyro.as_mut()?;
        gyro.advance();
        let s = self.ship.state(secs);
        // With a delay the gyro asks for an earlier heading (closed form, a few seconds back).
        let (ship, start) = (&mut self.ship, self.start);
        let heading_at = |u: Micros| {
            if u == t {
                s.heading
            } else {
                ship.heading((u - start) as f64 / 1e6)
            }
        };
        let r = gyro.read(t, heading_at, s.latitude);
        // Asks every receiver's coverage, so that each moves on as it did with one receiver.
        let mut gps_available = false;
        for o in self.coverage.iter_mut() {
            gps_available |= o.at(t).0 == GpsState::Good;
        }
        let truth = Truth {
            t,
            true_heading: s.heading,
            gyro_heading: r.printed,
            true_correction: wrap180(s.heading - r.printed),
            gps_available,
            speed_kn: s.speed_kn,
            latitude: s.latitude,
        };
        let mut line = super::gyro::hdt_line(&r);
        self.faults.mangle(&mut line, true);
        Some(SimEvent {
            t,
            input: Input::Gyro,
            unit: self.unit,
            line,
            truth: Some(truth),
        })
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

impl Iterator for Lane {
    type Item = SimEvent;

    fn next(&mut self) -> Option<SimEvent> {
        loop {
            let tg = self.gyro.as_mut().map_or(Micros::MAX, |g| g.next_time());
            // The attitude line: what is waiting, else the arrival of the next epoch.
            let (ta, waiting) = match (self.peek_pending(), self.receiver.as_mut()) {
                (Some(t), _) => (t, true),
                (None, Some(r)) => (r.next_arrival(), false),
                (None, None) => (Micros::MAX, false),
            };
            let t = tg.min(ta).max(self.last_t);
            if t >= self.end {
                return None;
            }
            if tg <= ta {
                self.last_t = t;
                return self.gyro_event(tg.max(self.last_t));
            }
            if waiting {
                let (tl, line) = self.take_pending()?;
                let tl = tl.max(self.last_t);
                self.last_t = tl;
                return Some(SimEvent {
                    t: tl,
                    input: Input::Attitude,
                    unit: self.unit,
                    line,
                    truth: None,
                });
            }
            // Build the next epoch's lines from the ship at the measurement epoch.
            let epoch = self.receiver.as_mut()?.next_epoch();
            let ship = self.ship.state(self.secs(epoch));
            let receiver = self.receiver.as_mut()?;
            let (state, empty) = self.coverage[self.unit].at(epoch);
            self.pending = receiver.burst(&ship, state, empty, &mut self.faults);
            self.next_pending = 0;
        }
    }
}
