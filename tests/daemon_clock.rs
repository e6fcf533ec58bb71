//! The daemon's clock seam, in process: the system clock stepping under a running daemon, and
//! the demo's simulated clock running the same pipeline fast.

mod daemon_support;

use daemon_support::*;
use gyrofix::config::Config;
use gyrofix::daemon::clock::Clock;
use gyrofix::daemon::{run_with, Edges};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The system clock stepping forwards into the middle of the next UTC day and back an hour,
/// injected through the clock seam
/// (in process: faketime would step the monotonic clock too, or not at all, depending on its
/// settings, and cannot step in the middle of a run without a file it polls; the seam is exactly
/// what the daemon reads). No crash, one output per gyro sentence throughout, the correction stays
/// the GPS's, and the raw log rotates to the day of the stamps.
#[test]
fn clock_steps_neither_crash_nor_corrupt() {
    use gyrofix::daemon::clock::{OffsetClock, SystemClock};
    let dir = Scratch::new("clock");
    let cfg = Config::parse(&config(&dir.0, ""), &dir.path("gyrofix.toml")).unwrap();
    let rt = two_worker_runtime();
    rt.block_on(async {
        let clock = OffsetClock::new(SystemClock);
        // To noon tomorrow, whatever the time now: the hour back must stay in tomorrow's raw
        // log (a step back over midnight splits the logs' order; see README, Known limits).
        let day = 86_400_000_000;
        let forward = day + (day / 2 - SystemClock.utc().rem_euclid(day));
        let ChannelRun {
            instruments,
            out: mut orx,
            stop,
            edges,
        } = ChannelRun::new(Arc::new(clock.clone()), "test", 4096);
        let daemon = tokio::spawn(run_with(cfg.clone(), edges));
        let mut sent = 0usize;
        let mut tick = tokio::time::interval(Duration::from_millis(50));
        for n in 0..200 {
            tick.tick().await;
            match n {
                60 => clock.step(forward),
                120 => clock.step(-3_600_000_000),
                _ => {}
            }
            instruments.play(n).await;
            sent += 1;
        }
        // Stopped once every sentence played has had its answer (a shortfall shows below).
        let mut out = Vec::new();
        let _ = tokio::time::timeout(Duration::from_secs(30), async {
            while out.len() < sent {
                let Some(s) = orx.recv().await else { break };
                out.push(String::from_utf8(s).unwrap().trim_end().to_string());
            }
        })
        .await;
        stop.send(true).unwrap();
        let report = tokio::time::timeout(Duration::from_secs(10), daemon)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        while let Ok(s) = orx.try_recv() {
            out.push(String::from_utf8(s).unwrap().trim_end().to_string());
        }
        assert_eq!(out.len(), sent, "{}", report.status);
        // Every sentence valid; the last ones carry the GPS correction to the played gyro.
        for (n, s) in out.iter().enumerate() {
            let (_, _, h) = parse_heading(s).unwrap_or_else(|| panic!("{s}"));
            let c = wrap180(h - gyro_heading(n as f64 / 20.0));
            if n >= 20 && n % 60 > 5 {
                assert!(
                    (c - TRUE_CORRECTION).abs() < 0.1,
                    "sentence {n}: {s} correction {c}: {}",
                    report.status
                );
            }
        }
        assert_eq!(
            logs(&dir.0, "gyro").len(),
            2,
            "rotation to the stepped day: {:?}",
            logs(&dir.0, "gyro")
        );
        // The raw logs, replayed, give what went out: across both steps and the rotation.
        let replayed = replay(&cfg, &stdout_format(), &dir.0);
        assert_eq!(replayed.sentences, out, "{}", report.status);
        assert!(
            report.status.contains(&format!("pairs={}", replayed.pairs)),
            "{}: {:?}",
            report.status,
            replayed.pairs
        );
        // The step forward is marked in the gyro log, so neither the daemon nor the replay
        // took the day the stamps skip for a gyro restart; the step back shows in the stamps.
        let markers: Vec<String> = logs(&dir.0, "gyro")
            .iter()
            .flat_map(|p| {
                std::fs::read_to_string(p)
                    .unwrap()
                    .lines()
                    .map(String::from)
                    .collect::<Vec<_>>()
            })
            .filter(|l| l.contains(" #GYROFIX,"))
            .collect();
        assert_eq!(markers.len(), 1, "{markers:?}");
        let marked: f64 = markers[0].rsplit(',').next().unwrap().parse().unwrap();
        assert!(
            (marked - forward as f64 * 1e-6).abs() < 0.5,
            "{} for {forward} µs",
            markers[0]
        );
        assert!(
            report.status.contains("clock step: 2") && !report.status.contains("gyro restart"),
            "{}",
            report.status
        );
    });
}

