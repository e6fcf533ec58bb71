//! The wire time of a serial output: when the bytes written so far will have left the UART, and
//! how much of the line the sentences use.
//!
//! A UART sends at its baud rate whatever the sentence rate asks. When the sentences need more
//! than the line carries (a 20 Hz gyro at 4800 baud with three decimals and THS is 92 % of the
//! line; a 25 Hz one is over), the kernel's output buffer fills, every sentence waits behind it,
//! and the ADCP gets headings seconds old (a 4 KB buffer at 4800 baud is 8.5 s) long before a
//! write ever blocks. The write timeout in [`super::output`] cannot see that, and the kernel's own
//! count (`TIOCOUTQ`) is 0 on a pseudo-terminal, so neither tests nor a virtual port would show it.
//! Instead the output keeps this model of the line: 10 bits a byte (8N1) at the configured baud.
//! A sentence that, by the model, would leave the wire after it is stale is dropped instead of
//! queued behind the others; and the share of the line in use is measured over each minute, so an
//! output near its limit is reported before it drops anything.
//!
//! Pure: the caller passes the time in.

use std::time::Duration;
use tokio::time::Instant;

/// Bits on the wire per byte: start bit, 8 data bits, stop bit.
const BITS_PER_BYTE: u64 = 10;
/// The period over which the share of the line in use is measured.
pub const USE_WINDOW: Duration = Duration::from_secs(60);

#[derive(Debug)]
pub struct LineBudget {
    byte_ns: u64,
    /// When everything written so far has been sent, by the model.
    free_at: Instant,
    window_start: Instant,
    window_busy: Duration,
}

impl LineBudget {
    pub fn new(baud: u32, now: Instant) -> LineBudget {
        LineBudget {
            byte_ns: BITS_PER_BYTE * 1_000_000_000 / u64::from(baud.max(1)),
            free_at: now,
            window_start: now,
            window_busy: Duration::ZERO,
        }
    }

    /// How long `len` bytes take on the wire.
    pub fn wire_time(&self, len: usize) -> Duration {
        Duration::from_nanos(self.byte_ns * len as u64)
    }

    /// When the last of `len` bytes written at `now` would have left the wire.
    pub fn sent_by(&self, now: Instant, len: usize) -> Instant {
        self.free_at.max(now) + self.wire_time(len)
    }

    /// Records `len` bytes written at `now`. Returns the share of the line used over the
    /// [`USE_WINDOW`] that this write closed, if it closed one.
    pub fn wrote(&mut self, now: Instant, len: usize) -> Option<f64> {
        let closed = self.roll(now);
        self.free_at = self.sent_by(now, len);
        self.window_busy += self.wire_time(len);
        closed
    }

    /// How long a sentence written at `now` would wait behind the bytes written before it.
    pub fn wait(&self, now: Instant) -> Duration {
        self.free_at.saturating_duration_since(now)
    }

    /// Forgets the backlog: the kernel's buffer was discarded, or the port reopened.
    pub fn cleared(&mut self, now: Instant) {
        self.free_at = now;
    }

    /// Closes the window when `now` is past it; returns its share of the line.
    fn roll(&mut self, now: Instant) -> Option<f64> {
        let elapsed = now.saturating_duration_since(self.window_start);
        if elapsed < USE_WINDOW {
            return None;
        }
        let used = self.window_busy.as_secs_f64() / elapsed.as_secs_f64();
        self.window_start = now;
        self.window_busy = Duration::ZERO;
        Some(used)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HDT: usize = 20; // "$HEHDT,218.19,T*1c\r\n"

    #[test]
    fn one_hdt_at_4800_baud_takes_the_design_figure() {
        // docs/design.md §2: "one 4800-baud HDT takes 40 ms on the wire" (20 bytes × 10 bits / 4800).
        let b = LineBudget::new(4800, Instant::now());
        assert_eq!(b.wire_time(HDT), Duration::from_nanos(41_666_660));
    }

    #[test]
    fn a_rate_the_line_carries_never_backs_up() {
        let t0 = Instant::now();
        let mut b = LineBudget::new(4800, t0);
        for k in 0..20 * 120 {
            let now = t0 + Duration::from_millis(50) * k;
            // Each sentence goes out before the next arrives.
            assert!(b.sent_by(now, HDT) < now + Duration::from_millis(50));
            assert_eq!(b.wait(now), Duration::ZERO);
            b.wrote(now, HDT);
        }
        let end = t0 + Duration::from_secs(120);
        let used = b.wrote(end, 0).unwrap();
        // 20 Hz × 20 bytes × 10 bits = 4000 of 4800 bit/s.
        assert!((used - 4000.0 / 4800.0).abs() < 0.01, "{used}");
    }

    #[test]
    fn a_rate_over_the_line_backs_up_by_the_excess() {
        let t0 = Instant::now();
        let mut b = LineBudget::new(4800, t0);
        // 30 Hz × 20 bytes = 600 B/s into a 480 B/s line: 120 B/s (0.25 s/s) more every second.
        let period = Duration::from_nanos(1_000_000_000 / 30);
        let mut now = t0;
        for _ in 0..30 * 10 {
            b.wrote(now, HDT);
            now += period;
        }
        let behind = b.wait(now);
        assert!(
            (behind.as_secs_f64() - 2.5).abs() < 0.05,
            "{behind:?} behind after 10 s"
        );
        b.cleared(now);
        assert_eq!(b.wait(now), Duration::ZERO);
        assert_eq!(b.sent_by(now, HDT), now + b.wire_time(HDT));
    }

    #[test]
    fn use_is_reported_per_whole_window() {
        let t0 = Instant::now();
        let mut b = LineBudget::new(9600, t0);
        // Half the line for a minute: 480 B/s of 960; no figure before the minute is whole
        // (the last of these writes is at 59 s).
        for s in 0..60 {
            assert_eq!(b.wrote(t0 + Duration::from_secs(s), 480), None);
        }
        let used = b.wrote(t0 + USE_WINDOW, 0).unwrap();
        assert!((used - 0.5).abs() < 1e-6, "{used}");
        // A silent minute after it.
        let used = b.wrote(t0 + USE_WINDOW * 2, 0).unwrap();
        assert_eq!(used, 0.0);
    }
}
