//! Framing and parsing cost per sentence type, and the `nmea` crate on the same HDT line for
//! comparison. docs/design.md §2 asks for ≥ 2 million sentences/s on one core in replay; the parse target
//! is well under 100 ns for an HDT.
//!
//! `cargo bench --bench parse -- --warm-up-time 1 --measurement-time 3`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gyrofix::sentence::framer::Framer;
use gyrofix::sentence::{parse, ParseOptions};

const SENTENCES: [(&str, &str); 6] = [
    ("hdt", "$HEHDT,218.19,T*1c"),
    ("ths", "$INTHS,304.5,A*25"),
    (
        "pashr_att",
        "$PASHR,ATT,88536.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0*0E",
    ),
    (
        "pashr_posmv",
        "$PASHR,183944.821,74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1*05",
    ),
    ("psxn_23", "$PSXN,23,0.58,-1.09,218.83,0.78*1F"),
    (
        "gga",
        "$INGGA,000000.16,2200.110899,S,01756.359432,W,1,12,0.7,-2.76,M,4.67,M,,*6C",
    ),
];

fn frame_and_parse(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame+parse");
    group.throughput(Throughput::Elements(1));
    for (name, line) in SENTENCES {
        // As it arrives on the wire: one sentence with its CR LF per read.
        let wire = format!("{line}\r\n").into_bytes();
        let mut framer = Framer::new(Framer::DEFAULT_MAX_LEN);
        let opts = ParseOptions::default();
        assert!(parse(line.as_bytes(), opts).is_ok(), "{line}");
        group.bench_function(name, |b| {
            b.iter(|| {
                framer.push(black_box(&wire), |s| {
                    black_box(parse(s, opts)).ok();
                })
            })
        });
    }
    group.finish();
}

fn parse_only(c: &mut Criterion) {
    let mut group = c.benchmark_group("parse");
    group.throughput(Throughput::Elements(1));
    for (name, line) in SENTENCES {
        let opts = ParseOptions::default();
        group.bench_function(name, |b| b.iter(|| parse(black_box(line.as_bytes()), opts)));
    }
    group.finish();
}

fn nmea_crate(c: &mut Criterion) {
    let mut group = c.benchmark_group("nmea crate");
    group.throughput(Throughput::Elements(1));
    let line = SENTENCES[0].1;
    assert!(matches!(
        nmea::parse_str(line),
        Ok(nmea::ParseResult::HDT(_))
    ));
    group.bench_function("hdt", |b| {
        b.iter(|| nmea::parse_str(black_box(line)).is_ok())
    });
    group.finish();
}

criterion_group!(benches, frame_and_parse, parse_only, nmea_crate);
criterion_main!(benches);
