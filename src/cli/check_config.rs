//! `gyrofix check-config`: validate a configuration file and say what is wrong, where.

use crate::config::{find_key_line, Config};
use std::path::PathBuf;

mod places;
mod ports;
mod sources;

/// Validate a configuration file before the daemon reads it.
///
/// Prints `FILE: ok (...)` with a summary, or `FILE:LINE: key `KEY`: what is wrong` and exits 1.
/// Unknown keys are errors, and so is anything `gyrofix run` would refuse to start with (no
/// `[gyro] port`, a `required` port that does not exist, a port that is a regular file) or could
/// not write in (a `[log] dir`, state directory or status socket directory that cannot be
/// created or written); what it would start with and warn about (no attitude port, no output, a
/// port not there yet) is printed as a warning. The places are checked by trying (a probe file
/// or directory, removed at once), as the user running check-config: the service runs as user
/// gyrofix, so check as root or as gyrofix. The daemon reads /etc/gyrofix/gyrofix.toml; after an edit, check it,
/// then `systemctl restart gyrofix`.
#[derive(clap::Args, Debug)]
pub struct CheckConfigArgs {
    /// The TOML file to check.
    pub file: PathBuf,
}

pub fn run(args: &CheckConfigArgs) -> Result<(), String> {
    // Read once: the text is parsed, and the findings' lines are looked up in it.
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| format!("{}: cannot read: {e}", args.file.display()))?;
    let cfg = Config::parse(&text, &args.file).map_err(|e| e.to_string())?;
    let mut findings = crate::daemon::preflight(&cfg);
    findings.extend(ports::outputs(&cfg));
    findings.extend(places::check(&cfg));
    findings.extend(sources::bind(&cfg));
    let at = |key: &str| {
        let line = ports::array_key_line(&text, key)
            .or_else(|| find_key_line(&text, key))
            .map_or(String::new(), |l| format!(":{l}"));
        format!("{}{line}: key `{key}`", args.file.display())
    };
    let mut refused = Vec::new();
    for f in &findings {
        if f.refused {
            refused.push(format!("{}: {}", at(&f.key), f.message));
        } else {
            say!("{}: warning: {}", at(&f.key), f.message);
        }
    }
    if !refused.is_empty() {
        return Err(refused.join("\n"));
    }
    let ok = format!(
        "{}: ok ({} output{}, step {}, model {}, attitude format {}{})\n",
        args.file.display(),
        cfg.output.len(),
        if cfg.output.len() == 1 { "" } else { "s" },
        cfg.correction.step,
        cfg.correction.model,
        cfg.attitude[0].format,
        units(&cfg)
    );
    super::print(ok.as_bytes())
}

/// The gyros and receivers by name, in priority order, when there are several of either (a
/// file with one of each reads as it always has).
fn units(cfg: &Config) -> String {
    let mut out = String::new();
    if cfg.gyro.len() > 1 {
        let names: Vec<&str> = cfg.gyro.iter().map(|g| g.name.as_str()).collect();
        out += &format!("; gyros {}", names.join(", "));
    }
    if cfg.attitude.len() > 1 {
        let names: Vec<String> = (cfg.attitude.iter())
            .map(|a| format!("{} ({})", a.name, a.format))
            .collect();
        out += &format!("; attitude receivers {}", names.join(", "));
    }
    out
}
