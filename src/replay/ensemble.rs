//! `gyrofix replay --ensemble 300s`: the correction averaged over fixed ensembles, as UHDAS's
//! `ens_hcorr.asc` has it, so that a CODAS user can compare gyrofix's correction with UHDAS's
//! or put it in its place.
//!
//! Ensembles are the intervals `[k·D, (k+1)·D)` of UTC (D the duration given; 300 s puts their
//! ends on the five minutes, as UHDAS's do). One line per ensemble that has rows, in the order
//! the replay reached them (after a step back of the logging clock an ensemble may come again):
//!
//! The first eight columns are UHDAS's, in its order and sign (its `ens_hcorr.asc` as
//! `quick_adcp.py` writes it), so that a script reading one reads the other; the ninth is
//! gyrofix's own:
//!
//! ```text
//! % enddday, mean head, last head, dhfix, stddh, ndh, badmask(bad==1) persist_win filled_by
//!  212.0034722    250.81    250.57      -1.10     0.24    1500  0    0  0
//! ```
//!
//! - `enddday`: the ensemble's end, decimal days since 1 January 00:00 UTC of the `yearbase` in
//!   the header (the year of the first row), as CODAS times are;
//! - `mean head`, `last head`: the gyro's heading, its circular mean over the ensemble and its
//!   last, degrees (UHDAS: "headings listed are original heading device");
//! - `dhfix`: the mean of dh = gyro − GPS heading, degrees: UHDAS's sign, the negative of
//!   gyrofix's correction (a-ghdg = GPS − gyro);
//! - `stddh`: its sample standard deviation (NaN for fewer than two rows);
//! - `ndh`: the rows averaged;
//! - `badmask`: 0 when the rows are the GPS's (source gps; the ensemble's other rows are then
//!   left out), 1 when no row had a GPS correction (UHDAS's "bad": dh filled in);
//! - `persist_win`: gyrofix's reading of UHDAS's column: the ensembles in a row without GPS up
//!   to this one (0 with GPS);
//! - `filled_by`: 0 GPS, 1 estimator, 2 model (whichever had more rows, when no row had GPS),
//!   3 every row uncorrected (source none or backup: `dhfix` NaN and `ndh` 0).

use super::sink::RowSink;
use super::ReplayCounts;
use crate::engine::{Corrected, Source};
use crate::time::{civil_from_days, day_of, days_from_civil, Micros, MICROS_PER_DAY};
use std::fmt::Write as _;
use std::io::Write;

/// Running mean and variance (Welford) of one ensemble's rows of one kind.
#[derive(Clone, Copy, Debug, Default)]
struct Acc {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Acc {
    fn add(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    fn sd(&self) -> f64 {
        if self.n < 2 {
            f64::NAN
        } else {
            (self.m2 / (self.n - 1) as f64).sqrt()
        }
    }
}

/// The ensembles, written as they close.
pub struct Ensembles<'a> {
    out: &'a mut dyn Write,
    len: Micros,
    /// The current ensemble's index `k` and its rows by source: gps, estimator, model, none.
    cur: Option<(i64, [Acc; 4])>,
    /// The current ensemble's gyro headings: their unit vectors' sum, and the last.
    heads: ((f64, f64), f64),
    /// Ensembles in a row without GPS.
    bad_run: u64,
    yearbase: Option<i64>,
    text: String,
    written: std::io::Result<()>,
    pub ensembles: u64,
}

/// The header's first lines; the yearbase line follows with the first row.
pub const HEADER: &str = "% gyrofix replay --ensemble: the heading correction per ensemble, \
as UHDAS's ens_hcorr.asc (docs/formats.md)\n\
% headings listed are original heading device\n\
% dh = gyro - GPS heading, degrees: the negative of gyrofix's correction (a-ghdg)\n\
% filled_by: 0 GPS, 1 estimator, 2 model (no GPS in the ensemble), 3 uncorrected\n";

impl<'a> Ensembles<'a> {
    /// Ensembles of `len` (more than zero) into `out`.
    pub fn new(out: &'a mut dyn Write, len: Micros) -> Ensembles<'a> {
        Ensembles {
            out,
            len: len.max(1),
            cur: None,
            heads: ((0.0, 0.0), f64::NAN),
            bad_run: 0,
            yearbase: None,
            text: String::new(),
            written: Ok(()),
            ensembles: 0,
        }
    }

    fn close(&mut self) {
        let Some((k, acc)) = self.cur.take() else {
            return;
        };
        let end = (k + 1) * self.len;
        let yearbase = *self.yearbase.get_or_insert_with(|| {
            let (y, _, _) = civil_from_days(day_of(k * self.len));
            let _ = write!(
                self.text,
                "% yearbase {y}: enddday is decimal days since {y}-01-01 00:00 UTC, at the ensemble's end\n\
                 % enddday, mean head, last head, dhfix, stddh, ndh, badmask(bad==1) persist_win filled_by\n"
            );
            y
        });
        let dday =
            (end - days_from_civil(yearbase, 1, 1) * MICROS_PER_DAY) as f64 / MICROS_PER_DAY as f64;
        let (a, filled) = if acc[0].n > 0 {
            (acc[0], 0)
        } else if acc[1].n + acc[2].n > 0 {
            if acc[1].n >= acc[2].n {
                (acc[1], 1)
            } else {
                (acc[2], 2)
            }
        } else {
            (Acc::default(), 3)
        };
        let mean = if a.n > 0 { -a.mean } else { f64::NAN };
        let ((s, c), last) = std::mem::replace(&mut self.heads, ((0.0, 0.0), f64::NAN));
        let head = if s.hypot(c) > 1e-9 {
            s.atan2(c).to_degrees().rem_euclid(360.0)
        } else {
            f64::NAN
        };
        let bad = filled != 0;
        self.bad_run = if bad { self.bad_run + 1 } else { 0 };
        let _ = writeln!(
            self.text,
            "{dday:12.7} {:>9} {:>9} {:>10} {:>8} {:7} {:2} {:4} {filled:2}",
            num2(head),
            num2(last),
            num2(mean),
            num2(a.sd()),
            a.n,
            u8::from(bad),
            self.bad_run
        );
        self.ensembles += 1;
        if self.text.len() >= 1 << 16 {
            self.flush_text();
        }
    }

    fn flush_text(&mut self) {
        if self.written.is_ok() {
            self.written = self.out.write_all(self.text.as_bytes());
        }
        self.text.clear();
    }
}

/// Two decimals, as UHDAS writes them, or `NaN` (which MATLAB's `load` and numpy's
/// `loadtxt` read).
fn num2(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "NaN".into()
    }
}

impl RowSink for Ensembles<'_> {
    fn start(&mut self, _: &[String]) {
        self.written = self.out.write_all(HEADER.as_bytes());
    }

