//! The uncertainty's calibration on real logs, where there is no truth: some GPS attitude
//! records are **held back** from the engine, and each is compared with the corrected heading
//! sent at its own true instant (its receipt less the receiver's latency, `engine/latency.rs`),
//! interpolated between the rows either side: the heading's error, timing included, as the
//! simulator scores against its truth. `gyrofix fit` prints it and the report shows it.
//!
//! What is held back ([`HoldBack`]): every heading record of every `every_s`-th second (the
//! engine keeps the others, so the GPS rows are still GPS rows), and every record of the last
//! `gap` of each `period` (UTC), which makes GPS gaps whose estimator rows can be scored too.
//!
//! A held-back heading is the truth plus the receiver's own noise, so the row's σ is compared
//! widened by it: |corrected − GPS| against `√(σ² + gps_sd²)`. The records the engine would
//! have screened out (quality figures, pitch and roll, a-ghdg off by more than the outlier
//! limit, the gyro turning faster than `max_turn_rate` or silent) are not scored.

use crate::angle::{diff, wrap180};
use crate::config::Config;
use crate::engine::screen::{attitude_heading, screen};
use crate::engine::sigma::{Coverage, CoverageBySource};
use crate::engine::{Engine, Input, Source};
use crate::replay::{LogMerge, Logs, ReadOptions, ReplayCounts};
use crate::sentence;
use crate::time::{Micros, MICROS_PER_SEC};
use std::collections::VecDeque;
use std::path::PathBuf;

/// Output rows kept to find the two either side of a held-back record's instant (3 s of a
/// 20-Hz gyro; a receiver's latency is well under).
const RECENT_ROWS: usize = 64;

/// Which attitude records are held back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoldBack {
    /// Every heading record of every this-many-th second (0: none).
    pub every_s: u32,
    /// `(period, gap)`: every record of the last `gap` of each `period` (UTC); `None`: no gaps.
    pub gaps: Option<(Micros, Micros)>,
}

impl Default for HoldBack {
    /// One second in ten, and the last ten minutes of each hour.
    fn default() -> Self {
        HoldBack {
            every_s: 10,
            gaps: Some((3600 * MICROS_PER_SEC, 600 * MICROS_PER_SEC)),
        }
    }
}

impl HoldBack {
    /// Whether the attitude record at `t` is held back.
    pub fn holds(&self, t: Micros) -> bool {
        let second = t.div_euclid(MICROS_PER_SEC);
        let every = self.every_s > 0 && second.rem_euclid(self.every_s as i64) == 0;
        let gap = self
            .gaps
            .is_some_and(|(p, g)| p > 0 && t.rem_euclid(p) >= p - g);
        every || gap
    }
}

/// The held-back records' coverage, by the source of the row they were compared with.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Calibration {
    pub hold_back: Option<HoldBack>,
    pub by_source: CoverageBySource,
    /// Heading records held back, and of them those not scored (screened out, or no gyro).
    pub held: u64,
    pub unscored: u64,
    /// The GPS's own noise the σ was widened by, degrees.
    pub gps_sd: f64,
}

impl Calibration {
    pub fn coverage(&self, s: Source) -> &Coverage {
        self.by_source.get(s)
    }

    /// The table: per source with rows, n, within 1σ, within 2σ.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let what = match self.hold_back {
            Some(h) => {
                let mut parts = Vec::new();
                if h.every_s > 0 {
                    parts.push(format!("1 second in {}", h.every_s));
                }
                if let Some((p, g)) = h.gaps {
                    parts.push(format!(
                        "the last {} min of every {} min",
                        g / (60 * MICROS_PER_SEC),
                        p / (60 * MICROS_PER_SEC)
                    ));
                }
                parts.join(" and ")
            }
            None => "nothing".into(),
        };
        let _ = writeln!(
            out,
            "uncertainty against GPS held back from the engine ({what}; {} records, {} not scored; σ widened by the GPS's own {:.3}°):",
            self.held, self.unscored, self.gps_sd
        );
        out.push_str(&self.by_source.table("source", 30));
        out
    }
}

/// A held-back heading waiting for the gyro to pass its instant.
#[derive(Clone, Copy, Debug)]
struct Held {
    t: Micros,
    heading: f64,
}

