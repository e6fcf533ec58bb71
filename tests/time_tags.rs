//! The time tags the parser reads (`sentence::TimeTag`), against the `nmea` crate where it
//! parses the sentence (GGA, RMC, ZDA, GST) and against the field's own text where it does not
//! (Ashtech ATT/AT2/PAT, POS MV `$PASHR`): the real NBP1406 logs, the shared vectors, and the
//! examples of the NMEA layouts the `nmea` crate documents.

use chrono::Timelike;
use gyrofix::sentence::{parse, Navigation, ParseOptions, Sentence, TimeTag};

fn ours(line: &str) -> Sentence {
    parse(line.as_bytes(), ParseOptions::default()).unwrap_or_else(|e| panic!("{line}: {e:?}"))
}

/// The `nmea` crate's time of a GGA, RMC, ZDA or GST, seconds of the day; `None` for an empty
/// one.
fn oracle(line: &str) -> Option<f64> {
    use nmea::ParseResult as P;
    let time = match nmea::parse_str(line).unwrap_or_else(|e| panic!("{line}: {e:?}")) {
        P::GGA(g) => g.fix_time,
        P::RMC(r) => r.fix_time,
        P::ZDA(z) => z.utc_time,
        P::GST(g) => g.time,
        other => panic!("{line}: {other:?}"),
    };
    time.map(|t| f64::from(t.num_seconds_from_midnight()) + f64::from(t.nanosecond()) * 1e-9)
}

fn navigation_tag(line: &str) -> Option<TimeTag> {
    match ours(line) {
        Sentence::Navigation(Navigation { time_tag, .. }) => time_tag,
        other => panic!("{line}: {other:?}"),
    }
}

fn utc(tag: Option<TimeTag>) -> Option<f64> {
    match tag {
        Some(TimeTag::Utc(s)) => Some(s),
        None => None,
        Some(t) => panic!("{t:?} is no UTC time"),
    }
}

/// Ours and the crate's agree to the nanosecond the crate keeps.
fn same(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() < 1e-6,
        (None, None) => true,
        _ => false,
    }
}

#[test]
fn gga_rmc_zda_of_the_nbp1406_seapaths_as_the_nmea_crate_reads_them() {
    let mut n = 0;
    for name in ["NBP1406_seap-2014-08-01", "NBP1406_s330-2014-08-01"] {
        let path = format!("{}/tests/data/nbp1406/{name}", env!("CARGO_MANIFEST_DIR"));
        for l in std::fs::read_to_string(path).unwrap().lines() {
            let line = l.split_once(' ').unwrap().1;
            if !["GGA,", "RMC,", "ZDA,"]
                .iter()
                .any(|t| line[3..].starts_with(t))
            {
                continue;
            }
            let (got, want) = (utc(navigation_tag(line)), oracle(line));
            assert!(want.is_some(), "{line}");
            assert!(same(got, want), "{line}: {got:?} vs {want:?}");
            n += 1;
        }
    }
    assert_eq!(n, 715 * 2 + 625 * 3);
}

#[test]
fn the_examples_of_the_layouts_as_the_nmea_crate_reads_them() {
    for line in [
        // The `nmea` crate's documented examples of GST and ZDA.
        "$GPGST,182141.000,15.5,15.3,7.2,21.8,0.9,0.5,0.8*54",
        "$GPZDA,160012.71,11,03,2004,-1,00*7D",
        // And its empty ones: no time, no tag.
        "$GPGST,,,,,,,,*57",
        "$GPZDA,,,,,,*48",
        // The shared vectors' GGA.
        "$INGGA,000000.16,2200.110899,S,01756.359432,W,1,12,0.7,-2.76,M,4.67,M,,*6C",
    ] {
        let (got, want) = (utc(navigation_tag(line)), oracle(line));
        assert!(same(got, want), "{line}: {got:?} vs {want:?}");
    }
    assert!(same(
        utc(navigation_tag(
            "$GPGST,182141.000,15.5,15.3,7.2,21.8,0.9,0.5,0.8*54"
        )),
        Some(18.0 * 3600.0 + 21.0 * 60.0 + 41.0)
    ));
}

