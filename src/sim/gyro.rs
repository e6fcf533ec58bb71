//! The gyrocompass: true heading, delayed, lagged by its first-order response, minus its error,
//! quantised to 0.1° inside and printed with two decimals as `$HEHDT,ddd.dd,T*hh`.
//!
//! The response (`SimConfig`): a pure delay `gyro_delay_s` (default 0) and a first-order lag
//! `gyro_lag_s` (default 0.8 s): the reading at t is the lagged heading of t − delay, the lag
//! solved exactly for a heading that changes linearly between readings.
//!
//! The error is written as the correction a-ghdg = true − gyro (the sign of the paper's Table 2
//! and of the engine):
//!
//! `correction(t, h, L) = curve(h) + latitude(L) + drift(t) + diurnal(t) + jitter(t)`
//!
//! - `curve`: the paper's eq. 2 with Table 2's parameters: day 334, cosine form, Θm −1.11°,
//!   Θi −2.89° (cusp at 180°); after the power failure (the `powerfail` scenario), day 335, sine
//!   form, Θm −2.77°, Θi −1.34° (cusp at 0°). Evaluated at the gyro's own (lagged) heading.
//!   With `gyro_settle_s` > 0 the term settles after a course change instead of following the
//!   heading at once: it relaxes towards `curve(gyro heading)` with that time constant, solved
//!   exactly for the target held over each reading's interval (0.2 s at 5 Hz); it starts (and
//!   restarts after the power cut) at its settled value.
//! - `latitude`: `−k·(sec L − sec 67°05′)`, zero at day 334's noon latitude, with k set so that
//!   52°S → 61°S moves the correction by −1.5° as in the paper's Fig. 3 (Drake Passage).
//! - `drift`: three slow sinusoids (periods of about 1, 2 and 4 days, amplitudes 0.05–0.12°,
//!   random phases): the drift with time of Fig. 2.
//! - `diurnal`: 0.25° × cos(2π(UTC − 12 h)/24 h), largest at 12 UTC as in Fig. 2.
//! - `jitter`: a first-order Gauss–Markov process, σ 0.02°, 60 s: the gyro's own short-period
//!   wander (Fig. 2's "less than 0.1°" with the quantisation).
//!
//! Stationary at 52°S the drift and diurnal terms add to peak-to-peak swings of up to about 0.8°
//! over days, Fig. 2's figure.
//!
//! A second gyro ([`SECOND_GYRO`]) has curves of its own and a constant bias, its correction
//! about 1° smaller in size than the first's at every heading (its raw heading about 1° lower), with drift phases and jitter of its own
//! stream. The primary gyro can fail (`SimConfig::gyro_fail`): silent, as in the power cut.

use super::rng::{Rng, Stream};
use super::ship::Sines;
use super::SimConfig;
use crate::angle::{wrap180, wrap360};
use crate::time::{Micros, MICROS_PER_DAY};

/// Form of the heading-dependent error (paper eq. 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveForm {
    /// `(Θm − Θi)·|cos(h/2)| + Θi`: cusp at 180°.
    Cos,
    /// `(Θi − Θm)·|sin(h/2)| + Θm`: cusp at 0°.
    Sin,
}

/// The heading-dependent part of the correction: Θm at heading 0°, Θi at 180°.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Curve {
    pub form: CurveForm,
    pub theta_m: f64,
    pub theta_i: f64,
}

impl Curve {
    /// Correction (true − gyro) at gyro heading `h`, degrees.
    pub fn at(&self, h: f64) -> f64 {
        let half = (h / 2.0).to_radians();
        match self.form {
            CurveForm::Cos => (self.theta_m - self.theta_i) * half.cos().abs() + self.theta_i,
            CurveForm::Sin => (self.theta_i - self.theta_m) * half.sin().abs() + self.theta_m,
        }
    }
}

/// Table 2, day 334 (before the power failure).
pub const DAY_334: Curve = Curve {
    form: CurveForm::Cos,
    theta_m: -1.11,
    theta_i: -2.89,
};
/// Table 2, day 335 (after the power failure, new form).
pub const DAY_335: Curve = Curve {
    form: CurveForm::Sin,
    theta_m: -2.77,
    theta_i: -1.34,
};
/// One gyro's error curves: before and after the power failure, and a constant bias added to both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorCurves {
    pub before: Curve,
    pub after: Curve,
    pub bias: f64,
}

