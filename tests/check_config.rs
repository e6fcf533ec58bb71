//! `gyrofix check-config` on the places the daemon opens: the `[[output]]` serial ports, the raw-log
//! directory, the state file's directory and the status socket's directory. A file check-config
//! passes must be one the daemon can write with; each case here used to print `ok`. And the
//! inputs: several gyros and receivers named in the summary, and each udp address tried.
//!
//! The tests run as root (here and in CI): the places refused are ones no user can write (/proc,
//! a path under a regular file, a directory that does not exist), not ones only root may.

mod common;

use common::Scratch;

use std::path::{Path, PathBuf};
use std::process::Output;

/// A configuration that passes (a gyro port that is a character device, an attitude port, the
/// log and state under `dir`, no status socket) with `extra` appended.
fn config(dir: &Path, extra: &str) -> String {
    format!(
        "[gyro]\nport = \"/dev/null\"\n\n[attitude]\nport = \"/dev/zero\"\n\n\
         [log]\ndir = \"{d}/log\"\n\n[state]\npath = \"{d}/state/state.toml\"\n\n\
         [status]\nsocket = \"\"\n{extra}",
        d = dir.display()
    )
}

/// Writes `text` to `dir/name.toml` and runs `gyrofix check-config` on it.
fn check(dir: &Scratch, name: &str, text: &str) -> (PathBuf, Output, String, String) {
    let file = dir.path(&format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("check-config")
        .arg(&file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    (file, out, stdout, stderr)
}

/// 1-based line of the first line of `text` starting with `start`, after line `after`.
fn line_of(text: &str, after: usize, start: &str) -> usize {
    text.lines()
        .enumerate()
        .skip(after)
        .find(|(_, l)| l.starts_with(start))
        .map(|(i, _)| i + 1)
        .unwrap_or_else(|| panic!("no line {start:?} in {text}"))
}

/// Whether the tests run as root (/proc/self belongs to the effective user).
fn is_root() -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0)
}

#[test]
fn the_base_config_passes() {
    let dir = Scratch::new("base");
    let (_, out, stdout, stderr) = check(&dir, "base", &config(&dir.0, ""));
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains(": ok (0 outputs"), "{stdout}");
}

/// Item 1: an output port that is not there is warned about as an input port is; a regular
/// file or a directory never opens as a serial line and is refused as for an input.
#[test]
fn an_output_port_missing_is_warned_and_one_that_is_no_device_is_refused() {
    let dir = Scratch::new("outputs");
    let base = config(&dir.0, "");
    let header = base.lines().count();

    let missing = config(
        &dir.0,
        "\n[[output]]\nkind = \"serial\"\nport = \"/nonexistent/adcp\"\n\n\
         [[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:10110\"\n",
    );
    let (file, out, stdout, stderr) = check(&dir, "missing", &missing);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains(": ok (2 outputs"), "{stdout}");
    let want = format!(
        "{}:{}: key `output[0].port`: warning: /nonexistent/adcp does not exist (yet): \
         the daemon waits for it",
        file.display(),
        line_of(&missing, header, "port = \"/nonexistent")
    );
    assert!(stderr.contains(&want), "{want:?} not in {stderr}");

    let plain = dir.path("plain.log");
    std::fs::write(&plain, "").unwrap();
    for (name, port) in [("file", plain.clone()), ("dir", dir.0.clone())] {
        let text = config(
            &dir.0,
            &format!(
                "\n[[output]]\nkind = \"stdout\"\n\n[[output]]\nkind = \"serial\"\n\
                 port = \"{}\"\n",
                port.display()
            ),
        );
        let (file, out, stdout, stderr) = check(&dir, name, &text);
        assert!(!out.status.success(), "{name}: {stdout}");
        let what = if name == "file" {
            "a regular file"
        } else {
            "a directory"
        };
        let want = format!(
            "{}:{}: key `output[1].port`: {} is {what}, not a serial device",
            file.display(),
            line_of(&text, header, "port = "),
            port.display()
        );
        assert!(stderr.contains(&want), "{want:?} not in {stderr}");
    }

    // A udp or stdout output has no port to open: a `port` left in it is not looked at.
    let udp = config(
        &dir.0,
        &format!(
            "\n[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:10110\"\nport = \"{}\"\n",
            plain.display()
        ),
    );
    let (_, out, _, stderr) = check(&dir, "udp", &udp);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("output[0].port"), "{stderr}");
}

