//! Added latency of `gyrofix run`: a gyro sentence's last byte written into a pseudo-terminal ->
//! the corrected sentence's last byte read from the output pseudo-terminal, at 20 Hz for 30 s
//! (`GYROFIX_LATENCY_SECS` to change). In the same run, interleaved, the same measurement through
//! a plain `socat` relay between two ptys: the floor of two pty hops and one relaying process.
//!
//! Then a second daemon, its attitude receiver on udp (127.0.0.1 only), measured in rounds of
//! 10 s quiet and 10 s while its udp input is flooded at 10 000 datagrams a second
//! (`GYROFIX_LATENCY_FLOOD_RATE`), a third each valid records, garbage and oversize datagrams;
//! the order alternates round by round, and each kind is pooled, so both see the same machine.
//! A gyro sentence not answered within 45 ms counts as 45 ms (and is counted).
//! `GYROFIX_LATENCY_FLOOD_LOG=1` also prints each segment's samples of 5 ms or more and the
//! daemon's log; `GYROFIX_LATENCY_FLOOD_SESSION=1` sends the flood from a child process in a
//! session of its own (scheduled apart from the bench's, under autogroup).
//! The heading must not wait for the flood (issue 27: p99 within 2x of quiet). The rounds are
//! `GYROFIX_LATENCY_SECS / 10`, at least 4 (`GYROFIX_LATENCY_FLOOD_ROUNDS` to change);
//! `GYROFIX_LATENCY_FLOOD_RATE=0` skips it.
//!
//! `cargo bench --bench latency`; `GYROFIX_LATENCY_WEB_CLIENTS=50 cargo bench --bench latency`
//! with that many live web pages connected (docs/web.md), each reading its event stream and
//! fetching the status and the four plots every 5 s (a real page: every 10 s).

#[path = "../tests/daemon_support/mod.rs"]
mod daemon_support;
#[path = "../tests/web_support/mod.rs"]
mod web_support;

use daemon_support::*;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::SeqCst};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Instants at which each line ended on `r`.
fn line_ends(mut r: File) -> mpsc::Receiver<Instant> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut b = [0u8; 1024];
        loop {
            match r.read(&mut b) {
                Ok(0) | Err(_) => return,
                Ok(n) => {
                    let now = Instant::now();
                    for _ in b[..n].iter().filter(|&&c| c == b'\n') {
                        if tx.send(now).is_err() {
                            return;
                        }
                    }
                }
            }
        }
    });
    rx
}

fn report(name: &str, mut v: Vec<Duration>) {
    v.sort();
    if v.is_empty() {
        println!("{name}: no samples");
        return;
    }
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    println!(
        "{name:<28} n={:<5} p50={:>8.1} us  p99={:>8.1} us  max={:>8.1} us",
        v.len(),
        q(0.5).as_secs_f64() * 1e6,
        q(0.99).as_secs_f64() * 1e6,
        v[v.len() - 1].as_secs_f64() * 1e6
    );
}

