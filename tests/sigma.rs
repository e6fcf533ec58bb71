//! Issue 28: the uncertainty tells the truth. Each row's 1σ `uncertainty` is scored against the
//! simulator's truth, per source: an honest σ has about two rows in three within it (68 % for a
//! normal error, 58 % for a uniform one such as the gyro's 0.1° steps), and the target is 60–76 %
//! for every source with at least [`MIN_ROWS`] rows, in every scenario and attitude format.
//!
//! The fast tier runs a few simulated hours in a debug build; the whole table (four scenarios,
//! three formats, a day each, and the slow gyro, each pooled over eight seeds) is the slow tier:
//! `cargo test --release --test sigma -- --ignored --nocapture` prints it.

mod common;

use common::Scratch;
use gyrofix::demo::{self, Plan};
use gyrofix::engine::sigma::{Coverage, COVERAGE_SOURCES};
use gyrofix::engine::{Engine, Source};
use gyrofix::sim::score::{Score, Scorer};
use gyrofix::sim::{AttitudeKind, Scenario, SimConfig, Simulator};

/// A source is judged when it has at least this many rows (a minute and a half at 5 Hz): fewer
/// are one or two stretches, whose errors are one or two draws, not a share.
const MIN_ROWS: u64 = 500;
/// The target share within 1σ.
const TARGET: (f64, f64) = (0.60, 0.76);

/// `warmup_hours` of the scenario's warm-up then `hours` of survey through one engine of the
/// demo's configuration, every row scored with its σ.
fn run(scenario: Scenario, kind: AttitudeKind, hours: f64, warmup_hours: f64, lag: f64) -> Score {
    run_seed(
        scenario,
        kind,
        (hours, warmup_hours),
        lag,
        Plan::default().seed,
    )
}

/// [`run`] on the simulator's `seed`.
fn run_seed(
    scenario: Scenario,
    kind: AttitudeKind,
    (hours, warmup_hours): (f64, f64),
    lag: f64,
    seed: u64,
) -> Score {
    let plan = Plan {
        scenario,
        hours,
        warmup_hours,
        gyro_lag_s: lag,
        seed,
        ..Plan::default()
    };
    let dir = Scratch::new(&format!("sigma-{scenario}-{}", kind.name()));
    let cfg = demo::demo_config(&dir, demo::Pace::Simulated);
    let mut engine = Engine::new(&cfg.engine_params());
    if warmup_hours > 0.0 {
        let warm = SimConfig {
            attitude_format: kind,
            ..plan.warmup()
        };
        for ev in Simulator::new(warm).unwrap() {
            engine.handle(ev.t, ev.input, ev.line.as_bytes());
        }
    }
    let survey = SimConfig {
        attitude_format: kind,
        ..plan.survey()
    };
    let mut scorer = Scorer::new();
    for ev in Simulator::new(survey).unwrap() {
        let out = engine.handle(ev.t, ev.input, ev.line.as_bytes());
        if let (Some(c), Some(truth)) = (out, &ev.truth) {
            scorer.add_with_sigma(truth, c.corrected_heading, c.source, c.uncertainty);
        }
    }
    scorer.score()
}

/// One line per source: `| scenario | format | source | n | within 1σ | within 2σ | RMS |`.
fn print(label: &str, s: &Score) {
    for src in COVERAGE_SOURCES {
        let c = s.coverage(src);
        if c.n > 0 {
            eprintln!(
                "| {label} | {} | {} | {:.0} % | {:.0} % | {:.3} |",
                src.as_str(),
                c.n,
                100.0 * c.share_1().unwrap(),
                100.0 * c.share_2().unwrap(),
                s.source(src).rms_deg
            );
        }
    }
}

/// Where `src` is in [`COVERAGE_SOURCES`].
fn index(src: Source) -> usize {
    COVERAGE_SOURCES.iter().position(|&s| s == src).unwrap()
}

/// Every source with enough rows in `coverage` (a run's, or several pooled) is within the
/// target; returns what failed.
fn misses(label: &str, coverage: impl Fn(Source) -> Coverage) -> Vec<String> {
    COVERAGE_SOURCES
        .iter()
        .filter_map(|&src| {
            let c = coverage(src);
            let share = c.share_1()?;
            let (lo, hi) = TARGET;
            (c.n >= MIN_ROWS && !(lo..=hi).contains(&share)).then(|| {
                format!(
                    "{label} {}: {:.1} % of {} within 1σ",
                    src.as_str(),
                    100.0 * share,
                    c.n
                )
            })
        })
        .collect()
}

/// Three hours of the box after six of warm-up, in the default Ashtech format: GPS rows and
/// the estimator's rows in the box's gaps both within the target.
#[test]
fn the_box_s_rows_are_within_their_sigma_two_times_in_three() {
    let s = run(Scenario::Box, AttitudeKind::Ashtech, 3.0, 6.0, 0.0);
    print("box ashtech 3 h", &s);
    assert!(s.coverage(Source::Gps).n > 20_000);
    assert!(s.coverage(Source::Estimator).n >= MIN_ROWS);
    let m = misses("box ashtech", |src| *s.coverage(src));
    assert!(m.is_empty(), "{m:#?}");
}

