//! `/metrics`: the snapshot in the Prometheus text exposition format (version 0.0.4), for the
//! ship's monitoring. Names are `gyrofix_*`; counters end in `_total`; see docs/web.md.

use crate::daemon::status::Snapshot;
use std::fmt::Write;

/// What the web server itself counts.
#[derive(Clone, Copy, Debug, Default)]
pub struct WebCounts {
    pub connections: usize,
    pub event_clients: usize,
    pub dropped_slow: u64,
    pub refused_full: u64,
    pub series_bytes: usize,
}

/// A label value, escaped as the format asks (backslash, double quote, line feed).
fn esc(v: &str) -> String {
    let mut o = String::with_capacity(v.len());
    for c in v.chars() {
        match c {
            '\\' => o.push_str("\\\\"),
            '"' => o.push_str("\\\""),
            '\n' => o.push_str("\\n"),
            _ => o.push(c),
        }
    }
    o
}

struct Out(String);

impl Out {
    fn head(&mut self, name: &str, kind: &str, help: &str) {
        let _ = writeln!(self.0, "# HELP {name} {help}");
        let _ = writeln!(self.0, "# TYPE {name} {kind}");
    }
    fn val(&mut self, name: &str, labels: &[(&str, &str)], v: f64) {
        self.0.push_str(name);
        if !labels.is_empty() {
            self.0.push('{');
            for (i, (k, l)) in labels.iter().enumerate() {
                if i > 0 {
                    self.0.push(',');
                }
                let _ = write!(self.0, "{k}=\"{}\"", esc(l));
            }
            self.0.push('}');
        }
        let _ = writeln!(self.0, " {v}");
    }
    fn one(&mut self, name: &str, kind: &str, help: &str, v: f64) {
        self.head(name, kind, help);
        self.val(name, &[], v);
    }
}

pub const SOURCES: [&str; 4] = ["gps", "estimator", "model", "none"];
pub const INPUT_STATES: [&str; 5] = ["starting", "open", "silent", "reconnecting", "ended"];

