//! `gyrofix status`: asks the running daemon over its status socket and prints what it does.

use crate::config::Config;
use crate::daemon::status::{query, InputSnapshot, OutputSnapshot, Snapshot};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Ask the running daemon what it is doing, at a glance.
///
/// Shows the source of the correction in use (gps, estimator, model or none), the correction and
/// its uncertainty, the age of the last good GPS record, each input line's state (open, silent,
/// reconnecting) with the lines read and rejected by reason, each output's state (open, not
/// open and retrying, blocked) with what it dropped, the error model (form, Θm, Θi, when last
/// fitted), the lag, and the attitude receiver's own latency from its time tags (which assumes
/// the PC's clock is disciplined by NTP or PTP; one that says the clock is off is not used). What is not known yet reads as such (`none yet`, `unknown`), and a
/// heading going out uncorrected (`startup = "pass-through"`) says `emitting UNCORRECTED`.
///
/// The daemon answers on a Unix socket (`[status] socket` in the configuration, default
/// /run/gyrofix/status.sock), readable by root and the gyrofix group only: run it with sudo or
/// as a member of that group. Exits 1 when no daemon answers.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// Print the daemon's snapshot as one line of JSON (for scripts) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// The status socket (default: `[status] socket` of --config).
    #[arg(long, value_name = "PATH")]
    pub socket: Option<PathBuf>,
    /// The daemon's configuration, read for its socket path only (default:
    /// /etc/gyrofix/gyrofix.toml if it exists, else the built-in /run/gyrofix/status.sock).
    #[arg(long, short, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

/// The configuration the daemon reads when none is named.
const DEFAULT_CONFIG: &str = "/etc/gyrofix/gyrofix.toml";

/// How long the daemon has to answer. It answers from its latest snapshot at once, so waiting
/// longer would only hide a hung daemon, or a socket that is not gyrofix's.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(3);

/// Bytes of an answer that is not a snapshot quoted in the error: enough to recognise what
/// answered, never a screenful.
const QUOTE: usize = 200;

fn socket_path(args: &StatusArgs) -> Result<PathBuf, String> {
    if let Some(s) = &args.socket {
        return Ok(s.clone());
    }
    // A file named with --config must be there (a typo must not quietly ask another daemon);
    // the default one may be missing, as on a machine where the package is not installed.
    let (file, cfg) = match &args.config {
        Some(p) => (p.clone(), Config::load(p).map_err(|e| e.to_string())?),
        None if Path::new(DEFAULT_CONFIG).exists() => (
            PathBuf::from(DEFAULT_CONFIG),
            Config::load(Path::new(DEFAULT_CONFIG)).map_err(|e| e.to_string())?,
        ),
        None => (PathBuf::from(DEFAULT_CONFIG), Config::default()),
    };
    if cfg.status.socket.as_os_str().is_empty() {
        return Err(format!(
            "{}: [status] socket is \"\": the daemon has no status socket",
            file.display()
        ));
    }
    Ok(cfg.status.socket)
}

pub fn run(args: &StatusArgs) -> Result<(), String> {
    let path = socket_path(args)?;
    let answer = query(&path, ANSWER_TIMEOUT).map_err(|e| {
        let hint = match e.kind() {
            std::io::ErrorKind::NotFound | std::io::ErrorKind::ConnectionRefused => {
                " (is the daemon running? `systemctl status gyrofix`)"
            }
            std::io::ErrorKind::PermissionDenied => {
                " (run as root or as a member of the gyrofix group)"
            }
            std::io::ErrorKind::TimedOut => {
                return format!(
                    "{}: the daemon did not answer within {} s (is it hung? `systemctl status gyrofix`)",
                    path.display(),
                    ANSWER_TIMEOUT.as_secs()
                );
            }
            _ => "",
        };
        format!("{}: {e}{hint}", path.display())
    })?;
    let (text, value) = parse_answer(&path, &answer)?;
    if args.json {
        return super::print(format!("{text}\n").as_bytes());
    }
    let snap: Snapshot =
        serde_json::from_value(value).map_err(|e| not_ours(&path, &answer, &e.to_string()))?;
    super::print(render(&snap).as_bytes())
}

