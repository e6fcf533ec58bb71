//! The places the daemon writes: `[log] dir` (the raw lines), the directory of `[state] path`
//! and that of `[status] socket`. Each is checked by trying, as the user check-config runs as:
//! permissions, read-only mounts, /proc and paths under a regular file all show in the attempt,
//! which reading mode bits would not.
//!
//! A directory that does not exist yet is not created. The daemon creates the log and state
//! directories itself, as the user it runs as; one made here by root would belong to root, and
//! the service (user gyrofix) could then not write in it. Instead the nearest directory that does
//! exist must take a new directory: a probe directory is made in it and removed at once. An
//! existing directory must take a new file: a probe file is written in it and removed. Nothing
//! is left behind either way.

use super::ports::what_is;
use crate::config::Config;
use crate::daemon::Finding;
use std::io::{ErrorKind, Write as _};
use std::os::unix::fs::MetadataExt as _;
use std::path::{Path, PathBuf};

/// The user systemd/gyrofix.service runs the daemon as (`User=`).
const SERVICE_USER: &str = "gyrofix";
const SERVICE_UNIT: &str = "systemd/gyrofix.service";
/// systemd's `RuntimeDirectory=gyrofix` makes this at each start and removes it at each stop, so
/// that it is missing while the service is stopped says nothing.
const RUNTIME_DIR: &str = "/run/gyrofix";
/// What the unit lets the service write (`LogsDirectory=`, `StateDirectory=`,
/// `RuntimeDirectory=`): under `ProtectSystem=strict` everything else is read-only to it, however
/// writable it is to whoever runs check-config.
const SERVICE_WRITES: [&str; 3] = ["/var/log/gyrofix", "/var/lib/gyrofix", RUNTIME_DIR];

pub(super) fn check(cfg: &Config) -> Vec<Finding> {
    let me = User::current();
    let mut out = Vec::new();
    // An existing log.dir that is not a directory is the daemon's preflight's finding already.
    if cfg.log.dir.is_dir() || !cfg.log.dir.exists() {
        let accepted = "the raw logs need a directory the daemon can create or write in \
                        (the service's own is /var/log/gyrofix, from LogsDirectory=)";
        out.extend(place("log.dir", &cfg.log.dir, None, true, accepted, &me));
    }
    // A state path that is a directory is the preflight's finding too.
    if !cfg.state.path.is_dir() {
        let dir = parent(&cfg.state.path);
        let accepted = "the state file needs a directory the daemon can create or write in \
                        (the service's own is /var/lib/gyrofix, from StateDirectory=)";
        out.extend(place(
            "state.path",
            &dir,
            Some(&cfg.state.path),
            true,
            accepted,
            &me,
        ));
    }
    if !cfg.status.socket.as_os_str().is_empty() {
        let dir = parent(&cfg.status.socket);
        let accepted = "the socket needs an existing directory the daemon can write in \
                        (the service's own is /run/gyrofix, from RuntimeDirectory=), \
                        or socket = \"\" for none";
        if dir != Path::new(RUNTIME_DIR) || dir.exists() {
            out.extend(place(
                "status.socket",
                &dir,
                Some(&cfg.status.socket),
                false,
                accepted,
                &me,
            ));
        }
    }
    out
}

