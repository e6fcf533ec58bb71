//! The daemon's outputs: blocked, missing or failing ports never hold the others nor write a
//! stale sentence late, and gpsd, an independent consumer, reads the corrected heading. Timeouts
//! are generous: nothing here measures speed.

mod daemon_support;

use daemon_support::*;
use gyrofix::config::Config;
use std::path::Path;
use std::sync::atomic::Ordering::SeqCst;
use std::sync::Arc;
use std::time::{Duration, Instant};

#[test]
fn a_blocked_or_missing_output_does_not_hold_the_others() {
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let port = sink.local_addr().unwrap().port();
    // A port nobody listens on (bound, then closed).
    let nobody = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let outputs = format!(
        "{}{}{}[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:{nobody}\"\n\n[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:{port}\"\nsentence = \"ths\"\ntalker = \"GP\"\n",
        serial_out(Path::new("{d}"), "blocked", "queue = 4"),
        serial_out(Path::new("{d}"), "missing", ""),
        serial_out(Path::new("{d}"), "out", "")
    );
    let rig = Rig::new("blocked", &outputs);
    let blocked = Pty::new(&rig.dir.path("blocked"));
    blocked.stop_output();
    let blocked_lines = blocked.reader();
    let (_out, lines) = rig.output();
    let udp = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let u = udp.clone();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    let rx = std::thread::spawn(move || {
        let mut b = [0u8; 256];
        while !s2.load(SeqCst) {
            if let Ok(n) = sink.recv(&mut b) {
                u.lock()
                    .unwrap()
                    .push(String::from_utf8_lossy(&b[..n]).into_owned());
            }
        }
    });
    let mut d = rig.daemon();
    let mut feeder = rig.feeder();
    wait_for_output(&lines, 200, &d, "no output");
    feeder.stop();
    // What was in flight is out before the stop: every gyro line the engine had, logged and
    // answered on both healthy outputs (a shortfall shows in the checks below).
    let _ = poll_status(&rig, Duration::from_secs(30), |s| {
        let n = s.engine.gyro_lines;
        count_lines(&logs(&rig.dir.0, "gyro")) as u64 == n
            && lines.len() as u64 == n
            && udp.lock().unwrap().len() as u64 == n
    });
    d.term_ok();
    stop.store(true, SeqCst);
    rx.join().unwrap();
    let gyro = count_lines(&logs(&rig.dir.0, "gyro"));
    let datagrams = udp.lock().unwrap().clone();
    let serial = lines.len();
    eprintln!(
        "gyro {gyro}, serial {serial}, udp {}, blocked {}",
        datagrams.len(),
        blocked_lines.len()
    );
    // One sentence out per gyro sentence on every healthy output.
    assert_eq!(serial, gyro, "{}", d.log());
    assert_eq!(datagrams.len(), gyro, "{}", d.log());
    assert!(
        blocked_lines.len() < 5,
        "the blocked output was not blocked"
    );
    for s in &datagrams {
        assert!(s.ends_with("\r\n"), "{s:?}");
        let (talker, kind, _) = parse_heading(s.trim_end()).unwrap();
        assert_eq!((talker.as_str(), kind.as_str()), ("GP", "THS"));
    }
    let log = d.log();
    let fin = final_status(&log);
    assert!(fin.contains("out0{written=0"), "{fin}");
}

/// Resumes output on a line [`Pty::stop_output`] suspended (as XON would), through a second fd
/// on the slave: flow control belongs to the tty, not to one descriptor.
fn resume_output(pty: &Pty) {
    use std::os::unix::fs::OpenOptionsExt;
    let slave = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(nix::libc::O_NOCTTY | nix::libc::O_NONBLOCK)
        .open(&pty.link)
        .unwrap();
    nix::sys::termios::tcflow(&slave, nix::sys::termios::FlowArg::TCOON).expect("tcflow");
}

/// The gyro heading of sentence `n` in [`a_blocked_output_never_writes_a_stale_sentence_late`]:
/// a different one for every sentence (0.01° apart), so each output sentence says which gyro
/// sentence it answers, hence how old it is.
fn numbered_heading(n: usize) -> String {
    format!("{}.{:02}", 100 + n / 100, n % 100)
}