/// The answer as its JSON text and value. The daemon answers one JSON object; one with an
/// `error` is its refusal. Anything else did not come from gyrofix, and --json must not pass
/// it on to a script as if it had.
fn parse_answer(path: &Path, answer: &[u8]) -> Result<(String, serde_json::Value), String> {
    if answer.is_empty() {
        return Err(format!(
            "{}: closed without an answer (not a gyrofix status socket?)",
            path.display()
        ));
    }
    let text = std::str::from_utf8(answer)
        .map_err(|e| not_ours(path, answer, &e.to_string()))?
        .trim_end();
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| not_ours(path, answer, &e.to_string()))?;
    if !value.is_object() {
        return Err(not_ours(path, answer, "not a JSON object"));
    }
    if let Some(e) = value.get("error").and_then(|e| e.as_str()) {
        return Err(format!(
            "{}: the daemon refused the request: {e}",
            path.display()
        ));
    }
    Ok((text.to_string(), value))
}

/// The error for an answer that is not a snapshot: why, and its first [`QUOTE`] bytes, escaped
/// so that the message stays one line whatever the bytes are.
fn not_ours(path: &Path, answer: &[u8], why: &str) -> String {
    let head = String::from_utf8_lossy(&answer[..answer.len().min(QUOTE)]);
    let of = if answer.len() > QUOTE {
        format!(" (the first {QUOTE} of {} bytes)", answer.len())
    } else {
        String::new()
    };
    format!(
        "{}: not a gyrofix status answer ({why}): {head:?}{of}",
        path.display()
    )
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "-".to_string(), f)
}

fn reasons(m: &BTreeMap<String, u64>) -> String {
    if m.is_empty() {
        return "0".into();
    }
    let total: u64 = m.values().sum();
    let list: Vec<String> = m.iter().map(|(k, v)| format!("{k} {v}")).collect();
    format!("{total} ({})", list.join(", "))
}

pub fn duration(s: f64) -> String {
    let s = s.max(0.0);
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 172_800.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.1} days", s / 86400.0)
    }
}

/// The head of the table, label and text, in the order `gyrofix status` prints them: the
/// source, the correction, the GPS, the model and the lag. The web page (src/web) shows the same.
pub fn fields(s: &Snapshot) -> Vec<(&'static str, String)> {
    let source = format!(
        "{}{}",
        s.source,
        if s.emitting && s.uncorrected {
            ", emitting UNCORRECTED (pass-through)"
        } else if s.emitting && s.source == "backup" {
            ", emitting the GPS heading: no gyro is healthy"
        } else if s.emitting {
            ", emitting"
        } else {
            ", NOT emitting (no fresh gyro heading)"
        }
    );
    let correction = match s.correction {
        Some(c) => format!("{c:+.3}° ± {}", opt(s.uncertainty, |u| format!("{u:.3}°"))),
        // An uncertainty without a correction would read as one of 0°.
        None => "none yet".to_string(),
    };
    let gps = match s.gps_age_s {
        Some(a) => format!("last good attitude record {} ago", duration(a)),
        None => "no good attitude record yet".to_string(),
    };
    let model = if s.model.theta_m.is_none() && s.model.theta_i.is_none() {
        "none yet".to_string()
    } else {
        let known =
            |v: Option<f64>| v.map_or_else(|| "unknown".to_string(), |v| format!("{v:+.2}°"));
        format!(
            "{}  Θm {}  Θi {}  fitted {}",
            s.model.form,
            known(s.model.theta_m),
            known(s.model.theta_i),
            s.model.fitted_at.as_deref().unwrap_or("not in this run")
        )
    };
    let lag = match s.lag_s {
        Some(l) => format!("{l:.3} s"),
        None => "unknown (not estimated yet)".to_string(),
    };
    let mut v = vec![
        ("source", source),
        ("correction", correction),
        ("GPS", gps),
        ("model", model),
        ("lag", lag),
        ("latency", latency(s)),
        ("lead", lead(s)),
    ];
    if s.gyros.len() > 1 {
        let following = match &s.following {
            Some(g) => format!(
                "{g}; {} switch{} since the start{}",
                s.switches,
                if s.switches == 1 { "" } else { "es" },
                s.last_switch
                    .as_deref()
                    .map_or(String::new(), |l| format!(", the last {l}"))
            ),
            None => "no gyro heard yet".to_string(),
        };
        v.push(("following", following));
    }
    v
}