/// The directory a file is in (`.` for a bare name, as the daemon opens it).
fn parent(p: &Path) -> PathBuf {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// What is wrong with a place, and whether it is a matter of who asks.
struct Problem {
    what: String,
    /// Permission denied: another user (the service's) might be allowed.
    permission: bool,
}

/// The finding for `dir` (the daemon creates it when `creates`), the directory of `file` when
/// the key names a file in it, if it cannot be used.
fn place(
    key: &str,
    dir: &Path,
    file: Option<&Path>,
    creates: bool,
    accepted: &str,
    me: &User,
) -> Option<Finding> {
    let Err(mut p) = usable(dir, creates) else {
        return outside_the_unit(key, dir);
    };
    if let Some(f) = file {
        p.what = format!("{}: {}", f.display(), p.what);
    }
    // A permission refused to someone who is neither root nor the service's user says nothing
    // about the service: a warning, with how to know. Anything else (no such directory, a
    // regular file on the way, /proc, a read-only mount, or root or gyrofix refused) stops the
    // daemon's user as well.
    let refused = !p.permission || me.root || me.name == SERVICE_USER;
    let message = if refused {
        format!("{}: {accepted} ({})", p.what, me.checked_as())
    } else {
        format!(
            "{}: {accepted} (checked as {}; the service runs as {SERVICE_USER} \
             ({SERVICE_UNIT}), which may be allowed: to know, check as root or as \
             {SERVICE_USER}, with sudo -u {SERVICE_USER} gyrofix check-config FILE)",
            p.what, me.name
        )
    };
    Some(Finding {
        key: key.into(),
        refused,
        message,
    })
}

/// A place usable here but read-only to the service as the unit ships, said as a warning: a
/// drop-in may add it (`ReadWritePaths=`), which check-config cannot see. /tmp is the service's
/// own (`PrivateTmp=yes`), emptied when it stops.
fn outside_the_unit(key: &str, dir: &Path) -> Option<Finding> {
    if SERVICE_WRITES.iter().any(|w| dir.starts_with(w)) {
        return None;
    }
    let d = dir.display();
    let tmp = if dir.starts_with("/tmp") || dir.starts_with("/var/tmp") {
        " (and its /tmp and /var/tmp are its own, PrivateTmp=yes, emptied when it stops)"
    } else {
        ""
    };
    Some(Finding {
        key: key.into(),
        refused: false,
        message: format!(
            "{d} is outside what the service may write: {SERVICE_UNIT} has ProtectSystem=strict \
             and writes only {}{tmp}; for {d}, add ReadWritePaths={d} in a drop-in \
             (systemctl edit gyrofix)",
            SERVICE_WRITES.join(", ")
        ),
    })
}

/// Whether `dir` can be written in (made first, when `creates` and it is missing), by trying.
fn usable(dir: &Path, creates: bool) -> Result<(), Problem> {
    let d = dir.display();
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => probe_file(dir).map_err(|e| Problem {
            what: format!("{d} cannot be written in ({e})"),
            permission: e.kind() == ErrorKind::PermissionDenied,
        }),
        Ok(m) => Err(Problem {
            what: format!("{d} is {}, not a directory", what_is(&m.file_type())),
            permission: false,
        }),
        Err(e) if e.kind() == ErrorKind::PermissionDenied => Err(Problem {
            what: format!("{d} cannot be reached ({e})"),
            permission: true,
        }),
        Err(_) if !creates => Err(Problem {
            what: format!(
                "{d} does not exist, and the daemon does not create it (without it \
                 `gyrofix status` has no one to ask)"
            ),
            permission: false,
        }),
        Err(_) => {
            // Nearest existing ancestor; a regular file on the way fails as ENOTDIR, so its
            // metadata is that of a file.
            let mut up = dir.parent();
            let (anc, m) = loop {
                let a = match up {
                    Some(a) if !a.as_os_str().is_empty() => a,
                    _ => Path::new("."),
                };
                match std::fs::metadata(a) {
                    Ok(m) => break (a, m),
                    Err(e) if e.kind() == ErrorKind::PermissionDenied => {
                        return Err(Problem {
                            what: format!(
                                "{d} cannot be created: {} cannot be reached ({e})",
                                a.display()
                            ),
                            permission: true,
                        })
                    }
                    Err(_) if a == Path::new(".") || a == Path::new("/") => {
                        return Err(Problem {
                            what: format!("{d} cannot be created: no directory above it exists"),
                            permission: false,
                        })
                    }
                    Err(_) => up = a.parent(),
                }
            };
            if !m.is_dir() {
                return Err(Problem {
                    what: format!(
                        "{d} cannot be created: {} is {}, not a directory",
                        anc.display(),
                        what_is(&m.file_type())
                    ),
                    permission: false,
                });
            }
            probe_dir(anc).map_err(|e| Problem {
                what: format!(
                    "{d} cannot be created: {} does not take a new directory ({e})",
                    anc.display()
                ),
                permission: e.kind() == ErrorKind::PermissionDenied,
            })
        }
    }
}

/// A name no one else uses, in `dir`.
fn probe_name(dir: &Path) -> PathBuf {
    dir.join(format!(".gyrofix-check-config-{}", std::process::id()))
}

/// Writes a file in `dir` and removes it.
fn probe_file(dir: &Path) -> std::io::Result<()> {
    let p = probe_name(dir);
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&p)
        .and_then(|mut f| f.write_all(b"gyrofix check-config\n"));
    // Removed even when the write failed (a full disk): the open made it.
    let removed = std::fs::remove_file(&p);
    written?;
    removed
}

/// Makes a directory in `dir` and removes it.
fn probe_dir(dir: &Path) -> std::io::Result<()> {
    let p = probe_name(dir);
    std::fs::create_dir(&p)?;
    std::fs::remove_dir(&p)
}

/// Who check-config runs as.
struct User {
    name: String,
    root: bool,
}

impl User {
    /// The effective user, by /proc/self's owner (std has no geteuid; nix's needs a feature the
    /// crate does not build), named from /etc/passwd.
    fn current() -> User {
        let Ok(uid) = std::fs::metadata("/proc/self").map(|m| m.uid()) else {
            return User {
                name: "this user".into(),
                root: false,
            };
        };
        let name = std::fs::read_to_string("/etc/passwd")
            .ok()
            .and_then(|t| {
                t.lines().find_map(|l| {
                    let mut f = l.split(':');
                    let name = f.next()?;
                    (f.nth(1)?.parse::<u32>().ok()? == uid).then(|| name.to_string())
                })
            })
            .unwrap_or_else(|| format!("uid {uid}"));
        User {
            name,
            root: uid == 0,
        }
    }

    /// Under whom this was checked, and whom `run` needs it for.
    fn checked_as(&self) -> String {
        if self.name == SERVICE_USER {
            format!("checked as {SERVICE_USER}, the user the service runs as ({SERVICE_UNIT})")
        } else {
            format!(
                "checked as {}; the service runs as {SERVICE_USER} ({SERVICE_UNIT}): it needs \
                 to write there too",
                self.name
            )
        }
    }
}