/// An output port that blocks (flow control: XOFF, a stalled USB adapter, a hung reader on a
/// virtual port) for longer than `stale_after` and then unblocks: what comes out after it must
/// not be older than `stale_after`, not even the sentence whose write had already begun when the
/// port blocked, and the sentences dropped for it are counted as stale.
///
/// The port is blocked with TCOOFF rather than by not reading: a pty whose reader stops buffers
/// some 64 KB, minutes of headings, before a write blocks.
#[test]
fn a_blocked_output_never_writes_a_stale_sentence_late() {
    use std::io::Write;
    use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
    use std::sync::Mutex;
    let rig = Rig::new("late", SERIAL_OUT);
    let stale_after = Config::load(&rig.cfg).unwrap().policy.stale_after.0;
    let (out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let t0 = Instant::now();
    // The gyro alone, without GPS: the daemon passes the heading through unchanged (correction 0,
    // flagged), so an output heading is the gyro heading it answers, to the hundredth.
    let sent: Arc<Mutex<Vec<Instant>>> = Arc::default();
    let stop = Arc::new(AtomicBool::new(false));
    let feeder = {
        let (sent, stop) = (sent.clone(), stop.clone());
        let mut g = rig.gyro.as_ref().unwrap().master.try_clone().unwrap();
        std::thread::spawn(move || {
            let start = Instant::now();
            let mut n = 0usize;
            while !stop.load(Relaxed) && n < 25_000 {
                let s = format!("{}\r\n", nmea(&format!("HEHDT,{},T", numbered_heading(n))));
                sent.lock().unwrap().push(Instant::now());
                let _ = g.write_all(s.as_bytes());
                n += 1;
                // The gyro's 20 Hz.
                if let Some(w) = (start + Duration::from_millis(50) * n as u32)
                    .checked_duration_since(Instant::now())
                {
                    std::thread::sleep(w);
                }
            }
        })
    };
    // The age of each output sentence received since `t`: arrival minus the gyro sentence's send.
    let ages = |t: Instant| -> Vec<(Duration, String)> {
        let sent = sent.lock().unwrap();
        lines
            .0
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, l)| *at >= t && !l.is_empty())
            .map(|(at, l)| {
                let (_, _, h) = parse_heading(l).unwrap_or_else(|| panic!("bad sentence {l:?}"));
                let n = ((h - 100.0) * 100.0).round() as usize;
                assert!(
                    n < sent.len() && l.contains(&format!(",{},", numbered_heading(n))),
                    "{l:?} answers no gyro sentence sent"
                );
                (at.saturating_duration_since(sent[n]), l.clone())
            })
            .collect()
    };
    wait_for_output(&lines, 40, &d, "no output");
    let before = ages(t0);
    let normal = before.iter().map(|(a, _)| *a).max().unwrap();
    eprintln!("unblocked: oldest of {} sentences {normal:?}", before.len());

    // Blocked for twice `stale_after`, then unblocked.
    out.stop_output();
    // The block must outlast `stale_after`: time must pass.
    std::thread::sleep(stale_after * 2);
    let resumed = Instant::now();
    resume_output(&out);
    let s = poll_status(&rig, Duration::from_secs(30), |s| {
        ages(resumed).len() >= 40 && s.outputs[0].dropped_stale > 0
    })
    .unwrap_or_else(|last| {
        panic!(
            "after unblocking: {} sentences, status {last}\n{}",
            ages(resumed).len(),
            d.log()
        )
    });
    stop.store(true, Relaxed);
    feeder.join().unwrap();
    let after = ages(resumed);
    let (oldest, which) = after.iter().max_by_key(|(a, _)| *a).unwrap().clone();
    let o = &s.outputs[0];
    eprintln!(
        "after unblocking: {} sentences, the first {:?} old, the oldest {oldest:?} ({which}); \
         written {}, dropped_stale {}, dropped_full {}",
        after.len(),
        after[0].0,
        o.written,
        o.dropped_stale,
        o.dropped_full
    );
    // Arrival minus send also holds the trip in (feeder -> daemon) and out (daemon -> reader),
    // milliseconds normally; the slack is for a loaded machine, well under the 2 x stale_after a
    // sentence written late would show.
    let slack = Duration::from_millis(750);
    assert!(
        oldest <= stale_after + slack,
        "a sentence went out {oldest:?} after the gyro sent it ({which}), stale_after {stale_after:?}"
    );
    // The first write after the block starts on a fresh line (CR LF), in case an abandoned write
    // left half a sentence on the wire.
    assert_eq!(
        lines.since(resumed).first().map(String::as_str),
        Some(""),
        "{:?}",
        &lines.since(resumed)[..3]
    );
    let log = d.log();
    assert_eq!(
        log.matches("blocked: sentences not written").count(),
        1,
        "{log}"
    );
    assert_eq!(log.matches("writing again").count(), 1, "{log}");
    d.assert_running();
    d.term_ok();
}

