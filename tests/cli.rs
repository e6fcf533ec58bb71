//! The command line as other tools use it: `replay`'s CSV and summary, `fit`'s table,
//! `check-config`'s errors — running the real binary.

mod common;

use std::process::Command;

fn gyrofix() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gyrofix"))
}

fn data(name: &str) -> String {
    format!("{}/tests/data/nbp1406/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn replay_writes_the_csv_and_ends_with_a_summary() {
    let out = common::run_ok(gyrofix().args([
        "replay",
        "--gyro",
        &data("NBP1406_gyr1-2014-08-01"),
        "--attitude",
        &data("NBP1406_seap-2014-08-01"),
    ]));
    let csv = String::from_utf8(out.stdout).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("time,gyro_heading,correction,corrected_heading,source"));
    assert_eq!(lines.clone().count(), 5000);
    let first = lines.next().unwrap();
    assert!(
        first.starts_with("2014-08-01T00:00:00.183000Z,218.530,"),
        "{first}"
    );
    let stderr = String::from_utf8(out.stderr).unwrap();
    let summary = stderr.lines().last().unwrap();
    assert!(summary.starts_with("summary: "), "{summary}");
    for key in [
        "gyro_lines=5000",
        "attitude_lines=5000",
        "pairs=",
        "accepted=",
        "lag_s=",
        "mean_pair_a_ghdg=",
        "sd_pair_a_ghdg=",
        "mean_csv_correction=",
        "sd_csv_correction=",
    ] {
        assert!(summary.contains(key), "{key} missing from {summary}");
    }
}

#[test]
fn replay_of_a_missing_file_says_which() {
    let out = gyrofix()
        .args([
            "replay",
            "--gyro",
            "/nonexistent/gyro.log",
            "--attitude",
            "/dev/null",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/gyro.log"));
}

/// `gyrofix check-config PATH`, run to the end.
fn check_config(path: &std::path::Path) -> std::process::Output {
    gyrofix().arg("check-config").arg(path).output().unwrap()
}

#[test]
fn check_config_accepts_the_example_and_names_file_line_and_key() {
    let example = format!("{}/config/gyrofix.toml", env!("CARGO_MANIFEST_DIR"));
    let ok = check_config(example.as_ref());
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );

    let dir = common::Scratch::new("cli");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[gyro]\nbaud = 4800\n\n[correction]\nstep = \"60s\"\nmodle = \"cos\"\n",
    )
    .unwrap();
    let out = check_config(&bad);
    assert!(!out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(
        msg.contains(&format!("{}:6: key `correction.modle`", bad.display())),
        "{msg}"
    );
}

#[test]
fn check_config_accepts_every_shipped_config_file() {
    let dir = format!("{}/config", env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let out = check_config(&path);
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            n += 1;
        }
    }
    assert!(n >= 1, "no config/*.toml");
}

#[test]
fn check_config_names_a_silent_talker_and_a_zero_duration() {
    let dir = common::Scratch::new("cli-bounds");
    for (name, text, expect) in [
        (
            "talker.toml",
            "[[output]]\nkind = \"stdout\"\ntalker = \"PA\"\n",
            ":3: key `output[0].talker`",
        ),
        (
            "restart.toml",
            "[correction]\nstep = \"60s\"\nrestart_gap = \"0s\"\n",
            ":3: key `correction.restart_gap`: restart_gap 0s must be longer than \
             screening.max_gyro_gap (2s)",
        ),
    ] {
        let bad = dir.join(name);
        std::fs::write(&bad, text).unwrap();
        let out = check_config(&bad);
        assert!(!out.status.success());
        let msg = String::from_utf8_lossy(&out.stderr);
        assert!(msg.contains(&format!("{}{expect}", bad.display())), "{msg}");
    }
}

