//! What the page shows of one snapshot: a verdict on the heading going to the ADCP, and the
//! lines of `gyrofix status` in its own words (the same functions make both, see
//! [`crate::cli::status`]). Built once per snapshot by the feed task and sent to every client.

use crate::cli::status::{duration, fields, input_lines, output_line};
use crate::daemon::status::Snapshot;
use serde::Serialize;

/// How good the heading going out is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Level {
    /// Corrected from the GPS, every line open.
    Good,
    /// Going out, but from the estimator or the model, or a line is not open.
    Degraded,
    /// Not going out, or the daemon has stopped publishing.
    Bad,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub level: Level,
    /// One line for the banner.
    pub text: String,
    /// Each reason, for the list under it.
    pub reasons: Vec<String>,
}

/// Snapshots older than this mean the engine task has stopped publishing (it does every second).
pub const STALLED_AFTER_S: f64 = 3.0;

/// The verdict on `s`, published `age_s` seconds ago.
pub fn verdict(s: &Snapshot, age_s: f64) -> Verdict {
    let mut bad = Vec::new();
    let mut degraded = Vec::new();
    if age_s > STALLED_AFTER_S {
        bad.push(format!(
            "the daemon has published no status for {}: stalled",
            duration(age_s)
        ));
    }
    if !s.emitting {
        bad.push("NOT emitting: no fresh gyro heading goes to the ADCP".to_string());
    }
    for i in &s.inputs {
        if i.state != "open" {
            let what = format!("{} line {}", i.name, i.state);
            if i.name == "gyro" {
                bad.push(what);
            } else {
                degraded.push(what);
            }
        }
    }
    match s.source.as_str() {
        "gps" => {}
        "none" => bad.push("no correction yet: the gyro's heading goes out as it is".into()),
        other => degraded.push(match s.gps_age_s {
            Some(a) => format!(
                "correction from the {other}: last good GPS attitude {} ago",
                duration(a)
            ),
            None => format!("correction from the {other}: no good GPS attitude yet"),
        }),
    }
    if s.clock_warning.is_some() {
        // The heading still goes out corrected, but the attitude's latency is not used: the
        // lead, and the gyro's lag behind real time shown, may be off by it.
        degraded.push(crate::engine::latency::CLOCK_LOOKS_OFF.into());
    }
    if s.engine_panics > 0 {
        degraded.push(format!(
            "engine panics {} (see the journal)",
            s.engine_panics
        ));
    }
    let (level, text) = if let Some(first) = bad.first() {
        (Level::Bad, format!("BAD: {first}"))
    } else if let Some(first) = degraded.first() {
        (Level::Degraded, format!("DEGRADED: {first}"))
    } else {
        (
            Level::Good,
            "GOOD: corrected from the GPS, every line open".to_string(),
        )
    };
    bad.extend(degraded);
    Verdict {
        level,
        text,
        reasons: bad,
    }
}

/// The document each server-sent event carries.
#[derive(Serialize)]
pub struct Live<'a> {
    /// The same document as `gyrofix status --json` and `/api/status`.
    pub status: &'a Snapshot,
    /// Seconds since the engine task published it.
    pub age_s: f64,
    pub verdict: Verdict,
    /// The head of `gyrofix status`: label, text.
    pub fields: Vec<(&'static str, String)>,
    /// Each input's two lines and each output's line, as `gyrofix status` prints them.
    pub inputs: Vec<InputView>,
    pub outputs: Vec<OutputView>,
    pub uptime: String,
    /// The plotted series' generation: the page redraws its plots when it changes.
    pub series: u64,
}

#[derive(Serialize)]
pub struct InputView {
    pub name: String,
    pub state: String,
    pub lines: [String; 2],
}

#[derive(Serialize)]
pub struct OutputView {
    pub name: String,
    /// Something dropped or failed since the start.
    pub trouble: bool,
    pub line: String,
}

pub fn live(s: &Snapshot, age_s: f64, series: u64) -> String {
    let l = Live {
        status: s,
        age_s,
        verdict: verdict(s, age_s),
        fields: fields(s),
        inputs: s
            .inputs
            .iter()
            .map(|i| InputView {
                name: i.name.clone(),
                state: i.state.clone(),
                lines: input_lines(i),
            })
            .collect(),
        outputs: s
            .outputs
            .iter()
            .map(|o| OutputView {
                name: o.name.clone(),
                trouble: o.dropped_full + o.dropped_stale + o.dropped_line + o.errors > 0,
                line: output_line(o),
            })
            .collect(),
        uptime: duration(s.uptime_s),
        series,
    };
    serde_json::to_string(&l).unwrap_or_else(|_| r#"{"error":"internal"}"#.into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::status::InputSnapshot;

    fn good() -> Snapshot {
        Snapshot {
            emitting: true,
            source: "gps".into(),
            gps_age_s: Some(0.2),
            inputs: ["gyro", "attitude"]
                .map(|n| InputSnapshot {
                    name: n.into(),
                    state: "open".into(),
                    ..Default::default()
                })
                .to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn the_verdict_says_what_is_wrong_first() {
        assert_eq!(verdict(&good(), 0.5).level, Level::Good);
        let mut s = good();
        s.source = "model".into();
        s.gps_age_s = Some(600.0);
        s.inputs[1].state = "silent".into();
        let v = verdict(&s, 0.5);
        assert_eq!(v.level, Level::Degraded);
        assert_eq!(v.text, "DEGRADED: attitude line silent");
        assert!(v.reasons[1].contains("from the model: last good GPS attitude 10 min ago"));
        s.emitting = false;
        s.inputs[0].state = "silent".into();
        let v = verdict(&s, 0.5);
        assert_eq!(v.level, Level::Bad);
        assert!(v.text.starts_with("BAD: NOT emitting"), "{}", v.text);
        assert!(v.reasons.contains(&"gyro line silent".to_string()));
        // The PC's clock looks off: the heading is corrected, but not as a GOOD one.
        let mut s = good();
        s.clock_warning = Some("the PC's clock looks off (is NTP or PTP running?): ...".into());
        let v = verdict(&s, 0.5);
        assert_eq!(v.level, Level::Degraded);
        assert_eq!(
            v.text,
            "DEGRADED: the PC's clock looks off (is NTP or PTP running?)"
        );
        let v = verdict(&good(), 7.0);
        assert_eq!(v.level, Level::Bad);
        assert!(
            v.text.contains("no status for 7.0 s: stalled"),
            "{}",
            v.text
        );
    }

    #[test]
    fn the_live_document_carries_the_status_and_its_lines() {
        let s = good();
        let j: serde_json::Value = serde_json::from_str(&live(&s, 0.1, 3)).unwrap();
        let back: Snapshot = serde_json::from_value(j["status"].clone()).unwrap();
        assert_eq!(back, s);
        assert_eq!(j["fields"][0][0], "source");
        assert_eq!(j["fields"][0][1], "gps, emitting");
        assert!(j["inputs"][0]["lines"][0]
            .as_str()
            .unwrap()
            .starts_with("gyro       open"));
        assert_eq!(j["series"], 3);
    }
}
