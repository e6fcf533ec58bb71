//! The ship: a course plan (legs joined by eased turns), autopilot wander, wave yaw, speed,
//! pitch, roll and heave, and the position integrated from speed and course.
//!
//! Heading, course and speed are closed-form functions of time within a plan segment, so any
//! instrument can ask for them at its own measurement time. The plan is generated one segment at
//! a time and only the current and the previous segment are kept; the position is integrated
//! forward as time advances. Memory is constant however long the run.

use super::rng::{Rng, Stream};
use super::{Scenario, SimConfig};
use crate::angle::wrap360;
use std::f64::consts::{PI, TAU};

/// Knots to metres per second.
pub const KNOT: f64 = 1852.0 / 3600.0;
const EARTH_RADIUS: f64 = 6_371_000.0;
/// Duration of each raised-cosine ramp of a turn's rate, seconds.
const TURN_RAMP_S: f64 = 30.0;

/// Where the ship is and how it moves at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShipState {
    /// True heading including wave yaw, degrees in [0, 360).
    pub heading: f64,
    /// Heading without wave yaw (the plan's course plus autopilot wander): the track direction.
    pub course: f64,
    /// Turn rate of the plan alone (the manoeuvre), degrees per second, signed (+ clockwise).
    pub turn_rate: f64,
    /// Speed over ground, knots.
    pub speed_kn: f64,
    /// Degrees, north positive.
    pub latitude: f64,
    /// Degrees, east positive.
    pub longitude: f64,
    /// Degrees, bow up positive.
    pub pitch: f64,
    /// Degrees, starboard down positive.
    pub roll: f64,
    /// Metres, up positive.
    pub heave: f64,
}

/// One piece of the plan: a straight leg (`turn == 0`) or an eased turn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Segment {
    /// Start and end, seconds since the start of the run (`t1` may be infinite).
    pub t0: f64,
    pub t1: f64,
    /// Course at `t0`.
    pub h0: f64,
    /// Signed course change over the segment.
    pub turn: f64,
    /// Peak turn rate (magnitude), degrees per second.
    pub rate: f64,
    /// Speeds at `t0` and `t1`, knots (eased in between).
    pub v0: f64,
    pub v1: f64,
}

impl Segment {
    fn leg(t0: f64, dur: f64, course: f64, speed: f64) -> Segment {
        Segment {
            t0,
            t1: t0 + dur,
            h0: course,
            turn: 0.0,
            rate: 0.0,
            v0: speed,
            v1: speed,
        }
    }

    /// A turn by `turn` degrees at a peak rate of at most `rate`: the rate rises and falls on
    /// raised-cosine ramps of [`TURN_RAMP_S`] (so the heading eases in and out), held between.
    fn turn(t0: f64, h0: f64, turn: f64, rate: f64, v0: f64, v1: f64) -> Segment {
        let d = turn.abs();
        // Too small a turn for the full rate: reach a lower peak on the same ramps.
        let rate = rate.min(d / TURN_RAMP_S).max(1e-9);
        let dur = TURN_RAMP_S + d / rate;
        Segment {
            t0,
            t1: t0 + dur,
            h0,
            turn,
            rate,
            v0,
            v1,
        }
    }

    fn hold(&self) -> f64 {
        (self.turn.abs() / self.rate - TURN_RAMP_S).max(0.0)
    }

    /// Course change since `t0` (signed) and the plan's turn rate at `t`.
    fn progress(&self, t: f64) -> (f64, f64) {
        if self.turn == 0.0 {
            return (0.0, 0.0);
        }
        let (r, ramp, hold) = (self.rate, TURN_RAMP_S, self.hold());
        let tau = (t - self.t0).clamp(0.0, 2.0 * ramp + hold);
        let (a, rate) = if tau <= ramp {
            let x = PI * tau / ramp;
            (
                r * (tau / 2.0 - ramp / TAU * x.sin()),
                r * (1.0 - x.cos()) / 2.0,
            )
        } else if tau <= ramp + hold {
            (r * ramp / 2.0 + r * (tau - ramp), r)
        } else {
            let s = tau - ramp - hold;
            let x = PI * s / ramp;
            (
                r * ramp / 2.0 + r * hold + r * (s / 2.0 + ramp / TAU * x.sin()),
                r * (1.0 + x.cos()) / 2.0,
            )
        };
        (a * self.turn.signum(), rate * self.turn.signum())
    }

    pub fn course(&self, t: f64) -> (f64, f64) {
        let (a, rate) = self.progress(t);
        (wrap360(self.h0 + a), rate)
    }

