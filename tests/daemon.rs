//! The daemon against real pseudo-terminals, the real `gyrofix run` binary, UDP on 127.0.0.1,
//! gpsd as an independent consumer, and a notify socket. Timeouts are generous: nothing here
//! measures speed.

mod daemon_support;

use daemon_support::*;
use gyrofix::config::Config;
use gyrofix::daemon::clock::Clock;
use gyrofix::daemon::engine_task::emits;
use gyrofix::daemon::input::InputSource;
use gyrofix::daemon::output::{output_format, OutputSink, OutputSpec};
use gyrofix::daemon::status::Snapshot;
use gyrofix::daemon::{run_with, Edges};
use gyrofix::engine::{Engine, EngineState, OutputFormat};
use gyrofix::replay::LogMerge;
use gyrofix::sentence::format::SentenceBuf;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering::SeqCst;
use std::sync::Arc;
use std::time::{Duration, Instant};

const SERIAL_OUT: &str = "[[output]]\nkind = \"serial\"\nport = \"{d}/out\"\n";

fn serial_out(dir: &Path, name: &str, extra: &str) -> String {
    format!(
        "[[output]]\nkind = \"serial\"\nport = \"{}/{name}\"\n{extra}\n",
        dir.display()
    )
}

fn logs(dir: &Path, which: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("log"))
        .map(|r| r.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    v.retain(|p| {
        p.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(&format!("{which}-"))
    });
    v.sort();
    v
}

fn count_lines(paths: &[PathBuf]) -> usize {
    paths
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap().lines().count())
        .sum()
}

/// One test's instruments and configuration: a scratch directory `{d}`, the gyro and attitude
/// ptys at `{d}/gyro` and `{d}/att`, and `{d}/gyrofix.toml`, the test configuration for those
/// lines with the given outputs.
struct Rig {
    dir: Scratch,
    gyro: Option<Pty>,
    att: Option<Pty>,
    cfg: PathBuf,
}

/// One of the rig's two input lines.
#[derive(Clone, Copy)]
enum Instrument {
    Gyro,
    Attitude,
}

impl Rig {
    /// `outputs`: the `[[output]]` tables, `{d}` standing for the scratch directory.
    fn new(name: &str, outputs: &str) -> Rig {
        let dir = Scratch::new(name);
        let gyro = Pty::new(&dir.path("gyro")).nonblocking();
        let att = Pty::new(&dir.path("att")).nonblocking();
        let cfg = dir.path("gyrofix.toml");
        std::fs::write(
            &cfg,
            config(
                &dir.0,
                &outputs.replace("{d}", &dir.0.display().to_string()),
            ),
        )
        .unwrap();
        Rig {
            dir,
            gyro: Some(gyro),
            att: Some(att),
            cfg,
        }
    }

    /// Rewrites the configuration file (before the daemon starts). The edit must change it, so a
    /// test never runs on the plain configuration believing it edited it.
    #[track_caller]
    fn edit_config(&self, edit: impl FnOnce(String) -> String) {
        let old = std::fs::read_to_string(&self.cfg).unwrap();
        let new = edit(old.clone());
        assert_ne!(new, old, "the edit left the configuration as it was");
        std::fs::write(&self.cfg, new).unwrap();
    }

    /// The serial output port `{d}/out` that [`SERIAL_OUT`] configures, and a reader of what the
    /// daemon writes to it. Keep the pty for as long as the output should stay plugged in.
    fn output(&self) -> (Pty, Lines) {
        let out = Pty::new(&self.dir.path("out"));
        let lines = out.reader();
        (out, lines)
    }

    /// The adapter of `which` is pulled: the feeder stops playing into it, its device path
    /// disappears and the line hangs up.
    fn unplug(&mut self, which: Instrument, feeder: &Feeder) {
        let (pty, played) = match which {
            Instrument::Gyro => (&mut self.gyro, &feeder.gyro),
            Instrument::Attitude => (&mut self.att, &feeder.attitude),
        };
        *played.lock().unwrap() = None;
        pty.take().expect("not plugged in").unplug();
    }

    /// A new adapter for `which` appears at the same device path, and the feeder plays into it.
    fn plug(&mut self, which: Instrument, feeder: &Feeder) {
        let (pty, played, name) = match which {
            Instrument::Gyro => (&mut self.gyro, &feeder.gyro, "gyro"),
            Instrument::Attitude => (&mut self.att, &feeder.attitude, "att"),
        };
        let p = Pty::new(&self.dir.path(name)).nonblocking();
        *played.lock().unwrap() = Some(p.master.try_clone().unwrap());
        *pty = Some(p);
    }

    /// A [`Feeder`] playing into the ptys plugged in.
    fn feeder(&self) -> Feeder {
        self.feeder_with(gyro_heading)
    }

    /// The same, the gyro heading `h` of the seconds since the start.
    fn feeder_with(&self, h: fn(f64) -> f64) -> Feeder {
        Feeder::start_with(
            self.gyro.as_ref().map(|p| p.master.try_clone().unwrap()),
            self.att.as_ref().map(|p| p.master.try_clone().unwrap()),
            h,
        )
    }

    /// The daemon, once it has opened both input lines. What waits on a line before the open is
    /// discarded (as on a real line nobody listened to), so a test that counts every line sent
    /// starts its feeder after this.
    fn daemon_listening(&self) -> Daemon {
        let d = self.daemon();
        d.wait_for_log(
            Duration::from_secs(10),
            "the daemon never opened both input lines",
            |log| log.matches("open line=").count() >= 2,
        );
        d
    }

    /// The daemon on this configuration, started now, with a log file of its own (the kill -9
    /// test starts two on one rig, and the first one's log must survive the second).
    fn daemon(&self) -> Daemon {
        static STARTED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = STARTED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Daemon::start(&self.cfg, &self.dir.path(&format!("stderr-{n}.log")))
    }
}

