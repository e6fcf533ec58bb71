//! The engine state across restarts: saved atomically every `state.interval` and at shutdown,
//! restored at start.
//!
//! Saving writes `<path>.tmp`, fsyncs it, renames it over `<path>` and fsyncs the directory, so
//! a crash or power cut at any moment leaves either the old or the new file, never half of one.
//! It runs on its own thread; the engine task hands it a snapshot without waiting (a slow disk
//! skips a save, and the next one carries the newer state anyway).
//!
//! Loading never fails the daemon: a missing file is a cold start; a file that does not parse,
//! or that the engine refuses (another version, another program's file, values out of range), is
//! reported and renamed aside to `<path>.bad-<UTC time>` so the next save does not destroy the
//! evidence; a state older than `state.max_age` (or from further in the future than that, after
//! the clock stepped) is reported and ignored.

use crate::engine::EngineState;
use crate::time::{iso_string, Micros};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, SyncSender};
use std::time::{Duration, Instant};
use tracing::{error, info, warn};

/// Reads the state file. `Ok(None)`: nothing to restore.
pub fn load(path: &Path, max_age: Duration, now: Micros) -> Option<EngineState> {
    let text = match std::fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            info!(path = %path.display(), "no saved state: cold start");
            return None;
        }
        Err(e) => {
            warn!(path = %path.display(), error = %e, "cannot read the saved state: cold start");
            return None;
        }
    };
    let parsed = std::str::from_utf8(&text)
        .map_err(|e| e.to_string())
        .and_then(|s| toml::from_str::<EngineState>(s).map_err(|e| e.to_string()));
    let state = match parsed {
        Ok(s) => s,
        Err(e) => {
            set_aside(path, now, &format!("does not parse: {}", e.trim()));
            return None;
        }
    };
    let age = now.saturating_sub(state.saved_at);
    if age.unsigned_abs() > max_age.as_micros() as u64 {
        warn!(
            path = %path.display(),
            saved_at = %iso_string(state.saved_at),
            age_h = age as f64 / 3.6e9,
            "saved state too old (or from the future): not restored"
        );
        return None;
    }
    Some(state)
}

/// Renames a bad state file to `<path>.bad-<time>` and says why.
pub fn set_aside(path: &Path, now: Micros, why: &str) {
    let stamp: String = iso_string(now)
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .collect();
    let mut aside = path.as_os_str().to_owned();
    aside.push(format!(".bad-{stamp}"));
    let aside = PathBuf::from(aside);
    match std::fs::rename(path, &aside) {
        Ok(()) => {
            error!(path = %path.display(), moved_to = %aside.display(), why, "saved state is bad: set aside, cold start")
        }
        Err(e) => {
            error!(path = %path.display(), why, error = %e, "saved state is bad and cannot be set aside: cold start")
        }
    }
}

/// Writes `bytes` to `path` atomically and durably.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)?;
    std::fs::File::open(&dir)?.sync_all()
}

enum Msg {
    Save(Box<EngineState>),
    SaveAndStop(Box<EngineState>, SyncSender<()>),
}

/// The engine task's handle on the state writer thread.
#[derive(Clone)]
pub struct StateWriter {
    tx: SyncSender<Msg>,
    path: PathBuf,
}

impl StateWriter {
    pub fn start(path: PathBuf) -> StateWriter {
        let (tx, rx) = mpsc::sync_channel::<Msg>(2);
        let file = path.clone();
        std::thread::Builder::new()
            .name("gyrofix-state".into())
            .spawn(move || {
                let mut failing: Option<Instant> = None;
                while let Ok(m) = rx.recv() {
                    let (s, ack) = match m {
                        Msg::Save(s) => (s, None),
                        Msg::SaveAndStop(s, a) => (s, Some(a)),
                    };
                    let r = toml::to_string(&*s)
                        .map_err(|e| std::io::Error::other(e.to_string()))
                        .and_then(|t| write_atomic(&path, t.as_bytes()));
                    let written = r.is_ok();
                    match r {
                        Ok(()) => {
                            if failing.take().is_some() {
                                info!(path = %path.display(), "state saved again");
                            }
                        }
                        Err(e) => {
                            let report = match failing {
                                None => true,
                                Some(t) => t.elapsed() >= Duration::from_secs(600),
                            };
                            if report {
                                error!(path = %path.display(), error = %e, "cannot save the state");
                                failing = Some(Instant::now());
                            }
                        }
                    }
                    if let Some(a) = ack {
                        // Acknowledged only once on disk: the stop says where it was saved.
                        if written {
                            let _ = a.send(());
                        }
                        return;
                    }
                }
            })
            .expect("cannot spawn the state thread");
        StateWriter { tx, path: file }
    }

