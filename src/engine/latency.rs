//! The attitude receiver's own latency: how long after the time it stamped a record with the
//! record reached the logging PC, measured from the record's time tag where it sends one.
//!
//! Each tag gives one value: the receipt time (the event's `t`) less the tag, the tag's day (a
//! UTC time of day) or week (a GPS time of week, less the leap seconds) taken from the receipt,
//! the difference wrapped into ± half a day or ± half a week. The latency is the median of the
//! last [`WINDOW`] values, so a record now and then delayed on the line moves it by nothing.
//!
//! Where the tags come from: an attitude record with its own (Ashtech `$PASHR,ATT`/`3DF`/`AT2`,
//! `$--PAT`, POS MV `$PASHR`) gives its own latency; a record without (Seapath `$PSXN,23`) takes
//! that of the GGA, RMC, ZDA and GST on the same input, the receiver's own sentences. The engine
//! only hands this the attitude input's, never the gyro's.
//!
//! It all assumes the logging PC's clock is disciplined (NTP or PTP): the receipt times are the
//! PC's, the tags the receiver's GPS-derived time. A latency that is negative, or above
//! [`MAX_LATENCY_S`], is no receiver's: the PC's clock is off, and the latency is not used
//! ([`Latency::in_use_s`] is `None`, [`Latency::clock_warning`] says so). Pure and deterministic:
//! driven by the event times only.

use crate::sentence::{Sentence, TimeTag};
use crate::time::{gps_micros, Micros, MICROS_PER_DAY, MICROS_PER_SEC, SECONDS_PER_WEEK};

/// Values the median is taken over: 32 s of a Seapath's ZDA and GGA at 1 Hz, 3 s of a 20 Hz
/// Ashtech. Even, so that two sentences of each epoch that arrive with different delays
/// (a Seapath 330's ZDA at 0.115 s and GGA at 0.125 s) give their midpoint whatever the
/// window's phase, not one or the other by turns.
pub const WINDOW: usize = 64;
/// Values needed before a latency is given: one delayed record among the first few would
/// otherwise be the median.
pub const MIN_VALUES: usize = 8;
/// Longer than this after its own time tag, a record says the PC's clock is off, not that the
/// receiver is slow. Receivers send a fix within its epoch: the Seapaths of NBP1406 0.12 s
/// after their tags, an Ashtech ADU within its 1 s output interval, the slowest 1 Hz fix
/// under a second, and a 4800-baud line's burst of sentences a second more. Three seconds is
/// above any of that and far below the tens of seconds a PC's clock drifts to without NTP, or
/// the whole seconds a wrong leap-second count or time zone puts it off by.
pub const MAX_LATENCY_S: f64 = 3.0;

/// Where the latency in use was measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TagSource {
    /// The attitude records' own time tags (Ashtech ATT/3DF/AT2, PAT, POS MV).
    Records,
    /// The GGA, RMC, ZDA and GST on the attitude input (a Seapath's `$PSXN,23` has none).
    Navigation,
}

impl TagSource {
    pub fn as_str(&self) -> &'static str {
        match self {
            TagSource::Records => "records",
            TagSource::Navigation => "navigation",
        }
    }

    /// In words, for the status: what the latency was measured from.
    pub fn words(&self) -> &'static str {
        match self {
            TagSource::Records => "the attitude records' own time tags",
            TagSource::Navigation => "the GGA/RMC/ZDA/GST time tags on the attitude line",
        }
    }
}

/// The head of what is said when the latency says the PC's clock is off: the journal's and the
/// status's words begin with it, and the web page's banner is it.
pub const CLOCK_LOOKS_OFF: &str = "the PC's clock looks off (is NTP or PTP running?)";

/// The latency measured and not used: the PC's clock looks off.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ClockWarning {
    /// The median receipt − tag, seconds: negative, or above [`MAX_LATENCY_S`].
    pub measured_s: f64,
    pub from: TagSource,
}

impl ClockWarning {
    /// What the status and the journal say.
    pub fn words(&self) -> String {
        let how = if self.measured_s < 0.0 {
            format!("{:.3} s before", -self.measured_s)
        } else {
            format!("{:.3} s after", self.measured_s)
        };
        format!(
            "{CLOCK_LOOKS_OFF}: the attitude receiver's sentences arrive {how} their own time \
             tags ({}); the attitude latency is not used",
            self.from.words()
        )
    }
}

