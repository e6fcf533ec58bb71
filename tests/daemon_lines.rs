//! The daemon's input lines against real pseudo-terminals and the real `gyrofix run` binary:
//! unplugged, silent, missing at start, cut mid-sentence, full of garbage, waiting before the
//! open, or sending records that are all refused. Timeouts are generous: nothing here measures
//! speed.

mod daemon_support;

use daemon_support::*;
use gyrofix::daemon::input::InputSource;
use std::sync::atomic::Ordering::SeqCst;
use std::sync::Arc;
use std::time::{Duration, Instant};

#[test]
fn unplugged_lines_come_back_without_a_restart() {
    let mut rig = Rig::new("unplug", SERIAL_OUT);
    let (out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder();
    wait_for_output(&lines, 40, &d, "no output");

    for round in 0..2 {
        // The gyro adapter is pulled: output stops (no stale heading), then comes back.
        rig.unplug(Instrument::Gyro, &feeder);
        let gone = Instant::now();
        // Nothing may go out without a gyro: time must pass to show it.
        std::thread::sleep(Duration::from_millis(1500 + 1000 * round));
        assert!(
            lines.since(gone + Duration::from_millis(800)).is_empty(),
            "output went on without a gyro"
        );
        let back = Instant::now();
        rig.plug(Instrument::Gyro, &feeder);
        assert!(
            wait_until(Duration::from_secs(10), || lines
                .first_after(back)
                .is_some()),
            "{}",
            d.log()
        );
        let after = lines.first_after(back).unwrap() - back;
        eprintln!("gyro back -> output: {after:?}");
        assert!(
            after < Duration::from_secs(2),
            "output resumed {after:?} after the gyro came back"
        );
    }

    // The attitude adapter is pulled: the heading keeps going out; the line is read again after.
    let before = feeder.attitude_sent.load(SeqCst);
    rig.unplug(Instrument::Attitude, &feeder);
    let gone = Instant::now();
    // The daemon has found the line gone, and the heading goes on without it.
    assert!(
        wait_until(Duration::from_secs(10), || log_count(
            &d.log(),
            "cannot open",
            "attitude"
        ) >= 1
            && lines.since(gone + Duration::from_millis(500)).len() > 20),
        "output stopped with the attitude line: {}",
        d.log()
    );
    let back = Instant::now();
    rig.plug(Instrument::Attitude, &feeder);
    let att_lines = || count_lines(&logs(&rig.dir.0, "attitude"));
    let n0 = att_lines();
    assert!(
        wait_until(Duration::from_secs(10), || att_lines() > n0 + 3),
        "attitude not read again: {}",
        d.log()
    );
    eprintln!("attitude back -> logged: {:?}", back.elapsed());
    assert!(back.elapsed() < Duration::from_secs(3));
    assert!(feeder.attitude_sent.load(SeqCst) > before);

    // The output adapter is pulled and put back: the heading goes out on the new one.
    out.unplug();
    // Put back once the daemon has found it gone.
    d.wait_for_log(
        Duration::from_secs(10),
        "the pulled output went unnoticed",
        |log| {
            log.lines().any(|l| {
                l.contains("output=") && (l.contains("write failed") || l.contains("cannot open"))
            })
        },
    );
    let back = Instant::now();
    let (_out, lines2) = rig.output();
    assert!(
        wait_until(Duration::from_secs(10), || lines2.len() > 3),
        "output not reopened: {}",
        d.log()
    );
    let after = lines2.first_after(back).unwrap() - back;
    eprintln!("output back -> first sentence: {after:?}");
    assert!(
        after < Duration::from_secs(2),
        "output resumed {after:?} after the port came back"
    );

    d.assert_running();
    let log = d.term_ok();
    // Each transition once, not once per retry.
    assert_eq!(log_count(&log, "cannot open", "gyro"), 2, "{log}");
    assert_eq!(log_count(&log, "cannot open", "attitude"), 1, "{log}");
}

/// A line that never sends anything after it is opened has not fallen silent: the daemon says
/// it has had no data since the open, once its `timeout` has passed since that open, and never
/// that it went silent.
#[test]
fn a_line_that_never_spoke_is_not_called_silent() {
    let rig = Rig::new("never", SERIAL_OUT);
    rig.edit_config(|text| text.replacen("timeout = \"3s\"", "timeout = \"1s\"", 1));
    let (_out, _lines) = rig.output();
    // No feeder: the gyro and the attitude unit stay mute.
    let started = Instant::now();
    let d = rig.daemon();
    let said = |log: &str| log_count(log, "no data since it was opened 1s ago; reopening", "gyro");
    assert!(
        wait_until(Duration::from_secs(15), || said(&d.log()) >= 1),
        "{}",
        d.log()
    );
    assert!(started.elapsed() >= Duration::from_secs(1));
    // Reopened again and again meanwhile, and told once.
    std::thread::sleep(Duration::from_millis(2500));
    let log = d.log();
    assert_eq!(said(&log), 1, "{log}");
    assert_eq!(log_count(&log, "silent", "gyro"), 0, "{log}");
}

/// A line that stays open but goes silent (the gyro stops talking, no hang-up, no error) is
/// reopened after its `timeout`, and again for as long as it stays silent; the transition is
/// logged once, `gyrofix status` shows it silent with its open count going up, nothing goes out
/// meanwhile, and once the gyro talks again corrected sentences flow at once.
#[test]
fn a_silent_line_is_reopened_and_read_again_when_data_resumes() {
    let rig = Rig::new("silent", SERIAL_OUT);
    // The gyro's timeout (the first in the test configuration) down to 1 s.
    rig.edit_config(|text| {
        let text = text.replacen("timeout = \"3s\"", "timeout = \"1s\"", 1);
        // The gyro's, and only the gyro's.
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(t["gyro"]["timeout"].as_str(), Some("1s"), "{text}");
        assert_eq!(t["attitude"]["timeout"].as_str(), Some("3s"), "{text}");
        text
    });
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let feeder = rig.feeder();
    wait_for_output(&lines, 20, &d, "no output");
    let s = poll_status(&rig, Duration::from_secs(10), |s| {
        input_snapshot(s, "gyro").state == "open"
    })
    .unwrap_or_else(|last| panic!("gyro never open in the status: {last}"));
    let opens0 = input_snapshot(&s, "gyro").opens;

    // The gyro stops talking; its pty stays open (no hang-up, no read error).
    *feeder.gyro.lock().unwrap() = None;
    let gone = Instant::now();
    let silent_logged = |log: &str| log_count(log, "silent; reopening", "gyro");
    // Reopened at least three times (about a second each), and at least 4 s of silence, so what
    // was in flight when it stopped has long gone out.
    let s = poll_status(&rig, Duration::from_secs(30), |s| {
        silent_logged(&d.log()) >= 1 && gone.elapsed() >= Duration::from_secs(4) && {
            let g = input_snapshot(s, "gyro");
            g.state == "silent" && g.opens >= opens0 + 3
        }
    })
    .unwrap_or_else(|last| panic!("silent gyro not reopened: {last}\n{}", d.log()));
    let g = input_snapshot(&s, "gyro");
    eprintln!(
        "silent gyro: opens {opens0} -> {} after {:?}",
        g.opens,
        gone.elapsed()
    );
    assert!(
        input_snapshot(&s, "attitude").state == "open",
        "the attitude line went on talking: {s:?}"
    );
    // No gyro, no output: nothing after what was in flight (generous slack on a loaded machine).
    let late = lines.since(gone + Duration::from_millis(2500));
    assert!(late.is_empty(), "output without a gyro: {late:?}");
    // Each transition logged once, not once per reopen.
    assert_eq!(silent_logged(&d.log()), 1, "{}", d.log());

    // The gyro talks again on the same, never-closed pty.
    *feeder.gyro.lock().unwrap() = Some(rig.gyro.as_ref().unwrap().master.try_clone().unwrap());
    let back = Instant::now();
    assert!(
        wait_until(Duration::from_secs(15), || lines.since(back).len() >= 20),
        "output did not resume: {}",
        d.log()
    );
    let after = lines.first_after(back).unwrap() - back;
    eprintln!("gyro talks again -> output: {after:?}");
    assert!(
        after < Duration::from_secs(5),
        "output resumed only {after:?} after the gyro talked again"
    );
    assert_corrected_hdt(&lines.since(back));
    if let Err(last) = poll_status(&rig, Duration::from_secs(10), |s| {
        input_snapshot(s, "gyro").state == "open" && s.emitting
    }) {
        panic!("gyro not open again in the status: {last}");
    }
    let log = d.log();
    assert!(log_count(&log, "receiving again", "gyro") > 0, "{log}");
    d.assert_running();
    d.term_ok();
}

/// A deterministic byte soup.
fn junk(seed: u64, n: usize) -> Vec<u8> {
    let mut x = seed | 1;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

#[test]
fn garbage_on_both_inputs_is_dropped_and_counted() {
    let rig = Rig::new("garbage", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder();
    wait_for_output(&lines, 20, &d, "no output");
    for i in 0..10u64 {
        let mut g = junk(i + 1, 600);
        g.extend_from_slice(b"\r\n$HEHDT,");
        g.extend(std::iter::repeat_n(b'7', 400));
        g.extend_from_slice(
            b"\r\n$HEHDT,123.00,T*00\r\n\xff\xfe\x80$HEHDT,\xff1.0,T*21\r\n$HEHDT,123.4",
        );
        g.extend_from_slice(b"\r\n");
        *feeder.gyro_extra.lock().unwrap() = g;
        let mut a = junk(i + 100, 600);
        a.extend_from_slice(b"\r\n$PASHR,ATT,1.0,10.0,0,0,0.001,0.01,0*00\r\n");
        a.extend(std::iter::repeat_n(b'$', 500));
        a.extend_from_slice(b"\r\n$PASHR,ATT,");
        a.extend(std::iter::repeat_n(b'9', 400));
        a.extend_from_slice(b"\r\n");
        *feeder.attitude_extra.lock().unwrap() = a;
        // The feeder has sent both before the next round replaces them.
        assert!(wait_until(Duration::from_secs(10), || feeder
            .gyro_extra
            .lock()
            .unwrap()
            .is_empty()
            && feeder.attitude_extra.lock().unwrap().is_empty()));
    }
    let n = lines.len();
    assert!(
        wait_until(Duration::from_secs(20), || lines.len() >= n + 20),
        "output stopped"
    );
    let log = d.term_ok();
    assert_corrected_hdt(&lines.all());
    let fin = final_status(&log);
    assert!(fin.contains("checksum: "), "{fin}");
    let field = |section: &str, key: &str| -> u64 {
        let s = &fin[fin.find(section).unwrap()..];
        let s = &s[s.find(&format!("{key}=")).unwrap() + key.len() + 1..];
        s.split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    for input in ["gyro_in{", "attitude_in{"] {
        assert!(
            field(input, "garbage_bytes") + field(input, "bad_bytes") > 0,
            "{input}: {fin}"
        );
        assert!(field(input, "overlong") > 0, "{input}: {fin}");
    }
}

/// A port that is not there at start (and not `required`) is waited for, not an error.
#[test]
fn a_port_missing_at_start_is_waited_for() {
    let mut rig = Rig::new("missing", SERIAL_OUT);
    rig.gyro.take().unwrap().unplug();
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder();
    // Neither an exit nor an output without the gyro: time must pass to show it.
    std::thread::sleep(Duration::from_millis(1500));
    d.assert_running();
    assert_eq!(lines.len(), 0);
    rig.plug(Instrument::Gyro, &feeder);
    assert!(
        wait_until(Duration::from_secs(10), || lines.len() > 5),
        "{}",
        d.log()
    );
    assert!(d.log().contains("port does not exist yet: waiting for it"));
    d.term_ok();
}

/// A sentence cut by an unplug is dropped and counted `partial` (the status documents "lines
/// cut by a reconnect"), not lost without a trace; the line's other counts carry on across it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sentence_cut_by_a_reconnect_is_counted_partial() {
    use gyrofix::daemon::clock::SystemClock;
    use gyrofix::daemon::input::{Inlet, InputCounters, InputTask};
    use gyrofix::daemon::Shutdown;
    use gyrofix::sentence::framer::Framer;
    use std::io::Write;
    use std::sync::atomic::Ordering::Relaxed;

    let dir = Scratch::new("partial");
    let link = dir.path("gyro");
    let mut p1 = Pty::new(&link);
    let c = Arc::new(InputCounters::default());
    let (tx, mut rx) = tokio::sync::mpsc::channel(4096);
    let task = InputTask {
        input: gyrofix::engine::Input::Gyro,
        unit: 0,
        name: "gyro".into(),
        source: InputSource::Serial {
            path: link.clone(),
            baud: 4800,
        },
        timeout: Duration::from_secs(3),
        max_len: Framer::DEFAULT_MAX_LEN,
        inlet: Inlet::new(Arc::new(SystemClock), tx),
        counters: c.clone(),
    };
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let h = tokio::spawn(task.run(Shutdown::new(stop_rx)));
    // `opens` counts an open once what waited on the line has been discarded: what is written
    // from then on is read.
    assert!(wait_until(Duration::from_secs(5), || c.opens.load(Relaxed) == 1));
    let full = format!("{}\r\n", hdt("HE", 100.0));
    let cut = b"$HEHDT,10"; // cut here by the unplug
    p1.master.write_all(full.as_bytes()).unwrap();
    p1.master.write_all(cut).unwrap();
    // Unplugged once the task has read the sentence and the cut one's start.
    let read = (full.len() + cut.len()) as u64;
    assert!(
        wait_until(Duration::from_secs(5), || c.bytes.load(Relaxed) == read),
        "{}",
        c.summary()
    );
    p1.unplug();
    let mut p2 = Pty::new(&link);
    assert!(wait_until(Duration::from_secs(5), || c.opens.load(Relaxed) == 2));
    p2.master.write_all(full.as_bytes()).unwrap();
    // Stopped once the second sentence is in (a shortfall shows in the checks below).
    wait_until(Duration::from_secs(5), || c.sentences.load(Relaxed) == 2);
    stop_tx.send(true).unwrap();
    h.await.unwrap();
    let mut events = 0;
    while rx.try_recv().is_ok() {
        events += 1;
    }
    assert_eq!(events, 2, "{}", c.summary());
    assert_eq!(c.sentences.load(Relaxed), 2, "{}", c.summary());
    assert_eq!(c.partial.load(Relaxed), 1, "{}", c.summary());
}

/// Found by the soak drill (scripts/soak.sh): after a kill -9 and a restart 5 s later, the gyro
/// lines that had waited on the line meanwhile were read at once when the new daemon opened it,
/// stamped with the time of the open and sent out as fresh: 66 sentences in 100 ms, up to 5 s
/// stale. Their arrival time is unknown, so what waits on a line before it is opened is dropped.
#[test]
fn lines_waiting_on_the_line_before_the_open_are_not_sent_as_fresh() {
    use std::io::Write;
    let rig = Rig::new("stale", SERIAL_OUT);
    let (_out, lines) = rig.output();
    // Five seconds of a heading the live feeder never plays, waiting in the gyro's pty.
    let mut g = rig.gyro.as_ref().unwrap().master.try_clone().unwrap();
    for _ in 0..100 {
        g.write_all(format!("{}\r\n", hdt("HE", 222.22)).as_bytes())
            .unwrap();
    }
    let mut d = rig.daemon();
    let _feeder = rig.feeder();
    wait_for_output(&lines, 40, &d, "no output");
    d.term_ok();
    let raw: String = logs(&rig.dir.0, "gyro")
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    assert!(!raw.is_empty());
    let stale = raw.lines().filter(|l| l.contains("222.22")).count();
    assert_eq!(stale, 0, "stale lines in the raw log");
    // The live feeder plays 100° ± 5°: nothing near 222° may come out.
    let h = headings(&lines.all());
    assert!(h.iter().all(|h| (80.0..120.0).contains(h)), "{h:?}");
}

/// An attitude receiver that keeps sending while every record is flagged (reacquiring): the
/// operator is told once, after `attitude.unused_warning`, with what became of the records, and
/// once when they are used again.
#[test]
fn attitude_lines_all_rejected_are_warned_about_once_with_the_reason() {
    let rig = Rig::new("unused", SERIAL_OUT);
    rig.edit_config(|text| {
        text.replace(
            "format = \"ashtech\"\n",
            "format = \"ashtech\"\nunused_warning = \"2s\"\n",
        )
    });
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let feeder = rig.feeder();
    wait_for_output(&lines, 40, &d, "no output");
    // The receiver goes on at 10 Hz, its ambiguities being reacquired (flag 1).
    feeder.attitude_on.store(false, SeqCst);
    let mut att = rig.att.as_ref().unwrap().master.try_clone().unwrap();
    let warning = "attitude lines arriving but none used";
    let until = Instant::now() + Duration::from_secs(20);
    let mut k = 0;
    while !d.log().contains(warning) && Instant::now() < until {
        let line = att_reacquiring(400_000.0 + k as f64 / 10.0, gyro_heading(0.0));
        std::io::Write::write_all(&mut att, format!("{line}\r\n").as_bytes()).unwrap();
        k += 1;
        // The receiver's 10 Hz: the records counted before the warning measure its delay.
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(
        d.log().contains(warning),
        "no warning after {k} flagged records: {}",
        d.log()
    );
    feeder.attitude_on.store(true, SeqCst);
    d.wait_for_log(Duration::from_secs(10), "not used again", |l| {
        l.contains("attitude used again")
    });
    let log = d.term_ok();
    assert_eq!(log.matches(warning).count(), 1, "{log}");
    let w = log.lines().find(|l| l.contains(warning)).unwrap();
    eprintln!("{w}");
    assert!(w.contains("reacquisition flag"), "{w}");
    // Warned when two seconds had gone by, not at once and not much later.
    assert!(
        (15..=40).contains(&k),
        "{k} flagged records before the warning: {w}"
    );
}
