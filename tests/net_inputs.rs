//! The network inputs over real sockets on 127.0.0.1 (and nowhere else): the real `gyrofix run`
//! with its gyro on a pty (or on tcp) and its attitude receiver on udp (or the pty), what it
//! emits, what it counts, and the replay of its raw logs. docs/network-inputs.md.

mod daemon_support;

use daemon_support::*;
use gyrofix::config::Config;
use gyrofix::daemon::output::output_format;
use gyrofix::sentence::tag_block::tag_block;
use std::io::Write;
use std::net::{TcpListener, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::SeqCst};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A udp port free on 127.0.0.1 now (bound and let go: the daemon binds it next).
fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A rig whose attitude input is `source` (TOML lines) instead of its pty, the gyro on its pty
/// playing a steady 100°.
fn rig_with_attitude(name: &str, source: &str) -> Rig {
    rig_with_attitude_out(name, source, SERIAL_OUT)
}

/// The same with the outputs `outputs`.
fn rig_with_attitude_out(name: &str, source: &str, outputs: &str) -> Rig {
    let rig = Rig::new(name, outputs);
    let att = format!("port = \"{}\"", rig.dir.path("att").display());
    rig.edit_config(|c| c.replace(&att, source));
    rig
}

/// Sends attitude datagrams to `port` at 10 Hz from 127.0.0.1 until stopped: `make(t, h)` builds
/// each from the Ashtech record at `t` s with the heading `h`, the gyro's plus
/// [`TRUE_CORRECTION`].
struct UdpAttitude {
    stop: Arc<AtomicBool>,
    sent: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl UdpAttitude {
    fn start(port: u16, make: fn(u64, String) -> Vec<u8>) -> UdpAttitude {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        UdpAttitude::start_to(sock, ([127, 0, 0, 1], port).into(), make)
    }

    /// The same from `sock` to `to`.
    fn start_to(
        sock: UdpSocket,
        to: std::net::SocketAddr,
        make: fn(u64, String) -> Vec<u8>,
    ) -> UdpAttitude {
        let (stop, sent) = (
            Arc::new(AtomicBool::new(false)),
            Arc::new(AtomicU64::new(0)),
        );
        let (s, n) = (stop.clone(), sent.clone());
        let thread = std::thread::spawn(move || {
            let start = Instant::now();
            let mut i = 0u64;
            while !s.load(SeqCst) {
                let t = i as f64 / 10.0;
                let rec = att(t, steady(t) + TRUE_CORRECTION);
                if sock.send_to(&make(i, rec), to).is_ok() {
                    n.fetch_add(1, SeqCst);
                }
                i += 1;
                if let Some(d) =
                    (start + Duration::from_millis(100 * i)).checked_duration_since(Instant::now())
                {
                    std::thread::sleep(d);
                }
            }
        });
        UdpAttitude {
            stop,
            sent,
            thread: Some(thread),
        }
    }

    fn stop(&mut self) {
        self.stop.store(true, SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for UdpAttitude {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The gyro played on the rig's pty, no attitude pty.
fn gyro_only(rig: &Rig) -> Feeder {
    Feeder::start_with(
        rig.gyro.as_ref().map(|p| p.master.try_clone().unwrap()),
        None,
        steady,
    )
}

/// The corrections of the last `n` lines out: the heading less the gyro's steady 100°.
fn last_corrections(lines: &Lines, n: usize) -> Vec<f64> {
    let h = headings(&lines.all());
    h[h.len().saturating_sub(n)..]
        .iter()
        .map(|h| wrap180(h - steady(0.0)))
        .collect()
}

/// Waits until the output carries the true correction (GPS less gyro), or fails with the log.
#[track_caller]
fn wait_for_correction(lines: &Lines, d: &Daemon) {
    let ok = wait_until(Duration::from_secs(40), || {
        let c = last_corrections(lines, 5);
        c.len() == 5 && c.iter().all(|c| (c - TRUE_CORRECTION).abs() < 0.05)
    });
    assert!(
        ok,
        "no corrected output: {:?}\n{}",
        last_corrections(lines, 5),
        d.log()
    );
}

/// Stops the feeders' effect on the counts: waits until the engine has every line the gyro
/// sent and the output every sentence, then SIGTERM; the daemon's log.
fn settle_and_stop(rig: &Rig, d: &mut Daemon, lines: &Lines, gyro_sent: u64) -> String {
    let _ = poll_status(rig, Duration::from_secs(30), |s| {
        s.engine.gyro_lines == gyro_sent && lines.len() as u64 == s.outputs[0].written
    });
    let (status, _) = d.term();
    let log = d.log();
    assert!(status.success(), "exit {status:?}: {log}");
    log
}

/// The `{name}{...}` counters of the attitude input in the final status line.
fn attitude_counter(log: &str, name: &str) -> u64 {
    let fin = final_status(log);
    let at = fin.find("attitude_in{").unwrap_or_else(|| panic!("{fin}"));
    let part = &fin[at + "attitude_in{".len()..];
    let part = &part[..part.find('}').unwrap()];
    part.split_whitespace()
        .find_map(|kv| kv.strip_prefix(&format!("{name}=")))
        .map_or(0, |v| v.parse().unwrap())
}

#[test]
fn plain_nmea_datagrams_give_corrected_hdt_and_the_raw_logs_replay_to_the_live_output() {
    let port = free_udp_port();
    let rig = rig_with_attitude("net-udp", &format!("udp = \"127.0.0.1:{port}\""));
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut gyro = gyro_only(&rig);
    // Two sentences to a datagram, garbage before them, and the last without its line end.
    let mut udp = UdpAttitude::start(port, |_, rec| {
        format!("\x00\x07junk{rec}\r\n$GPVTG,,T,,M,0.0,N,0.0,K*4E").into_bytes()
    });
    wait_for_correction(&lines, &d);
    let s = poll_status(&rig, Duration::from_secs(10), |s| {
        input_snapshot(s, "attitude").state == "open"
    })
    .unwrap();
    assert_eq!(
        input_snapshot(&s, "attitude").port,
        format!("udp 127.0.0.1:{port}")
    );
    udp.stop();
    gyro.stop();
    let log = settle_and_stop(&rig, &mut d, &lines, gyro.gyro_sent.load(SeqCst));
    let sent = udp.sent.load(SeqCst);
    // Each datagram's garbage is counted, as a serial line's is; both sentences are logged.
    assert_eq!(attitude_counter(&log, "garbage_bytes"), 6 * sent, "{log}");
    let a = logs(&rig.dir.0, "attitude");
    assert_eq!(
        count_lines(&a),
        2 * sent as usize,
        "attitude log incomplete"
    );

    let cfg = Config::load(&rig.cfg).unwrap();
    let replayed = replay(&cfg, &output_format(&cfg.output[0]), &rig.dir.0);
    assert_eq!(
        lines.all(),
        replayed.sentences,
        "replay differs from the live output"
    );
}

#[test]
fn iec_61162_450_tag_blocks_are_checked_and_a_bad_one_drops_its_sentence() {
    let port = free_udp_port();
    let rig = rig_with_attitude(
        "net-450",
        &format!("udp = \"127.0.0.1:{port}\"\nallow = [\"127.0.0.1\"]"),
    );
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut gyro = gyro_only(&rig);
    // Every third datagram's tag block has a wrong checksum, and its record a heading 20° off:
    // were it taken, the correction would show it.
    let mut udp = UdpAttitude::start(port, |i, rec| {
        let good = tag_block(&format!("s:GP0001,n:{i}"));
        if i % 3 == 2 {
            let wrong = rec.replace(",101.5000,", ",121.5000,");
            let fields = format!("s:GP0001,n:{i}");
            let x = fields.bytes().fold(0u8, |x, b| x ^ b);
            format!("UdPbC\0\\{fields}*{:02X}\\{wrong}\r\n", x ^ 0x55).into_bytes()
        } else {
            format!("UdPbC\0{good}{rec}\r\n").into_bytes()
        }
    });
    wait_for_correction(&lines, &d);
    udp.stop();
    gyro.stop();
    let log = settle_and_stop(&rig, &mut d, &lines, gyro.gyro_sent.load(SeqCst));
    let sent = udp.sent.load(SeqCst);
    let bad = (0..sent).filter(|i| i % 3 == 2).count() as u64;
    assert_eq!(attitude_counter(&log, "bad_tag"), bad, "{log}");
    assert_eq!(attitude_counter(&log, "sentences"), sent - bad, "{log}");
    let a = logs(&rig.dir.0, "attitude");
    let logged: String = a
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    assert!(
        !logged.contains(",121.5000,"),
        "a sentence behind a bad tag block was taken"
    );
    // The tag blocks are not logged: the raw log is the sentences, as for a serial line.
    assert!(!logged.contains("\\s:"), "{logged}");
    // Nothing out ever showed the 20° record (the gyro passed through, then the true correction).
    let all = last_corrections(&lines, usize::MAX);
    assert!(all.iter().all(|c| c.abs() < 2.0), "{all:?}");
}

#[test]
fn a_sender_not_allowed_is_counted_and_dropped() {
    let port = free_udp_port();
    let rig = rig_with_attitude(
        "net-allow",
        &format!("udp = \"127.0.0.1:{port}\"\nallow = [\"10.1.2.3\"]"),
    );
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut gyro = gyro_only(&rig);
    let mut udp = UdpAttitude::start(port, |_, rec| format!("{rec}\r\n").into_bytes());
    // The gyro passes through uncorrected: nothing from 127.0.0.1 reaches the engine.
    wait_for_output(&lines, 40, &d, "no output");
    udp.stop();
    // `gyrofix status --json` counts them too, on the attitude input.
    let s = poll_status(&rig, Duration::from_secs(10), |s| {
        s.inputs
            .iter()
            .any(|i| i.name == "attitude" && i.not_allowed == udp.sent.load(SeqCst))
    });
    assert!(s.is_ok(), "{s:?}");
    gyro.stop();
    let log = settle_and_stop(&rig, &mut d, &lines, gyro.gyro_sent.load(SeqCst));
    assert_eq!(
        attitude_counter(&log, "not_allowed"),
        udp.sent.load(SeqCst),
        "{log}"
    );
    assert_eq!(attitude_counter(&log, "sentences"), 0, "{log}");
    assert_eq!(count_lines(&logs(&rig.dir.0, "attitude")), 0);
    assert!(last_corrections(&lines, 10).iter().all(|c| c.abs() < 1e-9));
}

/// 61162-450 is multicast: the group joined on the loopback interface, sent to with a TTL of 0
/// from 127.0.0.1, so nothing leaves the machine. Linux delivers multicast on `lo` even without
/// its MULTICAST flag (so on the kernel this was written on); a kernel that does not fails this
/// test with the message below rather than skip it: the test never changes the machine.
#[test]
fn a_multicast_group_joined_on_loopback_is_read() {
    let port = free_udp_port();
    let group = "239.192.0.1";
    let rig = rig_with_attitude(
        "net-mcast",
        &format!(
            "udp = \"{group}:{port}\"\ngroup = \"{group}\"\ninterface = \"127.0.0.1\"\n\
             allow = [\"127.0.0.1\"]"
        ),
    );
    let (_out, lines) = rig.output();
    let d = rig.daemon_listening();
    let mut gyro = gyro_only(&rig);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_multicast_ttl_v4(0).unwrap();
    sock.set_multicast_loop_v4(true).unwrap();
    let to = (group.parse::<std::net::Ipv4Addr>().unwrap(), port).into();
    let mut udp = UdpAttitude::start_to(sock, to, |i, rec| {
        format!("UdPbC\0{}{rec}\r\n", tag_block(&format!("s:GP0001,n:{i}"))).into_bytes()
    });
    let ok = wait_until(Duration::from_secs(40), || {
        let c = last_corrections(&lines, 5);
        c.len() == 5 && c.iter().all(|c| (c - TRUE_CORRECTION).abs() < 0.05)
    });
    udp.stop();
    gyro.stop();
    assert!(
        ok,
        "nothing sent to {group} on 127.0.0.1 reached the daemon: multicast on the loopback \
         interface is not available on this kernel (`ip link set lo multicast on` may make it \
         so; this test does not change the machine). Daemon log:\n{}",
        d.log()
    );
}

/// A gyro's NMEA server on 127.0.0.1 that plays 20 Hz HDT to one connection at a time, for as
/// long as `up`; when `up` goes false it drops the connection and stops listening.
fn gyro_server(listener: TcpListener, up: Arc<AtomicBool>, sent: Arc<AtomicU64>) {
    listener.set_nonblocking(true).unwrap();
    let start = Instant::now();
    let mut i = 0u64;
    while up.load(SeqCst) {
        let Ok((mut conn, _)) = listener.accept() else {
            std::thread::sleep(Duration::from_millis(10));
            continue;
        };
        while up.load(SeqCst) {
            if conn
                .write_all(format!("{}\r\n", hdt("HE", steady(0.0))).as_bytes())
                .is_err()
            {
                break;
            }
            sent.fetch_add(1, SeqCst);
            i += 1;
            if let Some(d) =
                (start + Duration::from_millis(50 * i)).checked_duration_since(Instant::now())
            {
                std::thread::sleep(d);
            }
        }
    }
}

#[test]
fn a_tcp_gyro_that_disconnects_and_comes_back_is_reconnected_and_the_output_resumes() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let rig = Rig::new("net-tcp", SERIAL_OUT);
    let gyro = format!("port = \"{}\"", rig.dir.path("gyro").display());
    rig.edit_config(|c| c.replace(&gyro, &format!("tcp = \"{addr}\"")));
    let (up, sent) = (Arc::new(AtomicBool::new(true)), Arc::new(AtomicU64::new(0)));
    let (u, s) = (up.clone(), sent.clone());
    let server = std::thread::spawn(move || gyro_server(listener, u, s));
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let _att = Feeder::start_with(
        None,
        rig.att.as_ref().map(|p| p.master.try_clone().unwrap()),
        steady,
    );
    wait_for_correction(&lines, &d);

    // The server goes away: connection closed, then refused for 2 s.
    up.store(false, SeqCst);
    server.join().unwrap();
    std::thread::sleep(Duration::from_secs(2));
    let before = lines.len();
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(lines.len(), before, "output without a gyro");
    let s = snapshot(&rig).unwrap();
    assert_eq!(input_snapshot(&s, "gyro").state, "reconnecting", "{s:?}");
    assert_eq!(input_snapshot(&s, "gyro").port, format!("tcp {addr}"));

    // It comes back on the same address: the daemon reconnects and the output resumes.
    let listener = TcpListener::bind(addr).unwrap();
    up.store(true, SeqCst);
    let (u, s2) = (up.clone(), sent.clone());
    let server = std::thread::spawn(move || gyro_server(listener, u, s2));
    let back = Instant::now();
    wait_for_output(&lines, before + 40, &d, "the output did not resume");
    eprintln!(
        "output resumed {:?} after the server came back",
        back.elapsed()
    );
    wait_for_correction(&lines, &d);
    let s = snapshot(&rig).unwrap();
    assert_eq!(input_snapshot(&s, "gyro").state, "open");
    assert!(input_snapshot(&s, "gyro").opens >= 2, "{s:?}");
    up.store(false, SeqCst);
    server.join().unwrap();
    let (status, _) = d.term();
    let log = d.log();
    assert!(status.success(), "{log}");
    // Each outage told once, however many connects it took: the one in the middle, and the
    // server's going away at the end.
    assert_eq!(log_count(&log, "closed by the server", "gyro"), 2, "{log}");
    assert_eq!(log_count(&log, "cannot connect", "gyro"), 1, "{log}");
    assert_eq!(log_count(&log, "receiving again", "gyro"), 1, "{log}");
}

/// The resident set of a process, kB.
fn vm_rss(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap()
}

/// Floods `port` from 127.0.0.1 at `rate` datagrams a second for `secs`: a third valid
/// attitude records, a third garbage, a third oversize. How many were sent.
pub fn flood(port: u16, rate: u64, secs: f64) -> u64 {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let oversize = vec![b'$'; 2000];
    let start = Instant::now();
    let total = (rate as f64 * secs) as u64;
    let burst = rate / 100;
    let mut n = 0u64;
    while n < total {
        for _ in 0..burst {
            let rec;
            let d: &[u8] = match n % 3 {
                0 => {
                    rec = format!(
                        "{}\r\n",
                        att(n as f64 * 1e-4, steady(0.0) + TRUE_CORRECTION)
                    );
                    rec.as_bytes()
                }
                1 => b"\xff\xfe garbage, nothing like NMEA \x00\x01",
                _ => &oversize,
            };
            let _ = sock.send_to(d, ("127.0.0.1", port));
            n += 1;
        }
        if let Some(d) =
            (start + Duration::from_millis(10 * n / burst)).checked_duration_since(Instant::now())
        {
            std::thread::sleep(d);
        }
    }
    n
}

#[test]
fn a_flood_on_the_attitude_udp_input_costs_counted_drops_never_a_gyro_heading() {
    let port = free_udp_port();
    // The output line fast enough that its own budget (a 4800 baud line drops sentences that
    // would wait on it, when a loaded machine delivers them in a bunch) is not what is tested.
    let rig = rig_with_attitude_out(
        "net-flood",
        &format!("udp = \"127.0.0.1:{port}\""),
        &format!("{SERIAL_OUT}baud = 115200\n"),
    );
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut gyro = gyro_only(&rig);
    let mut udp = UdpAttitude::start(port, |_, rec| format!("{rec}\r\n").into_bytes());
    wait_for_correction(&lines, &d);
    let rss0 = vm_rss(d.child.id());
    let flooded = flood(port, 10_000, 10.0);
    let rss1 = vm_rss(d.child.id());
    eprintln!("flood of {flooded} datagrams: VmRSS {rss0} kB -> {rss1} kB");
    udp.stop();
    gyro.stop();
    let gyro_sent = gyro.gyro_sent.load(SeqCst);
    let s = poll_status(&rig, Duration::from_secs(30), |s| {
        s.engine.gyro_lines == gyro_sent && lines.len() as u64 == s.outputs[0].written
    })
    .unwrap_or_else(|s| panic!("gyro lines lost in the flood: sent {gyro_sent}, {s}"));
    assert_eq!(input_snapshot(&s, "gyro").dropped, 0);
    let (status, _) = d.term();
    let log = d.log();
    assert!(status.success(), "{log}");
    // A sentence out for every gyro sentence in, and the correction held through the flood.
    assert_eq!(lines.len() as u64, gyro_sent, "{log}");
    assert!(last_corrections(&lines, 20)
        .iter()
        .all(|c| (c - TRUE_CORRECTION).abs() < 0.05));
    // What the flood cost is counted: every oversize datagram (unless the kernel dropped it
    // first, when its socket buffer was full), and garbage.
    let oversize = attitude_counter(&log, "oversize");
    assert!(
        oversize > 0 && oversize <= flooded / 3 + 1,
        "{oversize}: {log}"
    );
    assert!(attitude_counter(&log, "garbage_bytes") > 0, "{log}");
    // Memory stays bounded: the queue is bounded, and nothing grows with what is dropped.
    assert!(rss1 < rss0 + 16 * 1024, "VmRSS {rss0} kB -> {rss1} kB");
}

/// The attitude records of the daemon's raw logs whose time of week begins `tow`.
fn logged_records(rig: &Rig, tow: &str) -> usize {
    logs(&rig.dir.0, "attitude")
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .map(|l| l.matches(&format!("$PASHR,ATT,{tow}")).count())
        .sum()
}

/// docs/network-inputs.md: a network attitude input lets through 200 heading records a second
/// (at most 40 at once after a pause), ten times a 20 Hz receiver's; the rest are dropped
/// before they are stamped, counted `over_rate`, and are not in the raw log.
#[test]
fn records_past_the_rate_cap_are_counted_not_logged_and_the_replay_still_matches() {
    let port = free_udp_port();
    let rig = rig_with_attitude_out(
        "net-cap",
        &format!("udp = \"127.0.0.1:{port}\""),
        &format!("{SERIAL_OUT}baud = 115200\n"),
    );
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut gyro = gyro_only(&rig);
    // A receiver at 10 Hz, under the cap: every record arrives.
    let mut udp = UdpAttitude::start(port, |_, rec| format!("{rec}\r\n").into_bytes());
    wait_for_correction(&lines, &d);
    let s = snapshot(&rig).unwrap();
    assert_eq!(input_snapshot(&s, "attitude").over_rate, 0, "{s:?}");

    // 20 records a datagram every 10 ms for 3 s (2000 a second), time of week 301000 on, the
    // heading the true one: 6000 records, of which the cap lets through about 200 a second.
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    let mut flood = 0u64;
    for burst in 0..300u64 {
        let mut datagram = String::new();
        for _ in 0..20 {
            let t = 1000.0 + flood as f64 * 1e-4;
            datagram += &format!("{}\r\n", att(t, steady(0.0) + TRUE_CORRECTION));
            flood += 1;
        }
        assert!(datagram.len() <= 1472);
        sock.send_to(datagram.as_bytes(), ("127.0.0.1", port))
            .unwrap();
        if let Some(w) =
            (start + Duration::from_millis(10 * (burst + 1))).checked_duration_since(Instant::now())
        {
            std::thread::sleep(w);
        }
    }
    // `gyrofix status --json` counts them, on the attitude input; once it has every record
    // framed, none is still on its way.
    let framed = |s: &gyrofix::daemon::status::Snapshot| {
        let a = input_snapshot(s, "attitude");
        a.lines + a.over_rate >= flood + udp.sent.load(SeqCst)
    };
    let s = poll_status(&rig, Duration::from_secs(30), framed);
    let span = start.elapsed().as_secs_f64();
    assert!(s.is_ok(), "{s:?}");
    // Back to the receiver alone: its records arrive again (30 in 3 s, the snapshots a second
    // apart), none over the cap.
    std::thread::sleep(Duration::from_secs(1));
    let before = snapshot(&rig).unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let after = snapshot(&rig).unwrap();
    let (b, a) = (
        input_snapshot(&before, "attitude"),
        input_snapshot(&after, "attitude"),
    );
    assert_eq!(a.over_rate, b.over_rate, "{a:?}");
    assert!(a.lines >= b.lines + 15, "{b:?} -> {a:?}");
    udp.stop();
    gyro.stop();
    let log = settle_and_stop(&rig, &mut d, &lines, gyro.gyro_sent.load(SeqCst));
    let over = attitude_counter(&log, "over_rate");
    let sent = udp.sent.load(SeqCst);
    // Every record framed is either logged or counted over the cap (none queue-shed here).
    assert_eq!(attitude_counter(&log, "dropped"), 0, "{log}");
    assert_eq!(attitude_counter(&log, "sentences"), flood + sent, "{log}");
    let flood_logged = logged_records(&rig, "301");
    assert_eq!(
        (flood_logged + logged_records(&rig, "300")) as u64 + over,
        flood + sent,
        "{log}"
    );
    // What got through the flood is the cap's rate over the time the records arrived in (at
    // most from the first sent to the last counted), and its burst; and it is not nothing.
    assert!(
        (flood_logged as f64) <= 200.0 * span + 40.0,
        "{flood_logged} in {span} s"
    );
    assert!(flood_logged >= 200, "{flood_logged}");
    // The correction held, and the raw logs (without what the cap dropped) replay to the live
    // output.
    assert!(last_corrections(&lines, 20)
        .iter()
        .all(|c| (c - TRUE_CORRECTION).abs() < 0.05));
    let cfg = Config::load(&rig.cfg).unwrap();
    let replayed = replay(&cfg, &output_format(&cfg.output[0]), &rig.dir.0);
    assert_eq!(
        lines.all(),
        replayed.sentences,
        "replay differs from the live output"
    );
}

/// `gyrofix check-config FILE`: (success, stdout + stderr).
fn check_config(dir: &Scratch, text: &str) -> (bool, String) {
    let f = dir.path("check.toml");
    std::fs::write(&f, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("check-config")
        .arg(&f)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (
        out.status.success(),
        text.replace(&dir.0.display().to_string(), "{d}"),
    )
}

#[test]
fn check_config_refuses_two_sources_and_one_source_for_two_inputs_and_tries_the_bind() {
    let dir = Scratch::new("net-check");
    let base = config(&dir.0, "[[output]]\nkind = \"stdout\"\n");
    let att = format!("port = \"{}/att\"", dir.0.display());
    let gyro = format!("port = \"{}/gyro\"", dir.0.display());

    // Two sources in one table: the second key, with its line.
    let two = base.replace(&att, &format!("{att}\nudp = \"127.0.0.1:10110\""));
    let (ok, out) = check_config(&dir, &two);
    assert!(!ok, "{out}");
    assert!(
        out.contains("{d}/check.toml:7: key `attitude.udp`: [attitude] has both `port` and `udp`"),
        "{out}"
    );

    // One udp port for both inputs.
    let port = free_udp_port();
    let both = base
        .replace(&gyro, &format!("udp = \"127.0.0.1:{port}\""))
        .replace(&att, &format!("udp = \"0.0.0.0:{port}\""));
    let (ok, out) = check_config(&dir, &both);
    assert!(!ok, "{out}");
    assert!(
        out.contains(&format!(
            "{{d}}/check.toml:6: key `attitude.udp`: udp port {port} is the same as gyro.udp"
        )),
        "{out}"
    );

    // A free address binds: ok. One taken (say by the running daemon) is a warning.
    let one = base.replace(&att, &format!("udp = \"127.0.0.1:{port}\""));
    let (ok, out) = check_config(&dir, &one);
    assert!(ok, "{out}");
    assert!(!out.contains("attitude.udp"), "{out}");
    let holder = UdpSocket::bind(("127.0.0.1", port)).unwrap();
    let (ok, out) = check_config(&dir, &one);
    assert!(ok, "{out}");
    assert!(
        out.contains(&format!(
            "{{d}}/check.toml:6: key `attitude.udp`: warning: 127.0.0.1:{port} is in use"
        )),
        "{out}"
    );
    drop(holder);
}