/// [`held_back`] of the primary pair of several units: the first gyro's files with the first
/// receiver's, as `gyrofix fit` fits them.
pub fn held_back_logs(
    cfg: &Config,
    logs: &Logs,
    read: &ReadOptions,
    hb: HoldBack,
) -> Result<(Calibration, ReplayCounts), String> {
    let of = |input: Input| -> Vec<PathBuf> {
        logs.files
            .iter()
            .filter(|f| f.input == input && f.unit == 0)
            .map(|f| f.path.clone())
            .collect()
    };
    held_back(cfg, &of(Input::Gyro), &of(Input::Attitude), read, hb)
}

/// Runs the logs through a fresh engine of `cfg` with the records `hb` names held back, and
/// scores each against the corrected heading at its instant.
pub fn held_back(
    cfg: &Config,
    gyro: &[PathBuf],
    attitude: &[PathBuf],
    read: &ReadOptions,
    hb: HoldBack,
) -> Result<(Calibration, ReplayCounts), String> {
    let params = cfg.engine_params();
    let mut engine = Engine::new(&params);
    let mut merge = LogMerge::open_with(gyro, attitude, read)?;
    let sc = &params.screening;
    let mut cal = Calibration {
        hold_back: Some(hb),
        gps_sd: params.uncertainty.gps_sd,
        ..Calibration::default()
    };
    let mut waiting: VecDeque<Held> = VecDeque::new();
    let mut recent: VecDeque<(Micros, f64)> = VecDeque::with_capacity(RECENT_ROWS);
    let counts = merge.for_each(|t, input, _, line| {
        if input == Input::Attitude && hb.holds(t) {
            let opts = engine.parse_options(Input::Attitude);
            if let Ok(s) = sentence::parse(line, opts) {
                if let Some((h, family)) = attitude_heading(&s) {
                    // One record per instant: a Seapath sends its heading twice (HDT, PSXN,23).
                    let dup = waiting.back().is_some_and(|w| (t - w.t).abs() < 50_000);
                    if family.allowed(params.attitude_format) && !dup {
                        cal.held += 1;
                        if screen(&s, sc, None).is_empty() {
                            waiting.push_back(Held { t, heading: h });
                        } else {
                            cal.unscored += 1;
                        }
                    }
                    return;
                }
            }
        }
        let Some(c) = engine.handle(t, input, line) else {
            return;
        };
        if recent.len() == RECENT_ROWS {
            recent.pop_front();
        }
        recent.push_back((c.t, c.corrected_heading));
        // The held-back heading is the ship's at its true instant (receipt less the receiver's
        // latency): scored against the heading sent at that instant, interpolated between the
        // rows either side, as the simulator scores against its truth.
        while let Some(w) = waiting.front().copied() {
            let at = engine.true_instant(w.t);
            if at > c.t {
                break;
            }
            waiting.pop_front();
            // The rows either side of the instant (a 5-Hz gyro's last row before the record
            // arrived may already be past it).
            let after = recent
                .iter()
                .position(|r| r.0 >= at)
                .unwrap_or(recent.len());
            let (t1, h1) = recent
                .get(after)
                .copied()
                .unwrap_or((c.t, c.corrected_heading));
            let Some((t0, h0)) = after
                .checked_sub(1)
                .and_then(|i| recent.get(i).copied())
                .filter(|p| t1 - p.0 <= sc.max_gyro_gap)
            else {
                cal.unscored += 1;
                continue;
            };
            let span = (t1 - t0) as f64 / 1e6;
            let step = diff(h1, h0);
            if span > 0.0 && (step / span).abs() > sc.max_turn_rate {
                cal.unscored += 1;
                continue;
            }
            let frac = if span > 0.0 {
                (at - t0) as f64 / 1e6 / span
            } else {
                1.0
            };
            let err = wrap180(h0 + frac * step - w.heading);
            if err.abs() > sc.outlier {
                cal.unscored += 1;
                continue;
            }
            cal.by_source
                .add(c.source, err, c.uncertainty.hypot(cal.gps_sd));
        }
    });
    cal.unscored += waiting.len() as u64;
    Ok((cal, counts))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_back_names_every_tenth_second_and_the_end_of_each_hour() {
        let hb = HoldBack::default();
        let s = MICROS_PER_SEC;
        assert!(hb.holds(0) && hb.holds(10 * s + 900_000) && hb.holds(-10 * s));
        assert!(!hb.holds(s) && !hb.holds(19 * s + 999_999));
        // 00:50:00 to 01:00:00 is the gap.
        assert!(!hb.holds(3000 * s - 1 - 5 * s) && hb.holds(3001 * s) && hb.holds(3599 * s));
        assert!(!hb.holds(3601 * s));
        let none = HoldBack {
            every_s: 0,
            gaps: None,
        };
        assert!(!none.holds(0));
    }
}
