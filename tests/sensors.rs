//! Several gyros and attitude receivers (issue 27), over real pseudo-terminals and the real
//! binary: two gyros whose raw headings differ by 1°, two receivers 0.84° apart (R/V Palmer's
//! two Seapaths), and the faults of a ship: a gyro unplugged and back, every gyro gone, the
//! primary receiver reacquiring. Every figure is checked against the heading the feeder played.

mod daemon_support;

use daemon_support::*;
use gyrofix::daemon::status::Snapshot;
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering::SeqCst};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The gyros' corrections (GPS − gyro): their raw headings differ by 1°.
const CORR: [f64; 2] = [1.5, 0.5];
/// How much more than the ship each receiver reads.
const RX: [f64; 2] = [0.0, 0.84];
/// `[policy] hold` here: short, so the return is seen within the test.
const HOLD_S: f64 = 6.0;

/// The ship's heading `t` seconds into the run: the feeder's slow yaw.
fn truth(t: f64) -> f64 {
    gyro_heading(t)
}

/// Plays two gyros at 20 Hz and two Ashtech receivers at 10 Hz, each switchable.
struct Ship {
    /// While false, that gyro (receiver) is silent (reacquiring).
    gyro_on: [Arc<AtomicBool>; 2],
    rx_good: [Arc<AtomicBool>; 2],
    start: Instant,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Ship {
    fn start(mut gyros: [File; 2], mut rxs: [File; 2]) -> Ship {
        let gyro_on = [(); 2].map(|_| Arc::new(AtomicBool::new(true)));
        let rx_good = [(); 2].map(|_| Arc::new(AtomicBool::new(true)));
        let stop = Arc::new(AtomicBool::new(false));
        let start = Instant::now();
        let (g_on, r_ok, halt) = (gyro_on.clone(), rx_good.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let mut n: u64 = 0;
            while !halt.load(SeqCst) {
                let t = n as f64 / GYRO_HZ;
                let h = truth(t);
                for g in 0..2 {
                    if g_on[g].load(SeqCst) {
                        let raw = (h - CORR[g]).rem_euclid(360.0);
                        let _ = gyros[g].write_all(format!("{}\r\n", hdt("HE", raw)).as_bytes());
                    }
                }
                if n % 2 == 0 {
                    for r in 0..2 {
                        let gh = (h + RX[r]).rem_euclid(360.0);
                        let line = if r_ok[r].load(SeqCst) {
                            att_now(gh)
                        } else {
                            att_reacquiring(tow_now(), gh)
                        };
                        let _ = rxs[r].write_all(format!("{line}\r\n").as_bytes());
                    }
                }
                n += 1;
                let next = start + Duration::from_secs_f64(n as f64 / GYRO_HZ);
                if let Some(d) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
            }
        });
        Ship {
            gyro_on,
            rx_good,
            start,
            stop,
            thread: Some(thread),
        }
    }

    /// The ship's heading when `at` was.
    fn truth_at(&self, at: Instant) -> f64 {
        truth(at.saturating_duration_since(self.start).as_secs_f64())
    }
}

