//! `gyrofix status` against the real daemon on pseudo-terminals: what it shows follows the
//! inputs, the socket is the group's only, and a misbehaving client cannot hurt the heading.

mod daemon_support;

use daemon_support::*;
use gyrofix::daemon::status::Snapshot;
use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

struct Rig {
    dir: Scratch,
    gyro: Option<Pty>,
    att: Option<Pty>,
    cfg: PathBuf,
    sock: PathBuf,
}

impl Rig {
    fn new(name: &str) -> Rig {
        let dir = Scratch::new(name);
        let gyro = Pty::new(&dir.path("gyro")).nonblocking();
        let att = Pty::new(&dir.path("att")).nonblocking();
        let cfg = dir.path("gyrofix.toml");
        let out = format!(
            "[[output]]\nkind = \"serial\"\nport = \"{}/out\"\n",
            dir.0.display()
        );
        // GPS counts as absent after 3 s, so an unplugged receiver shows within seconds.
        let text = config(&dir.0, &out).replace(
            "gps_window = \"10s\"",
            "gps_window = \"10s\"\ngps_timeout = \"3s\"",
        );
        std::fs::write(&cfg, text).unwrap();
        let sock = dir.path("status.sock");
        Rig {
            dir,
            gyro: Some(gyro),
            att: Some(att),
            cfg,
            sock,
        }
    }

    fn daemon(&self) -> Daemon {
        Daemon::start(&self.cfg, &self.dir.path("stderr.log"))
    }

    fn feeder(&self) -> Feeder {
        Feeder::start(
            self.gyro.as_ref().map(|p| p.master.try_clone().unwrap()),
            self.att.as_ref().map(|p| p.master.try_clone().unwrap()),
        )
    }
}

fn status(sock: &Path, json: bool) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gyrofix"));
    c.arg("status").arg("--socket").arg(sock);
    if json {
        c.arg("--json");
    }
    let out = c.output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn snapshot(sock: &Path) -> Option<Snapshot> {
    let (ok, out, _) = status(sock, true);
    if !ok {
        return None;
    }
    Some(serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}")))
}

fn input<'a>(s: &'a Snapshot, name: &str) -> &'a gyrofix::daemon::status::InputSnapshot {
    s.inputs
        .iter()
        .find(|i| i.name == name)
        .unwrap_or_else(|| panic!("no input {name}: {s:?}"))
}