/// The attitude receiver's own latency, in words: the figure says what it assumes (the PC's
/// clock disciplined), a warning says plainly that the clock looks off and nothing is used.
fn latency(s: &Snapshot) -> String {
    if let Some(w) = &s.clock_warning {
        return format!("NOT USED: {w}");
    }
    let from = match s.attitude_latency_from.as_deref() {
        Some("records") => "the attitude records' own time tags",
        Some("navigation") => "the GGA/RMC/ZDA/GST time tags on the attitude line",
        _ => "their time tags",
    };
    match s.attitude_latency_s {
        Some(l) => format!(
            "{l:.3} s: the attitude line arrives that long after {from} (assumes the PC's \
             clock is disciplined by NTP or PTP)"
        ),
        None => "unknown (no time tags on the attitude line yet)".to_string(),
    }
}

/// The lead in words: on or off and why, and what it does against the GPS.
fn lead(s: &Snapshot) -> String {
    let l = &s.lead;
    let behind = l
        .behind_real_time_s
        .map_or("unknown".to_string(), |b| format!("{b:.3} s"));
    let state = match (l.mode.as_str(), l.on) {
        ("off", _) => "off (lead = \"off\")".to_string(),
        (_, true) => {
            format!("ON: the heading carried forward by the gyro's {behind} behind real time")
        }
        ("auto", false) => format!(
            "off: the gyro is {behind} behind real time, and a lead has not yet been seen to help"
        ),
        (_, false) => "not yet (learning the gyro's own motion)".to_string(),
    };
    match (l.rms_with_deg, l.rms_without_deg) {
        (Some(w), Some(wo)) => format!(
            "{state}; against the GPS at the same instant {w:.3}° RMS with it, {wo:.3}° without"
        ),
        _ => state,
    }
}

/// One line per gyro and per attitude receiver, without their indent: each gyro's health and
/// its own correction, each receiver's state and offset from the primary. Empty with one of
/// each (the lines above say it all).
pub fn unit_lines(s: &Snapshot) -> Vec<String> {
    let mut out = Vec::new();
    if s.gyros.len() < 2 && s.receivers.len() < 2 {
        return out;
    }
    for g in &s.gyros {
        out.push(format!(
            "gyro {:<10} {}{}, correction {} from {} via {}",
            g.name,
            if g.healthy { "healthy" } else { "NOT healthy" },
            if g.followed { ", followed" } else { "" },
            g.correction.map_or("none yet".into(), |c| format!(
                "{c:+.3}° ± {}",
                opt(g.uncertainty, |u| format!("{u:.3}°"))
            )),
            g.source,
            g.receiver
        ));
    }
    for (i, r) in s.receivers.iter().enumerate() {
        let offset = match (i, r.offset_deg) {
            (0, _) => "the primary".to_string(),
            (_, Some(o)) => format!("{o:+.3}° from the primary"),
            (_, None) => "offset from the primary not known yet".to_string(),
        };
        let latency = match (r.latency_s, r.clock_off) {
            (_, true) => ", latency NOT USED (the PC's clock looks off)".to_string(),
            (Some(l), false) => format!(", latency {l:.3} s"),
            (None, false) => String::new(),
        };
        out.push(format!(
            "attitude {:<6} {}{}, {offset}{latency}",
            r.name,
            if r.good { "good" } else { "NOT good" },
            if r.in_use { ", in use" } else { "" },
        ));
    }
    out
}