/// The primary gyro: Table 2.
pub const FIRST_GYRO: ErrorCurves = ErrorCurves {
    before: DAY_334,
    after: DAY_335,
    bias: 0.0,
};
/// The second gyro: a correction 0.96° (at 0°) to 1.04° (at 180°) smaller in size than the
/// first's before the power failure, 1.04–1.12° after it.
pub const SECOND_GYRO: ErrorCurves = ErrorCurves {
    before: Curve {
        form: CurveForm::Cos,
        theta_m: -0.25,
        theta_i: -1.95,
    },
    after: Curve {
        form: CurveForm::Sin,
        theta_m: -1.75,
        theta_i: -0.40,
    },
    bias: 0.1,
};

/// Latitude at which the latitude term is zero: day 334's noon latitude, 67°05′S.
pub const LATITUDE_REF: f64 = 67.0 + 5.0 / 60.0;
/// Amplitude of the diurnal term, degrees.
pub const DIURNAL_AMPLITUDE: f64 = 0.25;
const JITTER_SD: f64 = 0.02;
const JITTER_TAU_S: f64 = 60.0;

fn sec(deg: f64) -> f64 {
    1.0 / deg.to_radians().cos()
}

/// Gain of the latitude term: 1.5° between 52° and 61° (Fig. 3).
pub fn latitude_gain() -> f64 {
    1.5 / (sec(61.0) - sec(52.0))
}

/// The gyro's error, apart from the random jitter, as a function of time, heading and latitude.
#[derive(Clone, Debug)]
pub struct GyroModel {
    /// Start and end of the power cut, after which `after` replaces `before`.
    power_cut: Option<(Micros, Micros)>,
    before: Curve,
    after: Curve,
    /// Added to the curve (zero for the primary gyro).
    pub bias: f64,
    start: Micros,
    drift: Sines<3>,
}

impl GyroModel {
    pub(crate) fn new(cfg: &SimConfig, curves: ErrorCurves, rng: &mut Rng) -> GyroModel {
        let day = 3600.0 * 24.0;
        let drift = Sines::random(
            rng,
            [(0.05, 0.07), (0.07, 0.10), (0.09, 0.12)],
            [
                (0.9 * day, 1.3 * day),
                (1.8 * day, 2.4 * day),
                (3.5 * day, 4.5 * day),
            ],
        );
        GyroModel {
            power_cut: cfg.power_cut(),
            before: curves.before,
            after: curves.after,
            bias: curves.bias,
            start: cfg.start,
            drift,
        }
    }

    /// The heading-dependent curve in force at `t` (during the cut the gyro is off; the new curve
    /// is reported).
    pub fn curve(&self, t: Micros) -> Curve {
        match self.power_cut {
            Some((c0, _)) if t >= c0 => self.after,
            _ => self.before,
        }
    }

    /// The latitude term, degrees (`latitude` signed, either hemisphere).
    pub fn latitude_term(latitude: f64) -> f64 {
        let l = latitude.abs().min(85.0);
        -latitude_gain() * (sec(l) - sec(LATITUDE_REF))
    }

    /// The slow drift with time since the start, degrees.
    pub fn drift(&self, t: Micros) -> f64 {
        self.drift.at((t - self.start) as f64 / 1e6)
    }

    /// The diurnal term, largest at 12 UTC, degrees.
    pub fn diurnal(t: Micros) -> f64 {
        let day_frac = t.rem_euclid(MICROS_PER_DAY) as f64 / MICROS_PER_DAY as f64;
        DIURNAL_AMPLITUDE * (std::f64::consts::TAU * (day_frac - 0.5)).cos()
    }

    /// Everything but the curve: latitude, drift, diurnal, bias.
    pub fn offset(&self, t: Micros, latitude: f64) -> f64 {
        Self::latitude_term(latitude) + self.drift(t) + Self::diurnal(t) + self.bias
    }

    /// The correction (true − gyro) at `t` for gyro heading `h` at `latitude`, without jitter.
    pub fn correction(&self, t: Micros, h: f64, latitude: f64) -> f64 {
        self.curve(t).at(h) + self.offset(t, latitude)
    }
}

/// One gyro reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Reading {
    /// The heading as printed, degrees.
    pub printed: f64,
    /// In hundredths of a degree, 0..36000.
    pub hundredths: i64,
}

