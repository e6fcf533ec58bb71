//! Issue 24, "tell the people watching the truth", against the real daemon on pseudo-terminals:
//! an output that is not open says so, an uncorrected heading going out is said out loud,
//! nothing unknown reads as a number, and the start and the stop say what became of the state.

mod daemon_support;

use daemon_support::*;
use gyrofix::daemon::status::Snapshot;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::Ordering::SeqCst;
use std::time::Duration;

fn status(sock: &Path, json: bool) -> Option<String> {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gyrofix"));
    c.arg("status").arg("--socket").arg(sock);
    if json {
        c.arg("--json");
    }
    let out = c.output().unwrap();
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

fn snapshot(sock: &Path) -> Option<Snapshot> {
    let out = status(sock, true)?;
    Some(serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}")))
}

/// A daemon whose one output's port does not exist, with `lag = "auto"` and the GPS silent at
/// first: the output reads `not open, retrying`, what goes out is the gyro's own heading and
/// `gyrofix status` says so, the lag and the model read as not known. Then the GPS comes: one
/// journal line for the change of source. The stop says where the state went, with an ISO
/// `saved_at`; the next start gives the saved correction in degrees.
#[test]
fn the_status_and_the_journal_tell_the_truth() {
    let dir = Scratch::new("truth");
    let gyro = Pty::new(&dir.path("gyro")).nonblocking();
    let att = Pty::new(&dir.path("att")).nonblocking();
    let out = format!(
        "[[output]]\nkind = \"serial\"\nport = \"{}/missing-adcp\"\n",
        dir.0.display()
    );
    let cfg = dir.path("gyrofix.toml");
    let text = config(&dir.0, &out).replace("lag = \"0s\"", "lag = \"auto\"");
    std::fs::write(&cfg, text).unwrap();
    let sock = dir.path("status.sock");
    let mut d = Daemon::start(&cfg, &dir.path("stderr.log"));
    let feeder = Feeder::start(
        Some(gyro.master.try_clone().unwrap()),
        Some(att.master.try_clone().unwrap()),
    );
    feeder.attitude_on.store(false, SeqCst);

    let mut last = None;
    assert!(
        wait_until(Duration::from_secs(30), || {
            last = snapshot(&sock);
            last.as_ref().is_some_and(|s| s.emitting)
        }),
        "never emitting: {last:?}\n{}",
        d.log()
    );
    let s = last.unwrap();
    assert_eq!(s.source, "none");
    assert!(s.uncorrected, "{s:?}");
    assert_eq!(s.lag_s, None, "{s:?}");
    assert_eq!(s.outputs[0].state, "retrying", "{s:?}");
    let json = status(&sock, true).unwrap();
    assert!(json.contains("\"lag_s\":null"), "{json}");
    let text = status(&sock, false).unwrap();
    eprintln!("{text}");
    for want in [
        "source       none, emitting UNCORRECTED (pass-through)\n",
        "correction   none yet\n",
        "model        none yet\n",
        "lag          unknown",
        "  not open, retrying  output[0] serial ",
    ] {
        assert!(text.contains(want), "{want:?} not in\n{text}");
    }
    assert!(!text.contains("0.000 s"), "{text}");

    // The GPS comes: corrected, and the change is one journal line.
    feeder.attitude_on.store(true, SeqCst);
    assert!(
        wait_until(Duration::from_secs(30), || snapshot(&sock)
            .is_some_and(|s| s.source == "gps" && !s.uncorrected)),
        "never gps: {:?}\n{}",
        snapshot(&sock),
        d.log()
    );
    let log = d.term_ok();
    drop(feeder);
    let changes: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("source none -> gps"))
        .collect();
    assert_eq!(changes.len(), 1, "{log}");
    eprintln!("{}", changes[0]);
    assert!(changes[0].contains(": correction +1."), "{}", changes[0]);
    assert!(
        log.contains("gyro heading: emitting UNCORRECTED (pass-through"),
        "{log}"
    );
    // The final status line: the output's state, and no number for what is unknown.
    let fin = log.lines().find(|l| l.contains("final status:")).unwrap();
    eprintln!("{fin}");
    assert!(fin.contains("state=retrying}"), "{fin}");
    assert!(!fin.contains("theta_m=-"), "{fin}");
    // Where the state went, and its time as ISO 8601.
    let state = dir.path("state/state.toml");
    assert!(
        log.contains(&format!("state saved to {}", state.display())),
        "{log}"
    );
    let saved = std::fs::read_to_string(&state).unwrap();
    let at = saved
        .lines()
        .find(|l| l.starts_with("saved_at = "))
        .unwrap_or_else(|| panic!("{saved}"));
    assert!(
        at.starts_with("saved_at = \"20") && at.ends_with("Z\""),
        "{at}"
    );

    // The next start gives the saved correction in degrees.
    let mut d = Daemon::start(&cfg, &dir.path("stderr2.log"));
    d.wait_for_log(Duration::from_secs(10), "no state restored", |l| {
        l.contains("state restored")
    });
    let log = d.term_ok();
    let line = log.lines().find(|l| l.contains("state restored")).unwrap();
    eprintln!("{line}");
    assert!(line.contains("state restored: correction +1."), "{line}");
    assert!(!line.contains("None"), "{line}");
}