impl Drop for Ship {
    fn drop(&mut self) {
        self.stop.store(true, SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Rig {
    dir: Scratch,
    _ptys: Vec<Pty>,
    out: Lines,
    daemon: Daemon,
    ship: Ship,
}

impl Rig {
    fn start(name: &str, backup: &str) -> Rig {
        let dir = Scratch::new(name);
        let d = dir.0.display().to_string();
        let names = ["gyro1", "gyro2", "seapath1", "seapath2"];
        let ptys: Vec<Pty> = names
            .iter()
            .map(|n| Pty::new(&dir.path(n)).nonblocking())
            .collect();
        let out = Pty::new(&dir.path("out"));
        let lines = out.reader();
        let cfg = dir.path("gyrofix.toml");
        let text = format!(
            r#"[[gyro]]
name = "gyro1"
port = "{d}/gyro1"
timeout = "3s"

[[gyro]]
name = "gyro2"
port = "{d}/gyro2"
timeout = "3s"

[[attitude]]
name = "seapath1"
port = "{d}/seapath1"
format = "ashtech"

[[attitude]]
name = "seapath2"
port = "{d}/seapath2"
format = "ashtech"

[correction]
step = "2s"
min_pairs = 5
gps_window = "10s"
gps_timeout = "3s"
lag = "0s"

[policy]
stale_after = "2s"
hold = "{HOLD_S}s"
backup = "{backup}"

[log]
dir = "{d}/log"

[state]
path = "{d}/state/state.toml"
interval = "1s"

[status]
socket = "{d}/status.sock"

[[output]]
kind = "serial"
port = "{d}/out"
"#
        );
        std::fs::write(&cfg, text).unwrap();
        let daemon = Daemon::start(&cfg, &dir.path("stderr.log"));
        let m = |i: usize| ptys[i].master.try_clone().unwrap();
        let ship = Ship::start([m(0), m(1)], [m(2), m(3)]);
        let mut all = ptys;
        all.push(out);
        Rig {
            dir,
            _ptys: all,
            out: lines,
            daemon,
            ship,
        }
    }

    fn status(&self) -> Snapshot {
        let o = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
            .args(["status", "--json", "--socket"])
            .arg(self.dir.path("status.sock"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}\n{}", self.daemon.log());
        serde_json::from_slice(&o.stdout).unwrap()
    }

    /// Waits for `ok` on the status, at most `secs`.
    fn wait(&self, secs: u64, what: &str, ok: impl Fn(&Snapshot) -> bool) -> Instant {
        let until = Instant::now() + Duration::from_secs(secs);
        loop {
            if let Ok(o) = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
                .args(["status", "--json", "--socket"])
                .arg(self.dir.path("status.sock"))
                .output()
            {
                if let Ok(s) = serde_json::from_slice::<Snapshot>(&o.stdout) {
                    if ok(&s) {
                        return Instant::now();
                    }
                }
            }
            assert!(
                Instant::now() < until,
                "{what}: not within {secs} s: {:?}\n{}",
                self.status(),
                self.daemon.log()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Both gyros' corrections from the GPS and the second receiver's offset known.
    fn settle(&self) {
        self.wait(
            60,
            "both gyros corrected by the GPS, the offset known",
            |s| {
                s.following.as_deref() == Some("gyro1")
                    && s.gyros.len() == 2
                    && s.gyros.iter().all(|g| g.source == "gps" && g.healthy)
                    && s.receivers.get(1).is_some_and(|r| r.offset_deg.is_some())
            },
        );
    }

    /// The worst difference between what went out after `from` and the ship's heading then.
    fn worst_since(&self, from: Instant) -> (f64, usize) {
        let sent = self.out.0.lock().unwrap().clone();
        let mut worst = 0.0f64;
        let mut n = 0;
        for (at, line) in sent.iter().filter(|(at, _)| *at >= from) {
            let Some((_, _, h)) = parse_heading(line) else {
                panic!("not a heading sentence: {line:?}");
            };
            worst = worst.max(wrap180(h - self.ship.truth_at(*at)).abs());
            n += 1;
        }
        (worst, n)
    }
}

fn journal_has(log: &str, what: &str) -> usize {
    log.lines().filter(|l| l.contains(what)).count()
}

#[test]
fn gyro1_unplugged_gyro2_carries_the_output_and_gyro1_returns_after_the_hold() {
    let mut rig = Rig::start("sensors-failover", "none");
    rig.settle();
    let before = Instant::now();
    rig.ship.gyro_on[0].store(false, SeqCst);
    let took = rig.wait(15, "gyro2 followed", |s| {
        s.following.as_deref() == Some("gyro2")
    });
    assert!(
        took - before < Duration::from_secs(4),
        "{:?}",
        took - before
    );
    // The watchstander's `gyrofix status` names it, and each receiver's offset.
    let o = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(["status", "--socket"])
        .arg(rig.dir.path("status.sock"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("following    gyro2; 1 switch"), "{text}");
    assert!(text.contains("  gyro gyro1      NOT healthy"), "{text}");
    assert!(text.contains("from the primary"), "{text}");
    std::thread::sleep(Duration::from_secs(3));
    rig.ship.gyro_on[0].store(true, SeqCst);
    let back = Instant::now();
    let returned = rig.wait(30, "gyro1 followed again", |s| {
        s.following.as_deref() == Some("gyro1")
    });
    let after = (returned - back).as_secs_f64();
    assert!(
        (HOLD_S - 0.5..HOLD_S + 4.0).contains(&after),
        "returned {after:.1} s after gyro1 was back (hold {HOLD_S} s)"
    );
    std::thread::sleep(Duration::from_secs(1));
    // Every heading sent through both switches is the ship's: the output never jumped.
    let (worst, n) = rig.worst_since(before);
    assert!(n > 200, "{n} sentences");
    assert!(worst < 0.1, "a sentence {worst:.3}° off the ship's heading");
    let s = rig.status();
    assert_eq!(s.switches, 2, "{s:?}");
    let log = rig.daemon.log();
    assert_eq!(journal_has(&log, "gyro gyro1 failed"), 1, "{log}");
    assert_eq!(
        journal_has(&log, "output returns to it from gyro2"),
        1,
        "{log}"
    );
    // Each gyro has its raw log, by name.
    let logs: Vec<String> = std::fs::read_dir(rig.dir.path("log"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for n in ["gyro1-", "gyro2-", "seapath1-", "seapath2-"] {
        assert!(logs.iter().any(|l| l.starts_with(n)), "{n}: {logs:?}");
    }

    // The replay of those four logs is the live output, switches and all.
    rig.ship.stop.store(true, SeqCst);
    std::thread::sleep(Duration::from_millis(500));
    rig.wait(20, "every sentence written has come in", |s| {
        s.outputs[0].written == rig.out.len() as u64
    });
    rig.daemon.term_ok();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_gyrofix"));
    cmd.arg("replay")
        .arg("--config")
        .arg(rig.dir.path("gyrofix.toml"));
    for (flag, name) in [
        ("--gyro", "gyro1"),
        ("--gyro", "gyro2"),
        ("--attitude", "seapath1"),
        ("--attitude", "seapath2"),
    ] {
        for l in logs.iter().filter(|l| l.starts_with(&format!("{name}-"))) {
            cmd.arg(flag)
                .arg(format!("{name}={}", rig.dir.path("log").join(l).display()));
        }
    }
    let r = cmd.output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = String::from_utf8(r.stdout).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let live = headings(&rig.out.all());
    assert_eq!(rows.len(), live.len(), "replay rows against live sentences");
    for (i, (row, l)) in rows.iter().zip(&live).enumerate() {
        let r: f64 = row[3].parse().unwrap();
        assert!(
            wrap180(r - l).abs() <= 0.0051,
            "row {i}: replay {r} vs live {l}"
        );
    }
    let by_gyro = |g: &str| rows.iter().filter(|r| r[7] == g).count();
    assert!(by_gyro("gyro2") > 40, "{}", by_gyro("gyro2"));
    assert_eq!(by_gyro("gyro1") + by_gyro("gyro2"), rows.len());
    let summary = String::from_utf8_lossy(&r.stderr);
    assert!(summary.contains(" switches=2 "), "{summary}");
}

#[test]
fn every_gyro_gone_the_backup_sends_the_gps_heading_until_one_is_back() {
    let mut rig = Rig::start("sensors-backup", "attitude");
    rig.settle();
    for g in &rig.ship.gyro_on {
        g.store(false, SeqCst);
    }
    let gone = Instant::now();
    rig.wait(15, "the backup heading", |s| {
        s.source == "backup" && s.emitting
    });
    std::thread::sleep(Duration::from_secs(3));
    let during = Instant::now();
    std::thread::sleep(Duration::from_secs(3));
    // The GPS's 10 Hz goes out, the ship's heading.
    let (worst, n) = rig.worst_since(during);
    assert!(n >= 20, "{n} backup sentences in 3 s");
    assert!(worst < 0.1, "backup {worst:.3}° off the ship's heading");
    for g in &rig.ship.gyro_on {
        g.store(true, SeqCst);
    }
    rig.wait(15, "the gyro corrected again", |s| {
        s.source == "gps" && s.following.is_some()
    });
    let log = rig.daemon.log();
    assert_eq!(
        journal_has(&log, "-> backup: no gyro is healthy"),
        1,
        "{log}"
    );
    assert!(gone.elapsed() > Duration::from_secs(6));
    rig.daemon.term_ok();
}

#[test]
fn the_primary_receiver_reacquiring_hands_the_pairs_to_the_second_without_a_step() {
    let mut rig = Rig::start("sensors-receiver", "none");
    rig.settle();
    let s = rig.status();
    let offset = s.receivers[1].offset_deg.unwrap();
    assert!((offset - 0.84).abs() < 0.05, "offset {offset}");
    let before = s.correction.unwrap();
    rig.ship.rx_good[0].store(false, SeqCst);
    let from = Instant::now();
    rig.wait(20, "seapath2 in use", |s| {
        s.receivers.get(1).is_some_and(|r| r.in_use) && s.source == "gps"
    });
    std::thread::sleep(Duration::from_secs(4));
    let after = rig.status().correction.unwrap();
    assert!(
        (after - before).abs() < 0.05,
        "the correction moved from {before:.3} to {after:.3}"
    );
    let (worst, _) = rig.worst_since(from);
    assert!(worst < 0.1, "{worst}");
    assert!(!Path::new(&rig.dir.path("state")).as_os_str().is_empty());
    rig.daemon.term_ok();
}
