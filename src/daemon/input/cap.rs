//! The rate cap of a network attitude input: what a flood of valid sentences may cost.
//!
//! A real receiver sends its heading records at 1 to 20 Hz, and a few other sentences (position,
//! speed, time, quality) at the same rates. A network input receives as fast as anyone sends,
//! and every record let in is stamped, queued, logged and paired with the gyro, the pairing in
//! the gyro's own step: a flood of valid records would make each heading wait for hundreds of
//! pairs. So a network attitude input lets through at most [`RECORDS_PER_S`] records (lines of
//! a type that carries a heading) and [`SENTENCES_PER_S`] sentences of any type a second, ten
//! times what a fast receiver sends, and counts the rest `over_rate`. A line over the cap is
//! dropped before it is stamped: neither the engine nor the raw log has it, so a replay of the
//! logs still gives what the daemon emitted.
//!
//! Each cap is a token bucket on the monotonic clock, holding [`BURST_S`] of its rate, so a
//! bunch of lines a switch held back passes whole while a steady excess does not.

use std::time::Duration;
use tokio::time::Instant;

/// Heading records a second a network attitude input lets through: ten times a 20 Hz
/// receiver's.
pub const RECORDS_PER_S: u32 = 200;
/// Sentences of any type a second a network attitude input lets through: ten times a 20 Hz
/// receiver that sends five types.
pub const SENTENCES_PER_S: u32 = 1000;
/// How much of its rate a bucket holds: lines that arrive together after a pause pass.
pub const BURST_S: f64 = 0.2;

/// One token bucket: `per_s` lines a second, at most `per_s * BURST_S` at once.
#[derive(Debug)]
struct Bucket {
    /// What one line costs.
    cost: Duration,
    /// The most credit held.
    full: Duration,
    credit: Duration,
    last: Instant,
}

impl Bucket {
    fn new(per_s: u32, now: Instant) -> Bucket {
        let cost = Duration::from_secs(1) / per_s;
        let full = cost * ((per_s as f64 * BURST_S).round() as u32).max(1);
        Bucket {
            cost,
            full,
            credit: full,
            last: now,
        }
    }

    /// Credit for the time since the last look, then whether there is enough for one line.
    fn has_room(&mut self, now: Instant) -> bool {
        let gone = now.saturating_duration_since(self.last);
        self.last = now;
        self.credit = (self.credit + gone).min(self.full);
        self.credit >= self.cost
    }

    fn take(&mut self) {
        self.credit -= self.cost;
    }
}

/// The caps of one network attitude input.
#[derive(Debug)]
pub struct RateCap {
    records: Bucket,
    sentences: Bucket,
}

impl RateCap {
    pub fn new(now: Instant) -> RateCap {
        RateCap {
            records: Bucket::new(RECORDS_PER_S, now),
            sentences: Bucket::new(SENTENCES_PER_S, now),
        }
    }

    /// Whether `line` (from its `$`) may go on at `now`; a line that may is charged.
    pub fn admit(&mut self, line: &[u8], now: Instant) -> bool {
        if !self.sentences.has_room(now) {
            return false;
        }
        if carries_heading(line) {
            if !self.records.has_room(now) {
                return false;
            }
            self.records.take();
        }
        self.sentences.take();
        true
    }
}

/// Whether `line` is of a type some attitude format takes a heading from: `$PASHR` (Ashtech
/// `ATT`, POS MV), `$--PAT`, `$PSXN` (Seapath), `$--HDT`, `$--THS`.
fn carries_heading(line: &[u8]) -> bool {
    let Some(rest) = line.strip_prefix(b"$") else {
        return false;
    };
    let address = rest
        .split(|&b| b == b',' || b == b'*')
        .next()
        .unwrap_or(b"");
    match address {
        b"PASHR" | b"PSXN" => true,
        [_, _, t @ ..] if address.len() == 5 => matches!(t, b"PAT" | b"HDT" | b"THS"),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ATT: &[u8] = b"$PASHR,ATT,300000.0000,101.5000,0.0390,-0.9052,0.0024,0.0144,0*3A";
    const GGA: &[u8] = b"$GPGGA,000000.70,2200.112071,S,01756.360200,W,1,10,0.9,1.04,M,,M,,*41";

    #[test]
    fn the_heading_types_are_told_from_the_rest_by_their_address() {
        for l in [
            ATT,
            b"$GPPAT,1,2*00".as_slice(),
            b"$PSXN,23,0.1,0.2,101.5,0.3*00",
            b"$GPHDT,101.5,T*00",
            b"$INTHS,101.5,A*00",
        ] {
            assert!(carries_heading(l), "{}", String::from_utf8_lossy(l));
        }
        for l in [
            GGA,
            b"$INVTG,215.11,T,239.79,M,9.1,N,16.9,K,A*05".as_slice(),
            b"$GPZDA,000000.70,01,08,2014,,*6F",
            b"$HDT,1*00",
            b"PASHR,ATT",
        ] {
            assert!(!carries_heading(l), "{}", String::from_utf8_lossy(l));
        }
    }

    /// Lines offered evenly at `per_s` a second for `secs`: how many the cap lets through.
    fn offered(cap: &mut RateCap, t0: Instant, line: &[u8], per_s: u32, secs: u32) -> u32 {
        let step = Duration::from_secs(1) / per_s;
        (0..per_s * secs)
            .filter(|&i| cap.admit(line, t0 + step * i))
            .count() as u32
    }

    #[test]
    fn a_receiver_at_twenty_hertz_passes_whole_and_a_flood_is_held_to_the_cap() {
        let t0 = Instant::now();
        // 20 records and 80 other sentences a second for a minute: every one passes.
        let mut cap = RateCap::new(t0);
        let step = Duration::from_millis(10);
        let mut passed = 0;
        for i in 0..6000u32 {
            let line = if i % 5 == 0 { ATT } else { GGA };
            passed += cap.admit(line, t0 + step * i) as u32;
        }
        assert_eq!(passed, 6000);
        // 3333 records a second for 10 s: the burst (0.2 s of 200 a second) and then 200 a
        // second.
        let mut cap = RateCap::new(t0);
        let n = offered(&mut cap, t0, ATT, 3333, 10);
        assert!((40 + 2000 - 2..=40 + 2000).contains(&n), "{n}");
        // 5000 other sentences a second for 10 s: 0.2 s of 1000, then 1000 a second.
        let mut cap = RateCap::new(t0);
        let n = offered(&mut cap, t0, GGA, 5000, 10);
        assert!((200 + 10_000 - 2..=200 + 10_000).contains(&n), "{n}");
    }

    #[test]
    fn after_a_pause_a_bunch_passes_whole_up_to_the_burst() {
        let t0 = Instant::now();
        let mut cap = RateCap::new(t0);
        let later = t0 + Duration::from_secs(5);
        // 40 records (0.2 s of 200 a second) at one instant pass; the 41st does not.
        assert!((0..40).all(|_| cap.admit(ATT, later)));
        assert!(!cap.admit(ATT, later));
        // A record refused does not take the room of other sentences.
        assert!(cap.admit(GGA, later));
        // 5 ms later (a record's cost at 200 a second) there is room for one more.
        assert!(cap.admit(ATT, later + Duration::from_millis(5)));
        assert!(!cap.admit(ATT, later + Duration::from_millis(5)));
    }
}