    pub fn speed(&self, t: f64) -> f64 {
        if self.v0 == self.v1 || !self.t1.is_finite() {
            return self.v0;
        }
        let x = ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0);
        self.v0 + (self.v1 - self.v0) * (1.0 - (PI * x).cos()) / 2.0
    }

    pub fn end_course(&self) -> f64 {
        wrap360(self.h0 + self.turn)
    }
}

/// A sum of sinusoids `Σ aᵢ sin(2π t / pᵢ + φᵢ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sines<const N: usize> {
    pub amp: [f64; N],
    pub period: [f64; N],
    pub phase: [f64; N],
}

impl<const N: usize> Sines<N> {
    pub fn random(rng: &mut Rng, amp: [(f64, f64); N], period: [(f64, f64); N]) -> Self {
        let mut s = Sines {
            amp: [0.0; N],
            period: [1.0; N],
            phase: [0.0; N],
        };
        for i in 0..N {
            s.amp[i] = rng.range(amp[i].0, amp[i].1);
            s.period[i] = rng.range(period[i].0, period[i].1);
            s.phase[i] = rng.phase();
        }
        s
    }

    pub fn at(&self, t: f64) -> f64 {
        (0..N)
            .map(|i| self.amp[i] * (TAU * t / self.period[i] + self.phase[i]).sin())
            .sum()
    }

    /// Largest possible |d/dt|.
    pub fn rate_bound(&self) -> f64 {
        (0..N)
            .map(|i| self.amp[i].abs() * TAU / self.period[i])
            .sum()
    }
}

/// Where the scenario's plan is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Plan {
    /// The Bellingshausen Sea grid: south leg, east, north leg, east, ... `step` counts pieces.
    Grid { step: u32, next_speed: f64 },
    /// One course for ever.
    Steady,
    /// Moored; one short bow-thruster swing (as on the paper's day 314) if the run is long enough.
    Moored { step: u32 },
}

/// Geometry of the box survey: north–south legs of about 60 km, 15 km apart.
const GRID_NS_KM: (f64, f64) = (55.0, 65.0);
const GRID_EW_KM: (f64, f64) = (14.5, 15.5);
const UNDERWAY_KN: (f64, f64) = (8.5, 9.8);
/// Drake Passage: 165°, speed set so that 52°S → 61°S takes 72 h (about 8 kn, as in the paper).
pub const DRAKE_COURSE: f64 = 165.0;
pub const DRAKE_START_LAT: f64 = -52.0;
pub const DRAKE_END_LAT: f64 = -61.0;
pub const DRAKE_HOURS: f64 = 72.0;
/// The bow-thruster test of the stationary scenario: when, how far, how long held.
const THRUSTER_AT_S: f64 = 26.0 * 3600.0;
const THRUSTER_DEG: f64 = 6.0;
const THRUSTER_HOLD_S: f64 = 15.0 * 60.0;
const THRUSTER_RATE: f64 = 0.2;

fn drake_speed() -> f64 {
    (DRAKE_START_LAT - DRAKE_END_LAT).abs() * 60.0
        / (DRAKE_HOURS * DRAKE_COURSE.to_radians().cos().abs())
}

/// The simulated ship.
#[derive(Clone, Debug)]
pub struct Ship {
    rng: Rng,
    plan: Plan,
    max_turn_rate: f64,
    prev: Segment,
    cur: Segment,
    /// Autopilot wander (underway) or swinging at the mooring, degrees.
    wander: Sines<2>,
    /// Wave-induced yaw, degrees.
    yaw: Sines<2>,
    /// Slow speed variation, knots (zero when moored).
    surge: Sines<1>,
    pitch: Sines<1>,
    roll: Sines<1>,
    heave: Sines<1>,
    trim: f64,
    list: f64,
    /// Integrated position at `pos_t` (seconds since start).
    pos_t: f64,
    lat: f64,
    lon: f64,
}