/// Found by a review: check-config passed an empty file, which `gyrofix run` then refused, and
/// under `Restart=always` the service would have restarted every second. What the daemon
/// refuses, check-config refuses, naming the key; what it warns about, check-config warns about.
#[test]
fn check_config_refuses_what_the_daemon_refuses() {
    let dir = common::Scratch::new("cli-preflight");
    let text = |o: &std::process::Output| {
        (
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let empty = dir.join("empty.toml");
    std::fs::write(&empty, "").unwrap();
    let out = check_config(&empty);
    let (_, err) = text(&out);
    assert!(!out.status.success());
    assert!(err.contains("key `gyro.port`: not set"), "{err}");

    let required = dir.join("required.toml");
    std::fs::write(
        &required,
        "[gyro]\nport = \"/dev/null\"\n\n[attitude]\nport = \"/nonexistent/gps\"\nrequired = true\n",
    )
    .unwrap();
    let out = check_config(&required);
    let (_, err) = text(&out);
    assert!(!out.status.success());
    assert!(
        err.contains(&format!(
            "{}:5: key `attitude.port`: [attitude] port /nonexistent/gps does not exist (required = true)",
            required.display()
        )),
        "{err}"
    );

    // A regular file as a port, one line read twice, a state path that is a directory: the
    // daemon itself refuses them at start as check-config does (it used to retry such a port
    // every 5 s for as long as it ran).
    let plain = dir.join("plain.log");
    std::fs::write(&plain, "").unwrap();
    let wiring = dir.join("wiring.toml");
    std::fs::write(
        &wiring,
        format!(
            "[gyro]\nport = \"{}\"\n[attitude]\nport = \"/dev/null\"\nbaud = 4800\n[[output]]\n\
             kind = \"serial\"\nport = \"/dev/null\"\nbaud = 4800\n[[output]]\nkind = \"serial\"\n\
             port = \"/dev/null\"\nbaud = 19200\n[state]\npath = \"{}\"\n",
            plain.display(),
            dir.display()
        ),
    )
    .unwrap();
    let (_, err) = text(&check_config(&wiring));
    let run = gyrofix()
        .args(["run", "--config"])
        .arg(&wiring)
        .output()
        .unwrap();
    let (_, run_err) = text(&run);
    assert!(!run.status.success());
    for want in [
        "is not a serial device",
        // output[1] writes the attitude line again, and at another rate.
        "/dev/null is the same line as attitude.port, read and written at 4800 and 19200 baud",
        "/dev/null is the same line as output[0].port, one line per instrument and per output: every sentence would go out twice",
        "is a directory: name the state file",
    ] {
        assert!(err.contains(want), "check-config: {want:?} not in {err}");
        assert!(run_err.contains(want), "run: {want:?} not in {run_err}");
    }
    // The attitude line written by output[0] at the same 4800 baud is a split cable: said, not
    // refused.
    let split = "key `output[0].port`: warning: /dev/null is the same line as attitude.port, \
                 read and written: right for a split cable";
    assert!(err.contains(split), "{err}");
    assert!(!run_err.contains("output[0].port]"), "{run_err}");

    // The daemon starts with these, and says so.
    let warned = dir.join("warned.toml");
    std::fs::write(&warned, "[gyro]\nport = \"/nonexistent/gyro\"\n").unwrap();
    let out = check_config(&warned);
    let (stdout, err) = text(&out);
    assert!(out.status.success(), "{err}");
    assert!(stdout.contains(": ok (0 outputs"), "{stdout}");
    for want in [
        ":2: key `gyro.port`: warning: /nonexistent/gyro does not exist (yet): the daemon waits for it",
        "key `attitude.port`: warning: no [attitude] port",
        "key `output`: warning: no [[output]] configured",
    ] {
        assert!(err.contains(want), "{want:?} not in {err}");
    }
}

#[test]
fn every_command_has_help() {
    for cmd in ["replay", "fit", "check-config"] {
        let out = gyrofix().args([cmd, "--help"]).output().unwrap();
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}

#[test]
fn replay_can_start_from_a_saved_state() {
    use gyrofix::config::Config;
    use gyrofix::engine::Engine;
    // A state from the first run over the Seapath 200; then the gyro log alone, from that state.
    let mut e = Engine::new(&Config::default().engine_params());
    let mut sink = Vec::new();
    gyrofix::replay::replay(
        &mut e,
        &[data("NBP1406_gyr1-2014-08-01").into()],
        &[data("NBP1406_seap-2014-08-01").into()],
        &mut sink,
    )
    .unwrap();
    let dir = common::Scratch::new("state");
    let state = dir.join("state.toml");
    std::fs::write(&state, toml::to_string(&e.state(0)).unwrap()).unwrap();
    // The same replay, with the state file as it is at each call.
    let replay_from_state = || {
        let mut c = gyrofix();
        c.args([
            "replay",
            "--gyro",
            &data("NBP1406_gyr1-2014-08-01"),
            "--attitude",
            "/dev/null",
        ])
        .args(["--state", state.to_str().unwrap()]);
        c
    };
    let out = common::run_ok(&mut replay_from_state());
    let csv = String::from_utf8(out.stdout).unwrap();
    let first = csv.lines().nth(1).unwrap();
    assert!(first.contains(",estimator,"), "{first}");
    let c: f64 = first.split(',').nth(2).unwrap().parse().unwrap();
    let anchor = e.state(0).anchor.unwrap().correction;
    assert!((c - anchor).abs() < 0.05, "{first} vs the saved {anchor}");
    std::fs::write(&state, "not a state").unwrap();
    let bad = replay_from_state().output().unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("not a gyrofix state"));
}

// ---- Writing to a stdout that is gone or full (review finding: panics, exit 101) ----

use std::path::Path;
use std::process::{Output, Stdio};

/// Stdout on /dev/full: every write fails with ENOSPC, as on a full disk.
fn stdout_full(c: &mut Command) -> Output {
    let full = std::fs::File::create("/dev/full").unwrap();
    c.stdout(Stdio::from(full)).output().unwrap()
}

/// Stdout on a pipe whose read end is closed before the command starts, as after
/// `| head -0`: every write fails with EPIPE, deterministically (no race with a reader).
fn stdout_closed(c: &mut Command) -> Output {
    c.stdout(closed_pipe()).output().unwrap()
}

/// The write end of a pipe whose read end is already closed.
fn closed_pipe() -> Stdio {
    // nix's pipe, not std::io::pipe: that one is newer than the crate's rust-version.
    let (r, w) = nix::unistd::pipe().unwrap();
    drop(r);
    Stdio::from(w)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A closed pipe ends an offline command quietly and successfully (the reader took what it
/// wanted); a full disk is the one-line error, exit 1. Never a panic.
fn assert_quiet_on_closed_pipe(o: &Output, what: &str) {
    assert_eq!(o.status.code(), Some(0), "{what}: {}", stderr(o));
    assert!(!stderr(o).contains("panicked"), "{what}: {}", stderr(o));
}

fn assert_full_is_an_error(o: &Output, what: &str) {
    assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(o));
    assert!(
        stderr(o).ends_with("gyrofix: writing to stdout: No space left on device\n"),
        "{what}: {}",
        stderr(o)
    );
    assert!(!stderr(o).contains("panicked"), "{what}: {}", stderr(o));
}

/// replay and fit stream their product: a reader that went away (`| head`) ends them as quietly
/// as the other commands, a full disk is an error.
#[test]
fn replay_and_fit_survive_a_closed_or_full_stdout() {
    let (g, a) = (
        data("NBP1406_gyr1-2014-08-01"),
        data("NBP1406_seap-2014-08-01"),
    );
    for cmd in ["replay", "fit"] {
        let args = [cmd, "--gyro", g.as_str(), "--attitude", a.as_str()];
        assert_quiet_on_closed_pipe(&stdout_closed(gyrofix().args(args)), cmd);
        assert_full_is_an_error(&stdout_full(gyrofix().args(args)), cmd);
    }
}

/// `gyrofix demo --live | head -1`: once the reader has gone the demo ends, as on Ctrl-C, instead
/// of running in real time for the --hours asked (here an hour).
#[test]
fn a_live_demo_ends_when_its_reader_goes() {
    use std::sync::mpsc;
    let dir = scratch_dir("live-demo").join("out");
    let child = gyrofix()
        .args([
            "demo",
            "--live",
            "--hours",
            "1",
            "--warmup-hours",
            "0",
            "--no-report",
            "--out",
        ])
        .arg(&dir)
        .stdout(closed_pipe())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let pid = child.id();
    std::thread::spawn(move || tx.send(child.wait_with_output().unwrap()).unwrap());
    // Liveness, not speed: before the fix it ran for the hour.
    let out = rx
        .recv_timeout(std::time::Duration::from_secs(120))
        .unwrap_or_else(|_| {
            // SIGTERM, so the demo does not outlive the failed test.
            let _ = nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid as i32),
                nix::sys::signal::SIGTERM,
            );
            panic!("the live demo went on after its stdout closed")
        });
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
}

/// Messages on a stderr that cannot be written (`2>/dev/full`) are dropped, not a panic: the
/// product on stdout is what counts.
#[test]
fn a_full_stderr_is_not_a_panic() {
    let (g, a) = (
        data("NBP1406_gyr1-2014-08-01"),
        data("NBP1406_seap-2014-08-01"),
    );
    let dir = scratch_dir("full-stderr");
    let full = || Stdio::from(std::fs::File::create("/dev/full").unwrap());
    let runs: [(&str, Vec<String>); 3] = [
        (
            "replay",
            ["replay", "--gyro", &g, "--attitude", &a]
                .map(String::from)
                .to_vec(),
        ),
        (
            "simulate",
            ["simulate", "--hours", "0.01", "--out"]
                .map(String::from)
                .into_iter()
                .chain([dir.join("sim").display().to_string()])
                .collect(),
        ),
        (
            "demo",
            [
                "demo",
                "--hours",
                "0.01",
                "--warmup-hours",
                "0",
                "--no-report",
                "--out",
            ]
            .map(String::from)
            .into_iter()
            .chain([dir.join("demo").display().to_string()])
            .collect(),
        ),
    ];
    for (what, args) in runs {
        let out = gyrofix().args(&args).stderr(full()).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{what}");
        let product = if what == "simulate" {
            std::fs::metadata(dir.join("sim/gyro.log")).is_ok_and(|m| m.len() > 0)
        } else {
            !out.stdout.is_empty()
        };
        assert!(product, "{what}: its product still goes out");
    }
}

#[test]
fn completions_and_check_config_survive_a_closed_or_full_stdout() {
    let example = format!("{}/config/gyrofix.toml", env!("CARGO_MANIFEST_DIR"));
    let cases: [(&str, Vec<&str>); 2] = [
        ("completions", vec!["completions", "bash"]),
        ("check-config", vec!["check-config", &example]),
    ];
    for (what, args) in &cases {
        assert_quiet_on_closed_pipe(&stdout_closed(gyrofix().args(args)), what);
        assert_full_is_an_error(&stdout_full(gyrofix().args(args)), what);
    }
}

/// A stand-in for the daemon's status socket at `path`: each client's request line is read,
/// then `answer` is sent and the connection closed. The thread lives as long as the test binary.
fn fake_status_socket(path: &Path, answer: Vec<u8>) {
    use std::io::{BufRead, BufReader, Write};
    let _ = std::fs::remove_file(path);
    let listener = std::os::unix::net::UnixListener::bind(path).unwrap();
    std::thread::spawn(move || {
        for mut s in listener.incoming().flatten() {
            let mut line = String::new();
            let _ = BufReader::new(&s).read_line(&mut line);
            // The client may give up half-way through a long answer: not this thread's business.
            let _ = s.write_all(&answer);
        }
    });
}

fn scratch_dir(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("cli-{name}"))
}