/// The seam the demo uses: simulated instruments on channels, [`SimClock`] on tokio's paused,
/// auto-advancing clock. Ten minutes of ship time run in a moment, through the same tasks,
/// channels and engine, with every timer (state interval, staleness) on the simulated clock.
#[test]
fn simulated_time_runs_the_same_pipeline_fast() {
    use gyrofix::daemon::clock::SimClock;
    let dir = Scratch::new("sim");
    let cfg = Config::parse(&config(&dir.0, ""), &dir.path("gyrofix.toml")).unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .start_paused(true)
        .build()
        .unwrap();
    let wall = Instant::now();
    rt.block_on(async {
        let start_utc = 1_796_000_000_000_000; // 2026-11-30
        let clock = SimClock::new(start_utc);
        let ChannelRun {
            instruments,
            out: mut orx,
            stop,
            edges,
        } = ChannelRun::new(Arc::new(clock), "sim", 64);
        let (ctx, mut crx) = tokio::sync::mpsc::channel(16_384);
        let edges = Edges {
            corrected: Some(ctx),
            ..edges
        };
        let daemon = tokio::spawn(run_with(cfg, edges));
        let collector = tokio::spawn(async move {
            let mut v = Vec::new();
            while let Some(s) = orx.recv().await {
                v.push(String::from_utf8(s).unwrap().trim_end().to_string());
            }
            v
        });
        let n_total = 20 * 600;
        let mut tick = tokio::time::interval(Duration::from_millis(50));
        for n in 0..n_total {
            tick.tick().await;
            if n % 200 == 0 {
                // Real time for the raw-log thread, which does not run on the simulated clock: at
                // this speed it would otherwise fall behind and drop lines (counted, as a full
                // disk would).
                std::thread::sleep(Duration::from_millis(3));
            }
            instruments.play(n).await;
        }
        // The last lines' answers, on the simulated clock (no wall time): the collector counts
        // them below.
        tokio::time::sleep(Duration::from_millis(200)).await;
        stop.send(true).unwrap();
        let report = daemon.await.unwrap().unwrap();
        let out = collector.await.unwrap();
        assert_eq!(out.len(), n_total, "{}", report.status);
        let mut tapped = 0;
        while let Ok(c) = crx.try_recv() {
            assert!((0.0..360.0).contains(&c.corrected_heading));
            tapped += 1;
        }
        assert_eq!(tapped, n_total);
        let (_, _, last) = parse_heading(out.last().unwrap()).unwrap();
        let c = wrap180(last - gyro_heading((n_total - 1) as f64 / 20.0));
        assert!(
            (c - TRUE_CORRECTION).abs() < 0.02,
            "correction {c}: {}",
            report.status
        );
        // The raw log spans the ten simulated minutes; the state was saved on the simulated clock.
        let g = std::fs::read_to_string(&logs(&dir.0, "gyro")[0]).unwrap();
        let stamp =
            |l: &str| gyrofix::time::parse_iso(l.split(' ').next().unwrap().as_bytes()).unwrap();
        let span = stamp(g.lines().last().unwrap()) - stamp(g.lines().next().unwrap());
        assert!(
            (span - 600_000_000).abs() < 1_000_000,
            "span {span}: {}",
            report.status
        );
        let s = saved_state(&dir.0);
        assert!(
            s.saved_at >= start_utc + 599_000_000,
            "saved at {}",
            s.saved_at
        );
    });
    eprintln!("10 simulated minutes in {:?}", wall.elapsed());
}