/// An output port that blocks past `stale_after` (a write abandoned, maybe half a sentence on the
/// wire) and then fails (the adapter pulled while blocked) is reopened when it comes back, and the
/// first sentence on the reopened line starts on a fresh line (CR LF), so the ADCP's parser drops
/// the torn fragment instead of gluing it to that sentence. Before the block, from startup on, no
/// CR LF is added: one line per sentence.
#[test]
fn a_blocked_output_that_fails_and_is_reopened_starts_on_a_fresh_line() {
    let rig = Rig::new("resync", SERIAL_OUT);
    let (out, lines) = rig.output();
    let mut d = rig.daemon();
    let _feeder = rig.feeder();
    wait_for_output(&lines, 20, &d, "no output");
    let normal = lines.all();
    assert!(
        normal.iter().all(|l| parse_heading(l).is_some()),
        "before any fault, not one valid sentence per line: {:?}",
        &normal[..5]
    );

    // Blocked until a write is abandoned, then the adapter is pulled while still blocked.
    out.stop_output();
    d.wait_for_log(Duration::from_secs(30), "no write abandoned", |log| {
        log.contains("blocked: sentences not written")
    });
    out.unplug();
    d.wait_for_log(
        Duration::from_secs(30),
        "no write error after the hang-up",
        |log| log.contains("write failed"),
    );

    // Back: the first sentence on the reopened line starts with CR LF; then one per line.
    let (_out, lines) = rig.output();
    wait_for_output(&lines, 5, &d, "output not reopened");
    let got = lines.all();
    assert_eq!(
        got[0],
        "",
        "the first sentence after the reopen does not start on a fresh line: {:?}",
        &got[..5]
    );
    assert!(
        got[1..].iter().all(|l| parse_heading(l).is_some()),
        "{:?}",
        &got[..5]
    );
    d.assert_running();
    d.term_ok();
}

#[test]
fn gpsd_reads_our_corrected_heading() {
    let rig = Rig::new(
        "gpsd",
        "[[output]]\nkind = \"serial\"\nport = \"{d}/out\"\nsentence = \"hdt\"\ntalker = \"GP\"\n",
    );
    let dir = &rig.dir;
    let (a, b) = (dir.path("out"), dir.path("gpsd-in"));
    let mut socat = std::process::Command::new(require_tool("socat", "socat"))
        .arg("-d")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn socat");
    assert!(wait_until(Duration::from_secs(10), || a.exists() && b.exists()));
    let mut d = rig.daemon();
    let _feeder = rig.feeder_with(steady);
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let mut gpsd = std::process::Command::new(require_tool("gpsd", "gpsd"))
        .args(["-N", "-n", "-b", "-G"])
        .arg("-S")
        .arg(port.to_string())
        .arg("-F")
        .arg(dir.path("gpsd.sock"))
        .arg(&b)
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(dir.path("gpsd.log")).unwrap())
        .spawn()
        .expect("spawn gpsd");
    use std::io::{BufRead, BufReader, Write};
    let mut conn = None;
    wait_until(Duration::from_secs(10), || {
        conn = std::net::TcpStream::connect(("127.0.0.1", port)).ok();
        conn.is_some()
    });
    let mut conn = conn.expect("gpsd does not listen");
    conn.write_all(b"?WATCH={\"enable\":true,\"json\":true}\n")
        .unwrap();
    conn.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    let mut r = BufReader::new(conn);
    let want = 100.0 + TRUE_CORRECTION;
    let end = Instant::now() + Duration::from_secs(45);
    let mut seen = Vec::new();
    let mut found = None;
    while Instant::now() < end && found.is_none() {
        let mut l = String::new();
        if r.read_line(&mut l).is_err() || l.is_empty() {
            continue;
        }
        if l.contains("\"class\":\"ATT\"") || l.contains("\"class\":\"HDT\"") {
            if let Some(i) = l.find("\"heading\":") {
                let v: f64 = l[i + 10..]
                    .split([',', '}'])
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap();
                if (v - want).abs() < 0.01 {
                    found = Some(l.clone());
                }
            }
        }
        seen.push(l);
    }
    let _ = gpsd.kill();
    let _ = gpsd.wait();
    let (status, _) = d.term();
    let _ = socat.kill();
    let _ = socat.wait();
    assert!(
        found.is_some(),
        "gpsd never reported heading {want}: {:?}\ngpsd: {}\ngyrofix: {}",
        &seen[seen.len().saturating_sub(5)..],
        std::fs::read_to_string(dir.path("gpsd.log")).unwrap_or_default(),
        d.log()
    );
    eprintln!("gpsd: {}", found.unwrap().trim());
    assert!(status.success());
}