    /// The state file it writes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Offers a snapshot; skipped if the writer is still busy with earlier ones.
    pub fn offer(&self, s: EngineState) {
        let _ = self.tx.try_send(Msg::Save(Box::new(s)));
    }

    /// Saves a last snapshot and waits (at most `deadline` of real time) until it is on disk;
    /// false if it was not (in time, or at all: the write failed).
    /// The save starts at once, not when the result is awaited: several writers stopped one
    /// after another then share one deadline.
    pub fn save_and_stop(
        &self,
        s: EngineState,
        deadline: Duration,
    ) -> impl std::future::Future<Output = bool> {
        let tx = self.tx.clone();
        let saving = tokio::task::spawn_blocking(move || {
            super::send_and_wait(&tx, |ack| Msg::SaveAndStop(Box::new(s), ack), deadline)
        });
        async move { saving.await.unwrap_or(false) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gyrofix-state-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn atomic_write_replaces_the_file_and_leaves_no_tmp() {
        let d = scratch("atomic");
        let p = d.join("sub/state.toml");
        write_atomic(&p, b"a = 1\n").unwrap();
        write_atomic(&p, b"a = 2\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "a = 2\n");
        assert!(!d.join("sub/state.toml.tmp").exists());
        std::fs::remove_dir_all(d).unwrap();
    }

    /// `saved_at` is written as ISO 8601 UTC, and a file of the previous version, with integer
    /// microseconds, still loads.
    #[test]
    fn saved_at_is_iso_and_old_files_with_microseconds_still_load() {
        let d = scratch("iso");
        let p = d.join("state.toml");
        let cfg = crate::config::Config::default();
        let now = 1_800_000_000_123_456;
        let state = crate::engine::Engine::new(&cfg.engine_params()).state(now);
        let text = toml::to_string(&state).unwrap();
        assert!(
            text.contains("saved_at = \"2027-01-15T08:00:00.123456Z\"\n"),
            "{text}"
        );
        write_atomic(&p, text.as_bytes()).unwrap();
        let back = load(&p, Duration::from_secs(60), now).expect("loads");
        assert_eq!(back, state);
        // As the previous version wrote it.
        let old = text.replace(
            "saved_at = \"2027-01-15T08:00:00.123456Z\"",
            "saved_at = 1800000000123456",
        );
        assert_ne!(old, text);
        write_atomic(&p, old.as_bytes()).unwrap();
        let back = load(&p, Duration::from_secs(60), now).expect("an old file loads");
        assert_eq!(back, state);
        std::fs::remove_dir_all(d).unwrap();
    }

    #[test]
    fn a_foreign_file_is_set_aside_and_a_missing_one_is_a_cold_start() {
        let d = scratch("foreign");
        let p = d.join("state.toml");
        assert!(load(&p, Duration::from_secs(60), 0).is_none());
        std::fs::write(&p, "[package]\nname = \"not ours\"\n").unwrap();
        assert!(load(&p, Duration::from_secs(60), 1_800_000_000_000_000).is_none());
        assert!(!p.exists());
        let aside: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .filter_map(|e| e.ok())
            .collect();
        assert_eq!(aside.len(), 1);
        assert!(aside[0]
            .file_name()
            .to_string_lossy()
            .starts_with("state.toml.bad-20270115T"));
        std::fs::remove_dir_all(d).unwrap();
    }
}