impl Ship {
    pub fn new(cfg: &SimConfig) -> Ship {
        let mut rng = Rng::new(cfg.seed, Stream::Ship);
        let underway = cfg.scenario != Scenario::Stationary;
        let rough = cfg.scenario == Scenario::Drake;
        let wander = if underway {
            Sines::random(
                &mut rng,
                [(0.15, 0.3), (0.1, 0.2)],
                [(200.0, 300.0), (500.0, 700.0)],
            )
        } else {
            // Swinging to wind and tide at the pontoon.
            Sines::random(
                &mut rng,
                [(1.0, 1.5), (0.5, 0.8)],
                [(12.0 * 3600.0, 12.8 * 3600.0), (5.0 * 3600.0, 6.0 * 3600.0)],
            )
        };
        let yaw = match (underway, rough) {
            (false, _) => Sines::random(
                &mut rng,
                [(0.03, 0.06), (0.01, 0.03)],
                [(8.0, 10.0), (10.0, 12.0)],
            ),
            (true, false) => Sines::random(
                &mut rng,
                [(0.8, 1.5), (0.3, 0.6)],
                [(9.0, 11.5), (8.0, 9.0)],
            ),
            (true, true) => Sines::random(
                &mut rng,
                [(1.5, 2.0), (0.5, 1.0)],
                [(10.5, 12.0), (8.0, 9.5)],
            ),
        };
        let surge = if underway {
            Sines::random(&mut rng, [(0.1, 0.25)], [(1800.0, 3000.0)])
        } else {
            Sines {
                amp: [0.0],
                period: [1.0],
                phase: [0.0],
            }
        };
        let k = if !underway {
            0.05
        } else if rough {
            2.0
        } else {
            1.0
        };
        let pitch = Sines::random(&mut rng, [(1.0 * k, 1.5 * k)], [(6.0, 8.0)]);
        let roll = Sines::random(&mut rng, [(3.0 * k, 4.5 * k)], [(9.0, 12.0)]);
        let heave = Sines::random(&mut rng, [(0.5 * k, 0.9 * k)], [(7.0, 9.0)]);
        let trim = rng.range(-0.3, 0.6);
        let list = rng.range(-1.0, 1.0);
        let max_turn_rate = cfg.max_turn_rate;
        let (plan, first, lat, lon) = match cfg.scenario {
            Scenario::Box | Scenario::Powerfail => {
                let v = rng.range(UNDERWAY_KN.0, UNDERWAY_KN.1);
                let km = rng.range(GRID_NS_KM.0, GRID_NS_KM.1);
                (
                    Plan::Grid {
                        step: 0,
                        next_speed: v,
                    },
                    Segment::leg(0.0, km * 1000.0 / (v * KNOT), 180.0, v),
                    -66.85,
                    -79.5,
                )
            }
            Scenario::Drake => (
                Plan::Steady,
                Segment::leg(0.0, f64::INFINITY, DRAKE_COURSE, drake_speed()),
                DRAKE_START_LAT,
                -58.5,
            ),
            Scenario::Stationary => {
                let dur = if cfg.hours * 3600.0 > THRUSTER_AT_S + 3600.0 {
                    THRUSTER_AT_S
                } else {
                    f64::INFINITY
                };
                (
                    Plan::Moored { step: 0 },
                    Segment::leg(0.0, dur, 270.0, 0.0),
                    -51.69,
                    -57.83,
                )
            }
        };
        Ship {
            rng,
            plan,
            max_turn_rate,
            prev: first,
            cur: first,
            wander,
            yaw,
            surge,
            pitch,
            roll,
            heave,
            trim,
            list,
            pos_t: 0.0,
            lat,
            lon,
        }
    }

    /// The piece of plan after `cur`.
    fn next_segment(&mut self) -> Segment {
        let c = self.cur;
        let t0 = c.t1;
        let h = c.end_course();
        match &mut self.plan {
            Plan::Grid { step, next_speed } => {
                *step = (*step + 1) % 8;
                let s = *step;
                if s % 2 == 1 {
                    // A turn: left from south to east and from east to north, right on the way back.
                    let turn = if s == 1 || s == 3 { -90.0 } else { 90.0 };
                    let rate = self.max_turn_rate * self.rng.range(0.7, 1.0);
                    *next_speed = self.rng.range(UNDERWAY_KN.0, UNDERWAY_KN.1);
                    Segment::turn(t0, h, turn, rate, c.v1, *next_speed)
                } else {
                    let km = if s % 4 == 2 {
                        self.rng.range(GRID_EW_KM.0, GRID_EW_KM.1)
                    } else {
                        self.rng.range(GRID_NS_KM.0, GRID_NS_KM.1)
                    };
                    Segment::leg(t0, km * 1000.0 / (*next_speed * KNOT), h, *next_speed)
                }
            }
            Plan::Steady => Segment::leg(t0, f64::INFINITY, h, c.v1),
            Plan::Moored { step } => {
                *step += 1;
                let rate = THRUSTER_RATE.min(self.max_turn_rate);
                match *step {
                    1 => Segment::turn(t0, h, THRUSTER_DEG, rate, 0.0, 0.0),
                    2 => Segment::leg(t0, THRUSTER_HOLD_S, h, 0.0),
                    3 => Segment::turn(t0, h, -THRUSTER_DEG, rate, 0.0, 0.0),
                    _ => Segment::leg(t0, f64::INFINITY, h, 0.0),
                }
            }
        }
    }

