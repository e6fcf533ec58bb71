//! The engine task's own tests: what it says in the status, the journal and the snapshot.

use super::*;
use crate::daemon::clock::{OffsetClock, SystemClock};
use crate::engine::{FleetParams, Input};
use crate::time::MICROS_PER_SEC;

/// Hands `line` to the engine task as the inlet would: stamped `t`, arrived at `arrived`.
fn feed(f: &mut EngineTask, t: Micros, input: Input, line: &[u8], arrived: Instant) -> bool {
    let limit = || RateLimit::new(Duration::from_secs(60));
    let line = line.to_vec();
    let ev = Event {
        unit: 0,
        t,
        input,
        line,
        arrived,
    };
    f.handle(ev, &mut limit(), &mut limit())
}

/// `systemctl status` must not read as healthy while nothing goes out, and the GPS age it
/// shows keeps growing when every line has gone quiet.
#[test]
fn the_short_status_says_not_emitting_and_the_gps_age_grows() {
    let clock = OffsetClock::new(SystemClock);
    let cfg = Config::default();
    let mut f = EngineTask::new(
        &cfg,
        Fleet::new(&FleetParams::single(cfg.engine_params())),
        Arc::new(clock.clone()),
        Wiring::default(),
    );
    let t = clock.utc();
    for k in 0..40 {
        let at = t + k * MICROS_PER_SEC / 10;
        feed(
            &mut f,
            at,
            Input::Gyro,
            b"$HEHDT,100.00,T*1E",
            Instant::now(),
        );
        if k % 5 == 2 {
            let att = b"$PASHR,ATT,100000.0,101.5000,0.5000,-1.2000,0.0020,0.0150,0*00";
            feed(&mut f, at + 30_000, Input::Attitude, att, Instant::now());
        }
    }
    let live = f.notify_status(true);
    assert!(live.starts_with("gps correction +1.50°"), "{live}");
    clock.step(90 * MICROS_PER_SEC); // every line silent for a minute and a half
    let quiet = f.notify_status(false);
    assert!(quiet.starts_with("NOT EMITTING"), "{quiet}");
    let age: f64 = quiet
        .split("GPS ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // The last GPS record was 3.7 s after `t`, the step 90 s: about 86 s.
    assert!((84.0..=90.0).contains(&age), "{quiet}");
}

/// A task on `clock` with the configuration `text` (empty: the defaults).
fn task_on(clock: &OffsetClock<SystemClock>, text: &str) -> EngineTask {
    let cfg = Config::parse(text, std::path::Path::new("t")).unwrap();
    EngineTask::new(
        &cfg,
        Fleet::new(&FleetParams::single(cfg.engine_params())),
        Arc::new(clock.clone()),
        Wiring::default(),
    )
}

/// `n` gyro sentences at 10 Hz from `t`, with an Ashtech record on every fifth when `gps`.
fn play(f: &mut EngineTask, t: Micros, n: i64, gps: bool) {
    for k in 0..n {
        let at = t + k * MICROS_PER_SEC / 10;
        feed(f, at, Input::Gyro, b"$HEHDT,100.00,T*1E", Instant::now());
        if gps && k % 5 == 2 {
            let att = b"$PASHR,ATT,100000.0,101.5000,0.5000,-1.2000,0.0020,0.0150,0*00";
            feed(f, at + 30_000, Input::Attitude, att, Instant::now());
        }
    }
}

/// Before any correction, under pass-through, what goes out is the gyro's own heading, and
/// the status says so; a lag and a model not estimated yet read as unknown, not as numbers.
#[test]
fn the_status_says_uncorrected_and_unknown_as_they_are() {
    let clock = OffsetClock::new(SystemClock);
    let mut f = task_on(&clock, "");
    play(&mut f, clock.utc(), 10, false);
    f.publish(true);
    let snap = f.snapshot(true);
    assert_eq!(snap.source, "none");
    assert!(snap.uncorrected, "{snap:?}");
    assert_eq!(snap.lag_s, None, "{snap:?}");
    let json = serde_json::to_value(&snap).unwrap();
    assert_eq!(json["lag_s"], serde_json::Value::Null);
    let line = f.status_line();
    for want in [
        "source=none output=UNCORRECTED ",
        "lag_s=unknown ",
        "model=none_yet ",
    ] {
        assert!(line.contains(want), "{want:?} not in {line}");
    }
    assert!(!line.contains("theta_m=-"), "{line}");
    assert!(f.notify_status(true).starts_with("emitting UNCORRECTED"));
    // With GPS, corrected: no longer said.
    play(&mut f, clock.utc(), 40, true);
    let snap = f.snapshot(true);
    assert_eq!(snap.source, "gps");
    assert!(!snap.uncorrected);
    assert!(!f.status_line().contains("UNCORRECTED"));
}

/// The snapshot's source is the last gyro sentence's, its GPS age is now's: `gps` must not
/// be shown with a GPS age past `gps_timeout` (the lines quiet, the gyro too).
#[test]
fn source_gps_is_never_shown_past_gps_timeout() {
    let clock = OffsetClock::new(SystemClock);
    let mut f = task_on(&clock, "");
    play(&mut f, clock.utc(), 40, true);
    assert_eq!(f.snapshot(true).source, "gps");
    // The last record was 3.7 s after the start, in stamps ahead of the clock.
    clock.step(15 * MICROS_PER_SEC);
    let snap = f.snapshot(false);
    assert!(snap.gps_age_s.unwrap() > 10.0, "{snap:?}");
    assert_ne!(snap.source, "gps", "{snap:?}");
    let line = f.status_line();
    assert!(!line.contains("source=gps"), "{line}");
    assert!(!f.notify_status(false).contains("last: gps"));
}

/// Every change of source is one journal line with the correction and its uncertainty, not
/// one per sentence.
#[test]
fn each_change_of_source_is_one_journal_line() {
    let (_guard, log) = crate::daemon::test_log::capture();
    let clock = OffsetClock::new(SystemClock);
    let mut f = task_on(&clock, "");
    let t = clock.utc();
    play(&mut f, t, 20, false);
    play(&mut f, t + 2 * MICROS_PER_SEC, 40, true);
    // GPS gone: 20 s of gyro alone.
    play(&mut f, t + 6 * MICROS_PER_SEC, 200, false);
    let text = log.text();
    let changes: Vec<&str> = text.lines().filter(|l| l.contains("source ")).collect();
    assert_eq!(changes.len(), 2, "{text}");
    assert!(
        changes[0].contains("source none -> gps: correction +1.500° ± 0."),
        "{text}"
    );
    assert!(changes[1].contains("source gps -> "), "{text}");
    assert!(changes[1].contains(": correction +1.500° ± "), "{text}");
}

/// The unused-attitude warning names the source that really is in use (here none: the
/// heading goes out uncorrected) and what the lines look like when the format is wrong.
#[test]
fn the_unused_attitude_warning_says_the_source_and_what_the_lines_look_like() {
    let (_guard, log) = crate::daemon::test_log::capture();
    let clock = OffsetClock::new(SystemClock);
    let mut f = task_on(&clock, "[attitude]\nformat = \"ashtech\"\n");
    let t = clock.utc();
    let mut watch = AttitudeWatch::new(Duration::ZERO, Instant::now(), &f.engine().stats());
    for k in 0..30 {
        let at = t + k * MICROS_PER_SEC / 10;
        feed(
            &mut f,
            at,
            Input::Gyro,
            b"$HEHDT,100.00,T*1E",
            Instant::now(),
        );
        let psxn = b"$PSXN,23,0.58,-1.09,218.83,0.78*1F";
        feed(&mut f, at + 30_000, Input::Attitude, psxn, Instant::now());
    }
    f.watch_attitude(&mut watch);
    let text = log.text();
    let w = text
        .lines()
        .find(|l| l.contains("attitude lines arriving but none used"))
        .unwrap_or_else(|| panic!("no warning: {text}"));
    assert!(!w.contains("the estimator and the model"), "{w}");
    assert!(w.contains("the gyro heading goes out UNCORRECTED"), "{w}");
    assert!(
        w.contains("the lines look like Seapath $PSXN but attitude.format is \"ashtech\""),
        "{w}"
    );
}

/// A line handled late (the engine task held up by a blocking journal or notify socket)
/// goes out only while its heading is fresh, counted from its arrival, not from when it was
/// queued: otherwise a heading seconds old goes out as new.
#[tokio::test(start_paused = true)]
async fn a_line_handled_late_is_not_sent_as_fresh() {
    use crate::daemon::output::{OutputQueue, OutputSink, OutputTask};
    use crate::daemon::Shutdown;
    let cfg = Config::default();
    let queue = OutputQueue::new(64);
    let adcp = OutputSlot {
        name: "adcp".into(),
        format: crate::daemon::output::output_format(
            &Config::parse("[[output]]\nkind = \"stdout\"\n", std::path::Path::new("t"))
                .unwrap()
                .output[0],
        ),
        queue: queue.clone(),
    };
    let wiring = Wiring {
        outputs: vec![adcp],
        ..Wiring::default()
    };
    let mut f = EngineTask::new(
        &cfg,
        Fleet::new(&FleetParams::single(cfg.engine_params())),
        Arc::new(SystemClock),
        wiring,
    );
    let (tx, mut rx) = mpsc::channel(64);
    let (stop_tx, stop_rx) = watch::channel(false);
    let task = OutputTask {
        name: "adcp".into(),
        sink: OutputSink::Channel(tx),
        queue: queue.clone(),
        stale_after: cfg.policy.stale_after.0,
        ready: None,
    };
    let h = tokio::spawn(task.run(Shutdown::new(stop_rx)));
    let t = SystemClock.utc();
    let arrived = Instant::now();
    // The engine task was held up: the first line came 3 s ago, the second just now.
    tokio::time::sleep(Duration::from_secs(3)).await;
    assert!(feed(&mut f, t, Input::Gyro, b"$HEHDT,100.00,T*1E", arrived));
    let now = Instant::now();
    assert!(feed(&mut f, t + 1, Input::Gyro, b"$HEHDT,100.10,T*1F", now));
    tokio::time::sleep(Duration::from_millis(100)).await;
    stop_tx.send(true).unwrap();
    h.await.unwrap();
    let sent: Vec<String> = std::iter::from_fn(|| rx.try_recv().ok())
        .map(|b| String::from_utf8(b).unwrap())
        .collect();
    assert_eq!(sent.len(), 1, "{sent:?}");
    assert!(sent[0].starts_with("$HEHDT,100.1"), "{sent:?}");
    assert_eq!(queue.counters.dropped_stale.load(Relaxed), 1);
}

/// A GGA on the attitude line stamped `behind_s` before it arrives at `at`.
fn gga_behind(f: &mut EngineTask, at: Micros, behind_s: f64) {
    let tod = (at - (behind_s * 1e6) as Micros).rem_euclid(crate::time::MICROS_PER_DAY);
    let (s, cs) = (tod / MICROS_PER_SEC, tod % MICROS_PER_SEC / 10_000);
    let body = format!(
        "GPGGA,{:02}{:02}{:02}.{cs:02},2200.112071,S,01756.360200,W,1,10,0.9,1.04,M,,M,,",
        s / 3600,
        s / 60 % 60,
        s % 60
    );
    let line = format!(
        "${body}*{:02X}",
        crate::sentence::checksum::xor(body.as_bytes())
    );
    feed(f, at, Input::Attitude, line.as_bytes(), Instant::now());
}

/// A PC clock that looks off (the attitude's GGA 30 s before it arrives) is said once in the
/// journal however long it stays so, and once when it no longer does; the status says it all
/// the while, and shows no latency.
#[test]
fn a_clock_that_looks_off_is_said_once_and_once_when_it_is_right_again() {
    let (_guard, log) = crate::daemon::test_log::capture();
    let clock = OffsetClock::new(SystemClock);
    let mut f = task_on(&clock, "");
    let t = clock.utc();
    for k in 0..40 {
        gga_behind(&mut f, t + k * MICROS_PER_SEC, 30.0);
        f.watch_clock();
    }
    let snap = f.snapshot(true);
    assert_eq!(snap.attitude_latency_s, None);
    let w = snap.clock_warning.expect("a warning in the status");
    assert!(w.contains("the PC's clock looks off"), "{w}");
    assert!(f
        .status_line()
        .contains("attitude_latency_s=not_used_clock_off "));
    // Right again: once the window holds more good values than bad.
    for k in 40..120 {
        gga_behind(&mut f, t + k * MICROS_PER_SEC, 0.12);
        f.watch_clock();
    }
    let snap = f.snapshot(true);
    assert_eq!(snap.clock_warning, None);
    assert!((snap.attitude_latency_s.unwrap() - 0.12).abs() < 0.011);
    assert_eq!(snap.attitude_latency_from.as_deref(), Some("navigation"));
    let text = log.text();
    let off: Vec<&str> = text.lines().filter(|l| l.contains("looks off")).collect();
    assert_eq!(off.len(), 2, "{text}");
    assert!(off[0].contains("WARN"), "{}", off[0]);
    assert!(
        off[0].contains("the attitude latency is not used"),
        "{}",
        off[0]
    );
    assert!(off[0].contains("sentences arrive 30.0"), "{}", off[0]);
    assert!(off[1].contains("no longer looks off"), "{}", off[1]);
}