#[test]
fn status_follows_the_inputs_and_the_socket_is_the_groups_only() {
    let mut rig = Rig::new("status");
    let out = Pty::new(&rig.dir.path("out"));
    let lines = out.reader();
    let d = rig.daemon();
    let feeder = rig.feeder();

    // GPS present: the source is gps, both lines open, the output writes.
    let mut last = None;
    assert!(
        wait_until(Duration::from_secs(30), || {
            last = snapshot(&rig.sock);
            last.as_ref()
                .is_some_and(|s| s.source == "gps" && s.emitting)
        }),
        "never source gps: {last:?}\n{}",
        d.log()
    );
    let s = last.unwrap();
    assert_eq!(input(&s, "gyro").state, "open");
    assert_eq!(input(&s, "attitude").state, "open");
    assert!(input(&s, "gyro").lines > 0 && input(&s, "attitude").lines > 0);
    assert!(input(&s, "gyro").port.ends_with("/gyro"));
    let c = s.correction.expect("a correction");
    assert!((c - TRUE_CORRECTION).abs() < 0.2, "{c}");
    assert!(s.uncertainty.is_some());
    assert!(s.gps_age_s.is_some_and(|a| a < 2.0), "{:?}", s.gps_age_s);
    assert_eq!(s.outputs.len(), 1);
    assert!(wait_until(Duration::from_secs(5), || snapshot(&rig.sock)
        .is_some_and(|s| s.outputs[0].written > 0)));
    assert!(s.engine.pairs > 0);
    assert!(!s.version.is_empty() && s.at.ends_with('Z'));

    // The table says the same, at a glance.
    let (ok, text, err) = status(&rig.sock, false);
    assert!(ok, "{err}");
    eprintln!("{text}");
    for want in [
        "source       gps, emitting",
        "correction   +1.",
        "GPS          last good attitude record",
        "model        ",
        "lag          ",
        "  gyro       open",
        "  attitude   open",
        "outputs",
        "written ",
        "dropped ",
    ] {
        assert!(text.contains(want), "{want:?} missing from\n{text}");
    }

    // Mode 0660: only the service's group (and root) may ask.
    {
        use std::os::unix::fs::{FileTypeExt, PermissionsExt};
        let m = std::fs::metadata(&rig.sock).unwrap();
        assert!(m.file_type().is_socket());
        assert_eq!(m.permissions().mode() & 0o777, 0o660);
    }

    // The GPS receiver is unplugged: estimator, the GPS age grows, the line reconnects.
    *feeder.attitude.lock().unwrap() = None;
    rig.att.take().unwrap().unplug();
    let mut last = None;
    assert!(
        wait_until(Duration::from_secs(20), || {
            last = snapshot(&rig.sock);
            last.as_ref().is_some_and(|s| {
                s.source == "estimator" && input(s, "attitude").state == "reconnecting"
            })
        }),
        "never estimator + reconnecting: {last:?}"
    );
    let a1 = last.unwrap().gps_age_s.unwrap();
    // Asked again until the GPS age has grown (a stuck age shows in the checks below).
    let mut s = snapshot(&rig.sock).unwrap();
    wait_until(Duration::from_secs(10), || {
        s = snapshot(&rig.sock).unwrap();
        s.gps_age_s.is_some_and(|a2| a2 > a1 + 0.5 && a2 > 3.0)
    });
    let a2 = s.gps_age_s.unwrap();
    assert!(a2 > a1 + 0.5, "GPS age did not grow: {a1} -> {a2}");
    assert!(a2 > 3.0, "{a2}");
    assert!(s.emitting, "the gyro still goes out");
    assert_eq!(input(&s, "gyro").state, "open");
    let (_, text, _) = status(&rig.sock, false);
    assert!(text.contains("source       estimator"), "{text}");
    assert!(text.contains("  attitude   reconnecting"), "{text}");

    // The gyro is unplugged too: not emitting, the gyro line reconnecting.
    *feeder.gyro.lock().unwrap() = None;
    rig.gyro.take().unwrap().unplug();
    assert!(
        wait_until(Duration::from_secs(10), || snapshot(&rig.sock).is_some_and(
            |s| !s.emitting && input(&s, "gyro").state == "reconnecting"
        )),
        "{:?}",
        snapshot(&rig.sock)
    );
    drop(lines);
    let mut d = d;
    let (st, _) = d.term();
    assert!(st.success(), "{}", d.log());
    assert!(!rig.sock.exists(), "the socket is removed at exit");
}

/// Sends `req`, returns what came back (empty when the daemon closed without an answer).
fn raw(sock: &Path, req: &[u8]) -> String {
    let mut s = UnixStream::connect(sock).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.set_write_timeout(Some(Duration::from_secs(5))).unwrap();
    let _ = s.write_all(req);
    let mut out = String::new();
    let _ = s.read_to_string(&mut out);
    out
}

