//! `gyrofix status`'s rendering, tested on snapshots written here: the lines a watchstander
//! reads, in their words.

use super::*;
use crate::daemon::status::{ModelSnapshot, RawLogSnapshot};

#[test]
fn renders_a_fitted_model_rejections_and_a_stopped_output() {
    let s = Snapshot {
        version: "0.1.0".into(),
        at: "2026-12-13T09:17:54.123456Z".into(),
        uptime_s: 9000.0,
        emitting: false,
        source: "model".into(),
        correction: Some(-0.734),
        uncertainty: Some(0.41),
        gps_age_s: Some(5400.0),
        lag_s: Some(0.25),
        model: ModelSnapshot {
            form: "cos".into(),
            theta_m: Some(0.62),
            theta_i: Some(-0.91),
            fitted_at: Some("2026-12-13T06:00:00.000000Z".into()),
        },
        inputs: vec![InputSnapshot {
            name: "attitude".into(),
            port: "/dev/serial/by-id/gps".into(),
            state: "silent".into(),
            rejected: [("brms".to_string(), 3), ("checksum".to_string(), 2)].into(),
            ..Default::default()
        }],
        outputs: vec![
            OutputSnapshot {
                name: "adcp".into(),
                dropped_full: 7,
                dropped_line: 3,
                line_use: Some(0.917),
                ..Default::default()
            },
            OutputSnapshot {
                name: "output[1] udp 127.0.0.1:5000".into(),
                written: 12,
                ..Default::default()
            },
        ],
        rawlog: Some(RawLogSnapshot {
            written: 1000,
            dropped: 2,
            available: Some(12_345_678_901),
            left_s: Some(6 * 86_400 + 8640),
        }),
        ..Default::default()
    };
    let t = render(&s);
    for want in [
        "up 2.5 h",
        "source       model, NOT emitting",
        "correction   -0.734° ± 0.410°",
        "last good attitude record 90 min ago",
        "cos  Θm +0.62°  Θi -0.91°  fitted 2026-12-13T06:00:00",
        "lag          0.250 s",
        "  attitude   silent        /dev/serial/by-id/gps",
        "rejected 5 (brms 3, checksum 2)",
        "adcp: written 0, dropped 7 (queue full) + 0 (stale) + 3 (line too slow), errors 0; line 92 % used\n",
        // No serial line, no line figures.
        "udp 127.0.0.1:5000: written 12, dropped 0 (queue full) + 0 (stale), errors 0\n",
        "raw logs     written 1000, dropped 2; disk 12.3 GB free, about 6.1 days at the current rate\n",
    ] {
        assert!(t.contains(want), "{want:?} not in\n{t}");
    }
    // What --json prints is what the table is made from.
    let back: Snapshot = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
}

/// Nothing unknown is shown as a number, an uncorrected heading going out is said out loud,
/// and every output says whether it is open.
#[test]
fn renders_the_unknown_as_unknown_and_the_uncorrected_out_loud() {
    let s = Snapshot {
        emitting: true,
        uncorrected: true,
        source: "none".into(),
        // What the engine reports with no correction.
        uncertainty: Some(3.0),
        lag_s: None,
        model: ModelSnapshot {
            form: "cos".into(),
            ..Default::default()
        },
        outputs: vec![
            OutputSnapshot {
                name: "output[0] serial /dev/ttyADCP @ 4800".into(),
                state: "retrying".into(),
                dropped_stale: 75,
                ..Default::default()
            },
            OutputSnapshot {
                name: "output[1] udp 127.0.0.1:5000".into(),
                state: "open".into(),
                ..Default::default()
            },
        ],
        ..Default::default()
    };
    let t = render(&s);
    for want in [
        "source       none, emitting UNCORRECTED (pass-through)\n",
        "correction   none yet\n",
        "model        none yet\n",
        "lag          unknown",
        "  not open, retrying  output[0] serial /dev/ttyADCP @ 4800: written 0, dropped 0 (queue full) + 75 (stale)",
        "  open                output[1] udp 127.0.0.1:5000: written 0",
    ] {
        assert!(t.contains(want), "{want:?} not in\n{t}");
    }
    assert!(!t.contains("0.000 s"), "{t}");
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["lag_s"], serde_json::Value::Null);
    assert_eq!(json["uncorrected"], true);
    assert_eq!(json["outputs"][0]["state"], "retrying");
    // One parameter known, the other not: the other reads unknown.
    let half = Snapshot {
        model: ModelSnapshot {
            form: "cos".into(),
            theta_m: Some(0.5),
            ..Default::default()
        },
        ..s
    };
    assert!(
        render(&half).contains("Θm +0.50°  Θi unknown"),
        "{}",
        render(&half)
    );
}

