//! `gyrofix fit` on logs of a simulated box survey whose gyro follows the paper's Table 2: the
//! day-334 cos curve, the day-335 sin curve after the power failure, and a day with no course
//! near 180° on which Θi must be held ("Θi nominal as no courses near 180°").

mod common;

use common::{att, hdt, nmea, DAY334, S};
use gyrofix::config::{Config, Lag};
use gyrofix::engine::model::{ErrorModel, Form};
use gyrofix::time::{format_iso, MICROS_PER_DAY};
use std::io::Write;

fn write_day(g: &mut impl Write, a: &mut impl Write, day0: i64, curve: ErrorModel, legs: &[f64]) {
    let mut ts = [0u8; 27];
    let leg_len = 3600 * S;
    for i in 0..(86_400 * 2) {
        let t = day0 + i * S / 2;
        let k = ((t - day0) / leg_len) as usize;
        let truth = legs[k % legs.len()] + 1.5 * ((i as f64) * 0.07).sin();
        let gyro = truth - curve.value(truth);
        format_iso(t, &mut ts);
        writeln!(
            g,
            "{} {}",
            std::str::from_utf8(&ts).unwrap(),
            hdt("HE", (gyro.rem_euclid(360.0) * 100.0).round() / 100.0)
        )
        .unwrap();
        if i % 2 == 1 {
            writeln!(a, "{} {}", std::str::from_utf8(&ts).unwrap(), att(truth)).unwrap();
        }
        if i % 120 == 0 {
            // 67°05'S at noon on every day.
            writeln!(
                a,
                "{} {}",
                std::str::from_utf8(&ts).unwrap(),
                nmea("GPGGA,120000.00,6705.000,S,07000.000,W,1,08,1.0,10.0,M,,M,,")
            )
            .unwrap();
        }
    }
}

#[test]
fn the_daily_table_recovers_table_2() {
    let dir = common::Scratch::new("fit");
    let (gp, ap) = (dir.join("gyro.log"), dir.join("attitude.log"));
    {
        let mut g = std::io::BufWriter::new(std::fs::File::create(&gp).unwrap());
        let mut a = std::io::BufWriter::new(std::fs::File::create(&ap).unwrap());
        let d334 = ErrorModel {
            form: Form::Cos,
            theta_m: -1.11,
            theta_i: -2.89,
        };
        let d335 = ErrorModel {
            form: Form::Sin,
            theta_m: -2.77,
            theta_i: -1.34,
        };
        let d336 = ErrorModel {
            form: Form::Sin,
            theta_m: -3.49,
            theta_i: -1.34,
        };
        let survey = [0.0, 90.0, 180.0, 90.0];
        write_day(&mut g, &mut a, DAY334, d334, &survey);
        write_day(&mut g, &mut a, DAY334 + MICROS_PER_DAY, d335, &survey);
        // Courses near north only: Θi is not constrained.
        write_day(
            &mut g,
            &mut a,
            DAY334 + 2 * MICROS_PER_DAY,
            d336,
            &[350.0, 20.0, 60.0, 300.0],
        );
    }
    let mut cfg = Config::default();
    cfg.correction.lag = Lag::Fixed(0.0);
    let rows =
        gyrofix::cli::fit::fit_days(&cfg, std::slice::from_ref(&gp), std::slice::from_ref(&ap))
            .unwrap();
    let mut table = Vec::new();
    gyrofix::cli::fit::write_table(&rows, false, &mut table).unwrap();
    let table = String::from_utf8(table).unwrap();
    eprintln!("{table}");
    assert_eq!(rows.len(), 3, "{table}");
    let want = [
        (-1.11, -2.89, Form::Cos),
        (-2.77, -1.34, Form::Sin),
        (-3.49, -1.34, Form::Sin),
    ];
    for (r, (m, i, form)) in rows.iter().zip(want) {
        let f = r.fit.as_ref().unwrap();
        assert_eq!(f.model.form, form, "{table}");
        assert!(
            (f.model.theta_m - m).abs() < 0.05 && (f.model.theta_i - i).abs() < 0.05,
            "{table}"
        );
        assert!(f.steps > 1000, "{table}");
        assert!((r.noon_latitude.unwrap() - -(67.0 + 5.0 / 60.0)).abs() < 1e-6);
    }
    assert_eq!(
        rows[2].fit.as_ref().unwrap().comment,
        "Θi nominal as no courses near 180°"
    );
    assert!(
        table.contains("67°05'S")
            && table
                .lines()
                .nth(1)
                .unwrap()
                .trim_start()
                .starts_with("334"),
        "{table}"
    );
}
