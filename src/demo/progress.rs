//! Progress on stderr over a span of ship time: a redrawn bar when stderr is a terminal, a plain
//! line every tenth of the span otherwise (a log, a test, CI). Cheap to call for every event: the
//! wall clock is looked at once in 4096 calls.

use crate::time::{iso_string, Micros};
use std::io::Write;
use std::time::{Duration, Instant};

pub struct Progress {
    label: String,
    start: Micros,
    end: Micros,
    tty: bool,
    enabled: bool,
    wall: Instant,
    calls: u64,
    last_draw: Instant,
    next_tenth: u32,
    drawn: bool,
}

impl Progress {
    /// Progress of `label` over ship time `[start, end)`.
    pub fn new(label: &str, start: Micros, end: Micros, tty: bool) -> Progress {
        let now = Instant::now();
        Progress {
            label: label.to_string(),
            start,
            end: end.max(start + 1),
            tty,
            enabled: true,
            wall: now,
            calls: 0,
            last_draw: now,
            next_tenth: 1,
            drawn: false,
        }
    }

    /// No output at all.
    pub fn hidden() -> Progress {
        let mut p = Progress::new("", 0, 1, false);
        p.enabled = false;
        p
    }

    fn fraction(&self, t: Micros) -> f64 {
        ((t - self.start) as f64 / (self.end - self.start) as f64).clamp(0.0, 1.0)
    }

    /// The simulation has reached ship time `t`.
    pub fn update(&mut self, t: Micros) {
        self.calls += 1;
        if !self.enabled || self.calls % 4096 != 0 {
            return;
        }
        let f = self.fraction(t);
        if self.tty {
            let now = Instant::now();
            if now.duration_since(self.last_draw) >= Duration::from_millis(100) {
                self.last_draw = now;
                self.draw(t, f);
            }
        } else if f * 10.0 >= self.next_tenth as f64 && self.next_tenth < 10 {
            self.next_tenth = (f * 10.0).floor() as u32 + 1;
            say!(
                "{}: {:3.0} % ship time {} after {:.1} s",
                self.label,
                f * 100.0,
                &iso_string(t)[..19],
                self.wall.elapsed().as_secs_f64()
            );
        }
    }

    fn draw(&mut self, t: Micros, f: f64) {
        const W: usize = 30;
        let n = (f * W as f64).round() as usize;
        let bar: String = "#".repeat(n) + &"-".repeat(W - n);
        let hours = (t - self.start) as f64 / 3.6e9;
        let mut e = std::io::stderr().lock();
        let _ = write!(
            e,
            "\r{}: [{bar}] {:5.1} h {} {:5.1} s ",
            self.label,
            hours,
            &iso_string(t)[11..19],
            self.wall.elapsed().as_secs_f64()
        );
        let _ = e.flush();
        self.drawn = true;
    }

    /// Ends the bar (a final 100 % line).
    pub fn finish(&mut self) {
        if !self.enabled {
            return;
        }
        let end = self.end;
        if self.tty {
            self.draw(end, 1.0);
            say!();
        } else {
            say!(
                "{}: 100 % in {:.1} s",
                self.label,
                self.wall.elapsed().as_secs_f64()
            );
        }
        self.enabled = false;
    }
}