/// Item 2: a log directory, a state directory or a status socket directory the daemon cannot
/// create or write is refused, naming the key, its line, and the user the service runs as.
#[test]
fn places_that_cannot_be_written_are_refused() {
    let dir = Scratch::new("places");
    let plain = dir.path("plain");
    std::fs::write(&plain, "").unwrap();
    let cases = [
        (
            "proc-log",
            "log.dir",
            "[log]\ndir = \"/proc/gyrofix-log\"\n".to_string(),
            "dir = ",
            "/proc/gyrofix-log cannot be created",
        ),
        (
            "file-log",
            "log.dir",
            format!("[log]\ndir = \"{}/log\"\n", plain.display()),
            "dir = ",
            "is a regular file, not a directory",
        ),
        (
            "proc-state",
            "state.path",
            "[state]\npath = \"/proc/gyrofix/state.toml\"\n".to_string(),
            "path = ",
            "/proc/gyrofix cannot be created",
        ),
        (
            "file-state",
            "state.path",
            format!("[state]\npath = \"{}/state/state.toml\"\n", plain.display()),
            "path = ",
            "is a regular file, not a directory",
        ),
        (
            "missing-socket",
            "status.socket",
            format!(
                "[status]\nsocket = \"{}/no-such-dir/status.sock\"\n",
                dir.0.display()
            ),
            "socket = ",
            "no-such-dir does not exist, and the daemon does not create it",
        ),
        (
            "proc-socket",
            "status.socket",
            "[status]\nsocket = \"/proc/status.sock\"\n".to_string(),
            "socket = ",
            "/proc cannot be written",
        ),
    ];
    for (name, key, table, start, what) in cases {
        // The table replaces the base's: TOML refuses a table defined twice.
        let table_name = table.lines().next().unwrap();
        let base = config(&dir.0, "");
        let mut text = String::new();
        let mut skip = false;
        for l in base.lines() {
            if l.starts_with('[') {
                skip = l == table_name;
                if skip {
                    text.push_str(&table);
                }
            }
            if !skip {
                text.push_str(l);
                text.push('\n');
            }
        }
        let (file, out, stdout, stderr) = check(&dir, name, &text);
        assert!(!out.status.success(), "{name}: passed: {stdout}{stderr}");
        let at = format!(
            "{}:{}: key `{key}`: ",
            file.display(),
            line_of(&text, 0, start)
        );
        let line = stderr
            .lines()
            .find(|l| l.contains(&at))
            .unwrap_or_else(|| panic!("{name}: {at:?} not in {stderr}"));
        assert!(line.contains(what), "{name}: {what:?} not in {line}");
        if is_root() {
            assert!(
                line.contains(
                    "checked as root; the service runs as gyrofix (systemd/gyrofix.service): \
                     it needs to write there too"
                ),
                "{name}: {line}"
            );
        }
    }
}

/// The check leaves nothing behind: a log or state directory that does not exist yet is not
/// created (the daemon creates it, as its own user), and the probe files are gone.
#[test]
fn a_directory_the_daemon_will_create_passes_and_is_not_created() {
    let dir = Scratch::new("debris");
    let sock_dir = dir.path("run");
    std::fs::create_dir(&sock_dir).unwrap();
    let text = config(&dir.0, "")
        .replace(
            "socket = \"\"",
            &format!("socket = \"{}/status.sock\"", sock_dir.display()),
        )
        .replace("/log\"", "/deep/er/log\"");
    let (_, out, stdout, stderr) = check(&dir, "debris", &text);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains(": ok"), "{stdout}");
    let mut left: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["debris.toml", "run"], "{stderr}");
    assert_eq!(std::fs::read_dir(&sock_dir).unwrap().count(), 0);
}

