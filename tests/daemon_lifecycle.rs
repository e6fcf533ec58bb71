//! The daemon's life: live output equal to the replay of its raw logs, SIGTERM, kill -9 and a
//! restart, SIGHUP, a bad configuration, a corrupt state, a failing disk, a panicking task,
//! sd_notify and the systemd unit. Timeouts are generous: nothing here measures speed.

mod daemon_support;

use daemon_support::*;
use gyrofix::config::Config;
use gyrofix::daemon::input::InputSource;
use gyrofix::daemon::output::output_format;
use gyrofix::daemon::{run_with, Edges};
use std::path::Path;
use std::sync::atomic::Ordering::SeqCst;
use std::sync::Arc;
use std::time::{Duration, Instant};

#[test]
fn live_output_equals_the_replay_of_its_raw_logs_and_sigterm_leaves_complete_logs_and_state() {
    let rig = Rig::new("replay", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut feeder = rig.feeder();
    wait_for_output(&lines, 160, &d, "no output");
    feeder.stop();
    // What was in flight is read and written before the SIGTERM: the engine has had every line
    // sent, and every sentence written has come in (a shortfall shows in the checks below).
    let sent = (
        feeder.gyro_sent.load(SeqCst),
        feeder.attitude_sent.load(SeqCst),
    );
    let _ = poll_status(&rig, Duration::from_secs(30), |s| {
        (s.engine.gyro_lines, s.engine.attitude_lines) == sent
            && lines.len() as u64 == s.outputs[0].written
    });
    let (status, took) = d.term();
    let log = d.log();
    assert!(status.success(), "exit {status:?}: {log}");
    eprintln!("SIGTERM to exit: {took:?}");
    assert!(took < Duration::from_secs(4), "took {took:?} to exit");

    // Complete logs: every sentence the instruments sent is in the raw logs.
    let (g, a) = (logs(&rig.dir.0, "gyro"), logs(&rig.dir.0, "attitude"));
    assert_eq!(
        count_lines(&g),
        feeder.gyro_sent.load(SeqCst) as usize,
        "gyro log incomplete"
    );
    assert_eq!(
        count_lines(&a),
        feeder.attitude_sent.load(SeqCst) as usize,
        "attitude log incomplete"
    );
    let first = std::fs::read_to_string(&g[0])
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert!(
        first.len() > 28 && first.as_bytes()[26] == b'Z' && first[28..].starts_with("$HEHDT,"),
        "{first}"
    );
    // And the state, which parses.
    let state = saved_state(&rig.dir.0);
    assert!(state.anchor.is_some(), "{state:?}");

    // Replay of the raw logs == live output, sentence for sentence.
    let cfg = Config::load(&rig.cfg).unwrap();
    let engine_replay = replay(&cfg, &output_format(&cfg.output[0]), &rig.dir.0);
    let (expect, last) = (engine_replay.sentences, engine_replay.last_correction);
    let got = lines.all();
    assert_eq!(
        got.len(),
        expect.len(),
        "live {} vs replay {}",
        got.len(),
        expect.len()
    );
    for (i, (g, e)) in got.iter().zip(&expect).enumerate() {
        assert_eq!(g, e, "sentence {i} differs");
    }
    let last = last.unwrap();
    assert!((last - TRUE_CORRECTION).abs() < 0.05, "correction {last}");

    // And `gyrofix replay` itself agrees.
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"));
    cmd.arg("replay").arg("--config").arg(&rig.cfg);
    for p in &g {
        cmd.arg("--gyro").arg(p);
    }
    for p in &a {
        cmd.arg("--attitude").arg(p);
    }
    let r = cmd.output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = String::from_utf8(r.stdout).unwrap();
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "corrected_heading")
        .unwrap();
    let replayed: Vec<f64> = rows
        .map(|r| r.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let live = headings(&got);
    assert_eq!(replayed.len(), live.len());
    for (r, l) in replayed.iter().zip(&live) {
        assert!(wrap180(r - l).abs() <= 0.0051, "replay {r} vs live {l}");
    }
}

#[test]
fn kill_9_and_restart_keeps_the_correction() {
    let rig = Rig::new("kill9", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder_with(steady);
    let corrected = hdt("HE", 100.0 + TRUE_CORRECTION);
    assert!(
        wait_until(Duration::from_secs(30), || lines
            .all()
            .iter()
            .rev()
            .take(40)
            .filter(|l| **l == corrected)
            .count()
            == 40),
        "no GPS correction: {:?} {}",
        lines.all().last(),
        d.log()
    );
    // The state (saved every second) is saved again once the correction goes out, then the kill.
    let corrected_at = utc_now();
    assert!(
        wait_until(Duration::from_secs(30), || try_saved_state(&rig.dir.0)
            .is_some_and(|s| s.saved_at > corrected_at)),
        "no state saved since the correction: {}",
        d.log()
    );
    d.kill9();
    // Back without GPS: only the saved state knows the correction.
    feeder.attitude_on.store(false, SeqCst);
    let restart = Instant::now();
    let mut d = rig.daemon();
    assert!(
        wait_until(Duration::from_secs(30), || lines.since(restart).len() >= 40),
        "{}",
        d.log()
    );
    let after = lines.since(restart);
    assert!(
        after.iter().all(|l| *l == corrected),
        "after restart: {:?}\n{}",
        &after[..5],
        d.log()
    );
    assert!(d.log().contains("state restored"), "{}", d.log());
    d.term_ok();
}

/// Runs `gyrofix run --config cfg`, which must refuse to start (exit non-zero); returns what it
/// said on stderr.
#[track_caller]
fn run_refused(cfg: &Path) -> String {
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("run")
        .arg("--config")
        .arg(cfg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(
        !r.status.success(),
        "gyrofix run did not refuse {}: {err}",
        cfg.display()
    );
    err
}

#[test]
fn a_bad_config_exits_non_zero_naming_file_line_and_key() {
    let dir = Scratch::new("badcfg");
    let cfg = dir.path("gyrofix.toml");
    std::fs::write(&cfg, "[gyro]\nbaud = 4800\nprot = \"/dev/ttyUSB0\"\n").unwrap();
    let err = run_refused(&cfg);
    assert!(
        err.contains(&format!("{}:3: key `gyro.prot`", cfg.display())),
        "{err}"
    );

    // A required port that is not there is an error too; a port that is not required is waited for.
    std::fs::write(
        &cfg,
        format!(
            "[gyro]\nport = \"{}/nope\"\nrequired = true\n",
            dir.0.display()
        ),
    )
    .unwrap();
    let err = run_refused(&cfg);
    assert!(err.contains("does not exist (required = true)"), "{err}");
}

#[test]
fn sd_notify_ready_watchdog_status_stopping() {
    let rig = Rig::new("notify", SERIAL_OUT);
    let _out = Pty::new(&rig.dir.path("out"));
    let sock_path = rig.dir.path("notify.sock");
    let sock = std::os::unix::net::UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut d = Daemon::start_with(
        &rig.cfg,
        &rig.dir.path("stderr.log"),
        &[("NOTIFY_SOCKET", sock_path.to_str().unwrap())],
    );
    let _feeder = rig.feeder();
    let mut got = String::new();
    let mut buf = [0u8; 4096];
    let mut read = |got: &mut String| {
        if let Ok(n) = sock.recv(&mut buf) {
            got.push_str(&String::from_utf8_lossy(&buf[..n]));
            got.push('\n');
        }
    };
    assert!(
        wait_until(Duration::from_secs(30), || {
            read(&mut got);
            got.contains("READY=1") && got.contains("WATCHDOG=1") && got.contains("STATUS=")
        }),
        "{got}\n{}",
        d.log()
    );
    let ready = got.find("READY=1").unwrap();
    assert!(got[ready..].contains("WATCHDOG=1"), "{got}");
    d.signal(nix::sys::signal::SIGTERM);
    assert!(
        wait_until(Duration::from_secs(10), || {
            read(&mut got);
            got.contains("STOPPING=1")
        }),
        "{got}"
    );
    let st = wait_timeout(&mut d.child, Duration::from_secs(10)).unwrap();
    assert!(st.success());
}

/// A raw-log directory and a state path that cannot be written (a full or read-only disk looks
/// the same to the daemon): reported once, and the heading keeps going out, one per gyro sentence.
#[test]
fn a_failing_disk_never_stops_the_heading() {
    let rig = Rig::new("disk", SERIAL_OUT);
    // Make the log dir and the state dir impossible: their parent is a regular file.
    let d = rig.dir.0.display().to_string();
    std::fs::write(rig.dir.path("file"), "not a directory").unwrap();
    rig.edit_config(|text| {
        text.replace(
            &format!("dir = \"{d}/log\""),
            &format!("dir = \"{d}/file/log\""),
        )
        .replace(
            &format!("path = \"{d}/state/state.toml\""),
            &format!("path = \"{d}/file/state.toml\""),
        )
    });
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut feeder = rig.feeder();
    wait_for_output(&lines, 100, &d, "no output");
    feeder.stop();
    // What was in flight has gone out (a shortfall shows in the check below).
    let sent = feeder.gyro_sent.load(SeqCst);
    wait_until(Duration::from_secs(30), || lines.len() as u64 == sent);
    let log = d.term_ok();
    assert_eq!(lines.len() as u64, sent, "{log}");
    assert_eq!(log.matches("raw log failing").count(), 1, "{log}");
    assert_eq!(log.matches("cannot save the state").count(), 1, "{log}");
}

/// A corrupt state file is set aside and never fatal; under `startup = "silent"` nothing goes
/// out before a correction exists, then the corrected heading does.
#[test]
fn a_corrupt_state_is_set_aside_and_silent_startup_waits_for_a_correction() {
    let rig = Rig::new(
        "corrupt",
        &format!("{SERIAL_OUT}\n[[output]]\nkind = \"stdout\"\ntalker = \"GP\"\n"),
    );
    rig.edit_config(|text| text.replace("[policy]\n", "[policy]\nstartup = \"silent\"\n"));
    std::fs::create_dir_all(rig.dir.path("state")).unwrap();
    std::fs::write(rig.dir.path("state/state.toml"), "this is = not [a state\n").unwrap();
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder_with(steady);
    feeder.attitude_on.store(false, SeqCst);
    assert!(
        wait_until(Duration::from_secs(30), || count_lines(&logs(
            &rig.dir.0, "gyro"
        )) >= 40),
        "{}",
        d.log()
    );
    assert_eq!(lines.len(), 0, "silent start-up emitted {:?}", lines.all());
    feeder.attitude_on.store(true, SeqCst);
    wait_for_output(&lines, 10, &d, "no output once the GPS is back");
    let want = hdt("HE", 100.0 + TRUE_CORRECTION);
    assert!(lines.all().iter().all(|l| *l == want), "{:?}", lines.all());
    d.term_ok();
    // The stdout output carried the same sentences, with its own talker.
    let serial = lines.all();
    let stdout: Vec<String> = d
        .stdout()
        .lines()
        .map(|l| l.trim_end().to_string())
        .collect();
    assert_eq!(stdout.len(), serial.len(), "{stdout:?}");
    assert!(
        stdout
            .iter()
            .all(|l| *l == hdt("GP", 100.0 + TRUE_CORRECTION)),
        "{stdout:?}"
    );
    let aside: Vec<_> = std::fs::read_dir(rig.dir.path("state"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with("state.toml.bad-")
        })
        .collect();
    assert_eq!(aside.len(), 1, "{}", d.log());
    // And the good state written since parses.
    let s = saved_state(&rig.dir.0);
    assert!(s.anchor.is_some());
}

/// SIGHUP reopens the raw logs, as logrotate needs: the moved file is closed, a new one is made.
#[test]
fn sighup_reopens_the_raw_logs() {
    let rig = Rig::new("hup", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let _feeder = rig.feeder();
    assert!(wait_until(Duration::from_secs(30), || lines.len() >= 20
        && !logs(&rig.dir.0, "gyro").is_empty()));
    let g = logs(&rig.dir.0, "gyro").remove(0);
    let rotated = rig.dir.path("rotated.log");
    std::fs::rename(&g, &rotated).unwrap();
    // Until told, the daemon writes on into the moved file, as under logrotate.
    let moved = count_lines(std::slice::from_ref(&rotated));
    assert!(
        wait_until(Duration::from_secs(10), || count_lines(
            std::slice::from_ref(&rotated)
        ) > moved),
        "the moved file is not written: {}",
        d.log()
    );
    d.signal(nix::sys::signal::SIGHUP);
    assert!(
        wait_until(Duration::from_secs(10), || g.exists()
            && count_lines(std::slice::from_ref(&g)) > 5),
        "{}",
        d.log()
    );
    let before = count_lines(std::slice::from_ref(&rotated));
    // Nothing more may reach the rotated file: time must pass to show it (a flush a second).
    std::thread::sleep(Duration::from_millis(1000));
    assert_eq!(
        count_lines(std::slice::from_ref(&rotated)),
        before,
        "still writing the rotated file"
    );
    d.assert_running();
    d.term_ok();
}

/// The systemd unit: `systemd-analyze verify` silent, offline security exposure 2.0 or lower.
#[test]
fn the_systemd_unit_verifies_and_is_hardened() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("systemd/verify.sh");
    require_tool("systemd-analyze", "systemd");
    let r = std::process::Command::new(require_tool("sh", "dash"))
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_gyrofix"))
        .output()
        .expect("sh systemd/verify.sh");
    let out = String::from_utf8_lossy(&r.stdout).to_string() + &String::from_utf8_lossy(&r.stderr);
    eprintln!("{out}");
    assert!(r.status.success(), "{out}");
}

/// A task that panics (here the gyro input's reader) stops the daemon with an error naming it,
/// for systemd to restart it (`Restart=always`): before, the fusion task went on feeding the
/// watchdog while no gyro line could ever arrive again.
#[test]
fn a_panicking_task_stops_the_daemon_with_an_error() {
    struct Boom;
    impl tokio::io::AsyncRead for Boom {
        fn poll_read(
            self: std::pin::Pin<&mut Self>,
            _: &mut std::task::Context<'_>,
            _: &mut tokio::io::ReadBuf<'_>,
        ) -> std::task::Poll<std::io::Result<()>> {
            panic!("the reader failed");
        }
    }
    let dir = Scratch::new("panic");
    let cfg = Config::parse(&config(&dir.0, ""), &dir.path("gyrofix.toml")).unwrap();
    let rt = two_worker_runtime();
    // The attitude channel stays open (`_instruments`): the daemon must not end for want of input.
    let ChannelRun {
        instruments: _instruments,
        out: _out,
        stop: _stop,
        edges,
    } = ChannelRun::new(Arc::new(gyrofix::daemon::clock::SystemClock), "o", 64);
    let edges = Edges {
        gyro: Some(InputSource::Reader(Box::new(Boom))),
        ..edges
    };
    let r = rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(20), run_with(cfg, edges)).await
    });
    let Err(err) = r.expect("the daemon ran on") else {
        panic!("stopped without an error")
    };
    assert!(err.contains("gyro input task panicked"), "{err}");
}

