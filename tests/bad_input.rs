//! Fuzz-style property tests: random bytes and mutated real sentences through the framer, the
//! parsers and the engine. Nothing may panic, and every sentence the engine makes us emit must
//! be well formed (checksum, length, CRLF) with a heading in [0, 360) — checked by the `nmea`
//! crate, an independent parser.

mod common;

use common::*;
use gyrofix::config::Config;
use gyrofix::engine::{Engine, Input, OutputFormat, SentenceChoice};
use gyrofix::sentence::format::SentenceBuf;
use gyrofix::sentence::framer::Framer;
use proptest::prelude::*;

fn real_lines() -> Vec<String> {
    let mut v = Vec::new();
    let tsv = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/sentences.tsv"
    ))
    .unwrap();
    v.extend(
        tsv.lines()
            .filter(|l| !l.starts_with('#'))
            .filter_map(|l| l.split('\t').next())
            .map(String::from),
    );
    for f in ["NBP1406_gyr1-2014-08-01", "NBP1406_s330-2014-08-01"] {
        let p = format!("{}/tests/data/nbp1406/{f}", env!("CARGO_MANIFEST_DIR"));
        v.extend(
            std::fs::read_to_string(p)
                .unwrap()
                .lines()
                .take(200)
                .filter_map(|l| l.split_once(' '))
                .map(|(_, s)| s.to_string()),
        );
    }
    v
}

/// Every sentence emitted: valid checksum, ≤ 82 chars, CRLF, heading in [0, 360).
fn check_emitted(out: &SentenceBuf) -> Result<(), TestCaseError> {
    let s = out.as_str();
    prop_assert!(s.ends_with("\r\n"), "{s:?}");
    prop_assert!(s.len() <= 82, "{s:?}");
    let body = &s[1..s.len() - 5];
    prop_assert_eq!(
        &s[s.len() - 4..s.len() - 2],
        format!("{:02X}", checksum(body))
    );
    let h: f64 = body.split(',').nth(1).unwrap().parse().unwrap();
    prop_assert!((0.0..360.0).contains(&h), "{s:?}");
    if s[3..6] == *"HDT" {
        match nmea::parse_str(s.trim_end()) {
            Ok(nmea::ParseResult::HDT(hdt)) => {
                let hh = hdt.heading.unwrap() as f64;
                prop_assert!((hh - h).abs() < 1e-3, "{s:?}");
            }
            other => prop_assert!(false, "nmea crate: {other:?} for {s:?}"),
        }
    }
    Ok(())
}

fn mutate(line: &str, ops: &[(u8, usize, u8)]) -> Vec<u8> {
    let mut b = line.as_bytes().to_vec();
    for &(op, pos, byte) in ops {
        if b.is_empty() {
            b.push(byte);
            continue;
        }
        let p = pos % b.len();
        match op % 4 {
            0 => b[p] = byte,
            1 => {
                b.remove(p);
            }
            2 => b.insert(p, byte),
            _ => b.truncate(p),
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn mutated_real_sentences_never_panic_nor_emit_garbage(
        picks in proptest::collection::vec((any::<usize>(), any::<bool>(), proptest::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 0..4)), 1..200),
        dt in proptest::collection::vec(-2_000_000i64..3_000_000, 1..200),
    ) {
        let lines = real_lines();
        let mut cfg = Config::default();
        cfg.correction.theta_m = Some(-1.0);
        cfg.correction.theta_i = Some(-2.0);
        let mut e = Engine::new(&cfg.engine_params());
        let mut t = DAY334;
        let mut out = SentenceBuf::default();
        let fmts = [
            OutputFormat::default(),
            OutputFormat { sentence: Some(SentenceChoice::Hdt), talker: None, decimals: 6 },
            OutputFormat { sentence: Some(SentenceChoice::Ths), talker: None, decimals: 0 },
        ];
        for (i, (pick, gyro, ops)) in picks.iter().enumerate() {
            t += dt[i % dt.len()];
            let line = mutate(&lines[pick % lines.len()], ops);
            let input = if *gyro { Input::Gyro } else { Input::Attitude };
            if let Some(c) = e.handle(t, input, &line) {
                prop_assert!(c.correction.is_finite() && c.correction.abs() <= cfg.correction.max_correction);
                prop_assert!(c.uncertainty.is_finite() && c.uncertainty >= 0.0);
                prop_assert!((0.0..360.0).contains(&c.corrected_heading));
                for f in &fmts {
                    c.format(f, &mut out);
                    check_emitted(&out)?;
                }
            }
        }
    }

    #[test]
    fn random_bytes_through_framer_and_engine(bytes in proptest::collection::vec(any::<u8>(), 0..4096), cut in 1usize..64) {
        let mut framer = Framer::new(Framer::DEFAULT_MAX_LEN);
        let mut e = Engine::new(&Config::default().engine_params());
        let mut out = SentenceBuf::default();
        let mut t = DAY334;
        let mut sentences = Vec::new();
        for chunk in bytes.chunks(cut) {
            framer.push(chunk, |s| sentences.push(s.to_vec()));
        }
        for (i, s) in sentences.iter().enumerate() {
            t += 100_000;
            prop_assert!(s.len() <= Framer::DEFAULT_MAX_LEN);
            let input = if i % 2 == 0 { Input::Gyro } else { Input::Attitude };
            if let Some(c) = e.handle(t, input, s) {
                c.format(&OutputFormat::default(), &mut out);
                check_emitted(&out)?;
            }
        }
    }

    #[test]
    fn any_heading_and_correction_formats_validly(h in -1e4f64..1e4, g in 0f64..360.0) {
        // A ship sailing every heading, GPS present: the emitted sentence stays valid across 0/360.
        let mut d = Drive::new(&Config::default());
        let gh = (g * 100.0).round() / 100.0;
        let mut out = SentenceBuf::default();
        for i in 0..40 {
            let t = DAY334 + i * S / 5;
            if let Some(c) = d.gyro(t, &hdt("HE", gh)) {
                c.format(&OutputFormat { sentence: None, talker: None, decimals: 2 }, &mut out);
                check_emitted(&out)?;
            }
            d.attitude(t, &att(gyrofix::angle::wrap360(gh + (h % 5.0))));
        }
    }
}
