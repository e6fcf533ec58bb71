//! The GPS attitude receiver and what it sends on the attitude line: the attitude record in the
//! configured format (Ashtech `$PASHR,ATT`, POS MV-style `$PASHR`, Seapath `$PSXN,20` + `$PSXN,23`)
//! at its rate, and `$--GGA` + `$--VTG` once a second.
//!
//! Each record describes the ship at its measurement epoch and arrives a latency later; the lines
//! of one epoch follow each other at the line's speed (19200 baud). Heading noise is 0.05° (one
//! sigma). Whether the record is good, flagged or absent comes from [`super::outages`]; the faults
//! (wild headings, stray flags, empty records, damaged lines) from [`super::faults`].
//!
//! A second receiver (`Receiver::unit` 1) reads the ship's heading plus its antenna's
//! misalignment, [`SECOND_ANTENNA_OFFSET`], with noise and timing of its own stream; its
//! coverage is its own [`super::outages::Outages`].

use super::faults::Faults;
use super::nmea::{finish, push_angle, push_fixed, push_heading, push_hhmmss, push_units};
use super::outages::GpsState;
use super::rng::{Rng, Stream};
use super::ship::ShipState;
use super::{AttitudeKind, SimConfig};
use crate::angle::wrap360;
use crate::time::{gps_utc_offset, Micros, MICROS_PER_SEC};

/// One sigma of the attitude heading, degrees (the paper's 3DF: 1 mrad).
pub const HEADING_NOISE: f64 = 0.05;
/// What the second receiver's heading reads above the ship's, degrees: the offset between R/V
/// Palmer's two Seapaths on NBP1406.
pub const SECOND_ANTENNA_OFFSET: f64 = 0.84;
/// Time one character takes on a 19200-baud line (10 bits), microseconds.
const CHAR_US: Micros = 521;

/// GPS seconds of the week at UTC `t` (microseconds), as Ashtech prints it.
pub fn gps_time_of_week(t: Micros) -> f64 {
    const GPS_EPOCH: i64 = 315_964_800; // 1980-01-06T00:00:00Z
    let us = t + (gps_utc_offset(t) - GPS_EPOCH) * MICROS_PER_SEC;
    us.rem_euclid(604_800 * MICROS_PER_SEC) as f64 / 1e6
}

/// The lines of one epoch, with their arrival times.
#[derive(Debug, Default)]
pub(crate) struct Burst {
    pub lines: [Option<(Micros, String)>; 4],
}

impl Burst {
    fn push(&mut self, t: Micros, line: String) {
        if let Some(slot) = self.lines.iter_mut().find(|s| s.is_none()) {
            *slot = Some((t, line));
        }
    }
}

/// The receiver's random draws for one epoch.
struct Draws {
    noise: f64,
    mrms: f64,
    brms: f64,
    heading_sd: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct Receiver {
    rng: Rng,
    kind: AttitudeKind,
    start: Micros,
    period: f64,
    latency: Micros,
    k: u64,
    last_second: Option<i64>,
    talker: &'static str,
    power_cut: Option<(Micros, Micros)>,
    antenna_height: f64,
    /// Added to the ship's heading: zero for the primary, [`SECOND_ANTENNA_OFFSET`] for the second.
    heading_offset: f64,
}

impl Receiver {
    /// Receiver `unit` (0: the primary).
    pub fn unit(cfg: &SimConfig, unit: usize) -> Receiver {
        let mut rng = Rng::for_unit(cfg.seed, Stream::Attitude, unit);
        let antenna_height = rng.range(15.0, 22.0);
        Receiver {
            rng,
            kind: cfg.attitude_format,
            start: cfg.start,
            period: 1e6 / cfg.attitude_hz,
            latency: (cfg.attitude_latency_s * 1e6).round() as Micros,
            k: 0,
            last_second: None,
            talker: match cfg.attitude_format {
                AttitudeKind::Ashtech => "GP",
                AttitudeKind::PosMv | AttitudeKind::Seapath => "IN",
            },
            power_cut: cfg.power_cut(),
            antenna_height,
            heading_offset: if unit == 0 {
                0.0
            } else {
                SECOND_ANTENNA_OFFSET
            },
        }
    }

    /// Measurement epoch of the next record (skipping the power cut).
    pub fn next_epoch(&mut self) -> Micros {
        loop {
            let e = self.start + (self.k as f64 * self.period).round() as Micros;
            match self.power_cut {
                Some((c0, c1)) if e >= c0 && e < c1 => self.k += 1,
                _ => return e,
            }
        }
    }