/// What `gyrofix status --json` answers, or None while the daemon does not (yet) answer.
fn snapshot(rig: &Rig) -> Option<Snapshot> {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("status")
        .arg("--json")
        .arg("--socket")
        .arg(rig.dir.path("status.sock"))
        .output()
        .unwrap();
    if !out.status.success() {
        return None;
    }
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

/// Asks `gyrofix status` until its answer satisfies `ok` or `timeout` passes. `Ok`: the answer
/// that did; `Err`: the last one seen, `{:?}`-formatted for the message (`None`: the daemon never
/// answered).
fn poll_status(
    rig: &Rig,
    timeout: Duration,
    mut ok: impl FnMut(&Snapshot) -> bool,
) -> Result<Snapshot, String> {
    let mut last = None;
    if wait_until(timeout, || {
        last = snapshot(rig);
        last.as_ref().is_some_and(&mut ok)
    }) {
        Ok(last.unwrap())
    } else {
        Err(format!("{last:?}"))
    }
}

/// The line `name` (`gyro`, `attitude`) in a status answer.
fn input_snapshot<'a>(s: &'a Snapshot, name: &str) -> &'a gyrofix::daemon::status::InputSnapshot {
    s.inputs
        .iter()
        .find(|i| i.name == name)
        .unwrap_or_else(|| panic!("no input {name}: {s:?}"))
}

/// Waits (up to 30 s) until at least `n` lines have come out on `lines`; fails the test with
/// `what` and the daemon's log otherwise.
#[track_caller]
fn wait_for_output(lines: &Lines, n: usize, d: &Daemon, what: &str) {
    assert!(
        wait_until(Duration::from_secs(30), || lines.len() >= n),
        "{what} ({} of {n} lines): {}",
        lines.len(),
        d.log()
    );
}

/// Checks that every line is a valid `$HEHDT` sentence with a heading the feeder's gyro
/// (100° ± 5°) plus a correction of a few degrees can give.
#[track_caller]
fn assert_corrected_hdt(lines: &[String]) {
    for l in lines {
        let (talker, kind, h) =
            parse_heading(l).unwrap_or_else(|| panic!("bad output sentence {l:?}"));
        assert_eq!((talker.as_str(), kind.as_str()), ("HE", "HDT"), "{l}");
        assert!((90.0..110.0).contains(&h), "{l}");
    }
}

/// How many lines of the daemon's `log` say `what` about the input line `line` (`line="gyro"`).
fn log_count(log: &str, what: &str, line: &str) -> usize {
    let line = format!("line=\"{line}\"");
    log.lines()
        .filter(|l| l.contains(what) && l.contains(&line))
        .count()
}

/// The status line the daemon logs as it exits, with every counter.
#[track_caller]
fn final_status(log: &str) -> &str {
    log.lines()
        .find(|l| l.contains("final status"))
        .unwrap_or_else(|| panic!("no final status in the log: {log}"))
}

/// The engine state saved in `dir` (the test configuration's `state/state.toml`), which must
/// parse.
fn saved_state(dir: &Path) -> EngineState {
    toml::from_str(&std::fs::read_to_string(dir.join("state/state.toml")).unwrap())
        .expect("state file parses")
}

/// What a replay of the daemon's own raw logs gives, through the same engine.
struct Replay {
    /// The sentences an output in `fmt` would have written.
    sentences: Vec<String>,
    /// The correction of the last of them.
    last_correction: Option<f64>,
    /// The pairs the engine counted.
    pairs: u64,
}

/// Replays the raw logs in `dir` through a fresh engine on `cfg`, writing what it emits as an
/// output in `fmt` would: what the daemon that wrote the logs must have sent.
fn replay(cfg: &Config, fmt: &OutputFormat, dir: &Path) -> Replay {
    let mut merge = LogMerge::open(&logs(dir, "gyro"), &logs(dir, "attitude")).unwrap();
    let mut engine = Engine::new(cfg);
    let mut sentences = Vec::new();
    let mut last_correction = None;
    merge.for_each(|t, input, _, line| {
        if let Some(c) = engine.handle(t, input, line) {
            if emits(&c, cfg.policy.startup) {
                let mut b = SentenceBuf::default();
                c.format(fmt, &mut b);
                sentences.push(b.as_str().trim_end().to_string());
                last_correction = Some(c.correction);
            }
        }
    });
    Replay {
        sentences,
        last_correction,
        pairs: engine.stats().pairs,
    }
}

/// The format of a `kind = "stdout"` output with no options: what the in-process runs write.
fn stdout_format() -> OutputFormat {
    output_format(
        &Config::parse("[[output]]\nkind = \"stdout\"\n", Path::new("x"))
            .unwrap()
            .output[0],
    )
}

/// The daemon in this process (`run_with`) on channels in place of ptys, without signals or
/// systemd: what `instruments` send is read as the lines' bytes, each sentence of its one output
/// arrives on `out`, and `stop` ends the run; `edges` wires them, for `run_with`.
struct ChannelRun {
    instruments: Instruments,
    out: tokio::sync::mpsc::Receiver<Vec<u8>>,
    stop: tokio::sync::watch::Sender<bool>,
    edges: Edges,
}

/// The gyro and the attitude receiver of a [`ChannelRun`].
struct Instruments {
    gyro: tokio::sync::mpsc::Sender<Vec<u8>>,
    attitude: tokio::sync::mpsc::Sender<Vec<u8>>,
}

/// A runtime with two worker threads, as the daemon's own.
fn two_worker_runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

impl ChannelRun {
    /// On `clock`, with one output called `output` in [`stdout_format`] whose channel holds
    /// `out_capacity` sentences.
    fn new(clock: Arc<dyn Clock>, output: &str, out_capacity: usize) -> ChannelRun {
        let (gtx, grx) = tokio::sync::mpsc::channel(64);
        let (atx, arx) = tokio::sync::mpsc::channel(64);
        let (otx, orx) = tokio::sync::mpsc::channel(out_capacity);
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let edges = Edges {
            clock,
            gyro: Some(InputSource::Bytes(grx)),
            attitude: Some(InputSource::Bytes(arx)),
            outputs: Some(vec![OutputSpec {
                name: output.into(),
                sink: OutputSink::Channel(otx),
                format: stdout_format(),
                queue: 64,
            }]),
            signals: false,
            notify: false,
            stop: Some(stop_rx),
            ..Edges::default()
        };
        ChannelRun {
            instruments: Instruments {
                gyro: gtx,
                attitude: atx,
            },
            out: orx,
            stop: stop_tx,
            edges,
        }
    }
}