#[test]
fn several_gyros_and_receivers_each_get_a_line_and_the_followed_one_is_named() {
    use crate::daemon::status::{GyroUnitSnapshot, ReceiverSnapshot};
    let gyro = |name: &str, healthy, followed| GyroUnitSnapshot {
        name: name.into(),
        healthy,
        followed,
        source: "gps".into(),
        correction: Some(1.5),
        uncertainty: Some(0.01),
        receiver: "seapath2".into(),
    };
    let s = Snapshot {
        source: "gps".into(),
        emitting: true,
        following: Some("sperry2".into()),
        switches: 1,
        last_switch: Some("2026-12-21T04:00:00Z gyro sperry failed".into()),
        gyros: vec![gyro("sperry", false, false), gyro("sperry2", true, true)],
        receivers: vec![
            ReceiverSnapshot {
                name: "seapath".into(),
                good: false,
                in_use: false,
                offset_deg: Some(0.0),
                clock_off: true,
                ..ReceiverSnapshot::default()
            },
            ReceiverSnapshot {
                name: "seapath2".into(),
                good: true,
                in_use: true,
                offset_deg: Some(0.84),
                latency_s: Some(0.117),
                ..ReceiverSnapshot::default()
            },
        ],
        ..Snapshot::default()
    };
    let text = render(&s);
    for want in [
        "following    sperry2; 1 switch since the start, the last 2026-12-21T04:00:00Z gyro sperry failed\n",
        "  gyro sperry     NOT healthy, correction +1.500° ± 0.010° from gps via seapath2\n",
        "  gyro sperry2    healthy, followed, correction +1.500° ± 0.010° from gps via seapath2\n",
        "  attitude seapath NOT good, the primary, latency NOT USED (the PC's clock looks off)\n",
        "  attitude seapath2 good, in use, +0.840° from the primary, latency 0.117 s\n",
    ] {
        assert!(text.contains(want), "{want:?} not in\n{text}");
    }
    // One of each: nothing more than before.
    let one = Snapshot {
        gyros: vec![gyro("gyro", true, true)],
        ..Snapshot::default()
    };
    assert!(!render(&one).contains("sensors"));
    assert!(!render(&one).contains("following"));
}

#[test]
fn the_lead_says_whether_it_is_on_why_and_what_it_does() {
    use crate::daemon::status::LeadSnapshot;
    let line = |lead: LeadSnapshot| {
        let s = Snapshot {
            lead,
            ..Snapshot::default()
        };
        fields(&s)
            .into_iter()
            .find(|(l, _)| *l == "lead")
            .map(|(_, t)| t)
            .unwrap()
    };
    assert_eq!(
        line(LeadSnapshot {
            mode: "auto".into(),
            on: true,
            behind_real_time_s: Some(1.148),
            rms_with_deg: Some(0.164),
            rms_without_deg: Some(0.321),
        }),
        "ON: the heading carried forward by the gyro's 1.148 s behind real time; against the \
         GPS at the same instant 0.164° RMS with it, 0.321° without"
    );
    assert_eq!(
        line(LeadSnapshot {
            mode: "auto".into(),
            behind_real_time_s: Some(0.01),
            ..LeadSnapshot::default()
        }),
        "off: the gyro is 0.010 s behind real time, and a lead has not yet been seen to help"
    );
    assert_eq!(
        line(LeadSnapshot {
            mode: "off".into(),
            ..LeadSnapshot::default()
        }),
        "off (lead = \"off\")"
    );
}

#[test]
fn the_latency_says_what_it_assumes_and_a_clock_off_says_it_is_not_used() {
    let mut s = Snapshot::default();
    let line = |s: &Snapshot| {
        fields(s)
            .into_iter()
            .find(|(l, _)| *l == "latency")
            .map(|(_, t)| t)
            .unwrap()
    };
    assert_eq!(line(&s), "unknown (no time tags on the attitude line yet)");
    s.attitude_latency_s = Some(0.117);
    s.attitude_latency_from = Some("navigation".into());
    assert_eq!(
        line(&s),
        "0.117 s: the attitude line arrives that long after the GGA/RMC/ZDA/GST time tags \
         on the attitude line (assumes the PC's clock is disciplined by NTP or PTP)"
    );
    s.attitude_latency_s = None;
    s.clock_warning = Some("the PC's clock looks off".into());
    assert_eq!(line(&s), "NOT USED: the PC's clock looks off");
    // And in the JSON, under the names scripts read.
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["attitude_latency_s"], serde_json::Value::Null);
    assert_eq!(json["clock_warning"], "the PC's clock looks off");
}

#[test]
fn a_network_inputs_own_drops_are_shown_only_when_there_are_some() {
    let mut i = InputSnapshot {
        name: "attitude".into(),
        ..InputSnapshot::default()
    };
    assert!(!input_lines(&i)[1].contains("not allowed"));
    i.not_allowed = 3;
    i.bad_tag = 1;
    let l = &input_lines(&i)[1];
    assert!(
        l.contains("queue full 0, not allowed 3, bad tag block 1; opened"),
        "{l}"
    );
    i.over_rate = 2000;
    let l = &input_lines(&i)[1];
    assert!(
        l.contains("bad tag block 1, over rate cap 2000; opened"),
        "{l}"
    );
}