#[test]
fn no_tag_without_a_fix_or_from_a_void_rmc() {
    // The receiver may not know the time yet; the crate reads the field all the same.
    for body in [
        "GPGGA,000000.70,2200.112071,S,01756.360200,W,0,00,,,M,,M,,",
        "INRMC,000000.16,V,2200.110899,S,01756.359432,W,9.1,215.11,010814,24.7,W,N",
    ] {
        let cs = body.bytes().fold(0u8, |a, b| a ^ b);
        let line = format!("${body}*{cs:02X}");
        assert!(oracle(&line).is_some(), "{line}");
        assert_eq!(navigation_tag(&line), None, "{line}");
    }
    // A VTG has no time.
    assert_eq!(navigation_tag("$GPVTG,213.66,T,,M,9.4,N,,K,A*1E"), None);
}

/// The shared vectors' attitude records with their tag field, read here from the text.
fn vectors() -> Vec<(String, String)> {
    let path = format!("{}/tests/data/sentences.tsv", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let s = l.split('\t').next()?.to_string();
            let f: Vec<&str> = s.split(',').collect();
            let tag = if s.starts_with("$PASHR,ATT") || s.starts_with("$PASHR,AT2") {
                f[2]
            } else if s.starts_with("$GPPAT") {
                f[1]
            } else {
                return None;
            };
            Some((s.clone(), tag.to_string()))
        })
        .collect()
}

#[test]
fn ashtech_records_carry_their_gps_time_of_week_and_pat_its_utc() {
    let allow = ParseOptions {
        allow_missing_checksum: true,
    };
    let mut n = 0;
    for (line, field) in vectors() {
        let Ok(Sentence::Ashtech(a)) = parse(line.as_bytes(), allow) else {
            continue; // a record without a solution: rejected, tag and all
        };
        let want = if line.starts_with("$GPPAT") {
            let h: f64 = field[0..2].parse().unwrap();
            let m: f64 = field[2..4].parse().unwrap();
            let s: f64 = field[4..].parse().unwrap();
            TimeTag::Utc(h * 3600.0 + m * 60.0 + s)
        } else {
            TimeTag::GpsTow(field.parse().unwrap())
        };
        assert_eq!(a.time_tag, Some(want), "{line}");
        n += 1;
    }
    assert!(n >= 6, "{n}");
}

#[test]
fn a_tag_that_is_no_time_is_none_and_the_record_is_used() {
    let with = |body: &str| {
        let cs = body.bytes().fold(0u8, |a, b| a ^ b);
        ours(&format!("${body}*{cs:02X}"))
    };
    for body in [
        "PASHR,ATT,,345.9640,0.0390,-0.9052,0.0024,0.0144,0",
        "PASHR,ATT,x1,345.9640,0.0390,-0.9052,0.0024,0.0144,0",
        "PASHR,ATT,604800.5,345.9640,0.0390,-0.9052,0.0024,0.0144,0",
        "PASHR,ATT,-1.0,345.9640,0.0390,-0.9052,0.0024,0.0144,0",
        "PASHR,3DF,,345.9640,0.0390,-0.9052,0.0024,0.0144,0",
        "GPPAT,256100.00,4018.48676,N,07108.22871,W,-00029.59,70.4317,000.73,-000.56,0.0030,0.0337,0",
        "GPPAT,,4018.48676,N,07108.22871,W,-00029.59,70.4317,000.73,-000.56,0.0030,0.0337,0",
    ] {
        match with(body) {
            Sentence::Ashtech(a) => {
                assert_eq!(a.time_tag, None, "{body}");
                assert!(a.heading > 0.0, "{body}");
            }
            other => panic!("{body}: {other:?}"),
        }
    }
    let Sentence::Ashtech(a) = with("PASHR,3DF,604800,345.9640,0.0390,-0.9052,0.0024,0.0144,0")
    else {
        panic!()
    };
    assert_eq!(a.time_tag, Some(TimeTag::GpsTow(604_800.0)));
    // GGA with a fix and a broken time: position read, no tag.
    let Sentence::Navigation(n) =
        with("GPGGA,2x0000.70,2200.112071,S,01756.360200,W,1,10,0.9,1.04,M,,M,,")
    else {
        panic!()
    };
    assert_eq!(n.time_tag, None);
    assert!(n.latitude.is_some());
}

#[test]
fn a_posmv_record_is_tagged_by_its_utc_time() {
    // UHDAS POS MV diagnostics: 18:39:44.821.
    let Sentence::PosMv(p) =
        ours("$PASHR,183944.821,74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1*05")
    else {
        panic!()
    };
    assert!((p.time_of_day - (18.0 * 3600.0 + 39.0 * 60.0 + 44.821)).abs() < 1e-9);
}