    /// When the first line of the next epoch arrives.
    pub fn next_arrival(&mut self) -> Micros {
        self.next_epoch() + self.latency
    }

    /// Builds the lines of the next epoch from the ship at its measurement time and the
    /// receiver's state, and moves on to the following epoch.
    pub fn burst(
        &mut self,
        ship: &ShipState,
        state: GpsState,
        empty: bool,
        faults: &mut Faults,
    ) -> Burst {
        let epoch = self.next_epoch();
        self.k += 1;
        let mut t = epoch + self.latency + self.rng.below(3000) as Micros;
        let mut b = Burst::default();
        let put = |t: &mut Micros, mut line: String, faults: &mut Faults, b: &mut Burst| {
            let len = line.len() as Micros + 2;
            faults.mangle(&mut line, false);
            b.push(*t, line);
            *t += len * CHAR_US;
        };
        // With faults off the receiver sends nothing rather than flagged or empty records.
        let state = if !faults.on() && state == GpsState::Flagged {
            GpsState::Silent
        } else {
            state
        };
        // Drawn every epoch whatever the state, so that faults on or off give the same good records.
        let d = Draws {
            noise: HEADING_NOISE * self.rng.normal(),
            mrms: self.rng.range(0.0008, 0.004),
            brms: self.rng.range(0.004, 0.03),
            heading_sd: self.rng.range(0.010, 0.016),
        };
        match state {
            GpsState::Good | GpsState::Flagged => {
                let mut flagged = state == GpsState::Flagged;
                // + 0.0 for the primary: exactly the ship's heading.
                let aligned = ship.heading + self.heading_offset;
                let mut heading = wrap360(aligned + d.noise);
                if flagged {
                    heading = wrap360(aligned + faults.range(-3.0, 3.0));
                } else if let Some(off) = faults.wild_offset() {
                    heading = wrap360(heading + off);
                } else if faults.stray_flag() {
                    flagged = true;
                }
                for line in self.records(epoch, ship, heading, flagged, &d, faults) {
                    put(&mut t, line, faults, &mut b);
                }
            }
            GpsState::Silent if empty && faults.on() => {
                for line in self.empty_records(epoch) {
                    put(&mut t, line, faults, &mut b);
                }
            }
            GpsState::Silent => {}
        }
        // Position and velocity once a second (on the first epoch of each new second).
        let second = epoch.div_euclid(MICROS_PER_SEC);
        if self.last_second != Some(second) {
            self.last_second = Some(second);
            let gga = self.gga(epoch, ship);
            put(&mut t, gga, faults, &mut b);
            let vtg = self.vtg(ship);
            put(&mut t, vtg, faults, &mut b);
        }
        b
    }

    fn records(
        &mut self,
        epoch: Micros,
        ship: &ShipState,
        heading: f64,
        flagged: bool,
        d: &Draws,
        faults: &mut Faults,
    ) -> Vec<String> {
        let mut out = Vec::with_capacity(2);
        match self.kind {
            AttitudeKind::Ashtech => {
                let mut s = String::with_capacity(72);
                s.push_str("$PASHR,ATT,");
                push_fixed(&mut s, gps_time_of_week(epoch), 4);
                s.push(',');
                push_heading(&mut s, heading, 4, 1);
                let (pitch, roll, mrms, brms) = if !flagged {
                    (ship.pitch, ship.roll, d.mrms, d.brms)
                } else if faults.coin(0.5) {
                    // As the UHDAS example: no attitude, baseline RMS in the thousands.
                    (
                        0.0,
                        0.0,
                        faults.range(0.001, 0.01),
                        faults.range(100.0, 20_000.0),
                    )
                } else {
                    (
                        ship.pitch,
                        ship.roll,
                        faults.range(0.005, 0.05),
                        faults.range(0.3, 5.0),
                    )
                };
                for v in [pitch, roll, mrms, brms] {
                    s.push(',');
                    push_fixed(&mut s, v, 4);
                }
                s.push_str(if flagged { ",1" } else { ",0" });
                finish(&mut s);
                out.push(s);
            }
            AttitudeKind::PosMv => {
                let mut s = String::with_capacity(72);
                s.push_str("$PASHR,");
                push_hhmmss(&mut s, epoch, 3);
                s.push(',');
                push_heading(&mut s, heading, 2, 1);
                s.push_str(",T");
                for v in [ship.roll, ship.pitch, ship.heave] {
                    s.push(',');
                    push_fixed(&mut s, v, 2);
                }
                let (hsd, aiding) = if flagged {
                    (
                        faults.range(0.05, 0.6),
                        if faults.coin(0.5) { 1 } else { 0 },
                    )
                } else {
                    (d.heading_sd, 2)
                };
                for v in [0.020, 0.020, hsd] {
                    s.push(',');
                    push_fixed(&mut s, v, 3);
                }
                s.push_str(&format!(",{aiding},1"));
                finish(&mut s);
                out.push(s);
            }
            AttitudeKind::Seapath => {
                let mut q = String::from(if flagged {
                    "$PSXN,20,0,0,2,0"
                } else {
                    "$PSXN,20,0,0,0,0"
                });
                if flagged && faults.coin(0.3) {
                    q = "$PSXN,20,1,0,1,0".into();
                }
                finish(&mut q);
                out.push(q);
                let mut s = String::with_capacity(48);
                s.push_str("$PSXN,23,");
                push_fixed(&mut s, ship.roll, 2);
                s.push(',');
                push_fixed(&mut s, ship.pitch, 2);
                s.push(',');
                push_heading(&mut s, heading, 2, 1);
                s.push(',');
                push_fixed(&mut s, ship.heave, 2);
                finish(&mut s);
                out.push(s);
            }
        }
        out
    }