/// The latency as the engine reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LatencyState {
    /// No tag seen yet (or fewer than [`MIN_VALUES`]).
    Unknown,
    /// Measured and plausible: in use.
    Trusted { latency_s: f64, from: TagSource },
    /// Measured and impossible for a receiver: the PC's clock is off.
    ClockOff(ClockWarning),
}

/// The median of the last [`WINDOW`] values, kept sorted as they come, so that the median is
/// there without sorting.
#[derive(Clone)]
struct Trailing {
    /// The values in arrival order, a ring: the oldest is at `next` once full.
    ring: [f64; WINDOW],
    next: usize,
    /// The same values, sorted (`len` of them).
    sorted: [f64; WINDOW],
    len: usize,
    /// The last tag measured: a sentence repeating it is the same fix sent again later in the
    /// burst (a Seapath 330's RMC, 0.4 s after its GGA of the same time), whose later arrival
    /// is the line's queue, not the receiver's latency.
    last_tag: Option<TimeTag>,
}

impl Trailing {
    fn new() -> Trailing {
        Trailing {
            ring: [0.0; WINDOW],
            next: 0,
            sorted: [0.0; WINDOW],
            len: 0,
            last_tag: None,
        }
    }

    fn push(&mut self, v: f64) {
        if self.len == WINDOW {
            let old = self.ring[self.next];
            // Present, as it was put in: the same bits.
            let at = self.sorted[..self.len].partition_point(|x| *x < old);
            self.sorted.copy_within(at + 1..self.len, at);
            self.len -= 1;
        }
        self.ring[self.next] = v;
        self.next = (self.next + 1) % WINDOW;
        let at = self.sorted[..self.len].partition_point(|x| *x < v);
        self.sorted.copy_within(at..self.len, at + 1);
        self.sorted[at] = v;
        self.len += 1;
    }

    /// The median (the mean of the middle two of an even count), once there are enough values.
    fn median(&self) -> Option<f64> {
        let n = self.len;
        if n < MIN_VALUES {
            return None;
        }
        let s = &self.sorted[..n];
        Some(if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        })
    }
}

/// The receiver's latency, from the records' tags and from the navigation sentences' tags.
#[derive(Clone)]
pub struct Latency {
    records: Trailing,
    navigation: Trailing,
    state: LatencyState,
}

impl Default for Latency {
    fn default() -> Self {
        Latency::new()
    }
}

impl Latency {
    pub fn new() -> Latency {
        Latency {
            records: Trailing::new(),
            navigation: Trailing::new(),
            state: LatencyState::Unknown,
        }
    }

    /// An attitude-input sentence received at `t`: its tag, if it has one, is measured.
    pub fn observe(&mut self, t: Micros, s: &Sentence) {
        let (tag, from) = match s {
            Sentence::Ashtech(a) => (a.time_tag, TagSource::Records),
            Sentence::PosMv(p) => (Some(TimeTag::Utc(p.time_of_day)), TagSource::Records),
            Sentence::Navigation(n) => (n.time_tag, TagSource::Navigation),
            _ => return,
        };
        if let Some(tag) = tag {
            self.tagged(t, tag, from);
        }
    }

    fn tagged(&mut self, t: Micros, tag: TimeTag, from: TagSource) {
        let w = match from {
            TagSource::Records => &mut self.records,
            TagSource::Navigation => &mut self.navigation,
        };
        if from == TagSource::Navigation && w.last_tag == Some(tag) {
            return;
        }
        w.last_tag = Some(tag);
        w.push(since_tag(t, tag));
        self.state = self.judge();
    }

    /// The records' own latency where they have tags, else the navigation sentences'.
    fn judge(&self) -> LatencyState {
        let (m, from) = match (self.records.median(), self.navigation.median()) {
            (Some(m), _) => (m, TagSource::Records),
            (None, Some(m)) => (m, TagSource::Navigation),
            (None, None) => return LatencyState::Unknown,
        };
        if (0.0..=MAX_LATENCY_S).contains(&m) {
            LatencyState::Trusted { latency_s: m, from }
        } else {
            LatencyState::ClockOff(ClockWarning {
                measured_s: m,
                from,
            })
        }
    }

    pub fn state(&self) -> LatencyState {
        self.state
    }

