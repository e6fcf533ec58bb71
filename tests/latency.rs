//! The attitude receiver's own latency (`engine/latency.rs`), through the engine: the real
//! NBP1406 Seapaths against an independent reading of their raw text, Ashtech ATT streams in
//! GPS time across a week's end, PAT across midnight, and a PC clock that is off.

use gyrofix::config::Config;
use gyrofix::engine::latency::TagSource;
use gyrofix::engine::{Engine, Input};
use gyrofix::time::parse_iso;

fn engine() -> Engine {
    Engine::new(&Config::default().engine_params())
}

/// `$body*hh`.
fn nmea(body: &str) -> String {
    let cs = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{cs:02X}")
}

/// Seconds since midnight of `hh:mm:ss.f…` written out in text (`000000.70`, or the raw log's
/// `00:00:00.814000`), read here digit by digit, not by the parser under test.
fn seconds_of_day(hh: &str, mm: &str, ss: &str) -> f64 {
    hh.parse::<f64>().unwrap() * 3600.0
        + mm.parse::<f64>().unwrap() * 60.0
        + ss.parse::<f64>().unwrap()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn log(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/tests/data/nbp1406/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Every line of a raw log on the attitude input, its stamp moved by `shift_s` (the PC's clock
/// that far off).
fn feed(e: &mut Engine, text: &str, shift_s: f64) {
    for l in text.lines() {
        let (stamp, line) = l.split_once(' ').unwrap();
        let t = parse_iso(stamp.as_bytes()).unwrap() + (shift_s * 1e6) as i64;
        e.handle(t, Input::Attitude, line.as_bytes());
    }
}

/// The independent figure: the median over the whole log of receipt time − the ZDA or GGA
/// time, from the text (both stamps are of 2014-08-01 and no line is near midnight).
fn zda_gga_median(text: &str) -> f64 {
    let mut v = Vec::new();
    for l in text.lines() {
        let (stamp, line) = l.split_once(' ').unwrap();
        if !(line[3..].starts_with("ZDA,") || line[3..].starts_with("GGA,")) {
            continue;
        }
        let tag = line.split(',').nth(1).unwrap();
        let tag = seconds_of_day(&tag[0..2], &tag[2..4], &tag[4..]);
        let received = seconds_of_day(&stamp[11..13], &stamp[14..16], &stamp[17..26]);
        v.push(received - tag);
    }
    assert!(v.len() > 1000, "{}", v.len());
    median(v)
}

#[test]
fn nbp1406_seapaths_are_a_tenth_of_a_second_behind_their_gga_and_zda() {
    for name in ["NBP1406_seap-2014-08-01", "NBP1406_s330-2014-08-01"] {
        let text = log(name);
        let want = zda_gga_median(&text);
        // What the issue says of them: 0.12 s.
        assert!((0.11..=0.125).contains(&want), "{name}: {want}");
        let mut e = engine();
        feed(&mut e, &text, 0.0);
        let st = e.status();
        let got = e.attitude_latency_s().expect(name);
        // `cargo test --test latency -- --nocapture nbp1406` shows the figures (docs/timing.md).
        eprintln!("{name}: engine {got:.4} s, median of the raw text's ZDA/GGA {want:.4} s");
        // The engine's window is the last half minute, the figure the whole log's: their
        // sentences' latencies spread over 0.110–0.126 s, and 3 ms is a tenth of that.
        assert!((got - want).abs() < 0.003, "{name}: {got} vs {want}");
        assert_eq!(st.attitude_latency_s, Some(got));
        // `$PSXN,23` has no tag: the figure is the navigation sentences'.
        assert_eq!(
            st.attitude_latency_from,
            Some(TagSource::Navigation),
            "{name}"
        );
        assert_eq!(st.clock_warning, None, "{name}");
    }
}

#[test]
fn a_pc_clock_10_s_slow_or_30_s_fast_gives_no_latency_and_a_warning() {
    let text = log("NBP1406_seap-2014-08-01");
    let want = zda_gga_median(&text);
    for shift in [-10.0, 30.0] {
        let mut e = engine();
        feed(&mut e, &text, shift);
        assert_eq!(e.attitude_latency_s(), None, "clock off by {shift} s");
        let st = e.status();
        assert_eq!(st.attitude_latency_s, None);
        let w = st.clock_warning.expect("a warning");
        assert!((w.measured_s - (want + shift)).abs() < 0.003, "{w:?}");
        let words = w.words();
        assert!(words.contains("the PC's clock looks off"), "{words}");
        assert!(
            words.contains("the attitude latency is not used"),
            "{words}"
        );
        assert!(
            words.contains(if shift < 0.0 { "before" } else { "after" }),
            "{words}"
        );
        // The heading itself is still used: only the latency is not.
        assert!(e.stats().attitude_records > 700);
    }
}

#[test]
fn time_tags_on_the_gyro_input_are_not_the_attitudes() {
    let text = log("NBP1406_s330-2014-08-01");
    let mut e = engine();
    // A gyro line that also carries the ZDA/GGA/RMC, 30 s off: nothing about the attitude.
    for l in text.lines() {
        let (stamp, line) = l.split_once(' ').unwrap();
        let t = parse_iso(stamp.as_bytes()).unwrap() + 30_000_000;
        e.handle(t, Input::Gyro, line.as_bytes());
    }
    let st = e.status();
    assert_eq!((st.attitude_latency_s, st.clock_warning), (None, None));
}

/// 2026-12-19T23:59:42Z: GPS time, 18 s ahead of UTC since 2017, begins a new week (Sunday
/// 00:00:00 GPS) then.
const WEEK_START_UTC_S: i64 = 1_797_724_782;

/// GPS seconds of the week at Unix time `unix_s`, worked out here: 315 964 800 is the GPS
/// epoch (1980-01-06) in Unix time, 18 the leap seconds since 2017-01-01.
fn gps_tow(unix_s: f64) -> f64 {
    (unix_s - 315_964_800.0 + 18.0).rem_euclid(604_800.0)
}

#[test]
fn week_start_is_a_sunday_in_gps_time() {
    // 1 797 724 800 is 2026-12-20T00:00:00Z, a Sunday (1970-01-01 was a Thursday).
    assert_eq!((WEEK_START_UTC_S + 18) % 86_400, 0);
    assert_eq!(((WEEK_START_UTC_S + 18) / 86_400 + 4) % 7, 0);
    assert!(gps_tow(WEEK_START_UTC_S as f64) < 1e-6);
}

#[test]
fn an_ashtech_att_in_gps_time_gives_its_latency_across_the_weeks_end() {
    let latency = 0.080;
    let mut e = engine();
    // 10 Hz for 20 s either side of the week's end, each record measured `latency` before
    // it arrives, give or take 4 ms; every 13th held up a further 0.7 s on the line.
    let mut seen = Vec::new();
    for i in -200..200i64 {
        let measured = WEEK_START_UTC_S as f64 + i as f64 * 0.1;
        let jitter = ((i * 7).rem_euclid(9) - 4) as f64 * 1e-3;
        let late = if i.rem_euclid(13) == 0 { 0.7 } else { 0.0 };
        let received = measured + latency + jitter + late;
        let line = nmea(&format!(
            "PASHR,ATT,{:.3},218.5000,0.0390,-0.9052,0.0024,0.0144,0",
            gps_tow(measured)
        ));
        e.handle(
            (received * 1e6).round() as i64,
            Input::Attitude,
            line.as_bytes(),
        );
        seen.push((i, e.attitude_latency_s()));
    }
    for (i, got) in seen.into_iter().skip(10) {
        let got = got.unwrap_or_else(|| panic!("record {i}: no latency"));
        assert!((got - latency).abs() < 0.005, "record {i}: {got}");
    }
    let st = e.status();
    assert_eq!(st.attitude_latency_from, Some(TagSource::Records));
    assert_eq!(st.clock_warning, None);
}

#[test]
fn an_att_tow_without_the_leap_seconds_is_18_s_off_and_not_used() {
    // A tow worked out from UTC without the leap seconds reads 18 s behind GPS time: the
    // records seem to arrive 18.1 s after they were measured. That is no receiver's latency,
    // and it is said, not used.
    let mut e = engine();
    for i in 0..20 {
        let measured = WEEK_START_UTC_S as f64 + 3600.0 + i as f64 * 0.2;
        let line = nmea(&format!(
            "PASHR,ATT,{:.3},218.5000,0.0390,-0.9052,0.0024,0.0144,0",
            gps_tow(measured) - 18.0
        ));
        e.handle(
            ((measured + 0.1) * 1e6) as i64,
            Input::Attitude,
            line.as_bytes(),
        );
    }
    let w = e.status().clock_warning.expect("a warning");
    assert!((w.measured_s - 18.1).abs() < 0.01, "{w:?}");
}

#[test]
fn a_pat_stream_in_utc_across_midnight() {
    let latency = 0.25;
    let midnight = 1_797_724_800.0; // 2026-12-20T00:00:00Z
    let mut e = engine();
    for i in -30..30i64 {
        let measured = midnight + i as f64 * 0.5;
        let tod = measured.rem_euclid(86_400.0);
        let (h, m, s) = (
            (tod / 3600.0).floor(),
            (tod / 60.0).floor() % 60.0,
            tod % 60.0,
        );
        let line = nmea(&format!(
            "GPPAT,{h:02}{m:02}{s:05.2},4018.48676,N,07108.22871,W,-00029.59,70.4317,000.73,-000.56,0.0030,0.0337,0"
        ));
        let received = measured + latency + if i % 2 == 0 { 0.002 } else { -0.002 };
        e.handle(
            (received * 1e6).round() as i64,
            Input::Attitude,
            line.as_bytes(),
        );
        if i > -20 {
            let got = e.attitude_latency_s().unwrap();
            assert!((got - latency).abs() < 0.003, "{i}: {got} ({line})");
        }
    }
    assert_eq!(e.status().attitude_latency_from, Some(TagSource::Records));
}

#[test]
fn a_record_with_its_own_tag_is_preferred_to_the_navigation_beside_it() {
    // An Ashtech that also sends GGA: the GGA 0.4 s after its time, the ATT 0.05 s after its.
    let mut e = engine();
    let t0 = WEEK_START_UTC_S as f64 + 7200.0;
    for i in 0..30 {
        let epoch = t0 + i as f64;
        let tod = epoch.rem_euclid(86_400.0);
        let (h, m, s) = (
            (tod / 3600.0).floor(),
            (tod / 60.0).floor() % 60.0,
            tod % 60.0,
        );
        let gga = nmea(&format!(
            "GPGGA,{h:02}{m:02}{s:05.2},2200.112071,S,01756.360200,W,1,10,0.9,1.04,M,,M,,"
        ));
        e.handle(
            ((epoch + 0.4) * 1e6) as i64,
            Input::Attitude,
            gga.as_bytes(),
        );
        if i == 10 {
            // Navigation only so far.
            let st = e.status();
            assert_eq!(st.attitude_latency_from, Some(TagSource::Navigation));
            assert!((st.attitude_latency_s.unwrap() - 0.4).abs() < 1e-3);
        }
        if i >= 10 {
            let att = nmea(&format!(
                "PASHR,ATT,{:.3},218.5000,0.0390,-0.9052,0.0024,0.0144,0",
                gps_tow(epoch)
            ));
            e.handle(
                ((epoch + 0.05) * 1e6) as i64,
                Input::Attitude,
                att.as_bytes(),
            );
        }
    }
    let st = e.status();
    assert_eq!(st.attitude_latency_from, Some(TagSource::Records));
    assert!(
        (st.attitude_latency_s.unwrap() - 0.05).abs() < 1e-3,
        "{st:?}"
    );
}

#[test]
fn a_posmv_record_is_timed_by_its_own_utc() {
    let mut e = engine();
    let t0 = WEEK_START_UTC_S as f64 + 600.0;
    for i in 0..40 {
        let measured = t0 + i as f64 * 0.1;
        let tod = measured.rem_euclid(86_400.0);
        let (h, m, s) = (
            (tod / 3600.0).floor(),
            (tod / 60.0).floor() % 60.0,
            tod % 60.0,
        );
        let line = nmea(&format!(
            "PASHR,{h:02}{m:02}{s:06.3},74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1"
        ));
        e.handle(
            ((measured + 0.03) * 1e6).round() as i64,
            Input::Attitude,
            line.as_bytes(),
        );
    }
    assert!((e.attitude_latency_s().unwrap() - 0.03).abs() < 1e-3);
}

#[test]
fn each_receiver_of_a_fleet_has_its_own_latency() {
    use gyrofix::engine::fleet::ReceiverUnit;
    use gyrofix::engine::{Fleet, FleetParams};
    // R/V Palmer's two Seapaths as the two receivers of one gyro.
    let mut p = FleetParams::single(Config::default().engine_params());
    let second = ReceiverUnit {
        name: "s330".into(),
        ..p.receivers[0].clone()
    };
    p.receivers.push(second);
    let mut f = Fleet::new(&p);
    let (seap, s330) = (
        log("NBP1406_seap-2014-08-01"),
        log("NBP1406_s330-2014-08-01"),
    );
    let mut lines: Vec<(i64, usize, &str)> = Vec::new();
    for (r, text) in [(0, &seap), (1, &s330)] {
        for l in text.lines() {
            let (stamp, line) = l.split_once(' ').unwrap();
            lines.push((parse_iso(stamp.as_bytes()).unwrap(), r, line));
        }
    }
    lines.sort_by_key(|&(t, r, _)| (t, r));
    for (t, r, line) in lines {
        f.handle(t, Input::Attitude, r, line.as_bytes());
    }
    for (r, text) in [(0, &seap), (1, &s330)] {
        let got = f.engine(0, r).attitude_latency_s().unwrap();
        let want = zda_gga_median(text);
        assert!((got - want).abs() < 0.003, "receiver {r}: {got} vs {want}");
    }
    // The gyro's status carries its chosen receiver's.
    let chosen = f.chosen(0);
    assert_eq!(
        f.status(0).attitude_latency_s,
        f.engine(0, chosen).attitude_latency_s()
    );
}
