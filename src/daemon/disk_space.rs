//! How long the raw-log disk lasts at the rate the logs grow. The raw logs are the only record a
//! replay can be made from, they grow by about 165 MB a day at 20 Hz + 10 Hz, and on a cruise
//! of months nobody watches `df`: a full disk costs every line from then on (the heading still
//! goes out). So the raw-log writer asks, once a minute, how much space is left to it and warns
//! while there is time to act.
//!
//! The space is what an unprivileged writer may use (`statvfs`: `f_bavail × f_frsize`, as `df`
//! shows it). The rate is the bytes the writer wrote over the trailing [`RATE_WINDOW`] (from the
//! start until then, once [`RATE_MIN`] has passed), so a change of input rate shows within hours.
//! Below `[log] low_space_warning` of logging left it warns once, then once a day while that
//! lasts; it says once when there is room again, at twice the threshold, so a disk hovering at
//! the edge does not warn every minute.

use std::collections::VecDeque;
use std::path::Path;
use std::time::Duration;

/// The trailing span the write rate is taken over.
pub const RATE_WINDOW: Duration = Duration::from_secs(6 * 3600);
/// No forecast from less writing time than this.
pub const RATE_MIN: Duration = Duration::from_secs(10 * 60);
/// A warning is repeated this often while the space stays low.
pub const REPEAT: Duration = Duration::from_secs(24 * 3600);
/// Samples kept: one a minute over the window.
const SAMPLES: usize = 6 * 60 + 2;

/// Bytes free to an unprivileged writer on the file system holding `dir`.
pub fn available(dir: &Path) -> std::io::Result<u64> {
    let s = nix::sys::statvfs::statvfs(dir).map_err(std::io::Error::from)?;
    Ok((s.blocks_available() as u64).saturating_mul(s.fragment_size() as u64))
}

/// What [`SpaceWatch::check`] found worth a journal line.
#[derive(Clone, Debug, PartialEq)]
pub enum Notice {
    /// Less than the threshold of logging left.
    Low { available: u64, left: Duration },
    /// Room again after a [`Notice::Low`]; `left` is `None` while nothing is being written.
    Room {
        available: u64,
        left: Option<Duration>,
    },
}

/// The forecast, from samples of the bytes written so far, at times since the start.
pub struct SpaceWatch {
    threshold: Duration,
    samples: VecDeque<(Duration, u64)>,
    /// When the last [`Notice::Low`] was given, while the space is low.
    warned: Option<Duration>,
}

impl SpaceWatch {
    /// Warns below `threshold` of logging left; a zero threshold never warns.
    pub fn new(threshold: Duration) -> SpaceWatch {
        SpaceWatch {
            threshold,
            samples: VecDeque::with_capacity(SAMPLES),
            warned: None,
        }
    }

    /// Takes a sample: `written` bytes in all by `now`, `available` bytes free. Returns the time
    /// left at the current rate (`None` until there is a rate, or while nothing is written) and
    /// a notice when one is due.
    pub fn check(
        &mut self,
        now: Duration,
        written: u64,
        available: u64,
    ) -> (Option<Duration>, Option<Notice>) {
        while self.samples.len() >= SAMPLES
            || self
                .samples
                .front()
                .is_some_and(|&(t, _)| now.saturating_sub(t) > RATE_WINDOW)
        {
            self.samples.pop_front();
        }
        self.samples.push_back((now, written));
        let &(t0, w0) = self.samples.front().expect("just pushed");
        let span = now.saturating_sub(t0);
        let left = (span >= RATE_MIN && written > w0).then(|| {
            let per_s = (written - w0) as f64 / span.as_secs_f64();
            Duration::try_from_secs_f64(available as f64 / per_s).unwrap_or(Duration::MAX)
        });
        if self.threshold.is_zero() {
            return (left, None);
        }
        let notice = match (left, self.warned) {
            (Some(l), None) if l < self.threshold => Some(Notice::Low { available, left: l }),
            (Some(l), Some(at)) if l < self.threshold && now.saturating_sub(at) >= REPEAT => {
                Some(Notice::Low { available, left: l })
            }
            (l, Some(_)) if l.is_none_or(|l| l >= self.threshold.saturating_mul(2)) => {
                self.warned = None;
                return (l, Some(Notice::Room { available, left: l }));
            }
            _ => None,
        };
        if notice.is_some() {
            self.warned = Some(now);
        }
        (left, notice)
    }
}

/// A size of disk space: `12.3 GB`, or `31 MB` below a gigabyte, where one decimal of a GB
/// would read as none left.
pub fn size(bytes: u64) -> String {
    if bytes >= 1_000_000_000 {
        format!("{:.1} GB", bytes as f64 / 1e9)
    } else {
        format!("{} MB", bytes / 1_000_000)
    }
}