    /// The latency in use, seconds: `None` while unknown or not trusted.
    pub fn in_use_s(&self) -> Option<f64> {
        match self.state {
            LatencyState::Trusted { latency_s, .. } => Some(latency_s),
            _ => None,
        }
    }

    /// Where the latency in use was measured from.
    pub fn in_use_from(&self) -> Option<TagSource> {
        match self.state {
            LatencyState::Trusted { from, .. } => Some(from),
            _ => None,
        }
    }

    pub fn clock_warning(&self) -> Option<ClockWarning> {
        match self.state {
            LatencyState::ClockOff(w) => Some(w),
            _ => None,
        }
    }

    /// The PC's clock stepped: what was measured against the old clock says nothing now.
    pub fn clear(&mut self) {
        *self = Latency::new();
    }
}

/// Receipt time `t` less the time tag, seconds, the tag's day or week being the receipt's: the
/// difference wrapped into ± half a day (UTC time of day) or ± half a week (GPS time of week).
pub fn since_tag(t: Micros, tag: TimeTag) -> f64 {
    let (now_us, tag_s, period_us) = match tag {
        TimeTag::Utc(s) => (t.rem_euclid(MICROS_PER_DAY), s, MICROS_PER_DAY),
        TimeTag::GpsTow(s) => {
            let week = SECONDS_PER_WEEK * MICROS_PER_SEC;
            (gps_micros(t).rem_euclid(week), s, week)
        }
    };
    let period = period_us as f64 * 1e-6;
    let d = now_us as f64 * 1e-6 - tag_s;
    // Into [-period/2, period/2): a tag just before midnight received just after is a moment
    // ago, not most of a day ahead.
    (d + 0.5 * period).rem_euclid(period) - 0.5 * period
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::days_from_civil;

    #[test]
    fn the_tag_takes_the_receipts_day_and_week() {
        let midnight = days_from_civil(2014, 8, 1) * MICROS_PER_DAY;
        // NBP1406 seap: ZDA 000000.70 received 00:00:00.814.
        let d = since_tag(midnight + 814_000, TimeTag::Utc(0.70));
        assert!((d - 0.114).abs() < 1e-9, "{d}");
        // A tag of the day before received after midnight, and the other way round.
        let d = since_tag(midnight + 50_000, TimeTag::Utc(86_399.9));
        assert!((d - 0.15).abs() < 1e-6, "{d}");
        let d = since_tag(midnight - 50_000, TimeTag::Utc(0.1));
        assert!((d + 0.15).abs() < 1e-6, "{d}");
        // 2014 had 16 leap seconds: the GPS week began at Saturday 23:59:44 UTC.
        let sunday = days_from_civil(2014, 8, 3) * MICROS_PER_DAY;
        let d = since_tag(sunday - 16 * MICROS_PER_SEC + 200_000, TimeTag::GpsTow(0.0));
        assert!((d - 0.2).abs() < 1e-6, "{d}");
        let d = since_tag(
            sunday - 16 * MICROS_PER_SEC + 200_000,
            TimeTag::GpsTow(604_799.9),
        );
        assert!((d - 0.3).abs() < 1e-6, "{d}");
    }

    #[test]
    fn the_median_follows_the_window_and_ignores_a_late_record() {
        let mut w = Trailing::new();
        for i in 0..MIN_VALUES - 1 {
            w.push(0.1 + i as f64 * 1e-3);
        }
        assert_eq!(w.median(), None);
        w.push(5.0); // one delayed record
                     // 0.100 .. 0.106 and 5.0: the middle two are 0.103 and 0.104.
        assert!((w.median().unwrap() - 0.1035).abs() < 1e-12);
        for _ in 0..WINDOW {
            w.push(0.2);
        }
        // The old values, the late one too, have left the window.
        assert_eq!(w.median(), Some(0.2));
        assert_eq!(w.sorted[..w.len], [0.2; WINDOW]);
    }

    #[test]
    fn the_sorted_copy_is_the_window_sorted() {
        let mut w = Trailing::new();
        let mut all = Vec::new();
        // A deterministic jumble with repeats.
        let mut x: u64 = 12345;
        for _ in 0..500 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let v = ((x >> 33) % 50) as f64 * 0.01;
            w.push(v);
            all.push(v);
            let mut want: Vec<f64> = all[all.len().saturating_sub(WINDOW)..].to_vec();
            want.sort_by(f64::total_cmp);
            assert_eq!(&w.sorted[..w.len], &want[..]);
        }
    }
}