impl Instruments {
    /// Plays sentence `n` of a 20 Hz gyro following [`gyro_heading`] and, on every other one, the
    /// attitude record of a GPS heading [`TRUE_CORRECTION`] ahead of it (as [`Feeder`] does).
    async fn play(&self, n: usize) {
        let t = n as f64 / 20.0;
        let h = gyro_heading(t);
        self.gyro
            .send(format!("{}\r\n", hdt("HE", h)).into_bytes())
            .await
            .unwrap();
        if n % 2 == 0 {
            self.attitude
                .send(format!("{}\r\n", att(t, h + TRUE_CORRECTION)).into_bytes())
                .await
                .unwrap();
        }
    }
}

#[test]
fn live_output_equals_the_replay_of_its_raw_logs_and_sigterm_leaves_complete_logs_and_state() {
    let rig = Rig::new("replay", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut feeder = rig.feeder();
    wait_for_output(&lines, 160, &d, "no output");
    feeder.stop();
    // Let the daemon read and write what is in flight.
    let n = lines.len();
    wait_until(Duration::from_secs(5), || {
        std::thread::sleep(Duration::from_millis(300));
        lines.len() == n
    });
    let (status, took) = d.term();
    let log = d.log();
    assert!(status.success(), "exit {status:?}: {log}");
    eprintln!("SIGTERM to exit: {took:?}");
    assert!(took < Duration::from_secs(4), "took {took:?} to exit");

    // Complete logs: every sentence the instruments sent is in the raw logs.
    let (g, a) = (logs(&rig.dir.0, "gyro"), logs(&rig.dir.0, "attitude"));
    assert_eq!(
        count_lines(&g),
        feeder.gyro_sent.load(SeqCst) as usize,
        "gyro log incomplete"
    );
    assert_eq!(
        count_lines(&a),
        feeder.attitude_sent.load(SeqCst) as usize,
        "attitude log incomplete"
    );
    let first = std::fs::read_to_string(&g[0])
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert!(
        first.len() > 28 && first.as_bytes()[26] == b'Z' && first[28..].starts_with("$HEHDT,"),
        "{first}"
    );
    // And the state, which parses.
    let state = saved_state(&rig.dir.0);
    assert!(state.anchor.is_some(), "{state:?}");

    // Replay of the raw logs == live output, sentence for sentence.
    let cfg = Config::load(&rig.cfg).unwrap();
    let engine_replay = replay(&cfg, &output_format(&cfg.output[0]), &rig.dir.0);
    let (expect, last) = (engine_replay.sentences, engine_replay.last_correction);
    let got = lines.all();
    assert_eq!(
        got.len(),
        expect.len(),
        "live {} vs replay {}",
        got.len(),
        expect.len()
    );
    for (i, (g, e)) in got.iter().zip(&expect).enumerate() {
        assert_eq!(g, e, "sentence {i} differs");
    }
    let last = last.unwrap();
    assert!((last - TRUE_CORRECTION).abs() < 0.05, "correction {last}");

    // And `gyrofix replay` itself agrees.
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"));
    cmd.arg("replay").arg("--config").arg(&rig.cfg);
    for p in &g {
        cmd.arg("--gyro").arg(p);
    }
    for p in &a {
        cmd.arg("--attitude").arg(p);
    }
    let r = cmd.output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = String::from_utf8(r.stdout).unwrap();
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "corrected_heading")
        .unwrap();
    let replayed: Vec<f64> = rows
        .map(|r| r.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let live = headings(&got);
    assert_eq!(replayed.len(), live.len());
    for (r, l) in replayed.iter().zip(&live) {
        assert!(wrap180(r - l).abs() <= 0.0051, "replay {r} vs live {l}");
    }
}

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
    std::thread::sleep(Duration::from_millis(2000));
    assert!(
        lines.since(gone + Duration::from_millis(500)).len() > 20,
        "output stopped with the attitude line"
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
    std::thread::sleep(Duration::from_millis(1500));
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
        std::thread::sleep(Duration::from_millis(300));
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

#[test]
fn a_blocked_or_missing_output_does_not_hold_the_others() {
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let port = sink.local_addr().unwrap().port();
    // A port nobody listens on (bound, then closed).
    let nobody = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let outputs = format!(
        "{}{}{}[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:{nobody}\"\n\n[[output]]\nkind = \"udp\"\naddr = \"127.0.0.1:{port}\"\nsentence = \"ths\"\ntalker = \"GP\"\n",
        serial_out(Path::new("{d}"), "blocked", "queue = 4"),
        serial_out(Path::new("{d}"), "missing", ""),
        serial_out(Path::new("{d}"), "out", "")
    );
    let rig = Rig::new("blocked", &outputs);
    let blocked = Pty::new(&rig.dir.path("blocked"));
    blocked.stop_output();
    let blocked_lines = blocked.reader();
    let (_out, lines) = rig.output();
    let udp = std::sync::Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
    let u = udp.clone();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    let rx = std::thread::spawn(move || {
        let mut b = [0u8; 256];
        while !s2.load(SeqCst) {
            if let Ok(n) = sink.recv(&mut b) {
                u.lock()
                    .unwrap()
                    .push(String::from_utf8_lossy(&b[..n]).into_owned());
            }
        }
    });
    let mut d = rig.daemon();
    let mut feeder = rig.feeder();
    wait_for_output(&lines, 200, &d, "no output");
    feeder.stop();
    std::thread::sleep(Duration::from_millis(700));
    d.term_ok();
    stop.store(true, SeqCst);
    rx.join().unwrap();
    let gyro = count_lines(&logs(&rig.dir.0, "gyro"));
    let datagrams = udp.lock().unwrap().clone();
    let serial = lines.len();
    eprintln!(
        "gyro {gyro}, serial {serial}, udp {}, blocked {}",
        datagrams.len(),
        blocked_lines.len()
    );
    // One sentence out per gyro sentence on every healthy output.
    assert_eq!(serial, gyro, "{}", d.log());
    assert_eq!(datagrams.len(), gyro, "{}", d.log());
    assert!(
        blocked_lines.len() < 5,
        "the blocked output was not blocked"
    );
    for s in &datagrams {
        assert!(s.ends_with("\r\n"), "{s:?}");
        let (talker, kind, _) = parse_heading(s.trim_end()).unwrap();
        assert_eq!((talker.as_str(), kind.as_str()), ("GP", "THS"));
    }
    let log = d.log();
    let fin = final_status(&log);
    assert!(fin.contains("out0{written=0"), "{fin}");
}

/// Resumes output on a line [`Pty::stop_output`] suspended (as XON would), through a second fd
/// on the slave: flow control belongs to the tty, not to one descriptor.
fn resume_output(pty: &Pty) {
    use std::os::unix::fs::OpenOptionsExt;
    let slave = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(nix::libc::O_NOCTTY | nix::libc::O_NONBLOCK)
        .open(&pty.link)
        .unwrap();
    nix::sys::termios::tcflow(&slave, nix::sys::termios::FlowArg::TCOON).expect("tcflow");
}

/// The gyro heading of sentence `n` in [`a_blocked_output_never_writes_a_stale_sentence_late`]:
/// a different one for every sentence (0.01° apart), so each output sentence says which gyro
/// sentence it answers, hence how old it is.
fn numbered_heading(n: usize) -> String {
    format!("{}.{:02}", 100 + n / 100, n % 100)
}

/// An output port that blocks (flow control: XOFF, a stalled USB adapter, a hung reader on a
/// virtual port) for longer than `stale_after` and then unblocks: what comes out after it must
/// not be older than `stale_after`, not even the sentence whose write had already begun when the
/// port blocked, and the sentences dropped for it are counted as stale.
///
/// The port is blocked with TCOOFF rather than by not reading: a pty whose reader stops buffers
/// some 64 KB, minutes of headings, before a write blocks.
#[test]
fn a_blocked_output_never_writes_a_stale_sentence_late() {
    use std::io::Write;
    use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
    use std::sync::Mutex;
    let rig = Rig::new("late", SERIAL_OUT);
    let stale_after = Config::load(&rig.cfg).unwrap().policy.stale_after.0;
    let (out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let t0 = Instant::now();
    // The gyro alone, without GPS: the daemon passes the heading through unchanged (correction 0,
    // flagged), so an output heading is the gyro heading it answers, to the hundredth.
    let sent: Arc<Mutex<Vec<Instant>>> = Arc::default();
    let stop = Arc::new(AtomicBool::new(false));
    let feeder = {
        let (sent, stop) = (sent.clone(), stop.clone());
        let mut g = rig.gyro.as_ref().unwrap().master.try_clone().unwrap();
        std::thread::spawn(move || {
            let start = Instant::now();
            let mut n = 0usize;
            while !stop.load(Relaxed) && n < 25_000 {
                let s = format!("{}\r\n", nmea(&format!("HEHDT,{},T", numbered_heading(n))));
                sent.lock().unwrap().push(Instant::now());
                let _ = g.write_all(s.as_bytes());
                n += 1;
                if let Some(w) = (start + Duration::from_millis(50) * n as u32)
                    .checked_duration_since(Instant::now())
                {
                    std::thread::sleep(w);
                }
            }
        })
    };
    // The age of each output sentence received since `t`: arrival minus the gyro sentence's send.
    let ages = |t: Instant| -> Vec<(Duration, String)> {
        let sent = sent.lock().unwrap();
        lines
            .0
            .lock()
            .unwrap()
            .iter()
            .filter(|(at, l)| *at >= t && !l.is_empty())
            .map(|(at, l)| {
                let (_, _, h) = parse_heading(l).unwrap_or_else(|| panic!("bad sentence {l:?}"));
                let n = ((h - 100.0) * 100.0).round() as usize;
                assert!(
                    n < sent.len() && l.contains(&format!(",{},", numbered_heading(n))),
                    "{l:?} answers no gyro sentence sent"
                );
                (at.saturating_duration_since(sent[n]), l.clone())
            })
            .collect()
    };
    wait_for_output(&lines, 40, &d, "no output");
    let before = ages(t0);
    let normal = before.iter().map(|(a, _)| *a).max().unwrap();
    eprintln!("unblocked: oldest of {} sentences {normal:?}", before.len());

    // Blocked for twice `stale_after`, then unblocked.
    out.stop_output();
    std::thread::sleep(stale_after * 2);
    let resumed = Instant::now();
    resume_output(&out);
    let s = poll_status(&rig, Duration::from_secs(30), |s| {
        ages(resumed).len() >= 40 && s.outputs[0].dropped_stale > 0
    })
    .unwrap_or_else(|last| {
        panic!(
            "after unblocking: {} sentences, status {last}\n{}",
            ages(resumed).len(),
            d.log()
        )
    });
    stop.store(true, Relaxed);
    feeder.join().unwrap();
    let after = ages(resumed);
    let (oldest, which) = after.iter().max_by_key(|(a, _)| *a).unwrap().clone();
    let o = &s.outputs[0];
    eprintln!(
        "after unblocking: {} sentences, the first {:?} old, the oldest {oldest:?} ({which}); \
         written {}, dropped_stale {}, dropped_full {}",
        after.len(),
        after[0].0,
        o.written,
        o.dropped_stale,
        o.dropped_full
    );
    // Arrival minus send also holds the trip in (feeder -> daemon) and out (daemon -> reader),
    // milliseconds normally; the slack is for a loaded machine, well under the 2 x stale_after a
    // sentence written late would show.
    let slack = Duration::from_millis(750);
    assert!(
        oldest <= stale_after + slack,
        "a sentence went out {oldest:?} after the gyro sent it ({which}), stale_after {stale_after:?}"
    );
    // The first write after the block starts on a fresh line (CR LF), in case an abandoned write
    // left half a sentence on the wire.
    assert_eq!(
        lines.since(resumed).first().map(String::as_str),
        Some(""),
        "{:?}",
        &lines.since(resumed)[..3]
    );
    let log = d.log();
    assert_eq!(
        log.matches("blocked: sentences not written").count(),
        1,
        "{log}"
    );
    assert_eq!(log.matches("writing again").count(), 1, "{log}");
    d.assert_running();
    d.term_ok();
}

/// An output port that blocks past `stale_after` (a write abandoned, maybe half a sentence on the
/// wire) and then fails (the adapter pulled while blocked) is reopened when it comes back, and the
/// first sentence on the reopened line starts on a fresh line (CR LF), so the ADCP's parser drops
/// the torn fragment instead of gluing it to that sentence. Before the block, from startup on, no
/// CR LF is added: one line per sentence.
#[test]
fn a_blocked_output_that_fails_and_is_reopened_starts_on_a_fresh_line() {
    let rig = Rig::new("resync", SERIAL_OUT);
    let (out, lines) = rig.output();
    let mut d = rig.daemon();
    let _feeder = rig.feeder();
    wait_for_output(&lines, 20, &d, "no output");
    let normal = lines.all();
    assert!(
        normal.iter().all(|l| parse_heading(l).is_some()),
        "before any fault, not one valid sentence per line: {:?}",
        &normal[..5]
    );

    // Blocked until a write is abandoned, then the adapter is pulled while still blocked.
    out.stop_output();
    d.wait_for_log(Duration::from_secs(30), "no write abandoned", |log| {
        log.contains("blocked: sentences not written")
    });
    out.unplug();
    d.wait_for_log(
        Duration::from_secs(30),
        "no write error after the hang-up",
        |log| log.contains("write failed"),
    );

    // Back: the first sentence on the reopened line starts with CR LF; then one per line.
    let (_out, lines) = rig.output();
    wait_for_output(&lines, 5, &d, "output not reopened");
    let got = lines.all();
    assert_eq!(
        got[0],
        "",
        "the first sentence after the reopen does not start on a fresh line: {:?}",
        &got[..5]
    );
    assert!(
        got[1..].iter().all(|l| parse_heading(l).is_some()),
        "{:?}",
        &got[..5]
    );
    d.assert_running();
    d.term_ok();
}

fn steady(_t: f64) -> f64 {
    100.0
}

#[test]
fn kill_9_and_restart_keeps_the_correction() {
    let rig = Rig::new("kill9", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder_with(steady);
    let corrected = hdt("HE", 100.0 + TRUE_CORRECTION);
    assert!(
        wait_until(Duration::from_secs(30), || lines
            .all()
            .iter()
            .rev()
            .take(40)
            .filter(|l| **l == corrected)
            .count()
            == 40),
        "no GPS correction: {:?} {}",
        lines.all().last(),
        d.log()
    );
    // The state is saved every second.
    std::thread::sleep(Duration::from_millis(2500));
    d.kill9();
    // Back without GPS: only the saved state knows the correction.
    feeder.attitude_on.store(false, SeqCst);
    let restart = Instant::now();
    let mut d = rig.daemon();
    assert!(
        wait_until(Duration::from_secs(30), || lines.since(restart).len() >= 40),
        "{}",
        d.log()
    );
    let after = lines.since(restart);
    assert!(
        after.iter().all(|l| *l == corrected),
        "after restart: {:?}\n{}",
        &after[..5],
        d.log()
    );
    assert!(d.log().contains("state restored"), "{}", d.log());
    d.term_ok();
}

#[test]
fn gpsd_reads_our_corrected_heading() {
    let rig = Rig::new(
        "gpsd",
        "[[output]]\nkind = \"serial\"\nport = \"{d}/out\"\nsentence = \"hdt\"\ntalker = \"GP\"\n",
    );
    let dir = &rig.dir;
    let (a, b) = (dir.path("out"), dir.path("gpsd-in"));
    let mut socat = std::process::Command::new("socat")
        .arg("-d")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("socat (apt-get install socat)");
    assert!(wait_until(Duration::from_secs(10), || a.exists() && b.exists()));
    let mut d = rig.daemon();
    let _feeder = rig.feeder_with(steady);
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let mut gpsd = std::process::Command::new("gpsd")
        .args(["-N", "-n", "-b", "-G"])
        .arg("-S")
        .arg(port.to_string())
        .arg("-F")
        .arg(dir.path("gpsd.sock"))
        .arg(&b)
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(dir.path("gpsd.log")).unwrap())
        .spawn()
        .expect("gpsd (apt-get install gpsd)");
    use std::io::{BufRead, BufReader, Write};
    let mut conn = None;
    wait_until(Duration::from_secs(10), || {
        conn = std::net::TcpStream::connect(("127.0.0.1", port)).ok();
        conn.is_some()
    });
    let mut conn = conn.expect("gpsd does not listen");
    conn.write_all(b"?WATCH={\"enable\":true,\"json\":true}\n")
        .unwrap();
    conn.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    let mut r = BufReader::new(conn);
    let want = 100.0 + TRUE_CORRECTION;
    let end = Instant::now() + Duration::from_secs(45);
    let mut seen = Vec::new();
    let mut found = None;
    while Instant::now() < end && found.is_none() {
        let mut l = String::new();
        if r.read_line(&mut l).is_err() || l.is_empty() {
            continue;
        }
        if l.contains("\"class\":\"ATT\"") || l.contains("\"class\":\"HDT\"") {
            if let Some(i) = l.find("\"heading\":") {
                let v: f64 = l[i + 10..]
                    .split([',', '}'])
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap();
                if (v - want).abs() < 0.01 {
                    found = Some(l.clone());
                }
            }
        }
        seen.push(l);
    }
    let _ = gpsd.kill();
    let _ = gpsd.wait();
    let (status, _) = d.term();
    let _ = socat.kill();
    let _ = socat.wait();
    assert!(
        found.is_some(),
        "gpsd never reported heading {want}: {:?}\ngpsd: {}\ngyrofix: {}",
        &seen[seen.len().saturating_sub(5)..],
        std::fs::read_to_string(dir.path("gpsd.log")).unwrap_or_default(),
        d.log()
    );
    eprintln!("gpsd: {}", found.unwrap().trim());
    assert!(status.success());
}

/// Runs `gyrofix run --config cfg`, which must refuse to start (exit non-zero); returns what it
/// said on stderr.
#[track_caller]
fn run_refused(cfg: &Path) -> String {
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("run")
        .arg("--config")
        .arg(cfg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert!(
        !r.status.success(),
        "gyrofix run did not refuse {}: {err}",
        cfg.display()
    );
    err
}

#[test]
fn a_bad_config_exits_non_zero_naming_file_line_and_key() {
    let dir = Scratch::new("badcfg");
    let cfg = dir.path("gyrofix.toml");
    std::fs::write(&cfg, "[gyro]\nbaud = 4800\nprot = \"/dev/ttyUSB0\"\n").unwrap();
    let err = run_refused(&cfg);
    assert!(
        err.contains(&format!("{}:3: key `gyro.prot`", cfg.display())),
        "{err}"
    );

    // A required port that is not there is an error too; a port that is not required is waited for.
    std::fs::write(
        &cfg,
        format!(
            "[gyro]\nport = \"{}/nope\"\nrequired = true\n",
            dir.0.display()
        ),
    )
    .unwrap();
    let err = run_refused(&cfg);
    assert!(err.contains("does not exist (required = true)"), "{err}");
}

#[test]
fn sd_notify_ready_watchdog_status_stopping() {
    let rig = Rig::new("notify", SERIAL_OUT);
    let _out = Pty::new(&rig.dir.path("out"));
    let sock_path = rig.dir.path("notify.sock");
    let sock = std::os::unix::net::UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut d = Daemon::start_with(
        &rig.cfg,
        &rig.dir.path("stderr.log"),
        &[("NOTIFY_SOCKET", sock_path.to_str().unwrap())],
    );
    let _feeder = rig.feeder();
    let mut got = String::new();
    let mut buf = [0u8; 4096];
    let mut read = |got: &mut String| {
        if let Ok(n) = sock.recv(&mut buf) {
            got.push_str(&String::from_utf8_lossy(&buf[..n]));
            got.push('\n');
        }
    };
    assert!(
        wait_until(Duration::from_secs(30), || {
            read(&mut got);
            got.contains("READY=1") && got.contains("WATCHDOG=1") && got.contains("STATUS=")
        }),
        "{got}\n{}",
        d.log()
    );
    let ready = got.find("READY=1").unwrap();
    assert!(got[ready..].contains("WATCHDOG=1"), "{got}");
    d.signal(nix::sys::signal::SIGTERM);
    assert!(
        wait_until(Duration::from_secs(10), || {
            read(&mut got);
            got.contains("STOPPING=1")
        }),
        "{got}"
    );
    let st = wait_timeout(&mut d.child, Duration::from_secs(10)).unwrap();
    assert!(st.success());
}

/// The system clock stepping forwards into the middle of the next UTC day and back an hour,
/// injected through the clock seam
/// (in process: faketime would step the monotonic clock too, or not at all, depending on its
/// settings, and cannot step in the middle of a run without a file it polls; the seam is exactly
/// what the daemon reads). No crash, one output per gyro sentence throughout, the correction stays
/// the GPS's, and the raw log rotates to the day of the stamps.
#[test]
fn clock_steps_neither_crash_nor_corrupt() {
    use gyrofix::daemon::clock::{OffsetClock, SystemClock};
    let dir = Scratch::new("clock");
    let cfg = Config::parse(&config(&dir.0, ""), &dir.path("gyrofix.toml")).unwrap();
    let rt = two_worker_runtime();
    rt.block_on(async {
        let clock = OffsetClock::new(SystemClock);
        // To noon tomorrow, whatever the time now: the hour back must stay in tomorrow's raw
        // log (a step back over midnight splits the logs' order; see README, Known limits).
        let day = 86_400_000_000;
        let forward = day + (day / 2 - SystemClock.utc().rem_euclid(day));
        let ChannelRun {
            instruments,
            out: mut orx,
            stop,
            edges,
        } = ChannelRun::new(Arc::new(clock.clone()), "test", 4096);
        let daemon = tokio::spawn(run_with(cfg.clone(), edges));
        let mut sent = 0usize;
        let mut tick = tokio::time::interval(Duration::from_millis(50));
        for n in 0..200 {
            tick.tick().await;
            match n {
                60 => clock.step(forward),
                120 => clock.step(-3_600_000_000),
                _ => {}
            }
            instruments.play(n).await;
            sent += 1;
        }
        tokio::time::sleep(Duration::from_millis(300)).await;
        stop.send(true).unwrap();
        let report = tokio::time::timeout(Duration::from_secs(10), daemon)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        let mut out = Vec::new();
        while let Ok(s) = orx.try_recv() {
            out.push(String::from_utf8(s).unwrap().trim_end().to_string());
        }
        assert_eq!(out.len(), sent, "{}", report.status);
        // Every sentence valid; the last ones carry the GPS correction to the played gyro.
        for (n, s) in out.iter().enumerate() {
            let (_, _, h) = parse_heading(s).unwrap_or_else(|| panic!("{s}"));
            let c = wrap180(h - gyro_heading(n as f64 / 20.0));
            if n >= 20 && n % 60 > 5 {
                assert!(
                    (c - TRUE_CORRECTION).abs() < 0.1,
                    "sentence {n}: {s} correction {c}: {}",
                    report.status
                );
            }
        }
        assert_eq!(
            logs(&dir.0, "gyro").len(),
            2,
            "rotation to the stepped day: {:?}",
            logs(&dir.0, "gyro")
        );
        // The raw logs, replayed, give what went out: across both steps and the rotation.
        let replayed = replay(&cfg, &stdout_format(), &dir.0);
        assert_eq!(replayed.sentences, out, "{}", report.status);
        assert!(
            report.status.contains(&format!("pairs={}", replayed.pairs)),
            "{}: {:?}",
            report.status,
            replayed.pairs
        );
        // The step forward is marked in the gyro log, so neither the daemon nor the replay
        // took the day the stamps skip for a gyro restart; the step back shows in the stamps.
        let markers: Vec<String> = logs(&dir.0, "gyro")
            .iter()
            .flat_map(|p| {
                std::fs::read_to_string(p)
                    .unwrap()
                    .lines()
                    .map(String::from)
                    .collect::<Vec<_>>()
            })
            .filter(|l| l.contains(" #GYROFIX,"))
            .collect();
        assert_eq!(markers.len(), 1, "{markers:?}");
        let marked: f64 = markers[0].rsplit(',').next().unwrap().parse().unwrap();
        assert!(
            (marked - forward as f64 * 1e-6).abs() < 0.5,
            "{} for {forward} µs",
            markers[0]
        );
        assert!(
            report.status.contains("clock step: 2") && !report.status.contains("gyro restart"),
            "{}",
            report.status
        );
    });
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
        let line = nmea(&format!(
            "PASHR,ATT,{:.4},{:.4},0.0390,-0.9052,0.0024,0.0144,1",
            400_000.0 + k as f64 / 10.0,
            gyro_heading(0.0)
        ));
        std::io::Write::write_all(&mut att, format!("{line}\r\n").as_bytes()).unwrap();
        k += 1;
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

/// A raw-log directory and a state path that cannot be written (a full or read-only disk looks
/// the same to the daemon): reported once, and the heading keeps going out, one per gyro sentence.
#[test]
fn a_failing_disk_never_stops_the_heading() {
    let rig = Rig::new("disk", SERIAL_OUT);
    // Make the log dir and the state dir impossible: their parent is a regular file.
    let d = rig.dir.0.display().to_string();
    std::fs::write(rig.dir.path("file"), "not a directory").unwrap();
    rig.edit_config(|text| {
        text.replace(
            &format!("dir = \"{d}/log\""),
            &format!("dir = \"{d}/file/log\""),
        )
        .replace(
            &format!("path = \"{d}/state/state.toml\""),
            &format!("path = \"{d}/file/state.toml\""),
        )
    });
    let (_out, lines) = rig.output();
    let mut d = rig.daemon_listening();
    let mut feeder = rig.feeder();
    wait_for_output(&lines, 100, &d, "no output");
    feeder.stop();
    std::thread::sleep(Duration::from_millis(700));
    let log = d.term_ok();
    assert_eq!(lines.len() as u64, feeder.gyro_sent.load(SeqCst), "{log}");
    assert_eq!(log.matches("raw log failing").count(), 1, "{log}");
    assert_eq!(log.matches("cannot save the state").count(), 1, "{log}");
}

/// A corrupt state file is set aside and never fatal; under `startup = "silent"` nothing goes
/// out before a correction exists, then the corrected heading does.
#[test]
fn a_corrupt_state_is_set_aside_and_silent_startup_waits_for_a_correction() {
    let rig = Rig::new(
        "corrupt",
        &format!("{SERIAL_OUT}\n[[output]]\nkind = \"stdout\"\ntalker = \"GP\"\n"),
    );
    rig.edit_config(|text| text.replace("[policy]\n", "[policy]\nstartup = \"silent\"\n"));
    std::fs::create_dir_all(rig.dir.path("state")).unwrap();
    std::fs::write(rig.dir.path("state/state.toml"), "this is = not [a state\n").unwrap();
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder_with(steady);
    feeder.attitude_on.store(false, SeqCst);
    assert!(
        wait_until(Duration::from_secs(30), || count_lines(&logs(
            &rig.dir.0, "gyro"
        )) >= 40),
        "{}",
        d.log()
    );
    assert_eq!(lines.len(), 0, "silent start-up emitted {:?}", lines.all());
    feeder.attitude_on.store(true, SeqCst);
    wait_for_output(&lines, 10, &d, "no output once the GPS is back");
    let want = hdt("HE", 100.0 + TRUE_CORRECTION);
    assert!(lines.all().iter().all(|l| *l == want), "{:?}", lines.all());
    d.term_ok();
    // The stdout output carried the same sentences, with its own talker.
    let serial = lines.all();
    let stdout: Vec<String> = d
        .stdout()
        .lines()
        .map(|l| l.trim_end().to_string())
        .collect();
    assert_eq!(stdout.len(), serial.len(), "{stdout:?}");
    assert!(
        stdout
            .iter()
            .all(|l| *l == hdt("GP", 100.0 + TRUE_CORRECTION)),
        "{stdout:?}"
    );
    let aside: Vec<_> = std::fs::read_dir(rig.dir.path("state"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with("state.toml.bad-")
        })
        .collect();
    assert_eq!(aside.len(), 1, "{}", d.log());
    // And the good state written since parses.
    let s = saved_state(&rig.dir.0);
    assert!(s.anchor.is_some());
}

/// SIGHUP reopens the raw logs, as logrotate needs: the moved file is closed, a new one is made.
#[test]
fn sighup_reopens_the_raw_logs() {
    let rig = Rig::new("hup", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let _feeder = rig.feeder();
    assert!(wait_until(Duration::from_secs(30), || lines.len() >= 20
        && !logs(&rig.dir.0, "gyro").is_empty()));
    let g = logs(&rig.dir.0, "gyro").remove(0);
    let rotated = rig.dir.path("rotated.log");
    std::fs::rename(&g, &rotated).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    d.signal(nix::sys::signal::SIGHUP);
    assert!(
        wait_until(Duration::from_secs(10), || g.exists()
            && count_lines(std::slice::from_ref(&g)) > 5),
        "{}",
        d.log()
    );
    let before = count_lines(std::slice::from_ref(&rotated));
    std::thread::sleep(Duration::from_millis(1000));
    assert_eq!(
        count_lines(std::slice::from_ref(&rotated)),
        before,
        "still writing the rotated file"
    );
    d.assert_running();
    d.term_ok();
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

/// The systemd unit: `systemd-analyze verify` silent, offline security exposure 2.0 or lower.
#[test]
fn the_systemd_unit_verifies_and_is_hardened() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("systemd/verify.sh");
    let r = std::process::Command::new("sh")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_gyrofix"))
        .output()
        .expect("sh systemd/verify.sh (needs systemd-analyze: apt-get install systemd)");
    let out = String::from_utf8_lossy(&r.stdout).to_string() + &String::from_utf8_lossy(&r.stderr);
    eprintln!("{out}");
    assert!(r.status.success(), "{out}");
}

/// The seam the demo uses: simulated instruments on channels, [`SimClock`] on tokio's paused,
/// auto-advancing clock. Ten minutes of ship time run in a moment, through the same tasks,
/// channels and engine, with every timer (state interval, staleness) on the simulated clock.
#[test]
fn simulated_time_runs_the_same_pipeline_fast() {
    use gyrofix::daemon::clock::SimClock;
    let dir = Scratch::new("sim");
    let cfg = Config::parse(&config(&dir.0, ""), &dir.path("gyrofix.toml")).unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .start_paused(true)
        .build()
        .unwrap();
    let wall = Instant::now();
    rt.block_on(async {
        let start_utc = 1_796_000_000_000_000; // 2026-11-30
        let clock = SimClock::new(start_utc);
        let ChannelRun {
            instruments,
            out: mut orx,
            stop,
            edges,
        } = ChannelRun::new(Arc::new(clock), "sim", 64);
        let (ctx, mut crx) = tokio::sync::mpsc::channel(16_384);
        let edges = Edges {
            corrected: Some(ctx),
            ..edges
        };
        let daemon = tokio::spawn(run_with(cfg, edges));
        let collector = tokio::spawn(async move {
            let mut v = Vec::new();
            while let Some(s) = orx.recv().await {
                v.push(String::from_utf8(s).unwrap().trim_end().to_string());
            }
            v
        });
        let n_total = 20 * 600;
        let mut tick = tokio::time::interval(Duration::from_millis(50));
        for n in 0..n_total {
            tick.tick().await;
            if n % 200 == 0 {
                // Real time for the raw-log thread, which does not run on the simulated clock: at
                // this speed it would otherwise fall behind and drop lines (counted, as a full
                // disk would).
                std::thread::sleep(Duration::from_millis(3));
            }
            instruments.play(n).await;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
        stop.send(true).unwrap();
        let report = daemon.await.unwrap().unwrap();
        let out = collector.await.unwrap();
        assert_eq!(out.len(), n_total, "{}", report.status);
        let mut tapped = 0;
        while let Ok(c) = crx.try_recv() {
            assert!((0.0..360.0).contains(&c.corrected_heading));
            tapped += 1;
        }
        assert_eq!(tapped, n_total);
        let (_, _, last) = parse_heading(out.last().unwrap()).unwrap();
        let c = wrap180(last - gyro_heading((n_total - 1) as f64 / 20.0));
        assert!(
            (c - TRUE_CORRECTION).abs() < 0.02,
            "correction {c}: {}",
            report.status
        );
        // The raw log spans the ten simulated minutes; the state was saved on the simulated clock.
        let g = std::fs::read_to_string(&logs(&dir.0, "gyro")[0]).unwrap();
        let stamp =
            |l: &str| gyrofix::time::parse_iso(l.split(' ').next().unwrap().as_bytes()).unwrap();
        let span = stamp(g.lines().last().unwrap()) - stamp(g.lines().next().unwrap());
        assert!(
            (span - 600_000_000).abs() < 1_000_000,
            "span {span}: {}",
            report.status
        );
        let s = saved_state(&dir.0);
        assert!(
            s.saved_at >= start_utc + 599_000_000,
            "saved at {}",
            s.saved_at
        );
    });
    eprintln!("10 simulated minutes in {:?}", wall.elapsed());
}

/// A port that is not there at start (and not `required`) is waited for, not an error.
#[test]
fn a_port_missing_at_start_is_waited_for() {
    let mut rig = Rig::new("missing", SERIAL_OUT);
    rig.gyro.take().unwrap().unplug();
    let (_out, lines) = rig.output();
    let mut d = rig.daemon();
    let feeder = rig.feeder();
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
        name: "gyro",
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
    assert!(wait_until(Duration::from_secs(5), || c.opens.load(Relaxed) == 1));
    tokio::time::sleep(Duration::from_millis(200)).await;
    let full = format!("{}\r\n", hdt("HE", 100.0));
    p1.master.write_all(full.as_bytes()).unwrap();
    p1.master.write_all(b"$HEHDT,10").unwrap(); // cut here by the unplug
    tokio::time::sleep(Duration::from_millis(300)).await;
    p1.unplug();
    let mut p2 = Pty::new(&link);
    assert!(wait_until(Duration::from_secs(5), || c.opens.load(Relaxed) == 2));
    tokio::time::sleep(Duration::from_millis(200)).await;
    p2.master.write_all(full.as_bytes()).unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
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

/// A task that panics (here the gyro input's reader) stops the daemon with an error naming it,
/// for systemd to restart it (`Restart=always`): before, the fusion task went on feeding the
/// watchdog while no gyro line could ever arrive again.
#[test]
fn a_panicking_task_stops_the_daemon_with_an_error() {
    struct Boom;
    impl tokio::io::AsyncRead for Boom {
        fn poll_read(
            self: std::pin::Pin<&mut Self>,
            _: &mut std::task::Context<'_>,
            _: &mut tokio::io::ReadBuf<'_>,
        ) -> std::task::Poll<std::io::Result<()>> {
            panic!("the reader failed");
        }
    }
    let dir = Scratch::new("panic");
    let cfg = Config::parse(&config(&dir.0, ""), &dir.path("gyrofix.toml")).unwrap();
    let rt = two_worker_runtime();
    // The attitude channel stays open (`_instruments`): the daemon must not end for want of input.
    let ChannelRun {
        instruments: _instruments,
        out: _out,
        stop: _stop,
        edges,
    } = ChannelRun::new(Arc::new(gyrofix::daemon::clock::SystemClock), "o", 64);
    let edges = Edges {
        gyro: Some(InputSource::Reader(Box::new(Boom))),
        ..edges
    };
    let r = rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(20), run_with(cfg, edges)).await
    });
    let Err(err) = r.expect("the daemon ran on") else {
        panic!("stopped without an error")
    };
    assert!(err.contains("gyro input task panicked"), "{err}");
}

/// A notify socket that nobody reads (PID 1 busy, as in a long `daemon-reload`) fills after ten
/// datagrams; a blocking send then held the fusion task, and with it the heading, until PID 1
/// read again. The heading must go on.
#[test]
fn a_notify_socket_nobody_reads_does_not_hold_the_heading() {
    let rig = Rig::new("notify-full", SERIAL_OUT);
    let (_out, lines) = rig.output();
    let sock_path = rig.dir.path("notify.sock");
    let _sock = std::os::unix::net::UnixDatagram::bind(&sock_path).unwrap(); // never read
    let mut d = Daemon::start_with(
        &rig.cfg,
        &rig.dir.path("stderr.log"),
        &[("NOTIFY_SOCKET", sock_path.to_str().unwrap())],
    );
    let _feeder = rig.feeder();
    wait_for_output(&lines, 40, &d, "no output");
    // READY, STATUS and a WATCHDOG a second: the queue of ten is full within ten seconds.
    let from = Instant::now();
    std::thread::sleep(Duration::from_secs(16));
    let got = lines.since(from + Duration::from_secs(12));
    assert!(
        got.len() > 40,
        "{} sentences in the last 4 s: {}",
        got.len(),
        d.log()
    );
    d.assert_running();
    d.term_ok();
}