/// The gyro's state: its schedule, lag, jitter.
#[derive(Clone, Debug)]
pub(crate) struct Gyro {
    pub model: GyroModel,
    rng: Rng,
    start: Micros,
    period: f64,
    k: u64,
    lag_s: f64,
    /// The pure delay, microseconds: the heading read at t is the ship's of t − delay.
    delay: Micros,
    /// Settling time constant of the curve term, seconds (0: at once).
    settle_s: f64,
    /// Quantisation step in hundredths of a degree (10 = 0.1°).
    step: i64,
    /// (time, delayed true heading, lag error, curve term) at the last reading, reset after a
    /// power cut.
    last: Option<(Micros, f64, f64, f64)>,
    jitter: f64,
    /// When it sends nothing: the power cut, and (the primary only) its failure.
    silent: [Option<(Micros, Micros)>; 2],
    /// Seeds the per-sentence timing jitter.
    timing_key: u64,
}

impl Gyro {
    /// The primary gyro.
    #[cfg(test)]
    pub fn new(cfg: &SimConfig) -> Gyro {
        Gyro::unit(cfg, 0)
    }

    /// Gyro `unit` (0: the primary, [`FIRST_GYRO`]; 1: [`SECOND_GYRO`]).
    pub fn unit(cfg: &SimConfig, unit: usize) -> Gyro {
        let mut rng = Rng::for_unit(cfg.seed, Stream::Gyro, unit);
        let curves = if unit == 0 { FIRST_GYRO } else { SECOND_GYRO };
        let model = GyroModel::new(cfg, curves, &mut rng);
        let jitter = JITTER_SD * rng.normal();
        let timing_key = rng.u64();
        Gyro {
            model,
            rng,
            start: cfg.start,
            period: 1e6 / cfg.gyro_hz,
            k: 0,
            lag_s: cfg.gyro_lag_s,
            delay: (cfg.gyro_delay_s * 1e6).round() as Micros,
            settle_s: cfg.gyro_settle_s,
            step: ((cfg.gyro_resolution * 100.0).round() as i64).max(1),
            last: None,
            jitter,
            silent: [
                cfg.power_cut(),
                if unit == 0 {
                    cfg.gyro_fail_window()
                } else {
                    None
                },
            ],
            timing_key,
        }
    }

    /// Time of the next sentence (nominal rate, up to 2 ms of serial timing jitter), skipping the
    /// power cut and the failure. Call [`Gyro::advance`] once it has been used.
    pub fn next_time(&mut self) -> Micros {
        loop {
            let nominal = self.start + (self.k as f64 * self.period).round() as Micros;
            if self
                .silent
                .iter()
                .flatten()
                .any(|&(c0, c1)| nominal >= c0 && nominal < c1)
            {
                self.k += 1;
                self.last = None;
                continue;
            }
            // Deterministic jitter from the index, so that peeking twice gives the same time.
            let j = (splitmix_u64(self.k ^ self.timing_key) % 2000) as Micros;
            return nominal + j;
        }
    }

    pub fn advance(&mut self) {
        self.k += 1;
    }

    /// The reading at `t` of a ship at `latitude` whose true heading at time u is
    /// `heading_at(u)`: the gyro asks for it at `t − delay` only.
    pub fn read(
        &mut self,
        t: Micros,
        mut heading_at: impl FnMut(Micros) -> f64,
        latitude: f64,
    ) -> Reading {
        let heading = heading_at(t - self.delay);
        let dt = self.last.map(|(t0, ..)| (t - t0) as f64 / 1e6);
        // First-order lag, solved exactly for a heading that changes linearly between readings:
        // e' = −e/τ − ḣ, with e = lagged − true.
        let err = match (self.last, dt) {
            (Some((_, h0, e0, _)), Some(dt)) if self.lag_s > 0.0 => {
                let hdot = wrap180(heading - h0) / dt.max(1e-6);
                let a = (-dt / self.lag_s).exp();
                e0 * a - self.lag_s * hdot * (1.0 - a)
            }
            _ => 0.0,
        };
        // Jitter: exact AR(1) step of the Gauss–Markov process.
        if let Some(dt) = dt {
            let a = (-dt / JITTER_TAU_S).exp();
            self.jitter = self.jitter * a + JITTER_SD * (1.0 - a * a).sqrt() * self.rng.normal();
        }
        let lagged = wrap360(heading + err);
        // The curve term: at once, or relaxing towards its value at the gyro's heading.
        let target = self.model.curve(t).at(lagged);
        let curve = match (self.last, dt) {
            (Some((.., c0)), Some(dt)) if self.settle_s > 0.0 => {
                target + (c0 - target) * (-dt / self.settle_s).exp()
            }
            _ => target,
        };
        self.last = Some((t, heading, err, curve));
        let correction = curve + self.model.offset(t, latitude);
        let gyro = wrap360(lagged - correction - self.jitter);
        let q = ((gyro * 100.0 / self.step as f64).round() as i64 * self.step).rem_euclid(36_000);
        Reading {
            printed: q as f64 / 100.0,
            hundredths: q,
        }
    }
}