/// `6.1 days` or `9.5 h`.
pub fn days(left: Duration) -> String {
    let h = left.as_secs_f64() / 3600.0;
    if h >= 48.0 {
        format!("{:.1} days", h / 24.0)
    } else {
        format!("{h:.1} h")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: Duration = Duration::from_secs(60);
    const DAY: Duration = Duration::from_secs(86_400);
    /// 20 Hz of 48-byte gyro lines and 10 Hz of 96-byte attitude lines, bytes a minute.
    const PER_MIN: u64 = (20 * 48 + 10 * 96) * 60;

    /// Runs `minutes` of logging at `PER_MIN` from minute `from`, with the disk filling as it
    /// goes from `free` bytes; returns the notices with their minute.
    fn run(w: &mut SpaceWatch, from: u64, minutes: u64, free: u64) -> Vec<(u64, Notice)> {
        let mut out = Vec::new();
        for m in from..from + minutes {
            let written = m * PER_MIN;
            let avail = free.saturating_sub((m - from) * PER_MIN);
            if let (_, Some(n)) = w.check(MIN * m as u32, written, avail) {
                out.push((m, n));
            }
        }
        out
    }

    #[test]
    fn forecasts_the_days_left_from_the_write_rate() {
        let mut w = SpaceWatch::new(DAY * 7);
        let day_bytes = PER_MIN * 1440; // 165.9 MB a day
        assert_eq!(day_bytes, 165_888_000);
        for m in 0..10 {
            assert_eq!(
                w.check(MIN * m, m as u64 * PER_MIN, 100 * day_bytes).0,
                None
            );
        }
        let (left, n) = w.check(MIN * 10, 10 * PER_MIN, 100 * day_bytes);
        let left = left.expect("a rate after 10 min");
        assert!(
            (left.as_secs_f64() / 86_400.0 - 100.0).abs() < 1e-9,
            "{left:?}"
        );
        assert_eq!(n, None);
    }

    #[test]
    fn warns_once_then_daily_then_says_when_there_is_room() {
        let mut w = SpaceWatch::new(DAY * 7);
        let day_bytes = PER_MIN * 1440;
        // Six days of space: the warning comes once there is a rate, at minute 10.
        let got = run(&mut w, 0, 2800, 6 * day_bytes);
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(got[0].0, 10);
        let Notice::Low { left, .. } = got[0].1 else {
            panic!("{got:?}")
        };
        assert!((left.as_secs_f64() / 86_400.0 - (6.0 - 10.0 / 1440.0)).abs() < 1e-6);
        // Repeated a day later, not every minute in between.
        assert_eq!(got[1].0, 10 + 1440);
        // The operator frees space: 13 days left is not room yet (hysteresis), 15 is.
        assert_eq!(run(&mut w, 2800, 5, 13 * day_bytes), vec![]);
        let got = run(&mut w, 2805, 1, 15 * day_bytes);
        assert!(matches!(got[..], [(2805, Notice::Room { .. })]), "{got:?}");
        assert_eq!(run(&mut w, 2806, 100, 15 * day_bytes), vec![]);
    }

    #[test]
    fn nothing_written_is_no_forecast_and_a_zero_threshold_never_warns() {
        let mut w = SpaceWatch::new(DAY);
        for m in 0..100 {
            assert_eq!(w.check(MIN * m, 5, 1), (None, None));
        }
        let mut off = SpaceWatch::new(Duration::ZERO);
        assert!(run(&mut off, 0, 100, 1).is_empty());
        assert!(off.check(MIN * 100, 100 * PER_MIN, 1).0.is_some());
    }

    #[test]
    fn the_rate_is_the_trailing_six_hours() {
        let mut w = SpaceWatch::new(Duration::ZERO);
        // A day at ten times the rate, then seven hours at the normal one.
        for m in 0..1440u64 {
            w.check(MIN * m as u32, m * 10 * PER_MIN, 0);
        }
        let base = 1440 * 10 * PER_MIN;
        let mut left = None;
        for m in 1440..1440 + 420u64 {
            left = w
                .check(MIN * m as u32, base + (m - 1440) * PER_MIN, 1440 * PER_MIN)
                .0;
        }
        let days = left.unwrap().as_secs_f64() / 86_400.0;
        assert!((days - 1.0).abs() < 0.01, "{days}");
    }

    /// `df` is the oracle for the space left.
    #[test]
    fn available_agrees_with_df() {
        let dir = std::env::temp_dir();
        let ours = available(&dir).unwrap();
        let out = std::process::Command::new("df")
            .args(["-B1", "--output=avail"])
            .arg(&dir)
            .output()
            .unwrap();
        let text = String::from_utf8(out.stdout).unwrap();
        let df: u64 = text.lines().nth(1).unwrap().trim().parse().unwrap();
        let diff = ours.abs_diff(df) as f64;
        assert!(
            diff <= 0.01 * df.max(1 << 30) as f64,
            "statvfs {ours}, df {df}"
        );
        assert!(available(Path::new("/nonexistent/gyrofix")).is_err());
    }

    #[test]
    fn says_days_and_hours() {
        assert_eq!(days(DAY * 6 + DAY / 10), "6.1 days");
        assert_eq!(days(Duration::from_secs(9 * 3600 + 1800)), "9.5 h");
        assert_eq!(size(12_345_678_901), "12.3 GB");
        assert_eq!(size(31_457_280), "31 MB");
    }
}
