//! The parser's tests: every row of the test vectors, every line of the NBP1406 logs, framing
//! and checksum faults, and random and mutated lines (never a panic, headings in range).

use super::*;
use proptest::prelude::*;
use std::path::Path;

fn p(line: &str) -> Result<Sentence, Reject> {
    parse(line.as_bytes(), ParseOptions::default())
}

fn heading_of(s: &Sentence) -> Option<f64> {
    match s {
        Sentence::Hdt { heading, .. } | Sentence::Ths { heading, .. } => Some(*heading),
        Sentence::Ashtech(a) => Some(a.heading),
        Sentence::PosMv(a) => Some(a.heading),
        Sentence::SeapathAttitude(a) => Some(a.heading),
        Sentence::SeapathQuality(_)
        | Sentence::Navigation(_)
        | Sentence::ClockStep { .. }
        | Sentence::Ignored => None,
    }
}

fn data(path: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(path);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

const PARSE_LEVEL: [Reject; 10] = [
    Reject::Malformed,
    Reject::Checksum,
    Reject::MissingChecksum,
    Reject::EmptyHeading,
    Reject::EmptyFields,
    Reject::BadField,
    Reject::ManualMode,
    Reject::SimulatorMode,
    Reject::NotValid,
    Reject::BadQuality,
];

/// Every row of sentences.tsv: the heading it names, or the parse-level rejection it names.
/// Quality rejections (flag, brms, heading accuracy) are the engine's: there the parse must
/// succeed and carry what the engine needs to reject it.
#[test]
fn sentence_vectors() {
    let text = data("sentences.tsv");
    let mut rows = 0;
    for row in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let cols: Vec<&str> = row.split('\t').collect();
        let (line, role, expect) = (cols[0], cols[1], cols[2]);
        assert!(["gyro", "attitude", "other"].contains(&role), "{row}");
        rows += 1;
        let opts = if line.contains('*') {
            ParseOptions::default()
        } else {
            // The one row without a checksum: rejected unless the input allows it.
            assert_eq!(p(line), Err(Reject::MissingChecksum), "{line}");
            ParseOptions {
                allow_missing_checksum: true,
            }
        };
        let got = parse(line.as_bytes(), opts);
        if let Some(h) = expect.strip_prefix("heading=") {
            let want: f64 = h.parse().unwrap();
            let s = got.unwrap_or_else(|e| panic!("{line}: {e:?}"));
            assert_eq!(heading_of(&s), Some(want), "{line}: {s:?}");
        } else if let Some(why) = expect.strip_prefix("reject:") {
            let reasons: Vec<&str> = why.split(", ").collect();
            if let Some(r) = PARSE_LEVEL.iter().find(|r| reasons.contains(&r.as_str())) {
                assert_eq!(got, Err(*r), "{line}");
                continue;
            }
            let s = got.unwrap_or_else(|e| {
                panic!("{line}: the engine screens {why:?}, the parse must not: {e:?}")
            });
            assert!(heading_of(&s).is_some(), "{line}: {s:?}");
            for reason in reasons {
                let carried = match (reason, s) {
                    ("reacquisition flag", Sentence::Ashtech(a)) => a.flag != 0,
                    ("brms", Sentence::Ashtech(a)) => a.brms.is_some_and(|b| b > 0.2),
                    ("heading accuracy", Sentence::PosMv(a)) => {
                        a.heading_sd.is_some_and(|sd| sd > 0.02)
                    }
                    ("estimated heading", Sentence::Ths { mode, .. }) => mode == ThsMode::Estimated,
                    _ => false,
                };
                assert!(carried, "{line}: {reason} not carried in {s:?}");
            }
        } else {
            assert_eq!(expect, "ignore", "{row}");
            let s = got.unwrap_or_else(|e| panic!("{line}: {e:?}"));
            assert_eq!(heading_of(&s), None, "{line}: {s:?}");
        }
    }
    assert!(rows >= 50, "{rows} rows");
}