    fn empty_records(&mut self, epoch: Micros) -> Vec<String> {
        let mut out = Vec::with_capacity(2);
        match self.kind {
            AttitudeKind::Ashtech => {
                let mut s = String::from("$PASHR,ATT,");
                push_fixed(&mut s, gps_time_of_week(epoch), 4);
                s.push_str(",,,,,,");
                finish(&mut s);
                out.push(s);
            }
            AttitudeKind::PosMv => {
                let mut s = String::from("$PASHR,");
                push_hhmmss(&mut s, epoch, 3);
                s.push_str(",,,,,,,,,,");
                finish(&mut s);
                out.push(s);
            }
            AttitudeKind::Seapath => {
                let mut q = String::from("$PSXN,20,2,2,2,2");
                finish(&mut q);
                out.push(q);
                let mut s = String::from("$PSXN,23,,,,");
                finish(&mut s);
                out.push(s);
            }
        }
        out
    }

    fn gga(&mut self, epoch: Micros, ship: &ShipState) -> String {
        let mut s = String::with_capacity(80);
        s.push('$');
        s.push_str(self.talker);
        s.push_str("GGA,");
        push_hhmmss(&mut s, epoch, 2);
        s.push(',');
        push_angle(&mut s, ship.latitude, true, 6);
        s.push(',');
        push_angle(&mut s, ship.longitude, false, 6);
        let sats = 8 + self.rng.below(5);
        s.push_str(&format!(",1,{sats:02},"));
        push_fixed(&mut s, self.rng.range(0.7, 1.2), 1);
        s.push(',');
        push_fixed(&mut s, self.antenna_height + ship.heave, 2);
        s.push_str(",M,,M,,");
        finish(&mut s);
        s
    }

    fn vtg(&mut self, ship: &ShipState) -> String {
        let (cog, sog) = if ship.speed_kn < 0.5 {
            (
                self.rng.range(0.0, 360.0),
                (ship.speed_kn + 0.05 * self.rng.normal()).abs(),
            )
        } else {
            (
                wrap360(ship.course + 0.3 * self.rng.normal()),
                (ship.speed_kn + 0.05 * self.rng.normal()).max(0.0),
            )
        };
        let mut s = String::with_capacity(48);
        s.push('$');
        s.push_str(self.talker);
        s.push_str("VTG,");
        push_heading(&mut s, cog, 2, 1);
        s.push_str(",T,,M,");
        push_units(&mut s, super::nmea::units(sog, 1), 1, 1);
        s.push_str(",N,");
        push_fixed(&mut s, sog * 1.852, 1);
        s.push_str(",K,A");
        finish(&mut s);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_of_week_uses_leap_seconds() {
        // 1992-11-29T00:00:00Z is a Sunday: the start of a GPS week, plus 8 leap seconds.
        let t = crate::time::days_from_civil(1992, 11, 29) * crate::time::MICROS_PER_DAY;
        assert_eq!(gps_utc_offset(t), 8);
        assert_eq!(gps_time_of_week(t), 8.0);
        let t2014 = crate::time::parse_iso(b"2014-08-01T00:00:00Z").unwrap();
        assert_eq!(gps_utc_offset(t2014), 16);
        // Friday 00:00 UTC + 16 s.
        assert_eq!(gps_time_of_week(t2014), 5.0 * 86_400.0 + 16.0);
    }
}