/// One input's two lines of the table, without their indent: its state and port, then its
/// counts.
pub fn input_lines(i: &InputSnapshot) -> [String; 2] {
    // A network input's own drops, only where there are any (a serial line has none).
    let mut net = String::new();
    for (what, n) in [
        ("not allowed", i.not_allowed),
        ("oversize", i.oversize),
        ("bad tag block", i.bad_tag),
        ("over rate cap", i.over_rate),
    ] {
        if n > 0 {
            net += &format!(", {what} {n}");
        }
    }
    [
        format!("{:<9}  {:<12}  {}", i.name, i.state, i.port),
        format!(
            "{:<9}  lines {}, rejected {}; dropped: garbage {} B, overlong {}, bad bytes {}, partial {}, queue full {}{net}; opened {}×",
            "",
            i.lines,
            reasons(&i.rejected),
            i.garbage_bytes,
            i.overlong,
            i.bad_bytes,
            i.partial,
            i.dropped,
            i.opens
        ),
    ]
}

/// One output's line of the table, without its indent.
pub fn output_line(x: &OutputSnapshot) -> String {
    // The line's figures only where there is a serial line to speak of: not for UDP or
    // stdout, nor in a serial output's first minute with nothing dropped.
    let slow = if x.line_use.is_some() || x.dropped_line > 0 {
        format!(" + {} (line too slow)", x.dropped_line)
    } else {
        String::new()
    };
    let line = x
        .line_use
        .map(|u| format!("; line {:.0} % used", u * 100.0))
        .unwrap_or_default();
    // The state first, as the inputs' (an older daemon's answer has none).
    let state = match crate::daemon::output::OutputState::named(&x.state) {
        Some(st) => st.words(),
        None if x.state.is_empty() => "?",
        None => x.state.as_str(),
    };
    format!(
        "{state:<18}  {}: written {}, dropped {} (queue full) + {} (stale){slow}, errors {}{line}",
        x.name, x.written, x.dropped_full, x.dropped_stale, x.errors
    )
}

/// The snapshot as the table `gyrofix status` prints.
pub fn render(s: &Snapshot) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "gyrofix {}, up {}, at {}",
        s.version,
        duration(s.uptime_s),
        s.at
    );
    for (label, text) in fields(s) {
        let _ = writeln!(o, "{label:<12} {text}");
    }
    let units = unit_lines(s);
    if !units.is_empty() {
        let _ = writeln!(o, "sensors");
        for l in units {
            let _ = writeln!(o, "  {l}");
        }
    }
    let _ = writeln!(o, "inputs");
    for i in &s.inputs {
        for l in input_lines(i) {
            let _ = writeln!(o, "  {l}");
        }
    }
    let _ = writeln!(o, "outputs");
    if s.outputs.is_empty() {
        let _ = writeln!(o, "  (none configured)");
    }
    for x in &s.outputs {
        let _ = writeln!(o, "  {}", output_line(x));
    }
    let e = &s.engine;
    let _ = writeln!(
        o,
        "engine       gyro {} accepted of {}; attitude {} records of {} lines; pairs {}, accepted {}, ignored {}",
        e.gyro_accepted, e.gyro_lines, e.attitude_records, e.attitude_lines, e.pairs, e.accepted, e.ignored
    );
    let _ = writeln!(o, "  rejected   {}", reasons(&e.rejected));
    if let Some(r) = &s.rawlog {
        let _ = write!(
            o,
            "raw logs     written {}, dropped {}",
            r.written, r.dropped
        );
        if let Some(a) = r.available {
            let _ = write!(o, "; disk {} free", crate::daemon::disk_space::size(a));
            if let Some(l) = r.left_s {
                let left = crate::daemon::disk_space::days(Duration::from_secs(l));
                let _ = write!(o, ", about {left} at the current rate");
            }
        }
        o.push('\n');
    }
    if s.engine_panics > 0 {
        let _ = writeln!(
            o,
            "engine panics {} (lines skipped; see the journal)",
            s.engine_panics
        );
    }
    o
}

#[cfg(test)]
#[path = "status_tests.rs"]
mod tests;
