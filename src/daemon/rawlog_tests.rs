//! The raw-log writer's tests: file names, days, flushing, a full or failing disk, SIGHUP.
use super::*;

/// A directory of this test's own under the temp dir, empty (not created).
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}
#[test]
fn names_and_lines() {
    let t = crate::time::parse_iso(b"2026-12-13T09:17:54.123456Z").unwrap();
    assert_eq!(file_name(Input::Gyro, day_of(t)), "gyro-2026-12-13.log");
    assert_eq!(
        file_name(Input::Attitude, day_of(t)),
        "attitude-2026-12-13.log"
    );
    assert_eq!(trim_eol(b"$HEHDT,274.07,T*19\r\n"), b"$HEHDT,274.07,T*19");
    assert_eq!(named_file("sperry2", day_of(t)), "sperry2-2026-12-13.log");
}

/// Each input of several has its own file, by its name.
#[test]
fn several_inputs_each_log_under_their_names() {
    let d = fresh_dir("gyrofix-rawlog-named");
    let rt = runtime();
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let log = RawLog::start_named(
        d.clone(),
        Duration::ZERO,
        &names(&["sperry", "anschutz"]),
        &names(&["seapath", "seapath2"]),
    );
    let t = crate::time::parse_iso(b"2026-12-13T09:00:00Z").unwrap();
    log.submit_unit(t, Input::Gyro, 1, b"$HEHDT,183.00,T*17".to_vec());
    log.submit_unit(t + 1, Input::Attitude, 1, b"$X".to_vec());
    log.submit_unit(t + 2, Input::Gyro, 0, b"$Y".to_vec());
    rt.block_on(log.shutdown(Duration::from_secs(5)));
    let read = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
    assert_eq!(
        read("anschutz-2026-12-13.log"),
        "2026-12-13T09:00:00.000000Z $HEHDT,183.00,T*17\n"
    );
    assert_eq!(
        read("seapath2-2026-12-13.log"),
        "2026-12-13T09:00:00.000001Z $X\n"
    );
    assert_eq!(
        read("sperry-2026-12-13.log"),
        "2026-12-13T09:00:00.000002Z $Y\n"
    );
    assert!(!d.join("seapath-2026-12-13.log").exists());
    std::fs::remove_dir_all(d).unwrap();
}

/// The first flush looks at the disk: the free space is published for the status, and the
/// days left only once there is a write rate (10 min).
#[test]
fn the_free_space_is_published_after_the_first_flush() {
    let d = fresh_dir("gyrofix-rawlog-space");
    let rt = runtime();
    let log = RawLog::start(d.clone(), Duration::from_secs(86_400));
    assert_eq!(log.counters.available(), None);
    let t = crate::time::parse_iso(b"2026-12-13T11:15:35.400000Z").unwrap();
    log.submit(t, Input::Gyro, b"$HEHDT,183.00,T*17".to_vec());
    // Flushed within half a second; waited for generously, a loaded machine is slow.
    let until = Instant::now() + Duration::from_secs(30);
    while log.counters.available().is_none() && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(50));
    }
    rt.block_on(log.shutdown(Duration::from_secs(5)));
    let free = log.counters.available().expect("looked at the disk");
    let now = super::disk_space::available(&d).unwrap();
    assert!(free.abs_diff(now) < 1 << 30, "{free} against {now}");
    assert_eq!(log.counters.left(), None);
    std::fs::remove_dir_all(d).unwrap();
}

/// A line is written when it reaches the OS, not when it is buffered: with the disk still
/// full, a buffered line is lost with the flush, and must count as dropped.
/// (A log file that is /dev/full: every write is buffered fine, every flush fails, ENOSPC.)
#[test]
fn lines_lost_with_a_buffer_the_disk_refused_count_as_dropped() {
    let d = fresh_dir("gyrofix-rawlog-full");
    std::fs::create_dir_all(&d).unwrap();
    let t = crate::time::parse_iso(b"2026-12-13T11:15:35.400000Z").unwrap();
    std::os::unix::fs::symlink("/dev/full", d.join(file_name(Input::Gyro, day_of(t)))).unwrap();
    let rt = runtime();
    let log = RawLog::start(d.clone(), Duration::ZERO);
    for i in 0..3 {
        log.submit(t + i * 50_000, Input::Gyro, b"$HEHDT,183.00,T*17".to_vec());
    }
    // Past the flush deadline: the flush has failed.
    std::thread::sleep(FLUSH_WITHIN + Duration::from_millis(500));
    assert_eq!(log.counters.written.load(Relaxed), 0);
    assert_eq!(log.counters.dropped.load(Relaxed), 3);
    rt.block_on(log.shutdown(Duration::from_secs(5)));
    std::fs::remove_dir_all(d).unwrap();
}