    fn segment_at(&mut self, t: f64) -> Segment {
        while t >= self.cur.t1 {
            self.prev = self.cur;
            self.cur = self.next_segment();
        }
        if t < self.cur.t0 {
            self.prev
        } else {
            self.cur
        }
    }

    /// Course (plan + wander), plan turn rate and speed at `t` seconds since start.
    fn motion(&mut self, t: f64) -> (f64, f64, f64) {
        let seg = self.segment_at(t);
        let (c, rate) = seg.course(t);
        let v = seg.speed(t);
        let v = if v > 0.0 {
            (v + self.surge.at(t)).max(0.0)
        } else {
            0.0
        };
        (wrap360(c + self.wander.at(t)), rate, v)
    }

    fn velocity(&mut self, t: f64) -> (f64, f64) {
        let (c, _, v) = self.motion(t);
        let (s, co) = c.to_radians().sin_cos();
        (v * KNOT * co, v * KNOT * s)
    }

    fn integrate_to(&mut self, t: f64) {
        if t <= self.pos_t {
            return;
        }
        let n = ((t - self.pos_t) / 1.0).ceil().max(1.0);
        let dt = (t - self.pos_t) / n;
        for _ in 0..n as u64 {
            let (vn, ve) = self.velocity(self.pos_t + dt / 2.0);
            self.step_position(vn, ve, dt);
            self.pos_t += dt;
        }
        self.pos_t = t;
    }

    fn step_position(&mut self, vn: f64, ve: f64, dt: f64) {
        let dlat = (vn * dt / EARTH_RADIUS).to_degrees();
        let coslat = self.lat.to_radians().cos().max(1e-6);
        let dlon = (ve * dt / (EARTH_RADIUS * coslat)).to_degrees();
        self.lat += dlat;
        self.lon = (self.lon + dlon + 540.0).rem_euclid(360.0) - 180.0;
    }

    /// The ship at `t` seconds since the start. Times should not go back by more than a few
    /// seconds from the latest asked for (instruments ask at their measurement time, a latency
    /// behind the newest event); a little back is answered by extrapolating the position.
    pub fn state(&mut self, t: f64) -> ShipState {
        let (course, turn_rate, speed_kn) = self.motion(t);
        let (lat, lon) = if t >= self.pos_t {
            self.integrate_to(t);
            (self.lat, self.lon)
        } else {
            let (vn, ve) = self.velocity(t);
            let dt = t - self.pos_t;
            let dlat = (vn * dt / EARTH_RADIUS).to_degrees();
            let dlon =
                (ve * dt / (EARTH_RADIUS * self.lat.to_radians().cos().max(1e-6))).to_degrees();
            (self.lat + dlat, self.lon + dlon)
        };
        ShipState {
            heading: wrap360(course + self.yaw.at(t)),
            course,
            turn_rate,
            speed_kn,
            latitude: lat,
            longitude: lon,
            pitch: self.trim + self.pitch.at(t),
            roll: self.list + self.roll.at(t),
            heave: self.heave.at(t),
        }
    }

    /// The true heading (wave yaw included) at `t` seconds since the start, as in
    /// [`Ship::state`], without moving the position on: for a gyro's delayed reading.
    pub fn heading(&mut self, t: f64) -> f64 {
        let (course, _, _) = self.motion(t);
        wrap360(course + self.yaw.at(t))
    }

    /// Largest |d heading/dt| the ship can show, degrees per second: the manoeuvring limit plus
    /// the largest rates of the autopilot wander and of the wave yaw.
    pub fn heading_rate_bound(&self) -> f64 {
        self.max_turn_rate + self.wander.rate_bound() + self.yaw.rate_bound()
    }