    #[inline]
    fn push(&mut self, _: &[u8], _: usize, c: &Corrected) {
        let k = c.t.div_euclid(self.len);
        if self.cur.is_some_and(|(cur, _)| cur != k) {
            self.close();
        }
        if c.gyro_heading.is_finite() {
            let (s, co) = c.gyro_heading.to_radians().sin_cos();
            self.heads.0 .0 += s;
            self.heads.0 .1 += co;
            self.heads.1 = c.gyro_heading;
        }
        let (_, acc) = self.cur.get_or_insert((k, [Acc::default(); 4]));
        let i = match c.source {
            Source::Gps => 0,
            Source::Estimator => 1,
            Source::Model => 2,
            // A backup heading is no gyro corrected: counted with the rows without a correction.
            Source::None | Source::Backup => 3,
        };
        if i < 3 {
            acc[i].add(c.correction);
        } else {
            acc[3].n += 1;
        }
    }

    fn ok(&self) -> bool {
        self.written.is_ok()
    }

    fn finish(&mut self, _: &ReplayCounts) -> Result<(), String> {
        self.close();
        self.flush_text();
        std::mem::replace(&mut self.written, Ok(()))
            .and_then(|_| self.out.flush())
            .map_err(|e| format!("writing the ensembles: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sentence::{HeadingKind, Talker};
    use crate::time::parse_iso;

    fn row(t: &str, correction: f64, source: Source) -> Corrected {
        Corrected {
            t: parse_iso(t.as_bytes()).unwrap(),
            gyro_heading: 100.0,
            correction,
            corrected_heading: 100.0 + correction,
            source,
            uncertainty: 0.1,
            speed_error: None,
            lead: 0.0,
            gyro_kind: HeadingKind::Hdt,
            gyro_talker: Talker::HE,
        }
    }

    #[test]
    fn ensembles_average_dh_in_uhdas_sign_and_say_when_filled() {
        let mut out = Vec::new();
        let mut e = Ensembles::new(&mut out, 300_000_000);
        e.start(&["gyro".into()]);
        for r in [
            // 00:00-00:05: GPS rows (the estimator's left out).
            row("2014-08-01T00:00:10Z", 1.0, Source::Gps),
            row("2014-08-01T00:01:10Z", 2.0, Source::Gps),
            row("2014-08-01T00:02:10Z", 3.0, Source::Gps),
            row("2014-08-01T00:03:10Z", 9.0, Source::Estimator),
            // 00:05-00:10: no GPS: the model's rows, more than the estimator's.
            row("2014-08-01T00:05:00Z", 0.5, Source::Estimator),
            row("2014-08-01T00:06:00Z", 0.25, Source::Model),
            row("2014-08-01T00:07:00Z", 0.75, Source::Model),
            // 00:15-00:20: one uncorrected row.
            row("2014-08-01T00:15:00Z", 0.0, Source::None),
        ] {
            e.push(b"", 0, &r);
        }
        e.finish(&ReplayCounts::default()).unwrap();
        assert_eq!(e.ensembles, 3);
        let text = String::from_utf8(out).unwrap();
        let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('%')).collect();
        assert!(text.contains("% yearbase 2014: enddday is decimal days since 2014-01-01"));
        assert!(text.contains(
            "% enddday, mean head, last head, dhfix, stddh, ndh, badmask(bad==1) persist_win filled_by\n"
        ));
        // 2014-08-01 is day 213, decimal day 212; 00:05 is 0.0034722 d. The third has no GPS
        // either: the second ensemble without it in a row.
        assert_eq!(
            rows,
            [
                " 212.0034722    100.00    100.00      -2.00     1.00       3  0    0  0",
                " 212.0069444    100.00    100.00      -0.50     0.35       2  1    1  2",
                " 212.0138889    100.00    100.00        NaN      NaN       0  1    2  3",
            ]
        );
    }
}