#[test]
fn garbage_huge_and_idle_clients_break_neither_the_daemon_nor_the_heading() {
    let rig = Rig::new("status-abuse");
    let out = Pty::new(&rig.dir.path("out"));
    let lines = out.reader();
    let mut d = rig.daemon();
    let _feeder = rig.feeder();
    assert!(
        wait_until(Duration::from_secs(30), || lines.len() >= 20
            && snapshot(&rig.sock).is_some()),
        "no output or no status: {}",
        d.log()
    );

    // Anything but `status` is refused; nothing else is offered.
    for req in [
        &b"set theta_m 5\n"[..],
        b"\xff\xfe\x00\x01garbage\n",
        b"STATUS please\n",
    ] {
        let a = raw(&rig.sock, req);
        assert_eq!(a.trim(), r#"{"error":"unknown request"}"#, "{req:?}");
    }
    // A plain `status` line and an empty line both answer the snapshot.
    assert!(raw(&rig.sock, b"status\n").contains("\"source\""));
    assert!(raw(&rig.sock, b"\n").contains("\"source\""));

    // A huge request without a newline: dropped unanswered after MAX_REQUEST bytes.
    let t = Instant::now();
    let n0 = lines.len();
    let huge = std::thread::spawn({
        let sock = rig.sock.clone();
        move || {
            let mut s = UnixStream::connect(&sock).unwrap();
            s.set_write_timeout(Some(Duration::from_secs(5))).unwrap();
            let chunk = vec![b'x'; 64 << 10];
            let mut sent = 0usize;
            while sent < (16 << 20) {
                match s.write(&chunk) {
                    Ok(n) => sent += n,
                    Err(_) => break,
                }
            }
            sent
        }
    });
    let sent = huge.join().unwrap();
    assert!(
        sent < (16 << 20),
        "the daemon read 16 MiB of one request ({sent})"
    );
    // Clients that connect and say nothing: more than the daemon serves at once.
    let idle: Vec<UnixStream> = (0..20)
        .map(|_| UnixStream::connect(&rig.sock).unwrap())
        .collect();
    // Once the daemon has taken them all on, it serves no one else.
    assert!(
        wait_until(Duration::from_secs(10), || raw(&rig.sock, b"status\n")
            .is_empty()),
        "served beyond MAX_CLIENTS"
    );
    // Meanwhile the heading kept going out, at the gyro's rate: a rate needs its 2.5 s to pass.
    std::thread::sleep(Duration::from_millis(2500).saturating_sub(t.elapsed()));
    let got = lines.len() - n0;
    let secs = t.elapsed().as_secs_f64();
    assert!(
        got as f64 > secs * GYRO_HZ * 0.7,
        "{got} sentences in {secs:.1} s while clients misbehaved"
    );
    // Once the idle clients time out, status answers again.
    drop(idle);
    assert!(
        wait_until(Duration::from_secs(5), || snapshot(&rig.sock).is_some()),
        "status no longer answers"
    );
    assert!(d.child.try_wait().unwrap().is_none(), "the daemon died");
    let (st, _) = d.term();
    assert!(st.success(), "{}", d.log());
}

#[test]
fn status_without_a_daemon_says_so_and_fails() {
    let dir = Scratch::new("status-none");
    let (ok, _, err) = status(&dir.path("nothing.sock"), false);
    assert!(!ok);
    assert!(err.contains("nothing.sock"), "{err}");
    assert!(err.contains("is the daemon running"), "{err}");
}

/// A daemon that has stopped accepting (its runtime wedged) leaves the status socket's backlog
/// full, and a plain connect to it waits for room for ever: `gyrofix status` must give up and
/// say so instead. The listener here has a backlog of 0 and one connection waiting in it.
#[test]
fn status_against_a_daemon_that_stopped_accepting_gives_up() {
    use nix::sys::socket::{bind, listen, socket, AddressFamily, Backlog, SockFlag, SockType};
    let dir = Scratch::new("status-wedged");
    let sock = dir.path("wedged.sock");
    let fd = socket(
        AddressFamily::Unix,
        SockType::Stream,
        SockFlag::empty(),
        None,
    )
    .unwrap();
    bind(
        std::os::fd::AsRawFd::as_raw_fd(&fd),
        &nix::sys::socket::UnixAddr::new(&sock).unwrap(),
    )
    .unwrap();
    listen(&fd, Backlog::new(0).unwrap()).unwrap();
    let _waiting = UnixStream::connect(&sock).unwrap();

    let mut child = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("status")
        .arg("--socket")
        .arg(&sock)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A watchdog, not a time limit on the answer: without it a hang would hang the test run.
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("`gyrofix status` still waiting after 60 s on a socket nobody accepts on");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("wedged.sock"), "{err}");
    assert!(err.contains("did not answer within 3 s"), "{err}");
}
