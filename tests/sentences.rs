//! Every line of `tests/data/sentences.tsv` (real sentences from public parsers, manuals and
//! logs, copied from `shared/vectors/`) must come out as its `expect` column says: an accepted
//! heading, a rejection with the reasons named, or ignored. Adding a line to the file is enough
//! to test a new sentence.

use gyrofix::config::Config;
use gyrofix::engine::params::Screening;
use gyrofix::engine::screen::{attitude_heading, screen};
use gyrofix::engine::{Engine, Input};
use gyrofix::sentence::{parse, ParseOptions, Sentence};

#[derive(Debug, PartialEq)]
enum Outcome {
    Heading(f64),
    Reject(Vec<String>),
    Ignore,
}

fn attitude_outcome(line: &str, opts: ParseOptions, cfg: &Screening) -> Outcome {
    match parse(line.as_bytes(), opts) {
        Err(r) => Outcome::Reject(vec![r.as_str().to_string()]),
        Ok(s) => match attitude_heading(&s) {
            None => Outcome::Ignore,
            Some((h, _)) => {
                let reasons = screen(&s, cfg, None);
                if reasons.is_empty() {
                    Outcome::Heading(h)
                } else {
                    Outcome::Reject(reasons.names().map(String::from).collect())
                }
            }
        },
    }
}

/// Gyro lines go through the whole engine: an accepted one comes back as a corrected heading.
fn gyro_outcome(line: &str, opts: ParseOptions) -> Outcome {
    let mut cfg = Config::default();
    cfg.gyro[0].allow_missing_checksum = opts.allow_missing_checksum;
    let mut e = Engine::new(&cfg.engine_params());
    match e.handle(0, Input::Gyro, line.as_bytes()) {
        Some(c) => Outcome::Heading(c.gyro_heading),
        None => {
            let r: Vec<String> = e.stats().rejected.keys().map(|k| k.to_string()).collect();
            if r.is_empty() {
                Outcome::Ignore
            } else {
                Outcome::Reject(r)
            }
        }
    }
}

fn other_outcome(line: &str, opts: ParseOptions) -> Outcome {
    match parse(line.as_bytes(), opts) {
        Err(r) => Outcome::Reject(vec![r.as_str().to_string()]),
        Ok(Sentence::Hdt { .. } | Sentence::Ths { .. }) => {
            panic!("{line}: an `other` line parsed as a heading")
        }
        // Misread as Ashtech, POS MV or Seapath attitude, it would have been a GPS reference.
        Ok(s) if attitude_heading(&s).is_some() => {
            panic!("{line}: an `other` line parsed as an attitude heading: {s:?}")
        }
        Ok(_) => Outcome::Ignore,
    }
}

fn outcome(role: &str, line: &str, opts: ParseOptions) -> Outcome {
    let cfg = Config::default();
    match role {
        "gyro" => gyro_outcome(line, opts),
        "attitude" => attitude_outcome(line, opts, &cfg.engine_params().screening),
        "other" => other_outcome(line, opts),
        r => panic!("unknown role {r}"),
    }
}

fn check(line: &str, got: &Outcome, expect: &str) -> Result<(), String> {
    let ok = if let Some(h) = expect.strip_prefix("heading=") {
        let want: f64 = h.parse().unwrap();
        matches!(got, Outcome::Heading(g) if (g - want).abs() < 1e-9)
    } else if let Some(why) = expect.strip_prefix("reject:") {
        match got {
            Outcome::Reject(ours) => why
                .split(',')
                .map(str::trim)
                .all(|w| ours.iter().any(|o| o == w)),
            _ => false,
        }
    } else if expect == "ignore" {
        *got == Outcome::Ignore
    } else {
        return Err(format!("{line}: unknown expectation {expect}"));
    };
    if ok {
        Ok(())
    } else {
        Err(format!("{line}\n    expected {expect}, got {got:?}"))
    }
}

#[test]
fn every_vector_comes_out_as_its_expect_column_says() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/sentences.tsv"
    ))
    .unwrap();
    let mut failures = Vec::new();
    let mut n = 0;
    for row in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let cols: Vec<&str> = row.split('\t').collect();
        assert!(cols.len() >= 3, "malformed row: {row}");
        let (line, role, expect) = (cols[0], cols[1], cols[2]);
        n += 1;
        let has_checksum = line.contains('*');
        if has_checksum {
            if let Err(e) = check(line, &outcome(role, line, ParseOptions::default()), expect) {
                failures.push(e);
            }
        } else {
            // Without a checksum a line is rejected unless the input allows that; where it
            // does, the line must come out as the file says.
            let strict = outcome(role, line, ParseOptions::default());
            if strict != Outcome::Reject(vec!["missing checksum".into()]) {
                failures.push(format!(
                    "{line}\n    expected `missing checksum` by default, got {strict:?}"
                ));
            }
            let lax = outcome(
                role,
                line,
                ParseOptions {
                    allow_missing_checksum: true,
                },
            );
            if let Err(e) = check(line, &lax, expect) {
                failures.push(e);
            }
        }
    }
    assert!(n >= 50, "only {n} vectors read");
    assert!(
        failures.is_empty(),
        "{} of {n} vectors failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn the_paper_s_seapath_gate_rejects_reduced_quality() {
    // `$PSXN,20,1,0,1,0` (heading quality 1, reduced) gates the heading that follows it.
    let cfg = Config::default();
    let q = match parse(b"$PSXN,20,1,0,1,0*3B", ParseOptions::default()).unwrap() {
        Sentence::SeapathQuality(q) => q,
        s => panic!("{s:?}"),
    };
    let h = parse(
        b"$PSXN,23,0.58,-1.09,218.83,0.78*1F",
        ParseOptions::default(),
    )
    .unwrap();
    let r = screen(&h, &cfg.engine_params().screening, Some(&q));
    assert_eq!(r.names().collect::<Vec<_>>(), vec!["heading quality"]);
    let normal = match parse(b"$PSXN,20,1,0,0,0*3A", ParseOptions::default()).unwrap() {
        Sentence::SeapathQuality(q) => q,
        s => panic!("{s:?}"),
    };
    assert!(screen(&h, &cfg.engine_params().screening, Some(&normal)).is_empty());
}
