//! The fuzz harnesses of `fuzz/` run on their seed corpus (`fuzz/seeds/<target>/`), on the
//! corpus the long campaigns grew (`fuzz/corpus-kept/<target>/`, merged to the inputs that each
//! add coverage) and on every input that once crashed them (`tests/data/fuzz-regressions/`), so
//! that `cargo test` checks the same invariants as `cargo fuzz` without needing it. The harness
//! source is shared: it is `fuzz/src/lib.rs`, included here.

#[allow(dead_code)]
#[path = "../fuzz/src/lib.rs"]
mod harness;

use std::path::Path;

type Harness = fn(&[u8]);

const TARGETS: [(&str, Harness); 4] = [
    ("framer", harness::framer),
    ("parse", harness::parse),
    ("parse_family", harness::parse_family),
    ("engine", harness::engine),
];

fn run_dir(dir: &Path, f: Harness) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
    files.sort();
    // On every core: the engine's kept corpus is 2 500 inputs of up to 3 000 lines,
    // 40 s on one core of an unoptimised test build.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = files.len().div_ceil(cores).max(1);
    std::thread::scope(|s| {
        for part in files.chunks(chunk) {
            s.spawn(move || {
                for p in part {
                    let data = std::fs::read(p).unwrap();
                    let r = std::panic::catch_unwind(|| f(&data));
                    assert!(r.is_ok(), "{} fails its invariants", p.display());
                }
            });
        }
    });
    files.len()
}

#[test]
fn seeds_pass_the_fuzz_invariants() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, f) in TARGETS {
        let n = run_dir(&root.join("fuzz/seeds").join(name), f);
        assert!(n > 0, "no seeds for {name}");
    }
}

/// What the campaigns found stays sound: each kept input reached code nothing else in the
/// corpus did when it was merged (README: "Fuzzing"), so a change that breaks an invariant on an
/// unusual path most likely fails here, in `cargo test`, before any fuzzing.
#[test]
fn kept_corpus_passes_the_fuzz_invariants() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, f) in TARGETS {
        let n = run_dir(&root.join("fuzz/corpus-kept").join(name), f);
        // Hundreds each when last merged: an empty or lost directory is a mistake, not a pass.
        assert!(n >= 100, "{n} kept inputs for {name}");
    }
}

/// The engine seeds reach every source of correction, so the fuzzer starts from deep states.
#[test]
fn engine_seeds_reach_every_source() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/engine");
    let mut total = [0u64; 4];
    for e in std::fs::read_dir(dir).unwrap() {
        let counts = harness::engine_run(&std::fs::read(e.unwrap().path()).unwrap());
        for (t, c) in total.iter_mut().zip(counts) {
            *t += c;
        }
    }
    assert!(
        total.iter().all(|&c| c > 0),
        "gps, estimator, model, none: {total:?}"
    );
}

#[test]
fn fixed_fuzz_crashes_stay_fixed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, f) in TARGETS {
        run_dir(&root.join("tests/data/fuzz-regressions").join(name), f);
    }
}