#[test]
fn ignore_rows_that_still_carry_something() {
    assert_eq!(
        p("$PSXN,20,1,0,0,0*3A"),
        Ok(Sentence::SeapathQuality(SeapathQuality {
            horizontal: 1,
            height: 0,
            heading: 0,
            roll_pitch: 0
        }))
    );
    assert!(matches!(
        p("$INGGA,000000.16,2200.110899,S,01756.359432,W,1,12,0.7,-2.76,M,4.67,M,,*6C"),
        Ok(Sentence::Navigation(_))
    ));
    assert!(matches!(
        p("$INVTG,215.11,T,239.79,M,9.1,N,16.9,K,A*05"),
        Ok(Sentence::Navigation(_))
    ));
}

/// Every line of the NBP1406 logs, as logged (`<time>Z <sentence>`), parses without rejection.
#[test]
fn nbp1406_round_trip() {
    let mut count = std::collections::BTreeMap::new();
    for name in [
        "NBP1406_gyr1-2014-08-01",
        "NBP1406_s330-2014-08-01",
        "NBP1406_seap-2014-08-01",
        "NBP1406_adcp-2014-08-01",
    ] {
        let text = data(&format!("nbp1406/{name}"));
        for (n, logged) in text.lines().enumerate() {
            let (time, line) = logged.split_once("Z ").unwrap();
            assert!(time.starts_with("2014-08-01T"), "{name}:{}", n + 1);
            let s = p(line).unwrap_or_else(|e| panic!("{name}:{}: {line}: {e:?}", n + 1));
            if let Some(h) = heading_of(&s) {
                assert!((200.0..230.0).contains(&h), "{name}:{}: {line}: {h}", n + 1);
            }
            let kind = match s {
                Sentence::Hdt { .. } => "hdt",
                Sentence::SeapathQuality(q) => {
                    assert_eq!(q.heading, 0, "{line}");
                    "psxn20"
                }
                Sentence::SeapathAttitude(_) => "psxn23",
                Sentence::Navigation(nav) => {
                    if let Some(lat) = nav.latitude {
                        assert!((-22.1..-21.9).contains(&lat), "{line}: {lat}");
                    }
                    "navigation"
                }
                Sentence::Ignored => "ignored",
                other => panic!("{line}: {other:?}"),
            };
            *count.entry((name, kind)).or_insert(0) += 1;
        }
    }
    assert_eq!(count[&("NBP1406_gyr1-2014-08-01", "hdt")], 5000);
    assert_eq!(count[&("NBP1406_s330-2014-08-01", "hdt")], 625);
    // GGA, VTG, RMC and ZDA (read for its time); `$PSXN,22` is ignored.
    assert_eq!(count[&("NBP1406_s330-2014-08-01", "navigation")], 625 * 4);
    assert_eq!(count[&("NBP1406_s330-2014-08-01", "ignored")], 625);
    assert_eq!(count[&("NBP1406_seap-2014-08-01", "psxn23")], 714);
    assert_eq!(count[&("NBP1406_adcp-2014-08-01", "ignored")], 5000);
}

#[test]
fn malformed_framing() {
    for line in [
        "",
        "HEHDT,274.07,T*19",
        "$",
        "$HEHDT",
        "$HEHDT*19",
        "$,274.07",
        "$HE HDT,274.07,T*19",
        "$HE-DT,274.07,T*19",
        "$HEHD,274.07,T*19",
        "$PSX,1",
        "$HEHDT,274.07,\tT*19",
        "$HEHDT,274.07,T*19\u{e9}",
        "\u{1}$HEHDT,274.07,T*19",
        "$HEHDT,274.07,T*1",
        "$HEHDT,274.07,T*19x",
        "$HEHDT,274.07,T*1g",
    ] {
        assert_eq!(p(line), Err(Reject::Malformed), "{line:?}");
    }
    assert_eq!(
        parse(b"$HEHDT,274.07,T*19\x00", ParseOptions::default()),
        Err(Reject::Malformed)
    );
    assert_eq!(
        parse(b"$HEHDT,2\xff4.07,T*19", ParseOptions::default()),
        Err(Reject::Malformed)
    );
}

#[test]
fn trailing_whitespace_and_lowercase_hex() {
    assert_eq!(
        p("$HEHDT,218.19,T*1c \r"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 218.19
        })
    );
    assert_eq!(
        p("$HEHDT,218.19,T*1C\r\n"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 218.19
        })
    );
}