/// A notify socket that nobody reads (PID 1 busy, as in a long `daemon-reload`) fills after ten
/// datagrams; a blocking send then held the fusion task, and with it the heading, until PID 1
/// read again. The heading must go on.
#[test]
fn a_notify_socket_nobody_reads_does_not_hold_the_heading() {
    let rig = Rig::new("notify-full", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let sock_path = rig.dir.path("notify.sock");
    let _sock = std::os::unix::net::UnixDatagram::bind(&sock_path).unwrap(); // never read
    let mut d = Daemon::start_with(
        &rig.cfg,
        &rig.dir.path("stderr.log"),
        &[("NOTIFY_SOCKET", sock_path.to_str().unwrap())],
    );
    let _feeder = rig.feeder();
    wait_for_output(&lines, 40, &d, "no output");
    // READY, STATUS and a WATCHDOG a second fill the queue of ten (`net.unix.max_dgram_qlen`);
    // the test's own datagrams, sent without blocking, fill it sooner and say when it is full.
    let probe = std::os::unix::net::UnixDatagram::unbound().unwrap();
    probe.set_nonblocking(true).unwrap();
    assert!(
        wait_until(Duration::from_secs(30), || matches!(
            probe.send_to(b"X", &sock_path),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock
        )),
        "the notify socket's queue never filled"
    );
    // The queue full, the daemon's notifications (a WATCHDOG a second) cannot go: the heading
    // goes on all the same.
    let full = Instant::now();
    assert!(
        wait_until(Duration::from_secs(30), || lines.since(full).len() > 40),
        "{} sentences since the notify queue filled: {}",
        lines.since(full).len(),
        d.log()
    );
    d.assert_running();
    d.term_ok();
}