pub fn render(s: &Snapshot, age_s: f64, w: &WebCounts) -> String {
    let mut o = Out(String::with_capacity(8192));
    let b = |x: bool| if x { 1.0 } else { 0.0 };
    o.one(
        "gyrofix_up",
        "gauge",
        "1: the daemon answers (this page is served by it).",
        1.0,
    );
    o.one(
        "gyrofix_snapshot_age_seconds",
        "gauge",
        "Seconds since the engine task last published its status (every second when well).",
        age_s,
    );
    o.one(
        "gyrofix_uptime_seconds",
        "gauge",
        "Seconds since the daemon started.",
        s.uptime_s,
    );
    o.one(
        "gyrofix_emitting",
        "gauge",
        "1 while corrected headings go out (a fresh gyro sentence within stale_after).",
        b(s.emitting),
    );
    o.head(
        "gyrofix_source",
        "gauge",
        "1 for where the correction of the last gyro sentence came from.",
    );
    for src in SOURCES {
        o.val("gyrofix_source", &[("source", src)], b(s.source == src));
    }
    for (name, help, v) in [
        (
            "gyrofix_correction_degrees",
            "The correction applied (GPS - gyro), degrees.",
            s.correction,
        ),
        (
            "gyrofix_correction_uncertainty_degrees",
            "One-sigma uncertainty of the correction, degrees.",
            s.uncertainty,
        ),
        (
            "gyrofix_gps_age_seconds",
            "Seconds since the last good GPS attitude pair.",
            s.gps_age_s,
        ),
        (
            "gyrofix_lag_seconds",
            "Lag of the gyro behind the GPS in use, seconds (absent until estimated).",
            s.lag_s,
        ),
    ] {
        if let Some(v) = v {
            o.one(name, "gauge", help, v);
        }
    }
    o.head(
        "gyrofix_model_theta_degrees",
        "gauge",
        "The error model's correction at heading 0 (m) and 180 (i), degrees.",
    );
    for (p, v) in [("m", s.model.theta_m), ("i", s.model.theta_i)] {
        if let Some(v) = v {
            o.val(
                "gyrofix_model_theta_degrees",
                &[("theta", p), ("form", &s.model.form)],
                v,
            );
        }
    }
    o.head(
        "gyrofix_input_state",
        "gauge",
        "1 for each input line's state (open is good).",
    );
    for i in &s.inputs {
        for st in INPUT_STATES {
            o.val(
                "gyrofix_input_state",
                &[("input", &i.name), ("state", st)],
                b(i.state == st),
            );
        }
    }
    type Count = fn(&crate::daemon::status::InputSnapshot) -> u64;
    let inputs: [(&str, &str, Count); 4] = [
        (
            "gyrofix_input_lines_total",
            "Lines framed and handed to the engine.",
            |i| i.lines,
        ),
        ("gyrofix_input_bytes_total", "Bytes read.", |i| i.bytes),
        (
            "gyrofix_input_opens_total",
            "Times the line was opened.",
            |i| i.opens,
        ),
        (
            "gyrofix_input_garbage_bytes_total",
            "Bytes outside any sentence.",
            |i| i.garbage_bytes,
        ),
    ];
    for (name, help, f) in inputs {
        o.head(name, "counter", help);
        for i in &s.inputs {
            o.val(name, &[("input", &i.name)], f(i) as f64);
        }
    }
    o.head(
        "gyrofix_input_dropped_total",
        "counter",
        "Lines dropped before the engine, by why.",
    );
    for i in &s.inputs {
        for (why, v) in [
            ("overlong", i.overlong),
            ("bad_bytes", i.bad_bytes),
            ("partial", i.partial),
            ("queue_full", i.dropped),
        ] {
            o.val(
                "gyrofix_input_dropped_total",
                &[("input", &i.name), ("why", why)],
                v as f64,
            );
        }
    }
    o.head(
        "gyrofix_input_rejected_total",
        "counter",
        "Lines the engine rejected, by reason.",
    );
    for i in &s.inputs {
        for (r, v) in &i.rejected {
            o.val(
                "gyrofix_input_rejected_total",
                &[("input", &i.name), ("reason", r)],
                *v as f64,
            );
        }
    }
    o.head(
        "gyrofix_output_written_total",
        "counter",
        "Sentences written to each output.",
    );
    for x in &s.outputs {
        o.val(
            "gyrofix_output_written_total",
            &[("output", &x.name)],
            x.written as f64,
        );
    }
    o.head(
        "gyrofix_output_dropped_total",
        "counter",
        "Sentences dropped by each output, by why (queue_full, stale, line).",
    );
    for x in &s.outputs {
        for (why, v) in [
            ("queue_full", x.dropped_full),
            ("stale", x.dropped_stale),
            ("line", x.dropped_line),
        ] {
            o.val(
                "gyrofix_output_dropped_total",
                &[("output", &x.name), ("why", why)],
                v as f64,
            );
        }
    }
    o.head(
        "gyrofix_output_errors_total",
        "counter",
        "Write errors of each output.",
    );
    for x in &s.outputs {
        o.val(
            "gyrofix_output_errors_total",
            &[("output", &x.name)],
            x.errors as f64,
        );
    }
    o.head(
        "gyrofix_output_line_use_ratio",
        "gauge",
        "Share of a serial output's line used over the last minute.",
    );
    for x in &s.outputs {
        if let Some(u) = x.line_use {
            o.val("gyrofix_output_line_use_ratio", &[("output", &x.name)], u);
        }
    }
    let e = &s.engine;
    for (name, help, v) in [
        (
            "gyrofix_engine_gyro_lines_total",
            "Gyro lines the engine saw.",
            e.gyro_lines,
        ),
        (
            "gyrofix_engine_gyro_accepted_total",
            "Gyro sentences accepted.",
            e.gyro_accepted,
        ),
        (
            "gyrofix_engine_attitude_lines_total",
            "Attitude lines the engine saw.",
            e.attitude_lines,
        ),
        (
            "gyrofix_engine_attitude_records_total",
            "Attitude records parsed.",
            e.attitude_records,
        ),
        (
            "gyrofix_engine_pairs_total",
            "Gyro-GPS pairs made.",
            e.pairs,
        ),
        (
            "gyrofix_engine_accepted_total",
            "Pairs that passed every screen.",
            e.accepted,
        ),
        ("gyrofix_engine_ignored_total", "Pairs ignored.", e.ignored),
        (
            "gyrofix_engine_panics_total",
            "Engine panics caught (lines skipped).",
            s.engine_panics,
        ),
    ] {
        o.one(name, "counter", help, v as f64);
    }
    o.head(
        "gyrofix_engine_rejected_total",
        "counter",
        "Every rejection, by reason (the lines' own and the pairs').",
    );
    for (r, v) in &e.rejected {
        o.val("gyrofix_engine_rejected_total", &[("reason", r)], *v as f64);
    }
    if let Some(r) = &s.rawlog {
        o.one(
            "gyrofix_rawlog_written_total",
            "counter",
            "Raw-log lines written.",
            r.written as f64,
        );
        o.one(
            "gyrofix_rawlog_dropped_total",
            "counter",
            "Raw-log lines dropped.",
            r.dropped as f64,
        );
        if let Some(a) = r.available {
            o.one(
                "gyrofix_rawlog_disk_available_bytes",
                "gauge",
                "Bytes free on the log disk.",
                a as f64,
            );
        }
        if let Some(l) = r.left_s {
            o.one(
                "gyrofix_rawlog_disk_left_seconds",
                "gauge",
                "Seconds of logging left at the current rate.",
                l as f64,
            );
        }
    }
    o.one(
        "gyrofix_web_connections",
        "gauge",
        "Open connections to the web server.",
        w.connections as f64,
    );
    o.one(
        "gyrofix_web_event_clients",
        "gauge",
        "Live pages (server-sent event streams).",
        w.event_clients as f64,
    );
    o.one(
        "gyrofix_web_dropped_slow_total",
        "counter",
        "Event streams closed because the client fell behind.",
        w.dropped_slow as f64,
    );
    o.one(
        "gyrofix_web_refused_total",
        "counter",
        "Connections closed at once because the server was full.",
        w.refused_full as f64,
    );
    o.one(
        "gyrofix_web_series_bytes",
        "gauge",
        "Memory the plotted series holds (allocated at start).",
        w.series_bytes as f64,
    );
    o.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::status::{InputSnapshot, OutputSnapshot};

    #[test]
    fn every_sample_line_is_well_formed_and_labels_are_escaped() {
        let s = Snapshot {
            emitting: true,
            source: "gps".into(),
            correction: Some(1.5),
            inputs: vec![InputSnapshot {
                name: "gyro".into(),
                state: "open".into(),
                lines: 42,
                rejected: [("checksum".to_string(), 2)].into(),
                ..Default::default()
            }],
            outputs: vec![OutputSnapshot {
                name: "output[1] udp \"x\"".into(),
                ..Default::default()
            }],
            ..Default::default()
        };
        let t = render(&s, 0.4, &WebCounts::default());
        for want in [
            "gyrofix_emitting 1\n",
            "gyrofix_source{source=\"gps\"} 1\n",
            "gyrofix_source{source=\"model\"} 0\n",
            "gyrofix_correction_degrees 1.5\n",
            "gyrofix_input_state{input=\"gyro\",state=\"open\"} 1\n",
            "gyrofix_input_lines_total{input=\"gyro\"} 42\n",
            "gyrofix_input_rejected_total{input=\"gyro\",reason=\"checksum\"} 2\n",
            "gyrofix_output_written_total{output=\"output[1] udp \\\"x\\\"\"} 0\n",
        ] {
            assert!(t.contains(want), "{want:?} not in\n{t}");
        }
        // No gauge for what is not known.
        assert!(!t.contains("gyrofix_gps_age_seconds "));
        for l in t.lines().filter(|l| !l.starts_with('#')) {
            let (name, v) = l.rsplit_once(' ').unwrap();
            assert!(v.parse::<f64>().is_ok(), "{l}");
            assert!(name.starts_with("gyrofix_"), "{l}");
        }
    }
}