#[test]
fn missing_checksum() {
    assert_eq!(p("$HEHDT,274.07,T"), Err(Reject::MissingChecksum));
    let allow = ParseOptions {
        allow_missing_checksum: true,
    };
    assert_eq!(
        parse(b"$HEHDT,274.07,T", allow),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 274.07
        })
    );
    // Allowing a missing checksum does not excuse a wrong one.
    assert_eq!(parse(b"$HEHDT,274.07,T*03", allow), Err(Reject::Checksum));
}

#[test]
fn types_we_do_not_use_are_ignored_unread() {
    // Proprietary gyro sentence whose checksum includes the '$' (0x79; without it, 0x5D).
    assert_eq!(p("$HEHRC09476,-004*79"), Ok(Sentence::Ignored));
    assert_eq!(p("$PRDID,-1.31,7.81,47.31*68"), Ok(Sentence::Ignored));
    assert_eq!(p("$PRDID,-1.31,7.81,47.31*00"), Ok(Sentence::Ignored));
    assert_eq!(p("$PRDID,-1.31,7.81,47.31"), Ok(Sentence::Ignored));
    assert_eq!(p("$PUHAW,UVH,-4.87,-6.04,219.2"), Ok(Sentence::Ignored));
    assert_eq!(
        p("$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*FF"),
        Ok(Sentence::Ignored)
    );
    assert_eq!(
        p("!AIVDM,1,1,,B,15MgK45P3@G?fl0E`JbR0OwT0@MS,0*00"),
        Ok(Sentence::Ignored)
    );
    // Lowercase addresses are no type we know.
    assert_eq!(p("$hehdt,274.07,T*19"), Ok(Sentence::Ignored));
}

#[test]
fn types_we_recognise_are_checked_then_ignored() {
    assert_eq!(p("$SDHDG,234.6,,,1.3,E*34"), Ok(Sentence::Ignored));
    assert_eq!(p("$HEHDG,311.2,1.7,W,0.0,E*50"), Err(Reject::Checksum));
    assert_eq!(p("$HEHDG,311.2,1.7,W,0.0,E*51"), Ok(Sentence::Ignored));
    assert_eq!(p("$APHDM,218.634,M*39"), Ok(Sentence::Ignored));
    assert_eq!(p("$APHDM,218.634,M*38"), Err(Reject::Checksum));
    assert_eq!(p("$HEROT,0.0,A*2B"), Ok(Sentence::Ignored));
    assert_eq!(p("$HEROT,0.0,A"), Err(Reject::MissingChecksum));
    assert_eq!(p("$INZDA,000000.17,01,08,2014,,*7F"), Err(Reject::Checksum));
}

#[test]
fn zda_and_gst_carry_their_time_only() {
    use super::{Navigation, TimeTag};
    let time_only = |tag| {
        Ok(Sentence::Navigation(Navigation {
            time_tag: tag,
            ..Navigation::default()
        }))
    };
    assert_eq!(
        p("$INZDA,000000.17,01,08,2014,,*7E"),
        time_only(Some(TimeTag::Utc(0.17)))
    );
    // A receiver without time yet, and a time that is none: no tag, and no rejection.
    let line = |body: &str| format!("${body}*{:02X}", checksum::xor(body.as_bytes()));
    assert_eq!(p(&line("GPZDA,,,,,,")), time_only(None));
    assert_eq!(p(&line("GPZDA,256100.00,01,08,2014,,")), time_only(None));
    // GST is read for its time, so its checksum is checked.
    let body = "GPGST,082356.00,1.8,,,,1.7,1.3,2.2";
    assert_eq!(
        p(&line(body)),
        time_only(Some(TimeTag::Utc(8.0 * 3600.0 + 23.0 * 60.0 + 56.0)))
    );
    let wrong = checksum::xor(body.as_bytes()) ^ 1;
    assert_eq!(p(&format!("${body}*{wrong:02X}")), Err(Reject::Checksum));
}

