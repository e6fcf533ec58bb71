//! The configuration's tests: parsing, the line and key of every error, and the bounds.

use super::*;

fn parse(s: &str) -> Result<Config, ConfigError> {
    Config::parse(s, Path::new("test.toml"))
}

/// The engine's own defaults (for tests without a file) are the configuration's.
#[test]
fn the_default_config_composes_the_engines_default_params() {
    assert_eq!(
        Config::default().engine_params(),
        crate::engine::Params::default()
    );
}

#[test]
fn empty_file_is_the_defaults() {
    assert_eq!(parse("").unwrap(), Config::default());
}

#[test]
fn unknown_key_names_file_line_and_key() {
    let e = parse("[correction]\nstep = \"60s\"\nstpe = \"15min\"\n").unwrap_err();
    assert_eq!(e.line, Some(3));
    assert_eq!(e.key.as_deref(), Some("correction.stpe"));
    let s = e.to_string();
    assert!(s.starts_with("test.toml:3: key `correction.stpe`"), "{s}");
}

#[test]
fn bad_duration_names_the_key() {
    let e = parse("\n[correction]\nstep = \"soon\"\n").unwrap_err();
    assert_eq!(e.line, Some(3));
    assert_eq!(e.key.as_deref(), Some("correction.step"));
    assert!(e.message.contains("not a duration"), "{}", e.message);
}

#[test]
fn wrong_type_names_the_key() {
    let e = parse("[attitude]\nbaud = \"fast\"\n").unwrap_err();
    assert_eq!(e.line, Some(2));
    assert_eq!(e.key.as_deref(), Some("attitude.baud"));
}

#[test]
fn semantic_errors_find_their_line() {
    let e = parse("[correction]\n# comment\nmin_pairs = 0\n").unwrap_err();
    assert_eq!(
        (e.line, e.key.as_deref()),
        (Some(3), Some("correction.min_pairs"))
    );
    let e =
        parse("[[output]]\nkind = \"stdout\"\n[[output]]\nkind = \"udp\"\naddr = \"nowhere\"\n")
            .unwrap_err();
    assert_eq!(
        (e.line, e.key.as_deref()),
        (Some(5), Some("output[1].addr"))
    );
}

#[test]
fn a_talker_the_formatter_refuses_is_a_config_error() {
    for bad in ["PA", "P1", "he", "H", "HEX", "H-", "É"] {
        let text = format!(
            "[[output]]\nkind = \"stdout\"\n[[output]]\nkind = \"stdout\"\n# x\ntalker = \"{bad}\"\n"
        );
        let e = parse(&text).unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(6), Some("output[1].talker")),
            "{bad}"
        );
        assert!(e.message.contains("not starting with P"), "{}", e.message);
        let s = e.to_string();
        assert!(s.starts_with("test.toml:6: key `output[1].talker`"), "{s}");
    }
    let e = parse("[[output]]\nkind = \"stdout\"\ntalker = \"PA\"\n").unwrap_err();
    assert!(e.message.contains("proprietary"), "{}", e.message);
    // What the formatter accepts, the configuration accepts: digits too.
    for good in ["mirror", "GP", "HC", "IN", "A1", "0A"] {
        let c = parse(&format!(
            "[[output]]\nkind = \"stdout\"\ntalker = \"{good}\"\n"
        ))
        .unwrap();
        assert_eq!(c.output[0].talker, good);
    }
}

/// Every printable two-character talker: the configuration accepts exactly those the
/// formatter writes a sentence with.
#[test]
fn config_accepts_exactly_the_talkers_the_formatter_emits() {
    use crate::sentence::format::{format_heading, SentenceBuf};
    use crate::sentence::{HeadingKind, Talker};
    let printable = (b' '..=b'~').filter(|&b| b != b'"' && b != b'\\');
    for a in printable.clone() {
        for b in printable.clone() {
            let t = [a, b];
            let text = format!(
                "[[output]]\nkind = \"stdout\"\ntalker = \"{}\"\n",
                std::str::from_utf8(&t).unwrap()
            );
            let mut out = SentenceBuf::default();
            format_heading(&mut out, HeadingKind::Hdt, Talker(t), 12.0, 2);
            assert_eq!(parse(&text).is_ok(), !out.is_empty(), "{text}");
        }
    }
}

/// `text` is rejected, naming `key` on `line`, with `bound` in the message.
#[track_caller]
fn rejected(text: &str, line: usize, key: &str, bound: &str) {
    let e = parse(text).unwrap_err();
    assert_eq!((e.line, e.key.as_deref()), (Some(line), Some(key)), "{e}");
    assert!(e.message.contains(bound), "{e}");
    let s = e.to_string();
    assert!(
        s.starts_with(&format!("test.toml:{line}: key `{key}`")),
        "{s}"
    );
}