    /// Largest |wave yaw + wander| rate, degrees per second (what adds to the plan's turn rate).
    pub fn yaw_rate_bound(&self) -> f64 {
        self.wander.rate_bound() + self.yaw.rate_bound()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::diff;

    fn cfg(s: Scenario) -> SimConfig {
        SimConfig {
            scenario: s,
            ..SimConfig::default()
        }
    }

    #[test]
    fn turns_ease_in_and_out_and_reach_the_new_course() {
        let seg = Segment::turn(100.0, 180.0, -90.0, 0.8, 9.0, 9.5);
        assert_eq!(seg.course(100.0), (180.0, 0.0));
        let (c, r) = seg.course(seg.t1);
        assert!(diff(c, 90.0).abs() < 1e-9 && r.abs() < 1e-9, "{c} {r}");
        let mut peak: f64 = 0.0;
        let mut last = seg.course(100.0).0;
        let mut t = 100.0;
        while t < seg.t1 {
            t += 0.1;
            let (c, r) = seg.course(t);
            assert!(r <= 0.0 && r.abs() <= 0.8 + 1e-12);
            // The closed form and its rate agree.
            assert!((diff(c, last) / 0.1 - r).abs() < 0.01, "t={t}");
            peak = peak.max(r.abs());
            last = c;
        }
        assert!((peak - 0.8).abs() < 1e-3);
        assert!((seg.speed(seg.t1) - 9.5).abs() < 1e-12);
        // A small turn cannot reach the full rate on the ramps.
        let small = Segment::turn(0.0, 10.0, 6.0, 0.8, 0.0, 0.0);
        assert!((small.course(small.t1).0 - 16.0).abs() < 1e-9);
        assert!(small.rate <= 6.0 / TURN_RAMP_S + 1e-12);
    }

    #[test]
    fn box_plan_alternates_south_east_north_east_with_90_degree_turns() {
        let c = cfg(Scenario::Box);
        let mut ship = Ship::new(&c);
        let mut courses = vec![];
        let mut t = 0.0;
        let mut max_rate: f64 = 0.0;
        while t < 30.0 * 3600.0 {
            let s = ship.state(t);
            max_rate = max_rate.max(s.turn_rate.abs());
            let seg = ship.cur;
            if seg.turn == 0.0 && courses.last() != Some(&seg.h0.round()) {
                courses.push(seg.h0.round());
            }
            t += 1.0;
        }
        assert_eq!(&courses[..6], &[180.0, 90.0, 0.0, 90.0, 180.0, 90.0]);
        assert!(max_rate <= c.max_turn_rate + 1e-12, "{max_rate}");
        assert!(max_rate > 0.6 * c.max_turn_rate);
    }

    #[test]
    fn grid_legs_are_about_15_km_apart_and_60_km_long() {
        let mut ship = Ship::new(&cfg(Scenario::Box));
        let s0 = ship.state(0.0);
        // End of the first south leg, and of the first east leg.
        let t1 = ship.cur.t1;
        let s1 = ship.state(t1);
        let ns_km = (s0.latitude - s1.latitude).to_radians() * EARTH_RADIUS / 1000.0;
        assert!((54.0..66.0).contains(&ns_km), "{ns_km}");
        let _ = ship.state(t1 + 1.0);
        let turn_end = ship.cur.t1;
        let _ = ship.state(turn_end + 1.0);
        let east_end = ship.cur.t1;
        let s2 = ship.state(turn_end);
        let s3 = ship.state(east_end);
        let ew_km = (s3.longitude - s2.longitude).to_radians()
            * EARTH_RADIUS
            * s3.latitude.to_radians().cos()
            / 1000.0;
        assert!((14.0..16.0).contains(&ew_km), "{ew_km}");
    }

    #[test]
    fn drake_goes_from_52_to_61_south_in_three_days() {
        let mut ship = Ship::new(&cfg(Scenario::Drake));
        let a = ship.state(0.0);
        let mut t = 0.0;
        while t < DRAKE_HOURS * 3600.0 {
            t += 10.0;
            let _ = ship.state(t);
        }
        let b = ship.state(DRAKE_HOURS * 3600.0);
        assert!((a.latitude + 52.0).abs() < 1e-9);
        assert!((b.latitude + 61.0).abs() < 0.05, "{}", b.latitude);
        assert!((7.5..8.2).contains(&drake_speed()));
    }

    #[test]
    fn looking_back_a_little_extrapolates_the_position() {
        let mut ship = Ship::new(&cfg(Scenario::Box));
        for i in 0..100 {
            let _ = ship.state(i as f64);
        }
        let back = ship.state(99.8);
        let mut fresh = Ship::new(&cfg(Scenario::Box));
        for i in 0..99 {
            let _ = fresh.state(i as f64);
        }
        let fwd = fresh.state(99.8);
        assert!((back.latitude - fwd.latitude).abs() < 1e-8);
        assert!(diff(back.heading, fwd.heading).abs() < 1e-9);
    }

    #[test]
    fn moored_ship_swings_slowly_around_270() {
        let c = SimConfig {
            scenario: Scenario::Stationary,
            hours: 30.0,
            ..SimConfig::default()
        };
        let mut ship = Ship::new(&c);
        let mut t = 0.0;
        while t < 30.0 * 3600.0 {
            let s = ship.state(t);
            assert!(diff(s.heading, 270.0).abs() < 9.0);
            assert_eq!(s.speed_kn, 0.0);
            assert!((s.latitude + 51.69).abs() < 1e-9);
            t += 60.0;
        }
    }
}