#[test]
fn pashr_families() {
    let pos = "$PASHR,POS,0,03,183530.00,2037.76012,N,08704.07373,W,058.48,,359.4,000.0,+000.0,2.2,2.2,0.0,1.0,BQ00*20";
    assert_eq!(p(pos), Ok(Sentence::Ignored));
    assert_eq!(p(&pos.replace("*20", "*21")), Err(Reject::Checksum));
    assert_eq!(p("$PASHR,LTN,3*3D"), Ok(Sentence::Ignored));
    assert_eq!(p("$PASHR,LTN,3*3E"), Err(Reject::Checksum));
    assert!(matches!(
        p("$PASHR,ATT,88536.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0*0E"),
        Ok(Sentence::Ashtech(_))
    ));
    assert!(matches!(
        p("$PASHR,183944.821,74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1*05"),
        Ok(Sentence::PosMv(_))
    ));
}

#[test]
fn heading_range() {
    let hdt = |h: &str| {
        let body = format!("HEHDT,{h},T");
        p(&format!("${body}*{:02X}", checksum::xor(body.as_bytes())))
    };
    assert_eq!(
        hdt("360"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 0.0
        })
    );
    assert_eq!(
        hdt("360.00"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 0.0
        })
    );
    assert_eq!(
        hdt("0.00"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 0.0
        })
    );
    assert_eq!(
        hdt("359.999"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 359.999
        })
    );
    assert_eq!(hdt("360.001"), Err(Reject::BadField));
    assert_eq!(hdt("-0.5"), Err(Reject::BadField));
    assert_eq!(hdt("1e2"), Err(Reject::BadField));
    assert_eq!(hdt("nan"), Err(Reject::BadField));
    assert_eq!(hdt("inf"), Err(Reject::BadField));
    assert_eq!(
        hdt("+274.07"),
        Ok(Sentence::Hdt {
            talker: Talker::HE,
            heading: 274.07
        })
    );
}

/// Real sentences with one byte changed or cut short: never a panic, and a heading is in range.
fn mutated() -> impl Strategy<Value = Vec<u8>> {
    let lines = vec![
        "$HEHDT,218.19,T*1c",
        "$INTHS,304.5,A*25",
        "$PASHR,ATT,88536.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0*0E",
        "$PASHR,AT2,562422.0000,254.6341,0.6977,0.1069,0.0028,0.0263,0,00,0.667,1.7814*65",
        "$GPPAT,002525.50,4018.48676,N,07108.22871,W,-00029.59,70.4317,000.73,-000.56,0.0030,0.0337,0*54",
        "$PASHR,183944.821,74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1*05",
        "$PSXN,23,0.58,-1.09,218.83,0.78*1F",
        "$PSXN,20,1,0,0,0*3A",
        "$INGGA,000000.16,2200.110899,S,01756.359432,W,1,12,0.7,-2.76,M,4.67,M,,*6C",
        "$INRMC,000000.16,A,2200.110899,S,01756.359432,W,9.1,215.11,010814,24.7,W,A*3B",
        "$INVTG,215.11,T,239.79,M,9.1,N,16.9,K,A*05",
    ];
    (
        proptest::sample::select(lines),
        any::<usize>(),
        any::<u8>(),
        any::<usize>(),
    )
        .prop_map(|(line, at, byte, cut)| {
            let mut v = line.as_bytes().to_vec();
            let at = at % v.len();
            v[at] = byte;
            v.truncate(cut % (v.len() + 1));
            v
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn never_panics_on_random_bytes(line in proptest::collection::vec(any::<u8>(), 0..120), allow in any::<bool>()) {
        let _ = parse(&line, ParseOptions { allow_missing_checksum: allow });
    }

    #[test]
    fn mutations_never_panic_and_headings_stay_in_range(line in mutated()) {
        let allow = ParseOptions { allow_missing_checksum: true };
        for opts in [ParseOptions::default(), allow] {
            if let Ok(s) = parse(&line, opts) {
                if let Some(h) = heading_of(&s) {
                    prop_assert!((0.0..360.0).contains(&h), "{:?}: {h}", String::from_utf8_lossy(&line));
                }
            }
        }
    }
}
