//! The raw-log time formats (docs/formats.md): the cost of reading a log's lines and their
//! time in each, against gyrofix's own ISO 8601, and of each stamp parser alone on one line.
//!
//! `cargo bench --bench stamps -- --warm-up-time 1 --measurement-time 3`
//!
//! `lines/<format>`: a 20 Hz gyro log of 20 000 lines (with a UTC sentence once a second for
//! plain, a `$UNIXD` line before each sentence for UHDAS), read from memory by the replay's
//! line reader with the format's reader, sentences handed out per second of CPU. The replay
//! reads each file on its own thread, so this is the reader thread's time per line before the
//! sentence is parsed.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gyrofix::replay::stamp::{scs::Scs, uhdas, usap::Usap, Split, TimeFormat, Timer};
use gyrofix::replay::LogLines;
use gyrofix::time::{civil_from_days, days_from_civil, format_iso, IsoParser, MICROS_PER_DAY};

const LINES: usize = 20_000;
const T0: i64 = 1_406_851_200_183_000; // 2014-08-01T00:00:00.183Z

fn nmea(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

/// The log in `format`, and the number of sentences in it.
fn log(format: TimeFormat) -> (Vec<u8>, usize) {
    let mut out = String::new();
    let mut n = 0;
    for i in 0..LINES as i64 {
        let t = T0 + i * 50_000;
        let day = t.div_euclid(MICROS_PER_DAY);
        let (y, m, d) = civil_from_days(day);
        let us = t.rem_euclid(MICROS_PER_DAY);
        let s = us / 1_000_000;
        let (hh, mm, ss, frac) = (s / 3600, s / 60 % 60, s % 60, us % 1_000_000);
        let hdt = nmea(&format!("HEHDT,{:.2},T", 200.0 + (i % 100) as f64 * 0.01));
        match format {
            TimeFormat::Iso => {
                let mut ts = [0u8; 27];
                format_iso(t, &mut ts);
                out += &format!("{} {hdt}\n", std::str::from_utf8(&ts).unwrap());
            }
            TimeFormat::Usap => {
                let doy = day - days_from_civil(y, 1, 1) + 1;
                let ms = frac / 1000;
                out += &format!(
                    "{:02}+{doy:03}:{hh:02}:{mm:02}:{ss:02}.{ms:03} {hdt}\n",
                    y % 100
                );
            }
            TimeFormat::Scs => {
                let ms = frac / 1000;
                out += &format!("{m:02}/{d:02}/{y},{hh:02}:{mm:02}:{ss:02}.{ms:03},{hdt}\n");
            }
            TimeFormat::Uhdas => {
                let dd =
                    (t - days_from_civil(y, 1, 1) * MICROS_PER_DAY) as f64 / MICROS_PER_DAY as f64;
                out += &format!("$UNIXD,{dd:.7},1.0312500\n{hdt}\n");
            }
            TimeFormat::Plain => {
                if i % 20 == 0 {
                    let zda = nmea(&format!(
                        "GPZDA,{hh:02}{mm:02}{ss:02}.00,{d:02},{m:02},{y},,"
                    ));
                    out += &format!("{zda}\n");
                    n += 1;
                }
                out += &format!("{hdt}\n");
            }
        }
        n += 1;
    }
    (out.into_bytes(), n)
}

fn lines(c: &mut Criterion) {
    let mut group = c.benchmark_group("lines");
    for format in TimeFormat::ALL {
        let (data, n) = log(format);
        group.throughput(Throughput::Elements(n as u64));
        let count = |data: &[u8]| {
            let mut l = LogLines::with_timer(data, Timer::new(format, 2014));
            let mut k = 0usize;
            while let Some(s) = l.next_line() {
                k += l.bytes(s.sentence).len();
            }
            assert_eq!(l.bad_lines(), 0);
            k
        };
        assert!(count(&data) > 0);
        group.bench_function(format.name(), |b| b.iter(|| count(black_box(&data))));
    }
    group.finish();
}

fn stamp(c: &mut Criterion) {
    let mut group = c.benchmark_group("stamp");
    group.throughput(Throughput::Elements(1));
    // A new second each time (the date cached, the time parsed), as along a log.
    let iso = [
        &b"2014-08-01T00:00:00.183000Z"[..],
        b"2014-08-01T00:00:01.183000Z",
    ];
    let mut p = IsoParser::default();
    let mut i = 0;
    group.bench_function("iso", |b| {
        b.iter(|| {
            i ^= 1;
            p.parse(black_box(iso[i]))
        })
    });
    let usap_lines = [
        &b"14+213:00:00:00.183 $HEHDT,218.53,T*12"[..],
        b"14+213:00:00:01.183 $HEHDT,218.53,T*12",
    ];
    let mut u = Usap::default();
    group.bench_function("usap", |b| {
        b.iter(|| {
            i ^= 1;
            u.split(black_box(usap_lines[i]))
        })
    });
    let scs_lines = [
        &b"08/01/2014,00:00:00.183,$HEHDT,218.53,T*12"[..],
        b"08/01/2014,00:00:01.183,$HEHDT,218.53,T*12",
    ];
    let mut s = Scs::default();
    group.bench_function("scs", |b| {
        b.iter(|| {
            i ^= 1;
            s.split(black_box(scs_lines[i]))
        })
    });
    let unixd = [
        &b"$UNIXD,212.0000021,1.0312500"[..],
        b"$UNIXD,212.0000137,1.0312616",
    ];
    let mut h = uhdas::Uhdas::new(2014);
    group.bench_function("uhdas_unixd", |b| {
        b.iter(|| {
            i ^= 1;
            h.split(black_box(unixd[i]))
        })
    });
    let mut plain = Timer::new(TimeFormat::Plain, 0).unwrap();
    let zda = nmea("GPZDA,000000.70,01,08,2014,,");
    assert!(matches!(plain.split(zda.as_bytes()), Split::Timed { .. }));
    group.bench_function("plain_zda", |b| {
        b.iter(|| plain.split(black_box(zda.as_bytes())))
    });
    group.bench_function("plain_hdt", |b| {
        b.iter(|| plain.split(black_box(&b"$HEHDT,218.53,T*12"[..])))
    });
    group.finish();
}

criterion_group!(benches, lines, stamp);
criterion_main!(benches);