fn splitmix_u64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// `$HEHDT,ddd.dd,T*hh` for a reading.
pub(crate) fn hdt_line(r: &Reading) -> String {
    let mut s = String::with_capacity(24);
    s.push_str("$HEHDT,");
    super::nmea::push_units(&mut s, r.hundredths, 2, 3);
    s.push_str(",T");
    super::nmea::finish(&mut s);
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Scenario;

    #[test]
    fn curves_have_table_2_values_at_0_and_180() {
        assert!((DAY_334.at(0.0) + 1.11).abs() < 1e-12);
        assert!((DAY_334.at(180.0) + 2.89).abs() < 1e-12);
        assert!((DAY_334.at(360.0) + 1.11).abs() < 1e-12);
        assert!((DAY_335.at(0.0) + 2.77).abs() < 1e-12);
        assert!((DAY_335.at(180.0) + 1.34).abs() < 1e-12);
        // Cusps: the cos form is continuous but not smooth at 180°, the sin form at 0°.
        assert!((DAY_334.at(179.0) - DAY_334.at(181.0)).abs() < 1e-12);
        assert!((DAY_335.at(1.0) - DAY_335.at(359.0)).abs() < 1e-12);
    }

    #[test]
    fn second_gyros_correction_is_about_a_degree_smaller() {
        let total = |c: &ErrorCurves, after: bool, h: f64| {
            (if after { c.after } else { c.before }).at(h) + c.bias
        };
        for after in [false, true] {
            for k in 0..360 {
                let h = k as f64;
                let d = total(&SECOND_GYRO, after, h) - total(&FIRST_GYRO, after, h);
                assert!((0.95..=1.13).contains(&d), "after {after}, {h}°: {d}");
            }
        }
        assert!(
            (total(&SECOND_GYRO, false, 0.0) - total(&FIRST_GYRO, false, 0.0) - 0.96).abs() < 1e-9
        );
    }

    #[test]
    fn latitude_term_reproduces_fig_3() {
        let d = GyroModel::latitude_term(-61.0) - GyroModel::latitude_term(-52.0);
        assert!((d + 1.5).abs() < 1e-9, "{d}");
        assert!(GyroModel::latitude_term(-LATITUDE_REF).abs() < 1e-12);
    }

    #[test]
    fn diurnal_term_peaks_at_noon() {
        let noon = 334 * MICROS_PER_DAY + MICROS_PER_DAY / 2;
        assert!((GyroModel::diurnal(noon) - DIURNAL_AMPLITUDE).abs() < 1e-12);
        assert!((GyroModel::diurnal(noon + MICROS_PER_DAY / 2) + DIURNAL_AMPLITUDE).abs() < 1e-12);
    }

    #[test]
    fn power_cut_switches_the_curve() {
        let cfg = SimConfig {
            scenario: Scenario::Powerfail,
            ..SimConfig::default()
        };
        let mut rng = Rng::new(1, Stream::Gyro);
        let m = GyroModel::new(&cfg, FIRST_GYRO, &mut rng);
        let (c0, _) = cfg.power_cut().unwrap();
        assert_eq!(m.curve(c0 - 1), DAY_334);
        assert_eq!(m.curve(c0), DAY_335);
    }

    #[test]
    fn lag_follows_a_steady_turn_by_tau() {
        let cfg = SimConfig {
            gyro_lag_s: 0.8,
            ..SimConfig::default()
        };
        let mut g = Gyro::new(&cfg);
        // A steady 1°/s turn: after a few τ the gyro trails by 0.8° (lag × rate).
        let mut last = 0.0;
        for k in 0..100 {
            let t = cfg.start + k * 200_000;
            let h = wrap360(10.0 + k as f64 * 0.2);
            let r = g.read(t, |_| h, -LATITUDE_REF);
            let c = g.model.correction(t, wrap360(h - 0.8), -LATITUDE_REF);
            last = wrap180(h - r.printed) - c;
        }
        // Quantisation 0.1° and jitter 0.02°: within 0.1°.
        assert!((last - 0.8).abs() < 0.1, "{last}");
    }

    /// The gyro's correction less its offset terms: the curve term plus jitter and quantisation.
    fn curve_seen(g: &Gyro, t: Micros, h: f64, r: &Reading) -> f64 {
        wrap180(h - r.printed) - g.model.offset(t, -LATITUDE_REF)
    }

    #[test]
    fn a_step_in_heading_shows_up_exactly_the_delay_later() {
        let cfg = SimConfig {
            gyro_lag_s: 0.0,
            gyro_delay_s: 0.4,
            gyro_resolution: 0.01,
            ..SimConfig::default()
        };
        let mut g = Gyro::new(&cfg);
        // The ship turns from 10° to 50° at once at `step`.
        let step = cfg.start + 60_000_000;
        let ship = |u: Micros| if u < step { 10.0 } else { 50.0 };
        let delay = 400_000;
        let mut times: Vec<Micros> = (0..600).map(|k| cfg.start + k * 200_000).collect();
        times.extend([step + delay - 1, step + delay, step + delay + 1]);
        times.sort();
        for t in times {
            let mut asked = Vec::new();
            let r = g.read(
                t,
                |u| {
                    asked.push(u);
                    ship(u)
                },
                -LATITUDE_REF,
            );
            assert_eq!(asked, [t - delay]);
            // Uncorrected by the curve, the reading is the heading of 0.4 s before, within the
            // curve's 1.11°–2.89° and the jitter.
            let seen = wrap180(r.printed + g.model.correction(t, r.printed, -LATITUDE_REF));
            let expect = if t < step + delay { 10.0 } else { 50.0 };
            assert!(
                (seen - expect).abs() < 0.2,
                "{t}: {seen}, expected {expect}"
            );
        }
    }

    #[test]
    fn after_a_turn_the_curve_term_settles_63_percent_in_one_time_constant() {
        let tau = 600.0;
        for settle in [0.0, tau] {
            let cfg = SimConfig {
                gyro_lag_s: 0.0,
                gyro_settle_s: settle,
                gyro_resolution: 0.01,
                ..SimConfig::default()
            };
            let mut g = Gyro::new(&cfg);
            // An hour at 000° (settled at Θm −1.11°), then 180° (Θi −2.89°) for 52 min, 1 Hz.
            let turn = cfg.start + 3_600_000_000;
            let at = |t: Micros| if t < turn { 0.0 } else { 180.0 };
            let mut seen = Vec::new();
            for k in 0..(3600 + 3100) {
                let t = cfg.start + k * 1_000_000;
                let r = g.read(t, |_| at(t), -LATITUDE_REF);
                seen.push((t, curve_seen(&g, t, at(t), &r)));
            }
            let curve_at = |secs: f64| {
                let t = turn + (secs * 1e6) as Micros;
                seen.iter().find(|s| s.0 >= t).unwrap().1
            };
            // Jitter 0.02° (one sigma) and the 0.01° step: within 0.08°.
            assert!((curve_at(-1.0) + 1.11).abs() < 0.08, "{}", curve_at(-1.0));
            let change = -2.89 - -1.11;
            if settle == 0.0 {
                assert!((curve_at(0.0) + 2.89).abs() < 0.08, "{}", curve_at(0.0));
            } else {
                // 1 − 1/e of the change after τ, 1 − e^−1/60 after 10 s, 1 − e^−5 after 5τ.
                let frac = |secs: f64| (curve_at(secs) + 1.11) / change;
                assert!((frac(tau) - 0.632).abs() < 0.05, "{}", frac(tau));
                assert!(frac(10.0).abs() < 0.06, "{}", frac(10.0));
                assert!(
                    (frac(5.0 * tau) - 0.993).abs() < 0.05,
                    "{}",
                    frac(5.0 * tau)
                );
            }
        }
    }

    #[test]
    fn printed_heading_is_quantised_and_never_360() {
        let cfg = SimConfig::default();
        let mut g = Gyro::new(&cfg);
        for k in 0..2000 {
            let t = cfg.start + k * 200_000;
            let r = g.read(t, |_| wrap360(k as f64 * 0.1793), -67.0);
            assert_eq!(r.hundredths % 10, 0);
            assert!((0..36_000).contains(&r.hundredths));
            let line = hdt_line(&r);
            assert!(crate::sim::nmea::checksum_ok(&line), "{line}");
            let printed: f64 = line[7..13].parse().unwrap();
            assert_eq!(printed, r.printed, "{line}");
        }
    }
}
