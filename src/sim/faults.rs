//! What goes wrong on the serial lines and in the receiver when faults are on: corrupted lines
//! (a changed byte, a wrong checksum, bytes of noise, non-ASCII among them), truncated lines,
//! wild headings that claim to be good (ambiguity errors, tens of degrees off, in bursts) and
//! stray records flagged bad inside good periods. One generator of its own, so that switching
//! faults off changes nothing else, and one per lane of instruments (`Faults::for_unit`), so
//! that the second gyro's and receiver's faults leave the first's as they were.

use super::nmea::checksum_ok;
use super::rng::{Rng, Stream};

/// Chances per line (or per good record) of each fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultRates {
    pub corrupt_attitude: f64,
    pub truncate_attitude: f64,
    pub corrupt_gyro: f64,
    pub truncate_gyro: f64,
    /// A burst of wild headings starts at a good record.
    pub wild_burst: f64,
    /// A good record is flagged bad all the same.
    pub stray_flag: f64,
}

impl Default for FaultRates {
    fn default() -> Self {
        FaultRates {
            corrupt_attitude: 1.0 / 2000.0,
            truncate_attitude: 1.0 / 2000.0,
            corrupt_gyro: 1.0 / 40_000.0,
            truncate_gyro: 1.0 / 40_000.0,
            wild_burst: 1.0 / 4000.0,
            stray_flag: 1.0 / 1500.0,
        }
    }
}

#[derive(Clone, Debug)]
pub(crate) struct Faults {
    rng: Rng,
    on: bool,
    rates: FaultRates,
    wild_left: u32,
    wild_offset: f64,
}

/// Noise a line picks up: printable, control and non-ASCII characters.
const NOISE: [char; 16] = [
    '#', '~', '\u{7}', '\u{1b}', '\u{3}', '$', ',', '*', 'ÿ', 'é', 'Â', '\u{fffd}', 'Z', '9', '\t',
    '\u{7f}',
];

impl Faults {
    #[cfg(test)]
    pub fn new(seed: u64, on: bool) -> Faults {
        Faults::for_unit(seed, 0, on)
    }

    /// The faults of one lane of instruments (0: the primary gyro and receiver).
    pub fn for_unit(seed: u64, unit: usize, on: bool) -> Faults {
        Faults {
            rng: Rng::for_unit(seed, Stream::Faults, unit),
            on,
            rates: FaultRates::default(),
            wild_left: 0,
            wild_offset: 0.0,
        }
    }

    pub fn on(&self) -> bool {
        self.on
    }

    /// For a good record: an offset of tens of degrees when inside a burst of wild headings.
    pub fn wild_offset(&mut self) -> Option<f64> {
        if !self.on {
            return None;
        }
        if self.wild_left == 0 && self.rng.chance(self.rates.wild_burst) {
            self.wild_left = 1 + self.rng.below(40) as u32;
            let mag = self.rng.range(15.0, 60.0);
            self.wild_offset = if self.rng.chance(0.5) { mag } else { -mag };
        }
        if self.wild_left > 0 {
            self.wild_left -= 1;
            Some(self.wild_offset)
        } else {
            None
        }
    }

    /// Whether a good record is flagged bad all the same.
    pub fn stray_flag(&mut self) -> bool {
        self.on && self.rng.chance(self.rates.stray_flag)
    }

    /// Picks between two values (for the receiver's choices that only matter with faults on).
    pub fn coin(&mut self, p: f64) -> bool {
        self.rng.chance(p)
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.rng.range(lo, hi)
    }

    /// Damages a finished line now and then; true if it did.
    pub fn mangle(&mut self, line: &mut String, gyro: bool) -> bool {
        if !self.on {
            return false;
        }
        let (pc, pt) = if gyro {
            (self.rates.corrupt_gyro, self.rates.truncate_gyro)
        } else {
            (self.rates.corrupt_attitude, self.rates.truncate_attitude)
        };
        let u = self.rng.f64();
        if u < pc {
            self.corrupt(line);
            true
        } else if u < pc + pt {
            self.truncate(line);
            true
        } else {
            false
        }
    }

    fn corrupt(&mut self, line: &mut String) {
        let star = line.rfind('*').unwrap_or(line.len());
        match self.rng.below(3) {
            0 if star > 2 => {
                // One byte of the body changed: the checksum no longer matches.
                let i = 1 + self.rng.below(star as u64 - 1) as usize;
                let old = line.as_bytes()[i];
                let mut new = b' ' + self.rng.below(94) as u8;
                if new == old || new == b'*' {
                    new = if old == b'0' { b'1' } else { b'0' };
                }
                line.replace_range(i..i + 1, &(new as char).to_string());
            }
            1 if star + 3 == line.len() => {
                // A wrong checksum.
                let c = u8::from_str_radix(&line[star + 1..], 16).unwrap_or(0);
                let wrong = c ^ (1 + self.rng.below(255) as u8);
                line.truncate(star + 1);
                line.push_str(&format!("{wrong:02X}"));
            }
            _ => {
                // Bytes of noise somewhere in the line.
                let n = 1 + self.rng.below(6) as usize;
                let mut at = self.rng.below(line.len() as u64 + 1) as usize;
                while !line.is_char_boundary(at) {
                    at -= 1;
                }
                let noise: String = (0..n)
                    .map(|_| NOISE[self.rng.below(NOISE.len() as u64) as usize])
                    .collect();
                line.insert_str(at, &noise);
            }
        }
        // Never let a corrupted line pass its checksum by chance.
        if checksum_ok(line) {
            line.insert(1, '#');
        }
    }

    fn truncate(&mut self, line: &mut String) {
        if line.len() < 4 {
            return;
        }
        let mut at = 1 + self.rng.below(line.len() as u64 - 3) as usize;
        while !line.is_char_boundary(at) {
            at -= 1;
        }
        line.truncate(at);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::nmea::finish;

    #[test]
    fn mangled_lines_never_pass_their_checksum() {
        let mut f = Faults::new(9, true);
        let mut hits = 0;
        for i in 0..200_000 {
            let mut l = format!(
                "$PASHR,ATT,{}.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0",
                88536 + i
            );
            finish(&mut l);
            let orig = l.clone();
            if f.mangle(&mut l, false) {
                hits += 1;
                assert!(!checksum_ok(&l), "{orig} -> {l:?}");
                assert_ne!(l, orig);
            } else {
                assert_eq!(l, orig);
            }
        }
        // 1/1000 per line: 200 ± 45.
        assert!((100..300).contains(&hits), "{hits}");
        let mut off = Faults::new(9, false);
        let mut l = "$HEHDT,274.07,T*19".to_string();
        for _ in 0..10_000 {
            assert!(!off.mangle(&mut l, true));
            assert!(off.wild_offset().is_none());
        }
    }

    #[test]
    fn wild_headings_come_in_bursts_of_tens_of_degrees() {
        let mut f = Faults::new(2, true);
        let mut n = 0;
        for _ in 0..400_000 {
            if let Some(o) = f.wild_offset() {
                assert!((15.0..60.0).contains(&o.abs()));
                n += 1;
            }
        }
        // 100 bursts of 20.5 records on average.
        assert!((1000..3500).contains(&n), "{n}");
    }
}