#[test]
fn input_timeouts_are_at_least_1s() {
    rejected(
        "[gyro]\n# x\ntimeout = \"0s\"\n",
        3,
        "gyro.timeout",
        "shorter than 1s",
    );
    rejected(
        "[attitude]\ntimeout = \"500ms\"\n",
        2,
        "attitude.timeout",
        "500ms is shorter than 1s",
    );
    parse("[gyro]\ntimeout = \"1s\"\n[attitude]\ntimeout = \"1s\"\n").unwrap();
}

#[test]
fn max_gyro_gap_is_at_least_100ms() {
    rejected(
        "[screening]\nmax_gyro_gap = \"0s\"\n",
        2,
        "screening.max_gyro_gap",
        "shorter than 100ms",
    );
    parse("[screening]\nmax_gyro_gap = \"100ms\"\n").unwrap();
}

#[test]
fn seapath_quality_age_is_at_least_1s() {
    rejected(
        "[screening]\nseapath_quality_age = \"0s\"\n",
        2,
        "screening.seapath_quality_age",
        "shorter than 1s",
    );
}

#[test]
fn restart_gap_is_longer_than_max_gyro_gap() {
    rejected(
        "[correction]\nstep = \"60s\"\nrestart_gap = \"0s\"\n",
        3,
        "correction.restart_gap",
        "longer than screening.max_gyro_gap (2s)",
    );
    rejected(
        "[correction]\nrestart_gap = \"2s\"\n",
        2,
        "correction.restart_gap",
        "longer than screening.max_gyro_gap (2s)",
    );
    // Only the gap is set: the error points at it.
    rejected(
        "[screening]\nmax_gyro_gap = \"10min\"\n",
        2,
        "screening.max_gyro_gap",
        "restart_gap 5m must be longer than screening.max_gyro_gap (10m)",
    );
    parse("[correction]\nrestart_gap = \"3s\"\n").unwrap();
}

#[test]
fn gps_window_is_at_least_1s() {
    rejected(
        "[correction]\ngps_window = \"0s\"\n",
        2,
        "correction.gps_window",
        "shorter than 1s",
    );
}

#[test]
fn gps_timeout_is_longer_than_the_lag() {
    rejected(
        "[correction]\ngps_timeout = \"0s\"\n",
        2,
        "correction.gps_timeout",
        "shorter than lag_max + 1s (4s)",
    );
    rejected(
        "[correction]\nlag = \"900ms\"\ngps_timeout = \"1800ms\"\n",
        3,
        "correction.gps_timeout",
        "shorter than lag + 1s (1s 900ms)",
    );
    // Only the lag search is set: the error points at it.
    rejected(
        "[correction]\nlag_max = \"20s\"\n",
        2,
        "correction.lag_max",
        "gps_timeout 10s is shorter than lag_max + 1s (21s)",
    );
    parse("[correction]\nlag = \"0s\"\ngps_timeout = \"1s\"\n").unwrap();
    parse("[correction]\nlag = \"900ms\"\ngps_timeout = \"1900ms\"\n").unwrap();
    // The gyro leads: a record is paired as soon as it arrives.
    parse("[correction]\nlag = \"-900ms\"\ngps_timeout = \"1s\"\n").unwrap();
}

#[test]
fn lag_max_covers_one_grid_step_when_the_lag_is_estimated() {
    rejected(
        "[correction]\nlag_max = \"0s\"\n",
        2,
        "correction.lag_max",
        "shorter than 50ms",
    );
    parse("[correction]\nlag_max = \"0s\"\nlag = \"0s\"\n").unwrap();
    parse("[correction]\nlag_max = \"50ms\"\n").unwrap();
}

#[test]
fn coverage_and_change_steps_are_at_least_1() {
    rejected(
        "[correction]\ncoverage_steps = 0\n",
        2,
        "correction.coverage_steps",
        "at least 1",
    );
    rejected(
        "[correction]\nchange_steps = 0\n",
        2,
        "correction.change_steps",
        "at least 1",
    );
}

#[test]
fn change_threshold_is_positive() {
    for v in ["0.0", "-1.0", "nan", "inf"] {
        rejected(
            &format!("[correction]\nchange_threshold = {v}\n"),
            2,
            "correction.change_threshold",
            "positive number of degrees",
        );
    }
}

/// A number too large for its type is refused by the TOML reader before serde has a path:
/// the key is still named, from its line.
#[test]
fn a_number_too_large_for_its_type_names_its_key() {
    rejected(
        "[[output]]\nkind = \"stdout\"\n[[output]]\nkind = \"stdout\"\nqueue = 18446744073709551616\n",
        5,
        "output[1].queue",
        "",
    );
    rejected(
        "# x\n[correction]\ncoverage_steps = 99999999999999999999\n",
        3,
        "correction.coverage_steps",
        "",
    );
}