/// The same with the simulator's slow gyro (lag 0.8 s): its rows' own part is the lead's
/// measured error (`engine::sigma::RowPart::Measured`), not the lag-aligned pairs' scatter,
/// which had put 82 % of the GPS rows and 84 % of the estimator's within 1σ.
#[test]
fn a_late_gyro_s_gps_rows_are_within_their_sigma_two_times_in_three() {
    let s = run(Scenario::Box, AttitudeKind::Ashtech, 3.0, 6.0, 0.8);
    print("box ashtech 3 h, gyro lag 0.8 s", &s);
    assert!(s.coverage(Source::Gps).n > 20_000);
    let m = misses("box ashtech, gyro lag 0.8 s", |src| *s.coverage(src));
    assert!(m.is_empty(), "{m:#?}");
}

/// The seeds a scenario's coverage is pooled over: one seed's day is a handful of long gaps,
/// each a draw of its own, and on the box the estimator's rows ran 43–85 % within 1σ from one
/// seed to the next (docs/method.md); eight make a share good to a few points.
const SEEDS: std::ops::RangeInclusive<u64> = 1..=8;

/// Every scenario in every attitude format, a day each after a day of warm-up, and the box with
/// the simulator's slow gyro (lag 0.8 s, whose rows' own part is the lead's measured error,
/// `engine::sigma::RowPart::Measured`), each pooled over [`SEEDS`]: every source within the
/// target.
#[test]
#[ignore = "slow tier: cargo test --release --test sigma -- --ignored --nocapture"]
fn every_scenario_and_format_pooled_over_eight_seeds_is_within_its_sigma_two_times_in_three() {
    let mut runs: Vec<(String, Scenario, AttitudeKind, f64)> = Vec::new();
    for scenario in Scenario::ALL {
        for kind in AttitudeKind::ALL {
            runs.push((format!("{scenario} | {}", kind.name()), scenario, kind, 0.0));
        }
    }
    let label = "box (gyro lag 0.8 s) | ashtech".to_string();
    runs.push((label, Scenario::Box, AttitudeKind::Ashtech, 0.8));
    let mut all = Vec::new();
    for (label, scenario, kind, lag) in runs {
        let mut pooled = [Coverage::default(); COVERAGE_SOURCES.len()];
        for seed in SEEDS {
            let s = run_seed(scenario, kind, (24.0, 24.0), lag, seed);
            for (p, src) in pooled.iter_mut().zip(COVERAGE_SOURCES) {
                *p += *s.coverage(src);
            }
        }
        for (p, src) in pooled.iter().zip(COVERAGE_SOURCES) {
            let Some(share) = p.share_1() else { continue };
            eprintln!(
                "| {label} | {} | {} | {:.1} % | {:.1} % |",
                src.as_str(),
                p.n,
                100.0 * share,
                100.0 * p.share_2().unwrap()
            );
        }
        all.extend(misses(&label, |src| pooled[index(src)]));
    }
    assert!(all.is_empty(), "{all:#?}");
}

/// The real logs of NBP1406 (10 minutes of Seapath at 1 Hz against a 5 Hz gyro): every third
/// second's Seapath heading held back from the engine and compared with the corrected heading at
/// its instant, the σ widened by the Seapath's own noise (`report::calibration`). There is no
/// gap in them, so only GPS rows; a share of ~200 records is good to about ±3 %, so at least
/// [`NBP_MIN_ROWS`] are asked for.
#[test]
fn nbp1406_gps_rows_are_within_their_sigma_of_held_back_seapath_records() {
    use gyrofix::config::Config;
    use gyrofix::replay::ReadOptions;
    use gyrofix::report::calibration::{held_back, HoldBack};
    const NBP_MIN_ROWS: u64 = 150;
    let data = |name: &str| {
        std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/nbp1406"))
            .join(name)
    };
    let hb = HoldBack {
        every_s: 3,
        gaps: None,
    };
    for att in ["NBP1406_s330-2014-08-01", "NBP1406_seap-2014-08-01"] {
        let (cal, _) = held_back(
            &Config::default(),
            &[data("NBP1406_gyr1-2014-08-01")],
            &[data(att)],
            &ReadOptions::default(),
            hb,
        )
        .unwrap();
        eprintln!("{att}\n{}", cal.table());
        let g = cal.coverage(Source::Gps);
        assert!(g.n >= NBP_MIN_ROWS, "{att}: {}", cal.table());
        let share = g.share_1().unwrap();
        assert!(
            (TARGET.0..=TARGET.1).contains(&share),
            "{att}: {:.1} % within 1σ\n{}",
            100.0 * share,
            cal.table()
        );
        // Held back, not fed: the engine saw a third fewer records than the log holds.
        assert!(cal.held >= g.n);
    }
}