/// Item 3: what the daemon's preflight finds about an output comes with the line of the key, as
/// check-config's other errors do (it used to say only the file and `output[1].port`).
#[test]
fn output_findings_name_the_line() {
    let dir = Scratch::new("lines");
    let text = config(
        &dir.0,
        "\n[[output]]\nkind = \"serial\"\nport = \"/dev/null\"\nbaud = 9600\n\n\
         [[output]]\nkind = \"serial\"\nport = \"/dev/null\"\nbaud = 9600\n",
    );
    let (file, out, _, stderr) = check(&dir, "twice", &text);
    assert!(!out.status.success());
    let header = config(&dir.0, "").lines().count();
    let first = line_of(&text, header, "port = ");
    let second = line_of(&text, first, "port = ");
    let want = format!(
        "{}:{second}: key `output[1].port`: /dev/null is the same line as output[0].port",
        file.display()
    );
    assert!(stderr.contains(&want), "{want:?} not in {stderr}");
    // A split cable: said against the output's line, not refused.
    let want = format!(
        "{}:{first}: key `output[0].port`: /dev/null is the same line as gyro.port",
        file.display()
    );
    assert!(stderr.contains(&want), "{want:?} not in {stderr}");
}

/// Usable here, read-only to the service: systemd/gyrofix.service has ProtectSystem=strict and
/// lets it write its own three directories only. Said, not refused (a drop-in may add the place).
#[test]
fn a_place_outside_the_units_directories_is_warned_about() {
    let dir = Scratch::new("unit");
    let (file, out, _, stderr) = check(&dir, "unit", &config(&dir.0, ""));
    assert!(out.status.success(), "{stderr}");
    let want = format!(
        "{}:{}: key `log.dir`: warning: {}/log is outside what the service may write: \
         systemd/gyrofix.service has ProtectSystem=strict",
        file.display(),
        line_of(&config(&dir.0, ""), 0, "dir = "),
        dir.0.display()
    );
    assert!(stderr.contains(&want), "{want:?} not in {stderr}");
    assert!(stderr.contains("PrivateTmp=yes"), "{stderr}");

    // The unit's own places: nothing to say about them (as root; as another user /var/log may
    // not take a probe, which is a warning of its own).
    let text = "[gyro]\nport = \"/dev/null\"\n[attitude]\nport = \"/dev/zero\"\n";
    let (_, out, _, stderr) = check(&dir, "defaults", text);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("ProtectSystem"), "{stderr}");
}

/// A permission refused to a user who is neither root nor gyrofix says nothing about the
/// service's user: a warning that says how to know, not a refusal. Run as nobody (through
/// setpriv) when the tests run as root, and as the developer's own user otherwise.
#[test]
fn a_permission_refused_to_another_user_is_a_warning() {
    let dir = Scratch::new("nobody");
    let closed = dir.path("closed");
    std::fs::create_dir(&closed).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&closed, std::fs::Permissions::from_mode(0o700)).unwrap();
    std::fs::set_permissions(&dir.0, std::fs::Permissions::from_mode(0o755)).unwrap();
    let text = config(&dir.0, "").replace("/log\"", "/closed/log\"");
    let file = dir.path("nobody.toml");
    std::fs::write(&file, &text).unwrap();
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o644)).unwrap();
    let (mut cmd, user) = if is_root() {
        let mut c = std::process::Command::new("setpriv");
        c.args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"])
            .arg(env!("CARGO_BIN_EXE_gyrofix"));
        (c, "nobody".to_string())
    } else {
        // The closed directory belongs to this user: take its own permission away too.
        std::fs::set_permissions(&closed, std::fs::Permissions::from_mode(0o000)).unwrap();
        let me = std::env::var("USER").unwrap_or_default();
        (
            std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix")),
            me,
        )
    };
    let out = cmd
        .arg("check-config")
        .arg(&file)
        .output()
        .unwrap_or_else(|e| panic!("setpriv: {e}: apt-get install util-linux"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.contains("key `log.dir`: warning: "))
        .unwrap_or_else(|| panic!("no log.dir warning in {stderr}"));
    for want in [
        &format!("{}/log cannot be ", closed.display()),
        "(Permission denied (os error 13))",
        &format!(
            "(checked as {user}; the service runs as gyrofix (systemd/gyrofix.service), which may \
         be allowed: to know, check as root or as gyrofix"
        ),
    ] {
        assert!(line.contains(want), "{want:?} not in {line}");
    }
}