/// Slips and absurd values are refused: each would make the daemon quietly wrong (GPS outages
/// labelled `gps`) or abort at start (a queue allocated at a size no machine has).
/// One table of cases, a row per slip, hence the length.
#[test]
fn slips_and_absurd_values_are_refused_naming_the_key() {
    for (text, line, key, why) in [
        (
            "[correction]\ngps_timeout = \"10h\"\n",
            2,
            "correction.gps_timeout",
            "longer than 10m",
        ),
        (
            "[correction]\nstep = \"25h\"\n",
            2,
            "correction.step",
            "longer than 1h",
        ),
        (
            "[correction]\ngap_step = \"1day\"\n",
            2,
            "correction.gap_step",
            "longer than 6h",
        ),
        (
            "[gyro]\ntimeout = \"1000000000h\"\n",
            2,
            "gyro.timeout",
            "longer than 1h",
        ),
        (
            "[attitude]\ntimeout = \"2h\"\n",
            2,
            "attitude.timeout",
            "longer than 1h",
        ),
        (
            "[correction]\nmin_pairs = 4294967295\n",
            2,
            "correction.min_pairs",
            "never be fitted",
        ),
        (
            "[screening]\nmax_turn_rate = 1e-300\n",
            2,
            "screening.max_turn_rate",
            "below 0.1",
        ),
        (
            "[screening]\noutlier = 1e308\n",
            2,
            "screening.outlier",
            "screen nothing",
        ),
        (
            "[screening]\nseapath_quality_max = 2\n",
            2,
            "screening.seapath_quality_max",
            "invalid",
        ),
        ("[gyro]\nbaud = 0\n", 2, "gyro.baud", "not a serial rate"),
        (
            "[attitude]\nbaud = 4294967295\n",
            2,
            "attitude.baud",
            "not a serial rate",
        ),
        ("[gyro]\nport = \"\"\n", 2, "gyro.port", "is empty"),
        (
            "[[output]]\nkind = \"stdout\"\nqueue = 10000000000\n",
            3,
            "output[0].queue",
            "more than 10000",
        ),
        (
            "[[output]]\nkind = \"serial\"\nport = \"/dev/ttyS0\"\nbaud = 0\n",
            4,
            "output[0].baud",
            "not a serial rate",
        ),
        (
            "[[output]]\nkind = \"serial\"\nport = \"\"\n",
            3,
            "output[0].port",
            "is empty",
        ),
        (
            "[[output]]\nkind = \"udp\"\naddr = \"0.0.0.0:0\"\n",
            3,
            "output[0].addr",
            "cannot be sent to",
        ),
        (
            "[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:0\"\n",
            3,
            "output[0].addr",
            "cannot be sent to",
        ),
    ] {
        rejected(text, line, key, why);
    }
    // What a ship uses still passes.
    parse(
        "[gyro]\nbaud = 4800\ntimeout = \"1h\"\n[correction]\ngps_timeout = \"10min\"\n\
         step = \"15min\"\n[screening]\nseapath_quality_max = 1\n[[output]]\n\
         kind = \"udp\"\naddr = \"239.192.0.1:10110\"\nqueue = 10000\n",
    )
    .unwrap();
}

#[test]
fn fit_window_holds_coverage_steps_steps() {
    rejected(
        "[correction]\nfit_window = \"0s\"\n",
        2,
        "correction.fit_window",
        "shorter than coverage_steps × step (3 × 1m = 3m)",
    );
    // The step is set, the fit window is not: the error points at the step.
    rejected(
        "[correction]\nstep = \"1h\"\ncoverage_steps = 7\n",
        2,
        "correction.step",
        "fit_window 6h is shorter than coverage_steps × step (7 × 1h = 7h)",
    );
    parse("[correction]\nfit_window = \"3min\"\n").unwrap();
}

#[test]
fn uncertainties_are_finite_and_not_negative() {
    for k in ["gps_sd", "drift_per_hour", "model_sd"] {
        for v in ["-0.1", "nan", "inf"] {
            rejected(
                &format!("[uncertainty]\n{k} = {v}\n"),
                2,
                &format!("uncertainty.{k}"),
                "finite number, 0 or more",
            );
        }
        parse(&format!("[uncertainty]\n{k} = 0.0\n")).unwrap();
    }
}

#[test]
fn stale_after_is_at_least_100ms() {
    rejected(
        "[policy]\nstale_after = \"0s\"\n",
        2,
        "policy.stale_after",
        "shorter than 100ms",
    );
    parse("[policy]\nstale_after = \"100ms\"\n").unwrap();
    rejected(
        "[policy]\nstale_after = \"2min\"\n",
        2,
        "policy.stale_after",
        "longer than 1m",
    );
}