#[test]
fn status_survives_a_closed_or_full_stdout() {
    let dir = scratch_dir("status-out");
    let sock = dir.join("status.sock");
    let snap = gyrofix::daemon::status::Snapshot::default();
    let mut answer = serde_json::to_vec(&snap).unwrap();
    answer.push(b'\n');
    fake_status_socket(&sock, answer);
    for json in [false, true] {
        let status = || {
            let mut c = gyrofix();
            c.arg("status").arg("--socket").arg(&sock);
            if json {
                c.arg("--json");
            }
            c
        };
        let what = if json { "status --json" } else { "status" };
        // The stand-in answers as the daemon does: the table (or the JSON) is printed.
        let ok = common::run_ok(&mut status());
        assert!(!ok.stdout.is_empty(), "{what}");
        assert_quiet_on_closed_pipe(&stdout_closed(&mut status()), what);
        assert_full_is_an_error(&stdout_full(&mut status()), what);
    }
}

// ---- `gyrofix status` saying what went wrong (review finding 2) ----

fn status_at(sock: &Path) -> Output {
    gyrofix()
        .arg("status")
        .arg("--socket")
        .arg(sock)
        .output()
        .unwrap()
}

#[test]
fn status_names_a_socket_that_never_answers() {
    let dir = scratch_dir("status-silent");
    let sock = dir.join("status.sock");
    // Bound and listening, never accepted: the kernel completes the connection, no one answers.
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    let out = status_at(&sock);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "gyrofix: {}: the daemon did not answer within 3 s",
            sock.display()
        )),
        "{err}"
    );
    assert!(!err.contains("os error 11"), "{err}");
}

