//! `--help` says what a user needs without the README, and the man pages come from the same
//! definition.

mod common;

use std::process::Command;

fn help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .args(args)
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success(), "{args:?}");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn every_command_help_names_its_key_options() {
    let top = help(&[]);
    for cmd in [
        "run",
        "status",
        "replay",
        "fit",
        "check-config",
        "simulate",
        "demo",
        "report",
        "completions",
    ] {
        assert!(top.contains(&format!("  {cmd} ")), "{cmd} not in\n{top}");
    }
    assert!(top.contains("/etc/gyrofix/gyrofix.toml"), "{top}");
    let cases: &[(&str, &[&str])] = &[
        (
            "run",
            &[
                "--config",
                "/etc/gyrofix/gyrofix.toml",
                "SIGHUP",
                "journalctl",
                "by-id",
            ],
        ),
        (
            "status",
            &[
                "--json",
                "--socket",
                "--config",
                "/run/gyrofix/status.sock",
                "gyrofix group",
            ],
        ),
        (
            "replay",
            &["--gyro", "--attitude", "--config", "source", "summary:"],
        ),
        ("fit", &["--gyro", "--attitude", "--config", "--csv", "Θm"]),
        (
            "check-config",
            &["<FILE>", "LINE", "systemctl restart gyrofix"],
        ),
        (
            "simulate",
            &["--scenario", "--hours", "--seed", "--out", "truth.csv"],
        ),
        ("completions", &["bash", "zsh", "fish"]),
        ("demo", &["--live", "--hours", "--out"]),
        (
            "report",
            &["--gyro", "--attitude", "--config", "--out", "--state"],
        ),
    ];
    for (cmd, words) in cases {
        let h = help(&[cmd]);
        // Every option has a line of its own saying what it is for.
        for line in h.lines().filter(|l| l.trim_start().starts_with("--")) {
            let documented = line.split("  ").filter(|s| !s.trim().is_empty()).count() > 1
                || h.lines()
                    .skip_while(|l| *l != line)
                    .nth(1)
                    .is_some_and(|n| !n.trim().is_empty() && !n.trim_start().starts_with('-'));
            assert!(
                documented,
                "gyrofix {cmd}: undocumented option {line:?}\n{h}"
            );
        }
        for w in *words {
            assert!(
                h.contains(w),
                "gyrofix {cmd} --help does not mention {w}:\n{h}"
            );
        }
    }
}

#[test]
fn man_pages_are_generated_for_every_command() {
    let dir = common::Scratch::new("man");
    common::run_ok(
        Command::new(env!("CARGO_BIN_EXE_gyrofix"))
            .args(["man", "--out"])
            .arg(&dir),
    );
    for page in [
        "gyrofix",
        "gyrofix-run",
        "gyrofix-status",
        "gyrofix-replay",
        "gyrofix-fit",
        "gyrofix-check-config",
        "gyrofix-simulate",
        "gyrofix-completions",
    ] {
        let p = dir.join(format!("{page}.1"));
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(text.contains(".TH"), "{page}.1 has no .TH");
        assert!(text.len() > 200, "{page}.1 is nearly empty");
    }
    let run = std::fs::read_to_string(dir.join("gyrofix-run.1")).unwrap();
    assert!(run.contains("SIGHUP") && run.contains("config"), "{run}");
    // The hidden `man` command documents nobody.
    assert!(!dir.join("gyrofix-man.1").exists());
}

#[test]
fn completions_for_bash_zsh_and_fish() {
    for (shell, want) in [
        ("bash", "_gyrofix"),
        ("zsh", "#compdef gyrofix"),
        ("fish", "complete -c gyrofix"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
            .args(["completions", shell])
            .output()
            .unwrap();
        let s = String::from_utf8(out.stdout).unwrap();
        assert!(out.status.success() && s.contains(want), "{shell}: {s}");
        assert!(s.contains("status"), "{shell} completion lacks status");
    }
}
