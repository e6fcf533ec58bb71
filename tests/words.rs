//! Issue 24, "tell the people watching the truth": configuration errors in the words of whoever
//! edits the file (which key, what was given, what it takes), durations that are one duration,
//! settings quoted back as the file spells them, and replay figures named for what they are.

use gyrofix::config::Config;
use std::path::{Path, PathBuf};
use std::process::Command;

fn gyrofix() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrofix"))
}

fn parse_err(text: &str) -> String {
    Config::parse(text, Path::new("ship.toml"))
        .map(|_| panic!("accepted: {text}"))
        .unwrap_err()
        .to_string()
}

fn data(name: &str) -> String {
    format!("{}/tests/data/nbp1406/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A scratch file of its own, removed at the end.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str, text: &str) -> Scratch {
        let p =
            std::env::temp_dir().join(format!("gyrofix-words-{name}-{}.toml", std::process::id()));
        std::fs::write(&p, text).unwrap();
        Scratch(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn a_value_of_the_wrong_kind_is_said_in_words_with_file_and_line() {
    let f = Scratch::new("baud", "[gyro]\n# the Sperry\nbaud = \"19200\"\n");
    let out = gyrofix().arg("check-config").arg(&f.0).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let want = format!(
        "{}:3: key `gyro.baud`: \"19200\" is text; give a whole number without quotes, e.g. \
         baud = 19200",
        f.0.display()
    );
    assert!(err.contains(&want), "{want:?} not in {err}");
}

#[test]
fn every_kind_of_key_says_what_was_given_and_what_it_takes() {
    for (text, want) in [
        (
            "[screening]\npitch_max = \"20\"\n",
            "ship.toml:2: key `screening.pitch_max`: \"20\" is text; give a number without \
             quotes, e.g. pitch_max = 20",
        ),
        (
            "[gyro]\nrequired = \"yes\"\n",
            "ship.toml:2: key `gyro.required`: \"yes\" is text; give true or false without \
             quotes, e.g. required = true",
        ),
        (
            "[gyro]\ntimeout = 10\n",
            "ship.toml:2: key `gyro.timeout`: 10 is a number; give a duration in quotes, a \
             number joined to its unit: \"10s\", \"2min\", \"1h30m\", e.g. timeout = \"10s\"",
        ),
        (
            "[gyro]\nport = 5\n",
            "ship.toml:2: key `gyro.port`: 5 is a number; give a path in quotes, e.g. port = \"5\"",
        ),
        (
            "[gyro]\nbaud = -1\n",
            "ship.toml:2: key `gyro.baud`: -1 is out of range: give a whole number from 0 to \
             4294967295",
        ),
        (
            "[gyro]\nbaud = 1.5\n",
            "ship.toml:2: key `gyro.baud`: 1.5 is a number; give a whole number without quotes",
        ),
        (
            "[screening]\nimu_ok = 1\n",
            "ship.toml:2: key `screening.imu_ok`: 1 is a number; give a list in brackets, e.g. \
             imu_ok = [1]",
        ),
        (
            "[correction]\nmodel = 5\n",
            "ship.toml:2: key `correction.model`: 5 is a number; give a word in quotes: one of \
             \"auto\", \"cos\", \"sin\", e.g. model = \"auto\"",
        ),
        (
            "[[output]]\nkind = true\n",
            "ship.toml:2: key `output[0].kind`: true is a true/false; give a word in quotes: one \
             of \"serial\", \"udp\", \"stdout\", e.g. kind = \"serial\"",
        ),
        (
            "gyro = 5\n",
            "ship.toml:1: key `gyro`: 5 is a number; give a table: a [name] line, its keys on \
             the lines below, e.g. [gyro]",
        ),
    ] {
        let e = parse_err(text);
        assert_eq!(e, want, "{text}");
        for jargon in [
            "invalid type",
            "expected",
            "u32",
            "f64",
            "struct",
            "string or table",
        ] {
            assert!(!e.contains(jargon), "{jargon:?} in {e}");
        }
    }
}

/// humantime joins what spaces part: "1 0s" was ten seconds.
#[test]
fn a_duration_is_numbers_joined_to_their_units() {
    for bad in ["1 0s", "10 s", "1h 30"] {
        let e = parse_err(&format!("[gyro]\ntimeout = \"{bad}\"\n"));
        assert!(
            e.starts_with("ship.toml:2: key `gyro.timeout`: ")
                && e.contains("is not one duration: write each number joined to its unit, like \"10s\", \"2min\" or \"1h30m\""),
            "{bad}: {e}"
        );
    }
    let e = parse_err("[correction]\nlag = \"1 0s\"\n");
    assert!(e.contains("key `correction.lag`"), "{e}");
    for (good, secs) in [
        ("6h", 21600),
        ("1h30m", 5400),
        ("1h 30min", 5400),
        (" 2h 0m 30s ", 7230),
    ] {
        let c = Config::parse(
            &format!("[correction]\nfit_window = \"{good}\"\n"),
            Path::new("t"),
        )
        .unwrap_or_else(|e| panic!("{good}: {e}"));
        assert_eq!(c.correction.fit_window.0.as_secs(), secs, "{good}");
    }
}

#[test]
fn check_config_quotes_the_settings_as_the_file_spells_them() {
    let f = Scratch::new(
        "spell",
        "[gyro]\nport = \"/dev/null\"\n[attitude]\nport = \"/dev/zero\"\nformat = \"seapath\"\n\
         [correction]\nmodel = \"cos\"\n[status]\nsocket = \"\"\n",
    );
    let out = gyrofix().arg("check-config").arg(&f.0).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("model cos, attitude format seapath)"),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The column of `csv` named `name`, as numbers.
fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == name)
        .unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn the_summary_names_the_pair_figures_and_the_csv_columns_apart() {
    let out = gyrofix()
        .args([
            "replay",
            "--gyro",
            &data("NBP1406_gyr1-2014-08-01"),
            "--attitude",
            &data("NBP1406_seap-2014-08-01"),
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let csv = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    let summary = stderr.lines().last().unwrap();
    let fig = |k: &str| -> f64 {
        summary
            .split_whitespace()
            .find_map(|kv| kv.strip_prefix(k)?.strip_prefix('='))
            .unwrap_or_else(|| panic!("no {k} in {summary}"))
            .parse()
            .unwrap()
    };
    assert!(!summary.contains("mean_correction="), "{summary}");
    assert!(fig("sd_pair_a_ghdg") >= 0.0);
    let _ = fig("mean_pair_a_ghdg");
    let c = column(&csv, "correction");
    let n = c.len() as f64;
    let mean = c.iter().sum::<f64>() / n;
    let sd = (c.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // The CSV has four decimals, the summary four: a rounding apart.
    assert!(
        (fig("mean_csv_correction") - mean).abs() < 2e-4,
        "{mean} {summary}"
    );
    assert!(
        (fig("sd_csv_correction") - sd).abs() < 2e-4,
        "{sd} {summary}"
    );
}

#[test]
fn replay_help_gives_each_column_with_its_unit() {
    let out = gyrofix().args(["replay", "--help"]).output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    let flat = help.split_whitespace().collect::<Vec<_>>().join(" ");
    for want in [
        "time: UTC",
        "gyro_heading: degrees true",
        "correction: degrees, GPS − gyro",
        "added to the gyro heading",
        "corrected_heading: degrees true",
        "source: no unit",
        "uncertainty: degrees, 1σ",
        "speed_error: degrees",
        "Positive on northerly courses",
        "−0.505 at 9 kn on 215° at 22°S",
        "only with `apply_speed_error = true`",
        "mean_pair_a_ghdg",
        "mean_csv_correction",
    ] {
        assert!(flat.contains(want), "{want:?} not in {help}");
    }
    // The example is the formula's.
    let e = gyrofix::engine::speed::speed_error(9.0, 215.0, -22.0).unwrap();
    assert_eq!(format!("{e:.3}"), "-0.505");
}