#[test]
fn status_quotes_little_of_a_stranger_s_answer() {
    let dir = scratch_dir("status-stranger");
    let sock = dir.join("status.sock");
    // 4 MB of something that is not JSON, with a newline and a bad byte early on.
    let mut junk = b"HTTP/1.0 200 OK\r\n\xff".to_vec();
    junk.resize(4 << 20, b'x');
    fake_status_socket(&sock, junk);
    let out = status_at(&sock);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(&sock.display().to_string()), "{err}");
    assert!(err.contains("not a gyrofix status answer"), "{err}");
    assert!(err.contains("HTTP/1.0 200 OK"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.len() < 600, "{} bytes of error", err.len());

    // The same for a JSON answer that is not a snapshot, and for --json, whose scripts would
    // otherwise take the stranger's answer for the daemon's.
    let dir2 = dir.join("json");
    std::fs::create_dir_all(&dir2).unwrap();
    let sock2 = dir2.join("status.sock");
    fake_status_socket(&sock2, b"[1,2,3]\n".to_vec());
    for json in [false, true] {
        let mut c = gyrofix();
        c.arg("status").arg("--socket").arg(&sock2);
        if json {
            c.arg("--json");
        }
        let out = c.output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "--json {json}: {err}");
        assert!(err.contains("not a gyrofix status answer"), "{err}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn status_with_a_missing_config_names_the_file() {
    let out = gyrofix()
        .args(["status", "--config", "/nonexistent/gyrofix.toml"])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with("gyrofix: /nonexistent/gyrofix.toml: cannot read"),
        "{err}"
    );
}