/// Several gyros and receivers (issue 27): a file with two gyros passes and names both, in the
/// file's order (their priority).
#[test]
fn two_gyros_and_two_receivers_are_named_in_the_summary() {
    let dir = Scratch::new("fleet");
    let text = format!(
        "[[gyro]]\nname = \"sperry\"\nport = \"/dev/null\"\n\n\
         [[gyro]]\nname = \"raytheon\"\ntcp = \"127.0.0.1:4001\"\n\n\
         [[attitude]]\nport = \"/dev/zero\"\nformat = \"posmv\"\n\n\
         [[attitude]]\ntcp = \"127.0.0.1:4002\"\nformat = \"seapath\"\n\n\
         [policy]\nhold = \"2min\"\n\n\
         [log]\ndir = \"{d}/log\"\n\n[state]\npath = \"{d}/state/state.toml\"\n\n\
         [status]\nsocket = \"\"\n",
        d = dir.0.display()
    );
    let (file, out, stdout, stderr) = check(&dir, "fleet", &text);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(
        stdout,
        format!(
            "{}: ok (0 outputs, step 1m, model auto, attitude format posmv; gyros sperry, \
             raytheon; attitude receivers attitude (posmv), attitude2 (seapath))\n",
            file.display()
        )
    );
}

/// Every entry's udp address is tried, and one that cannot be bound is refused under that
/// entry's key and line.
#[test]
fn an_address_that_cannot_be_bound_is_refused_for_every_entry() {
    let dir = Scratch::new("fleet-bind");
    // 203.0.113.0/24 is TEST-NET-3, for documentation: no interface of a test machine has it
    // (this sandbox has one in TEST-NET-1).
    let text = format!(
        "[[gyro]]\nport = \"/dev/null\"\n\n\
         [[gyro]]\nname = \"aft\"\nudp = \"203.0.113.1:10110\"\n\n\
         [attitude]\nudp = \"203.0.113.2:10111\"\n\n\
         [log]\ndir = \"{d}/log\"\n\n[state]\npath = \"{d}/state/state.toml\"\n\n\
         [status]\nsocket = \"\"\n",
        d = dir.0.display()
    );
    let (file, out, stdout, stderr) = check(&dir, "bind", &text);
    assert!(!out.status.success(), "{stdout}");
    for (key, line, addr) in [
        (
            "gyro[1].udp",
            line_of(&text, 0, "udp = "),
            "203.0.113.1:10110",
        ),
        (
            "attitude.udp",
            line_of(&text, line_of(&text, 0, "udp = "), "udp = "),
            "203.0.113.2:10111",
        ),
    ] {
        let want = format!(
            "{}:{line}: key `{key}`: cannot listen on udp {addr}: Cannot assign requested \
             address (os error 99)",
            file.display()
        );
        assert!(stderr.contains(&want), "{want:?} not in {stderr}");
    }
}

#[test]
fn every_gyros_and_receivers_port_is_checked_and_named_by_its_entry() {
    let dir = Scratch::new("units-ports");
    let d = dir.0.display();
    let text = format!(
        "[[gyro]]\nname = \"a\"\nport = \"/dev/null\"\n\n\
         [[gyro]]\nname = \"b\"\nport = \"{d}/nope\"\nrequired = true\n\n\
         [[attitude]]\nport = \"/dev/zero\"\n\n\
         [[attitude]]\nname = \"rx2\"\nport = \"/dev/null\"\n\n\
         [log]\ndir = \"{d}/log\"\n\n[state]\npath = \"{d}/state/state.toml\"\n\n\
         [status]\nsocket = \"\"\n"
    );
    let (file, out, _, stderr) = check(&dir, "units", &text);
    assert!(!out.status.success(), "{stderr}");
    let f = file.display();
    assert!(
        stderr.contains(&format!(
            "{f}:7: key `gyro[1].port`: [gyro[1]] port {d}/nope does not exist (required = true)"
        )),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!(
            "{f}:15: key `attitude[1].port`: /dev/null is the same line as gyro[0].port, one line \
             per instrument and per output: two readers would split its sentences"
        )),
        "{stderr}"
    );
}
