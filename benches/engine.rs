//! Criterion benches for the engine: cost per event (gyro sentence, attitude record), with the
//! parsing included, as the daemon and the replay pay it.
//!
//! `cargo bench --bench engine`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use gyrofix::config::Config;
use gyrofix::engine::{Engine, Input};

fn nmea(body: &str) -> String {
    let x = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{x:02X}")
}

fn bench_engine(c: &mut Criterion) {
    let gyro: Vec<String> = (0..1000)
        .map(|i| nmea(&format!("HEHDT,{:.2},T", 200.0 + (i as f64 * 0.01).sin())))
        .collect();
    let att: Vec<String> = (0..1000)
        .map(|i| {
            nmea(&format!(
                "PASHR,ATT,1000.0,{:.4},0.5,-1.2,0.0020,0.0150,0",
                201.5 + (i as f64 * 0.01).sin()
            ))
        })
        .collect();
    let mut g = c.benchmark_group("engine");
    g.throughput(Throughput::Elements(3));
    g.bench_function("2 gyro + 1 attitude", |b| {
        let mut e = Engine::new(&Config::default().engine_params());
        let mut t = 1_000_000_000_000_000i64;
        let mut i = 0usize;
        b.iter(|| {
            t += 50_000;
            black_box(e.handle(t, Input::Gyro, gyro[i % 1000].as_bytes()));
            t += 50_000;
            black_box(e.handle(t, Input::Gyro, gyro[(i + 1) % 1000].as_bytes()));
            e.handle(t + 10_000, Input::Attitude, att[i % 1000].as_bytes());
            i += 1;
        })
    });
    g.finish();
}

criterion_group!(benches, bench_engine);
criterion_main!(benches);
