//! `gyrofix run --config FILE`: the daemon. Loads the configuration (a bad one is reported with
//! its file, line and key, and the command fails), sets up logging (journald when stderr is the
//! journal, plain stderr otherwise), and runs [`crate::daemon::run`] on a small tokio runtime.

use crate::config::Config;
use std::path::PathBuf;
use std::time::Duration;

/// Run the daemon: gyro and GPS attitude in, corrected heading out.
///
/// Reads `[gyro] port` and `[attitude] port` (name them by /dev/serial/by-id/...), writes one
/// corrected sentence per gyro sentence to every `[[output]]` (serial, udp, stdout), logs every
/// received line to `[log] dir` (one file per line and UTC day) and keeps the correction and the
/// fitted model in `[state] path` across restarts. A line that vanishes is reopened when it
/// comes back; without a fresh gyro sentence nothing is sent (a stale heading is never
/// repeated). `gyrofix status` asks it what it is doing.
///
/// Normally run by systemd (`systemctl start gyrofix`; logs: `journalctl -u gyrofix`).
/// SIGTERM saves the state and exits; SIGHUP reopens the raw logs. `RUST_LOG=debug` for more.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The configuration file (TOML; check it with `gyrofix check-config FILE`).
    #[arg(long, short, default_value = "/etc/gyrofix/gyrofix.toml")]
    pub config: PathBuf,
}

pub fn run(args: Args) -> Result<(), String> {
    init_logging();
    crate::daemon::install_panic_hook();
    let cfg = Config::load(&args.config).map_err(|e| e.to_string())?;
    tracing::info!(config = %args.config.display(), version = env!("CARGO_PKG_VERSION"), "gyrofix starting");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("gyrofix")
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the runtime: {e}"))?;
    let r = rt.block_on(crate::daemon::run(cfg));
    // A task stuck on a blocked stdout must not hold the exit.
    rt.shutdown_timeout(Duration::from_millis(200));
    r
}

/// True when systemd connected stderr to the journal (`JOURNAL_STREAM` names its device:inode).
fn stderr_is_journal() -> bool {
    use std::os::fd::AsFd;
    use std::os::unix::fs::MetadataExt;
    let Some(js) = std::env::var_os("JOURNAL_STREAM") else {
        return false;
    };
    let js = js.to_string_lossy();
    let Some((dev, ino)) = js.split_once(':') else {
        return false;
    };
    let (Ok(dev), Ok(ino)) = (dev.parse::<u64>(), ino.parse::<u64>()) else {
        return false;
    };
    let Ok(fd) = std::io::stderr().as_fd().try_clone_to_owned() else {
        return false;
    };
    match std::fs::File::from(fd).metadata() {
        Ok(m) => m.dev() == dev && m.ino() == ino,
        Err(_) => false,
    }
}

/// Logging through tracing: journald (with structured fields) under systemd, stderr otherwise.
/// `RUST_LOG` takes a level or targets (`info`, `gyrofix=debug`); the default is `info`.
pub fn init_logging() {
    use tracing_subscriber::filter::{LevelFilter, Targets};
    use tracing_subscriber::prelude::*;
    let filter: Targets = std::env::var("RUST_LOG")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| Targets::new().with_default(LevelFilter::INFO));
    if stderr_is_journal() {
        if let Ok(j) = crate::daemon::journal::JournalLayer::new() {
            let _ = tracing_subscriber::registry()
                .with(j.with_filter(filter))
                .try_init();
            return;
        }
    }
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(ansi);
    let _ = tracing_subscriber::registry()
        .with(fmt.with_filter(filter))
        .try_init();
}