// ---- `gyrofix demo --out DIR` (review finding 3: it emptied DIR/raw whatever DIR was) ----

fn demo(out: &Path) -> Command {
    let mut c = gyrofix();
    c.args([
        "demo",
        "--hours",
        "0.02",
        "--warmup-hours",
        "0",
        "--no-report",
        "--scenario",
        "box",
    ])
    .arg("--out")
    .arg(out);
    c
}

#[test]
fn demo_refuses_a_directory_it_did_not_make() {
    let dir = scratch_dir("demo-foreign");
    std::fs::write(dir.join("thesis.tex"), "years of work").unwrap();
    std::fs::create_dir_all(dir.join("raw")).unwrap();
    std::fs::write(dir.join("raw/cruise.log"), "irreplaceable").unwrap();
    let out = demo(&dir).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(&dir.display().to_string()), "{err}");
    assert!(err.contains("not empty"), "{err}");
    assert_eq!(
        std::fs::read_to_string(dir.join("raw/cruise.log")).unwrap(),
        "irreplaceable"
    );
    assert!(dir.join("thesis.tex").exists());
    assert!(!dir.join(".gyrofix-demo").exists());
}

#[test]
fn demo_reuses_its_own_directory_and_survives_a_closed_or_full_stdout() {
    let dir = scratch_dir("demo-own");
    std::fs::remove_dir(&dir).unwrap();
    // A new directory, and stdout closed: the table is not wanted, the files are still written.
    let first = stdout_closed(&mut demo(&dir));
    assert_quiet_on_closed_pipe(&first, "demo");
    assert!(dir.join(".gyrofix-demo").exists());
    assert!(dir.join("summary.txt").exists());
    // Run again in the demo's own directory: its raw/ is emptied first, what else is there stays.
    std::fs::write(dir.join("raw/stale.log"), "from before").unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let second = stdout_full(&mut demo(&dir));
    assert_full_is_an_error(&second, "demo");
    assert!(!dir.join("raw/stale.log").exists());
    assert!(dir.join("notes.txt").exists());
}