/// A file whose last line was cut short (a full disk mid-flush, a kill or a power loss) gets
/// a line end before the next line is appended, or the first good sentence after it is glued
/// to the fragment and lost to the replay.
#[test]
fn a_torn_last_line_is_ended_before_appending() {
    let d = fresh_dir("gyrofix-rawlog-torn");
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("gyro-2026-12-13.log");
    std::fs::write(
        &file,
        "2026-12-13T11:15:35.400000Z $HEHDT,183.00,T*17\n2026-12-13T11:15:35.464084Z",
    )
    .unwrap();
    let rt = runtime();
    rt.block_on(async {
        let log = RawLog::start(d.clone(), Duration::ZERO);
        let t = crate::time::parse_iso(b"2026-12-13T11:15:56.164229Z").unwrap();
        log.submit(t, Input::Gyro, b"$HEHDT,183.10,T*14".to_vec());
        assert!(log.shutdown(Duration::from_secs(5)).await);
    });
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        "2026-12-13T11:15:35.400000Z $HEHDT,183.00,T*17\n\
         2026-12-13T11:15:35.464084Z\n\
         2026-12-13T11:15:56.164229Z $HEHDT,183.10,T*14\n"
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn writes_one_file_per_input_per_day_and_flushes_on_shutdown() {
    let d = fresh_dir("gyrofix-rawlog");
    let rt = runtime();
    rt.block_on(async {
        let log = RawLog::start(d.clone(), Duration::ZERO);
        let t = crate::time::parse_iso(b"2026-12-13T23:59:59.900000Z").unwrap();
        log.submit(t, Input::Gyro, b"$HEHDT,274.07,T*19".to_vec());
        log.submit(t + 200_000, Input::Gyro, b"$HEHDT,274.08,T*18".to_vec());
        log.submit(t + 300_000, Input::Attitude, b"$X".to_vec());
        assert!(log.shutdown(Duration::from_secs(5)).await);
    });
    let read = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
    assert_eq!(
        read("gyro-2026-12-13.log"),
        "2026-12-13T23:59:59.900000Z $HEHDT,274.07,T*19\n"
    );
    assert_eq!(
        read("gyro-2026-12-14.log"),
        "2026-12-14T00:00:00.100000Z $HEHDT,274.08,T*18\n"
    );
    assert_eq!(
        read("attitude-2026-12-14.log"),
        "2026-12-14T00:00:00.200000Z $X\n"
    );
    std::fs::remove_dir_all(d).unwrap();
}

/// A disk at the edge of full takes one write and refuses the next: one episode, reported
/// once, until the writing has gone on for [`STEADY`], so that the journal does not flap.
#[test]
fn a_disk_at_the_edge_of_full_is_one_episode() {
    let d = fresh_dir("gyrofix-rawlog-edge");
    std::fs::create_dir_all(&d).unwrap();
    let t = crate::time::parse_iso(b"2026-12-13T09:00:00Z").unwrap();
    let path = d.join(file_name(Input::Gyro, day_of(t)));
    let real = d.join("real.log");
    let point = |to: &Path| {
        let _ = std::fs::remove_file(&path);
        std::os::unix::fs::symlink(to, &path).unwrap();
    };
    let counters = Arc::new(RawLogCounters::default());
    let mut w = Writer::new(
        d.clone(),
        counters.clone(),
        Duration::ZERO,
        vec!["gyro".into(), "attitude".into()],
    );
    let hdt = b"$HEHDT,183.00,T*17";
    // Each line opens the file anew, as after the failure that closed it: here the disk
    // takes it or not.
    let line = |w: &mut Writer, to: &Path| {
        point(to);
        w.files[0] = None;
        w.retry_at = None; // the retry is due
        w.write(t, 0, hdt);
        w.flush();
    };
    line(&mut w, Path::new("/dev/full"));
    let first = w.failing.clone().expect("failing").1;
    line(&mut w, &real);
    assert!(w.failing.is_some(), "one good flush is not the end of it");
    line(&mut w, Path::new("/dev/full"));
    assert_eq!(
        w.failing.as_ref().map(|f| f.1),
        Some(first),
        "the same episode"
    );
    line(&mut w, &real);
    assert!(w.failing.is_some());
    w.ok_since = Some(Instant::now() - STEADY);
    line(&mut w, &real);
    assert!(w.failing.is_none(), "steady for STEADY: writing again");
    assert_eq!(std::fs::read_to_string(&real).unwrap().lines().count(), 3);
    std::fs::remove_dir_all(d).unwrap();
}

/// SIGHUP while the channel is full of lines (a slow disk): the reopen must not be lost, or
/// the writer goes on into the file logrotate moved away. Here the channel holds one line and
/// the reopen asked for finds it full.
#[test]
fn a_reopen_asked_for_while_the_channel_is_full_is_not_lost() {
    let d = fresh_dir("gyrofix-rawlog-hup");
    let t = crate::time::parse_iso(b"2026-12-13T09:00:00Z").unwrap();
    let counters = Arc::new(RawLogCounters::default());
    let (tx, rx) = mpsc::sync_channel(1);
    let log = RawLog {
        tx: tx.clone(),
        gyros: 1,
        counters: counters.clone(),
    };
    let mut w = Writer::new(
        d.clone(),
        counters.clone(),
        Duration::ZERO,
        vec!["gyro".into(), "attitude".into()],
    );
    let hdt = b"$HEHDT,183.00,T*17".to_vec();
    w.write(t, 0, &hdt);
    w.flush();
    let path = d.join(file_name(Input::Gyro, day_of(t)));
    std::fs::rename(&path, d.join("rotated.log")).unwrap(); // logrotate
    log.submit(t + 1, Input::Gyro, hdt.clone());
    log.reopen(); // the channel is full: only the flag gets through
    drop((log, tx));
    w.run(rx);
    let read = |p: &Path| std::fs::read_to_string(p).unwrap().lines().count();
    assert_eq!(read(&d.join("rotated.log")), 1);
    assert_eq!(
        read(&path),
        1,
        "the line after SIGHUP went into the rotated file"
    );
    std::fs::remove_dir_all(d).unwrap();
}