#[test]
fn a_lag_of_the_wrong_type_is_explained_in_words() {
    for v in ["true", "[1]"] {
        let e = parse(&format!("[correction]\nlag = {v}\n")).unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(2), Some("correction.lag")),
            "{e}"
        );
        assert!(e.message.contains("must be \"auto\", a duration"), "{e}");
        assert!(!e.message.contains("untagged"), "{e}");
    }
    assert_eq!(
        parse("[correction]\nlag = 0.5\n").unwrap().correction.lag,
        Lag::Fixed(0.5)
    );
}

#[test]
fn the_lead_is_auto_off_or_a_duration_and_a_wrong_one_is_named() {
    use crate::config::LeadMode;
    let lead = |v: &str| parse(&format!("[correction]\nlead = {v}\n")).map(|c| c.correction.lead);
    assert_eq!(Config::default().correction.lead, LeadMode::Auto);
    assert_eq!(lead("\"off\"").unwrap(), LeadMode::Off);
    assert_eq!(lead("\"auto\"").unwrap(), LeadMode::Auto);
    assert_eq!(lead("\"1200ms\"").unwrap(), LeadMode::Fixed(1.2));
    for v in ["\"soon\"", "1.2", "true"] {
        let e = lead(v).unwrap_err();
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(2), Some("correction.lead")),
            "{e}"
        );
        assert!(
            e.message.contains("\"auto\", \"off\" or a duration"),
            "{v}: {e}"
        );
    }
    rejected(
        "[correction]\nlead = \"8s\"\n",
        2,
        "correction.lead",
        "8s is more than 5s",
    );
}

/// humantime's `M` is a month: "5M" meant for minutes must not become a five-month timeout.
#[test]
fn months_and_years_are_refused_with_the_minute_spelled_out() {
    for v in ["5M", "1month", "2 months", "1y", "1year 2days"] {
        rejected(
            &format!("[gyro]\ntimeout = \"{v}\"\n"),
            2,
            "gyro.timeout",
            "months or years",
        );
    }
    assert_eq!(
        parse("[gyro]\ntimeout = \"5m\"\n").unwrap().gyro[0].timeout,
        Dur::secs(300)
    );
    parse("[state]\nmax_age = \"2weeks\"\n").unwrap();
}

#[test]
fn rms_limits_may_be_infinite_but_not_zero() {
    let c = parse("[screening]\nmrms_max = inf\nbrms_max = inf\n").unwrap();
    assert!(c.screening.mrms_max.is_infinite() && c.screening.brms_max.is_infinite());
    rejected(
        "[screening]\nbrms_max = 0.0\n",
        2,
        "screening.brms_max",
        "inf: not checked",
    );
    rejected(
        "[screening]\nmrms_max = nan\n",
        2,
        "screening.mrms_max",
        "positive",
    );
}

#[test]
fn state_interval_is_at_least_1s() {
    rejected(
        "[state]\ninterval = \"0s\"\n",
        2,
        "state.interval",
        "shorter than 1s",
    );
}

/// The audit's configuration: every zero duration it tried is now an error.
#[test]
fn zero_durations_are_rejected() {
    let text = "[policy]\nstale_after = \"0s\"\n[correction]\nrestart_gap = \"0s\"\n\
                gps_window = \"0s\"\nfit_window = \"0s\"\n[gyro]\ntimeout = \"0s\"\n";
    assert!(parse(text).is_err());
}

#[test]
fn lag_and_enums() {
    let c = parse(
        "[correction]\nlag = \"-300ms\"\nmodel = \"sin\"\n[attitude]\nformat = \"seapath\"\n",
    )
    .unwrap();
    assert_eq!(c.correction.lag, Lag::Fixed(-0.3));
    assert_eq!(c.correction.model, ModelForm::Sin);
    assert_eq!(c.attitude[0].format, AttitudeFormat::Seapath);
    let e = parse("[attitude]\nformat = \"garmin\"\n").unwrap_err();
    assert_eq!(e.key.as_deref(), Some("attitude.format"));
}

#[test]
fn the_example_config_is_valid_and_is_the_defaults() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/gyrofix.toml");
    let c = Config::load(&path).unwrap();
    let mut expect = Config {
        output: c.output.clone(),
        ..Config::default()
    };
    expect.gyro[0].port = c.gyro[0].port.clone();
    expect.attitude[0].port = c.attitude[0].port.clone();
    assert_eq!(
        c, expect,
        "config/gyrofix.toml must show the built-in defaults"
    );
}