/// utime + stime of a process, in clock ticks, and its resident set in kB.
fn cpu_and_rss(pid: u32) -> (u64, u64) {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = f.get(11).and_then(|u| u.parse::<u64>().ok()).unwrap_or(0)
        + f.get(12).and_then(|s| s.parse::<u64>().ok()).unwrap_or(0);
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let rss = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    (ticks, rss)
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("latency: bench");
        return;
    }
    if let Ok(to) = std::env::var("GYROFIX_LATENCY_FLOOD_CHILD") {
        return flood_child(&to);
    }
    let secs: f64 = std::env::var("GYROFIX_LATENCY_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    let dir = Scratch::new("latency");
    let web_clients: usize = std::env::var("GYROFIX_LATENCY_WEB_CLIENTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let web = if web_clients > 0 {
        "\n[web]\nlisten = \"127.0.0.1:0\"\n"
    } else {
        ""
    };

    // The daemon: gyro and attitude ptys in, one serial output pty.
    let gyro = Pty::new(&dir.path("gyro"));
    let att = Pty::new(&dir.path("att")).nonblocking();
    let out = Pty::new(&dir.path("out"));
    let cfg = dir.path("gyrofix.toml");
    std::fs::write(
        &cfg,
        config(
            &dir.0,
            &format!(
                "[[output]]\nkind = \"serial\"\nport = \"{}\"\n{web}",
                out.link.display()
            ),
        ),
    )
    .unwrap();
    let mut daemon = Daemon::start(&cfg, &dir.path("stderr.log"));
    let daemon_out = line_ends(out.master.try_clone().unwrap());
    let web_stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let web_events = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    if web_clients > 0 {
        daemon.wait_for_log(Duration::from_secs(20), "no web page", |l| {
            web_support::listen_addr(l).is_some()
        });
        let addr = web_support::listen_addr(&daemon.log()).unwrap();
        for _ in 0..web_clients {
            web_support::page_client(
                addr,
                Duration::from_secs(5),
                web_stop.clone(),
                web_events.clone(),
            );
        }
    }

    // The floor: socat relaying between two ptys.
    let (a, b) = (dir.path("relay-in"), dir.path("relay-out"));
    let mut socat = std::process::Command::new("socat")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .spawn()
        .expect("socat");
    assert!(
        wait_until(Duration::from_secs(10), || a.exists() && b.exists()),
        "socat did not start"
    );
    let mut relay_in = OpenOptions::new().write(true).open(&a).unwrap();
    let relay_rx = line_ends(OpenOptions::new().read(true).open(&b).unwrap());
    std::thread::sleep(Duration::from_millis(1500));

    let mut g = gyro.master.try_clone().unwrap();
    let mut at = att.master.try_clone().unwrap();
    let (mut d, mut r) = (Vec::new(), Vec::new());
    let period = Duration::from_millis(50);
    let start = Instant::now();
    let (cpu0, rss0) = cpu_and_rss(daemon.child.id());
    let n = (secs * 20.0) as u32;
    let drain = |rx: &mpsc::Receiver<Instant>| while rx.try_recv().is_ok() {};
    drain(&daemon_out);
    for i in 0..n {
        let t = i as f64 / 20.0;
        let h = gyro_heading(t);
        if i % 2 == 0 {
            let s = nmea(&format!(
                "PASHR,ATT,{:.4},{:.4},0.0390,-0.9052,0.0024,0.0144,0",
                3e5 + t,
                h + TRUE_CORRECTION
            ));
            let _ = at.write_all(format!("{s}\r\n").as_bytes());
        }
        let s = format!("{}\r\n", nmea(&format!("HEHDT,{h:.2},T")));
        g.write_all(s.as_bytes()).unwrap();
        let t0 = Instant::now();
        if let Ok(t1) = daemon_out.recv_timeout(Duration::from_millis(40)) {
            d.push(t1.saturating_duration_since(t0));
        }
        drain(&daemon_out);
        // The relay, half a period later so the two never overlap.
        std::thread::sleep(Duration::from_millis(5));
        relay_in.write_all(s.as_bytes()).unwrap();
        let t0 = Instant::now();
        if let Ok(t1) = relay_rx.recv_timeout(Duration::from_millis(30)) {
            r.push(t1.saturating_duration_since(t0));
        }
        drain(&relay_rx);
        if let Some(w) = (start + period * (i + 1)).checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
    }
    let (cpu1, rss1) = cpu_and_rss(daemon.child.id());
    let wall = start.elapsed().as_secs_f64();
    // Linux reports these in USER_HZ, 100 on every architecture gyrofix runs on.
    let cpu = (cpu1 - cpu0) as f64 / 100.0 / wall * 100.0;
    println!("gyro sentence last byte written -> corrected sentence last byte read, 20 Hz, {secs} s, ptys:");
    report("gyrofix run", d.clone());
    report("socat relay (floor)", r.clone());
    let med = |mut v: Vec<Duration>| {
        v.sort();
        v.get(v.len() / 2).copied().unwrap_or_default()
    };
    println!(
        "added by gyrofix over the floor (p50): {:.1} us",
        (med(d).as_secs_f64() - med(r).as_secs_f64()) * 1e6
    );
    println!("gyrofix CPU over the run: {cpu:.2} % of a core; RSS {rss0} kB -> {rss1} kB");
    if web_clients > 0 {
        web_stop.store(true, std::sync::atomic::Ordering::SeqCst);
        println!(
            "web pages: {web_clients}, events they read: {}",
            web_events.load(std::sync::atomic::Ordering::SeqCst)
        );
    }
    let _ = daemon.term();
    let _ = socat.kill();
    let _ = socat.wait();
    let rate: u64 = std::env::var("GYROFIX_LATENCY_FLOOD_RATE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    // Rounds of 10 s quiet and 10 s flooded: as many as make `secs` of each, and at least 4,
    // so each kind pools 800 samples or more (a p99 of 400 is only their 4th largest).
    let rounds: u32 = std::env::var("GYROFIX_LATENCY_FLOOD_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(((secs / SEGMENT_SECS).ceil() as u32).max(4));
    if rate > 0 && rounds > 0 {
        flood_run(&dir, rounds, rate);
    }
}

/// How long each quiet or flooded segment of the udp measurement lasts: the 10 s flood.
const SEGMENT_SECS: f64 = 10.0;

/// Whether a segment of the udp measurement runs with the flood on.
#[derive(Clone, Copy, PartialEq)]
enum Segment {
    Quiet,
    Flooded,
}

/// What one kind of segment gathered over the run: the latencies pooled, and the daemon's CPU
/// ticks and wall time while it ran.
#[derive(Default)]
struct Pool {
    samples: Vec<Duration>,
    ticks: u64,
    wall: f64,
    /// Each segment's own p99, for the per-round lines.
    p99s: Vec<Duration>,
    /// Gyro sentences with no answer within 45 ms (counted as 45 ms in the samples).
    timeouts: u32,
}

/// The `p`-quantile of `v` (nearest rank on the sorted samples), zero for none.
fn quantile(v: &[Duration], p: f64) -> Duration {
    let mut v = v.to_vec();
    v.sort();
    v.get(((v.len().max(1) - 1) as f64 * p).round() as usize)
        .copied()
        .unwrap_or_default()
}

/// A daemon with its attitude on udp: the heading latency in `rounds` rounds of a 10 s quiet
/// segment and a 10 s segment flooded at `rate` datagrams a second on that input, the order
/// alternating (quiet first, then flooded first), so that both kinds see the same machine; each
/// kind pooled over the rounds.
fn flood_run(dir: &Scratch, rounds: u32, rate: u64) {
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let gyro = Pty::new(&dir.path("gyro2"));
    let out = Pty::new(&dir.path("out2"));
    let cfg = dir.path("gyrofix-udp.toml");
    let text = config(
        &dir.0,
        &format!(
            "[[output]]\nkind = \"serial\"\nport = \"{}\"\n",
            out.link.display()
        ),
    )
    .replace(
        &format!("port = \"{}/gyro\"", dir.0.display()),
        &format!("port = \"{}\"", gyro.link.display()),
    )
    .replace(
        &format!("port = \"{}/att\"", dir.0.display()),
        &format!("udp = \"127.0.0.1:{port}\""),
    )
    .replace(
        &format!("dir = \"{}/log\"", dir.0.display()),
        &format!("dir = \"{}/log2\"", dir.0.display()),
    )
    .replace("status.sock", "status2.sock");
    std::fs::write(&cfg, text).unwrap();
    let mut daemon = Daemon::start(&cfg, &dir.path("stderr-udp.log"));
    let pid = daemon.child.id();
    let daemon_out = line_ends(out.master.try_clone().unwrap());
    std::thread::sleep(Duration::from_millis(1500));
    let att = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut g = gyro.master.try_clone().unwrap();
    let n = (SEGMENT_SECS * 20.0) as u32;
    // The gyro's and the receiver's time runs on across the segments: one voyage.
    let mut t_next = 0.0;
    let mut measure = |timeouts: &mut u32| {
        let mut d = Vec::new();
        let start = Instant::now();
        let period = Duration::from_millis(50);
        while daemon_out.try_recv().is_ok() {}
        for i in 0..n {
            let t = t_next + i as f64 / 20.0;
            let h = gyro_heading(t);
            if i % 2 == 0 {
                let s = nmea(&format!(
                    "PASHR,ATT,{:.4},{:.4},0.0390,-0.9052,0.0024,0.0144,0",
                    3e5 + t,
                    h + TRUE_CORRECTION
                ));
                let _ = att.send_to(format!("{s}\r\n").as_bytes(), ("127.0.0.1", port));
            }
            let s = format!("{}\r\n", nmea(&format!("HEHDT,{h:.2},T")));
            g.write_all(s.as_bytes()).unwrap();
            let t0 = Instant::now();
            // A line end from before the write is the last sentence's, late: not this one's.
            // No answer within the wait is a sample of the wait (at least that late), not a
            // sample left out: the worst cases are what the p99 is about.
            let wait = t0 + Duration::from_millis(45);
            let late = loop {
                match daemon_out.recv_timeout(wait.saturating_duration_since(Instant::now())) {
                    Ok(t1) if t1 < t0 => continue,
                    Ok(t1) => break t1 - t0,
                    Err(_) => {
                        *timeouts += 1;
                        break wait - t0;
                    }
                }
            };
            d.push(late);
            while daemon_out.try_recv().is_ok() {}
            if let Some(w) = (start + period * (i + 1)).checked_duration_since(Instant::now()) {
                std::thread::sleep(w);
            }
        }
        t_next += n as f64 / 20.0;
        d
    };
    let (mut quiet, mut loud) = (Pool::default(), Pool::default());
    let mut sent = 0;
    let rss_start = cpu_and_rss(pid).1;
    let mut rss_after = Vec::new();
    for round in 0..rounds {
        let order = if round % 2 == 0 {
            [Segment::Quiet, Segment::Flooded]
        } else {
            [Segment::Flooded, Segment::Quiet]
        };
        for kind in order {
            // What the last flood left queued is drained before a quiet segment starts.
            std::thread::sleep(Duration::from_millis(500));
            let (cpu0, _) = cpu_and_rss(pid);
            let wall = Instant::now();
            let mut timeouts = 0;
            let d = match kind {
                Segment::Quiet => measure(&mut timeouts),
                Segment::Flooded => {
                    let stop = Arc::new(AtomicBool::new(false));
                    let flooded = Arc::new(AtomicU64::new(0));
                    let (s, f) = (stop.clone(), flooded.clone());
                    let d = if std::env::var_os("GYROFIX_LATENCY_FLOOD_SESSION").is_some() {
                        let child = flood_in_own_session(port, rate);
                        let d = measure(&mut timeouts);
                        sent += stop_flood(child);
                        d
                    } else {
                        let flooder = std::thread::spawn(move || flood(port, rate, &s, &f));
                        let d = measure(&mut timeouts);
                        stop.store(true, SeqCst);
                        flooder.join().unwrap();
                        d
                    };
                    sent += flooded.load(SeqCst);
                    rss_after.push(cpu_and_rss(pid).1);
                    d
                }
            };
            let pool = match kind {
                Segment::Quiet => &mut quiet,
                Segment::Flooded => &mut loud,
            };
            pool.timeouts += timeouts;
            if std::env::var_os("GYROFIX_LATENCY_FLOOD_LOG").is_some() {
                let slow: Vec<(usize, u128)> = d
                    .iter()
                    .enumerate()
                    .filter(|(_, l)| l.as_millis() >= 5)
                    .map(|(i, l)| (i, l.as_millis()))
                    .collect();
                println!(
                    "{:?} round {round}: sample, ms >= 5: {slow:?}",
                    matches!(kind, Segment::Flooded)
                );
            }
            pool.wall += wall.elapsed().as_secs_f64();
            pool.ticks += cpu_and_rss(pid).0 - cpu0;
            pool.p99s.push(quantile(&d, 0.99));
            pool.samples.extend(d);
        }
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "attitude on udp: {rounds} rounds of {SEGMENT_SECS} s quiet and {SEGMENT_SECS} s flooded \
         at {rate} datagrams/s (order alternating; {sent} datagrams sent), pooled:"
    );
    for (i, (q, f)) in quiet.p99s.iter().zip(&loud.p99s).enumerate() {
        println!(
            "  round {}: p99 quiet {:.2} ms, flooded {:.2} ms",
            i + 1,
            ms(*q),
            ms(*f)
        );
    }
    let (pq, pf) = (
        quantile(&quiet.samples, 0.99),
        quantile(&loud.samples, 0.99),
    );
    report("gyrofix run, udp, quiet", quiet.samples.clone());
    report("gyrofix run, udp, flooded", loud.samples.clone());
    println!(
        "p99 flooded / quiet: {:.2} ms / {:.2} ms = {:.2} (issue 27: within 2); no answer within \
         45 ms: quiet {}, flooded {}",
        ms(pf),
        ms(pq),
        pf.as_secs_f64() / pq.as_secs_f64(),
        quiet.timeouts,
        loud.timeouts
    );
    // Linux reports these in USER_HZ, 100 on every architecture gyrofix runs on.
    let cpu = |p: &Pool| p.ticks as f64 / 100.0 / p.wall.max(1e-9) * 100.0;
    println!(
        "gyrofix CPU: quiet {:.1} %, flooded {:.1} % of a core; RSS {rss_start} kB at the start, \
         after each flood {rss_after:?} kB",
        cpu(&quiet),
        cpu(&loud)
    );
    let _ = daemon.term();
    // What the flood cost, as the daemon counted it on its way out.
    let log = daemon.log();
    if let Some(s) = log.lines().find(|l| l.contains("final status")) {
        for what in ["gyro_in", "attitude_in", "out0"] {
            if let Some(a) = s.find(what) {
                let rest = &s[a..];
                println!("{}", &rest[..rest.find('}').map_or(rest.len(), |e| e + 1)]);
            }
        }
    }
    if std::env::var_os("GYROFIX_LATENCY_FLOOD_LOG").is_some() {
        println!("{log}");
    }
}

/// Sends `rate` datagrams a second to 127.0.0.1:`port` in bursts every 9.7 ms until `stop`: a
/// third valid Ashtech records, a third garbage, a third oversize (2000 bytes). Not every 10 ms:
/// the gyro's sentences go every 50 ms from the same start, and bursts at a divisor of that
/// would land on every gyro sentence at the same phase (at its write, when the flood starts
/// with the segment); at 9.7 ms they sweep every phase of it, as a sender that knows nothing of
/// the gyro's timing does.
fn flood(port: u16, rate: u64, stop: &AtomicBool, sent: &AtomicU64) {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let valid = format!(
        "{}\r\n",
        nmea("PASHR,ATT,300000.0000,101.5000,0.0390,-0.9052,0.0024,0.0144,0")
    );
    let garbage = b"\xff\xfe garbage, nothing like NMEA \x00\x01".to_vec();
    let oversize = vec![b'$'; 2000];
    let kinds = [valid.into_bytes(), garbage, oversize];
    let period_us = 9_700;
    let burst = (rate * period_us / 1_000_000).max(1);
    let start = Instant::now();
    let mut n = 0u64;
    while !stop.load(SeqCst) {
        for _ in 0..burst {
            let _ = sock.send_to(&kinds[(n % 3) as usize], ("127.0.0.1", port));
            n += 1;
        }
        sent.store(n, SeqCst);
        let next = start + Duration::from_micros(period_us * n / burst);
        if let Some(w) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
    }
}

/// `GYROFIX_LATENCY_FLOOD_SESSION=1`: the flood sent by a child process in a session of its own,
/// which the kernel's autogroup scheduling then weighs apart from the bench's session (the
/// daemon's and the measuring threads'): as from another machine, but for the loopback's
/// receive path, which the sender pays.
fn flood_in_own_session(port: u16, rate: u64) -> std::process::Child {
    use std::os::unix::process::CommandExt;
    let mut c = std::process::Command::new(std::env::current_exe().unwrap());
    c.env("GYROFIX_LATENCY_FLOOD_CHILD", format!("{port}:{rate}"))
        .stdout(std::process::Stdio::piped());
    // SAFETY: setsid is async-signal-safe, and nothing else runs between fork and exec.
    unsafe {
        c.pre_exec(|| {
            nix::unistd::setsid()
                .map(|_| ())
                .map_err(std::io::Error::from)
        });
    }
    c.spawn().expect("flood child")
}

/// Stops the child's flood (SIGTERM); the datagrams it sent.
fn stop_flood(mut child: std::process::Child) -> u64 {
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    let _ = nix::sys::signal::kill(pid, nix::sys::signal::SIGTERM);
    let mut out = String::new();
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut out);
    }
    let _ = child.wait();
    out.trim().parse().unwrap_or(0)
}

/// The child's side: floods `PORT:RATE` until SIGTERM, then prints how many it sent.
fn flood_child(to: &str) {
    let (port, rate) = to.split_once(':').expect("PORT:RATE");
    let (port, rate): (u16, u64) = (port.parse().unwrap(), rate.parse().unwrap());
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(AtomicU64::new(0));
    signal_hook_stop(&stop);
    flood(port, rate, &stop, &sent);
    println!("{}", sent.load(SeqCst));
}

/// SIGTERM sets `stop`.
fn signal_hook_stop(stop: &Arc<AtomicBool>) {
    static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    let _ = STOP.set(stop.clone());
    extern "C" fn on_term(_: nix::libc::c_int) {
        if let Some(s) = STOP.get() {
            s.store(true, SeqCst);
        }
    }
    let action = nix::sys::signal::SigAction::new(
        nix::sys::signal::SigHandler::Handler(on_term),
        nix::sys::signal::SaFlags::empty(),
        nix::sys::signal::SigSet::empty(),
    );
    // SAFETY: the handler only stores into an atomic.
    unsafe {
        let _ = nix::sys::signal::sigaction(nix::sys::signal::SIGTERM, &action);
    }
}