/// With two gyros, `replay --state FILE` starts each pair from the file the daemon kept for
/// it: FILE for the primary, `<stem>-gyro2-s330.toml` beside it for the second gyro's. A pair
/// without its file starts cold, as the daemon's did; a bad one is an error that names it.
#[test]
fn replay_starts_every_pair_from_the_files_the_daemon_kept() {
    use gyrofix::config::Config;
    use gyrofix::engine::{Anchor, Engine, EngineState, Source, STATE_VERSION};
    use gyrofix::replay::Logs;
    let dir = common::Scratch::new("fleet-state");
    let state = |c: f64| EngineState {
        version: STATE_VERSION,
        saved_at: 1_700_000_000_000_000,
        anchor: Some(Anchor {
            correction: c,
            heading: 90.0,
            source: Source::Gps,
            gps_time: 1_700_000_000_000_000,
            data_weight: 1.0,
            gps_sigma: 0.02,
        }),
        model: None,
        lag_s: None,
        fits: Vec::new(),
        settle_s: None,
        sigma_calibration: None,
    };
    let write = |name: &str, c: f64| {
        std::fs::write(dir.join(name), toml::to_string(&state(c)).unwrap()).unwrap();
    };
    write("state.toml", 1.25);
    write("state-gyro2-s330.toml", -0.75);
    let logs = Logs {
        files: Vec::new(),
        gyros: vec!["gyro1".into(), "gyro2".into()],
        receivers: vec!["s330".into()],
    };
    let cfg = Config::default();
    let base = dir.join("state.toml");
    let fleet = gyrofix::cli::fleet_from(&cfg, &logs, Some(&base)).unwrap();
    let anchor = |g: usize| fleet.engine(g, 0).state(0).anchor.map(|a| a.correction);
    assert_eq!((anchor(0), anchor(1)), (Some(1.25), Some(-0.75)));
    // The second gyro's file gone: that pair starts cold.
    std::fs::remove_file(dir.join("state-gyro2-s330.toml")).unwrap();
    let fleet = gyrofix::cli::fleet_from(&cfg, &logs, Some(&base)).unwrap();
    assert_eq!(fleet.engine(1, 0).state(0).anchor, None);
    assert_eq!(
        fleet.engine(1, 0).state(0),
        Engine::new(&cfg.engine_params()).state(0)
    );
    // There but bad: an error naming it.
    std::fs::write(dir.join("state-gyro2-s330.toml"), "not a state").unwrap();
    let e = gyrofix::cli::fleet_from(&cfg, &logs, Some(&base))
        .err()
        .unwrap();
    assert!(
        e.contains("state-gyro2-s330.toml: not a gyrofix state"),
        "{e}"
    );
}
