//! `gyrofix replay --ensemble 300s`: the table of UHDAS's ens_hcorr.asc, checked against the
//! CSV of the same replay: per 300-s ensemble of UTC, the mean and standard deviation of
//! dh = gyro − GPS (the negative of the CSV's correction) over its GPS rows, their count, and
//! the estimator's or model's rows where it had none.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/nbp1406")
        .join(name)
}

fn replay(extra: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("replay")
        .arg("--gyro")
        .arg(data("NBP1406_gyr1-2014-08-01"))
        .arg("--attitude")
        .arg(data("NBP1406_seap-2014-08-01"))
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn each_ensemble_is_the_mean_dh_of_its_rows_in_uhdas_sign() {
    let csv = replay(&[]);
    let table = replay(&["--ensemble", "300s"]);
    assert!(table.contains("% yearbase 2014: enddday is decimal days since 2014-01-01 00:00 UTC"));
    // UHDAS's eight columns, in its order, then gyrofix's own.
    assert!(table.contains(
        "% enddday, mean head, last head, dhfix, stddh, ndh, badmask(bad==1) persist_win filled_by\n"
    ));
    // The CSV's rows by ensemble: (k, source) -> -corrections, and the last gyro heading.
    let mut by: std::collections::BTreeMap<i64, Vec<(String, f64)>> = Default::default();
    let mut last_head: std::collections::BTreeMap<i64, f64> = Default::default();
    for row in csv.lines().skip(1) {
        let f: Vec<&str> = row.split(',').collect();
        let t = gyrofix::time::parse_iso(f[0].as_bytes()).unwrap();
        let dh = -f[2].parse::<f64>().unwrap();
        let k = t.div_euclid(300_000_000);
        by.entry(k).or_default().push((f[4].to_string(), dh));
        last_head.insert(k, f[1].parse().unwrap());
    }
    let lines: Vec<Vec<&str>> = table
        .lines()
        .filter(|l| !l.starts_with('%'))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(lines.len(), by.len());
    let mut filled = 0;
    let mut run = 0;
    for (line, (k, rows)) in lines.iter().zip(&by) {
        assert_eq!(line.len(), 9, "{line:?}");
        let year0 = gyrofix::time::days_from_civil(2014, 1, 1) as f64;
        let dday = ((k + 1) * 300) as f64 / 86_400.0 - year0;
        assert!(
            (line[0].parse::<f64>().unwrap() - dday).abs() < 6e-8,
            "{line:?}"
        );
        assert!(
            (line[2].parse::<f64>().unwrap() - last_head[k]).abs() < 0.0051,
            "{line:?} last head {}",
            last_head[k]
        );
        let gps: Vec<f64> = rows.iter().filter(|r| r.0 == "gps").map(|r| r.1).collect();
        let (used, flag) = if gps.is_empty() {
            filled += 1;
            let est: Vec<f64> = rows
                .iter()
                .filter(|r| r.0 == "estimator")
                .map(|r| r.1)
                .collect();
            let model: Vec<f64> = rows
                .iter()
                .filter(|r| r.0 == "model")
                .map(|r| r.1)
                .collect();
            if est.len() >= model.len() {
                (est, "1")
            } else {
                (model, "2")
            }
        } else {
            (gps, "0")
        };
        let n = used.len() as f64;
        let mean = used.iter().sum::<f64>() / n;
        let sd = (used.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        // The CSV's four decimals and the table's two, as UHDAS writes them.
        assert!(
            (line[3].parse::<f64>().unwrap() - mean).abs() < 0.0051,
            "{line:?} {mean}"
        );
        assert!(
            (line[4].parse::<f64>().unwrap() - sd).abs() < 0.0051,
            "{line:?} {sd}"
        );
        assert_eq!(line[5], used.len().to_string());
        run = if flag == "0" { 0 } else { run + 1 };
        assert_eq!(line[6], if flag == "0" { "0" } else { "1" }, "{line:?}");
        assert_eq!(line[7], run.to_string(), "{line:?}");
        assert_eq!(line[8], flag);
    }
    assert!(
        filled > 0,
        "the NBP1406 hour has a GPS gap: an ensemble is filled"
    );
}