/// Writes the seed corpus (run by hand after changing the harness's input format):
/// `cargo test --test fuzz_regressions -- --ignored write_seeds`.
#[test]
#[ignore]
fn write_seeds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds");
    let write = |target: &str, name: String, data: &[u8]| {
        let dir = root.join(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(name), data).unwrap();
    };
    for t in ["framer", "parse", "parse_family", "engine"] {
        let _ = std::fs::remove_dir_all(root.join(t));
    }
    // parse: every vector as it is; framer: vectors and log lines as a serial stream.
    let tsv = include_str!("data/sentences.tsv");
    let vectors: Vec<&str> = tsv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(|l| l.split('\t').next().unwrap())
        .collect();
    for (i, v) in vectors.iter().enumerate() {
        write("parse", format!("vector-{i:02}"), v.as_bytes());
    }
    let logs = [
        "NBP1406_gyr1-2014-08-01",
        "NBP1406_s330-2014-08-01",
        "NBP1406_seap-2014-08-01",
        "NBP1406_adcp-2014-08-01",
    ];
    for name in logs {
        let text = std::fs::read_to_string(Path::new("tests/data/nbp1406").join(name)).unwrap();
        let lines: Vec<&str> = text
            .lines()
            .filter_map(|l| l.split_once(' ').map(|(_, s)| s))
            .collect();
        let short = name.split('_').nth(1).unwrap().split('-').next().unwrap();
        // A few distinct sentence types of each log for parse, and 40 lines as a stream.
        let mut seen = std::collections::BTreeSet::new();
        for s in &lines {
            let mut f = s.split(',');
            let (addr, sub) = (f.next().unwrap_or(""), f.next().unwrap_or(""));
            let kind = if addr.starts_with("$P") && sub.len() <= 3 {
                format!("{addr},{sub}")
            } else {
                addr.to_string()
            };
            if seen.insert(kind) {
                write("parse", format!("{short}-{}", seen.len()), s.as_bytes());
            }
        }
        let mut stream = vec![0u8, 7];
        for s in lines.iter().take(40) {
            stream.extend_from_slice(s.as_bytes());
            stream.extend_from_slice(b"\r\n");
        }
        write("framer", format!("{short}-stream"), &stream);
    }
    let mut mixed = vec![82u8, 3];
    for v in &vectors {
        mixed.extend_from_slice(v.as_bytes());
        mixed.extend_from_slice(b"\n");
    }
    mixed.extend_from_slice(b"\xff\xfe$HEHDT,21\x008.5\r$HEHDT,218.53,T*12$GP");
    write("framer", "vectors-stream".into(), &mixed);
    // parse_family: each family with the data of a real sentence of it.
    for (i, v) in vectors.iter().enumerate() {
        let Some(star) = v.find('*').or(Some(v.len())) else {
            continue;
        };
        let body = &v[1..star];
        for (f, fam) in harness::FAMILIES.iter().enumerate() {
            if let Some(data) = body.strip_prefix(&format!("{fam},")) {
                if !fam.contains(',') && (fam.starts_with("PASHR") || fam.starts_with("PSXN")) {
                    continue;
                }
                let mut seed = vec![f as u8, 0];
                seed.extend_from_slice(data.as_bytes());
                write("parse_family", format!("{fam}-{i:02}"), &seed);
            }
        }
    }
    for (f, fam) in harness::FAMILIES.iter().enumerate() {
        let mut seed = vec![f as u8, 0];
        seed.extend_from_slice(b"1.0,2.0,,T");
        write("parse_family", format!("{fam}-generic"), &seed);
    }
    // engine: realistic runs in each attitude family, a box survey with gaps, clock steps, bad
    // data mixed in, and dictionary lines. Each fits in the harness's EVENT_BUDGET of lines (a
    // burst second is a gyro line and one or two attitude lines, a gap second a gyro line), and
    // the courses are ones `heading_of` keeps (16·k + 5: a multiple of 16 would mean 0°).
    use harness::EngineSeed;
    const C0: u16 = 5; // 0.03°
    const C90: u16 = 16_389;
    const C180: u16 = 32_773;
    const C270: u16 = 49_157;
    for fam in 0..5u8 {
        // Steps of 5 s with 2 pairs, or the defaults (60 s, 10 pairs): the burst is 1 Hz.
        let f = if fam < 3 { 0xA8 } else { 0x00 };
        let mut s = EngineSeed::new([f, 0, 3, 0]);
        s.burst(C0, -1800, 240, fam, 0)
            .burst(C90, -2000, 240, fam, 3)
            .burst(C180, -2500, 240, fam, 7)
            .gap(300, C270)
            .burst(C270, -2100, 100, fam, 0);
        write("engine", format!("box-family-{fam}"), &s.0);
    }
    let mut s = EngineSeed::new([0, 0, 0, 0]);
    s.burst(C0, 1500, 600, 0, 0)
        .clock(-86_400_000)
        .burst(100, 1500, 120, 0, 0)
        .save_restore()
        .clock(3_600_000)
        .gap(400, 30_005)
        .burst(30_005, 30000, 300, 0, 0);
    write("engine", "clock-steps-and-large-aghdg".into(), &s.0);
    let mut s = EngineSeed::new([0b0100_0101, 0b0100_0001, 1, 0b0100_0000]);
    for i in 0..60u16 {
        s.dict_line(
            i,
            [(i % 8) as u8, (i * 7) as u8, (i * 37) as u8],
            (i as i16 % 5) - 1,
        );
    }
    write("engine", "dictionary-lines".into(), &s.0);
    let mut s = EngineSeed::new([0b0000_0110, 0b0000_0110, 0x55, 0b0001_0101]);
    s.burst(5000, -900, 600, 1, 0)
        .gap(600, 40_005)
        .burst(40_005, -900, 300, 2, 0)
        .save_restore()
        .gap(200, C0);
    write("engine", "posmv-seapath-sin-offset".into(), &s.0);
}
