//! `gyrofix simulate`: writes a simulated run as the daemon's raw logs plus the truth.
//!
//! One raw log per instrument, named as the daemon's default configuration names them:
//! `DIR/gyro.log` and `DIR/attitude.log`, and with `--gyros 2` / `--receivers 2` also
//! `DIR/gyro2.log` / `DIR/attitude2.log`. One line per sentence in the raw-log format
//! (`1992-11-29T00:00:00.000123Z $HEHDT,181.20,T*1F`, LF). `DIR/truth.csv` has one row per gyro
//! line: `time,true_heading,gyro_heading,true_correction,gps_available,speed_kn,latitude`, and
//! with two gyros a last column `gyro` naming the gyro of the row (`gyro` or `gyro2`), so a
//! scorer can score whichever gyro the output follows. Streaming and buffered: a month of
//! simulated time writes in constant memory.

use crate::engine::Input;
use crate::sim::{AttitudeKind, Scenario, SimConfig, Simulator, Truth};
use crate::time::format_iso;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Write a simulated run (ship, gyro with its errors, GPS with outages) as raw logs plus the truth.
///
/// Writes DIR/gyro.log and DIR/attitude.log in the daemon's raw-log format (and gyro2.log,
/// attitude2.log for second units), and DIR/truth.csv (time, true_heading, gyro_heading,
/// true_correction, gps_available, speed_kn, latitude, and gyro with two gyros), to try
/// `gyrofix replay` and `gyrofix fit` without a ship.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct SimulateArgs {
    /// box, drake, powerfail or stationary.
    #[arg(long, default_value = "box")]
    pub scenario: Scenario,
    /// Hours of ship time.
    #[arg(long, default_value_t = 24.0)]
    pub hours: f64,
    /// Random seed: the same seed, the same run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory for gyro.log, attitude.log and truth.csv (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Gyro sentences per second.
    #[arg(long, default_value_t = 5.0)]
    pub gyro_hz: f64,
    /// Attitude records per second.
    #[arg(long, default_value_t = 2.0)]
    pub attitude_hz: f64,
    /// ashtech, posmv or seapath.
    #[arg(long, default_value = "ashtech")]
    pub attitude_format: AttitudeKind,
    /// No bad records or damaged lines.
    #[arg(long)]
    pub no_faults: bool,
    /// Gyros, 1 or 2: the second (gyro2.log) reads about 1° lower, with its own error curve.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub gyros: usize,
    /// Attitude receivers, 1 or 2: the second (attitude2.log) reads +0.84°, with its own gaps.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub receivers: usize,
    /// The primary gyro sends nothing for HOURS from START_H hours into the run.
    #[arg(long, value_name = "START_H,HOURS", value_parser = parse_gyro_fail)]
    pub gyro_fail: Option<(f64, f64)>,
    /// Time constant of the gyro's first-order response, seconds: how far its heading trails a
    /// turn (rate × SECS) and how much of the wave yaw it smooths away. 0: it follows at once.
    #[arg(long, default_value_t = 0.8, value_name = "SECS")]
    pub gyro_response: f64,
    /// The gyro's pure delay, seconds (0 to 5): each sentence carries the (lagged) heading of
    /// SECS before it is sent, as a gyro's filtering and output buffering hold it back.
    #[arg(long, default_value_t = 0.0, value_name = "SECS")]
    pub gyro_delay: f64,
    /// How slowly the gyro's heading-dependent error settles after a course change, a time
    /// constant (e.g. `10min`): a real gyro's error takes minutes to reach its new value after a
    /// turn. 0s: at once.
    #[arg(long, default_value = "0s", value_name = "DURATION", value_parser = parse_settle)]
    pub gyro_settle: f64,
    /// Latency of the GPS attitude records, seconds (0 to 5): each describes the ship SECS
    /// before it arrives.
    #[arg(long, default_value_t = 0.2, value_name = "SECS")]
    pub attitude_latency: f64,
}

/// A settling time constant (`10min`, `600s`, `0s`), in seconds.
pub(crate) fn parse_settle(s: &str) -> Result<f64, String> {
    humantime::parse_duration(s.trim())
        .map(|d| d.as_secs_f64())
        .map_err(|e| format!("{s:?} is not a duration like 10min or 600s ({e})"))
}

/// `START_H,HOURS`, e.g. `1,0.5`.
pub(crate) fn parse_gyro_fail(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("expected START_H,HOURS (hours into the run, then how long), not {s:?}");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let num = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    match (num(a), num(b)) {
        (Some(at), Some(hours)) if at >= 0.0 && hours > 0.0 => Ok((at, hours)),
        (Some(_), Some(_)) => Err(format!(
            "{s:?}: the start must be 0 or more and the duration more than 0 hours"
        )),
        _ => Err(bad()),
    }
}

impl SimulateArgs {
    pub fn config(&self) -> SimConfig {
        SimConfig {
            scenario: self.scenario,
            hours: self.hours,
            seed: self.seed,
            gyro_hz: self.gyro_hz,
            attitude_hz: self.attitude_hz,
            attitude_format: self.attitude_format,
            faults: !self.no_faults,
            gyros: self.gyros,
            receivers: self.receivers,
            gyro_fail: self.gyro_fail,
            gyro_lag_s: self.gyro_response,
            gyro_delay_s: self.gyro_delay,
            gyro_settle_s: self.gyro_settle,
            attitude_latency_s: self.attitude_latency,
            ..SimConfig::default()
        }
    }
}

/// What a run wrote (all gyros', all receivers' lines).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Written {
    pub gyro_lines: u64,
    pub attitude_lines: u64,
}

fn create(dir: &Path, name: &str) -> Result<BufWriter<File>, String> {
    let p = dir.join(name);
    File::create(&p)
        .map(|f| BufWriter::with_capacity(1 << 16, f))
        .map_err(|e| format!("{}: {e}", p.display()))
}

/// One raw-log line: timestamp, space, sentence, LF.
fn log_line(w: &mut impl Write, t: crate::time::Micros, line: &str) -> std::io::Result<()> {
    let mut ts = [0u8; 27];
    format_iso(t, &mut ts);
    w.write_all(&ts)?;
    w.write_all(b" ")?;
    w.write_all(line.as_bytes())?;
    w.write_all(b"\n")
}

/// One row of truth.csv; `gyro` names the gyro with two of them, and is `None` with one.
fn truth_row(w: &mut impl Write, t: &Truth, gyro: Option<&str>) -> std::io::Result<()> {
    let mut ts = [0u8; 27];
    format_iso(t.t, &mut ts);
    w.write_all(&ts)?;
    write!(
        w,
        ",{:.4},{:.2},{:.4},{},{:.2},{:.6}",
        t.true_heading, t.gyro_heading, t.true_correction, t.gps_available, t.speed_kn, t.latitude
    )?;
    if let Some(g) = gyro {
        write!(w, ",{g}")?;
    }
    w.write_all(b"\n")
}

pub const TRUTH_HEADER: &str =
    "time,true_heading,gyro_heading,true_correction,gps_available,speed_kn,latitude";
/// With two gyros: the same columns, then the gyro of the row.
pub const TRUTH_HEADER_GYROS: &str =
    "time,true_heading,gyro_heading,true_correction,gps_available,speed_kn,latitude,gyro";

/// The name of instrument `unit` of a kind (`gyro`, `gyro2`; `attitude`, `attitude2`): the
/// daemon's default configuration names, and the stem of its raw log.
pub fn unit_name(input: Input, unit: usize) -> String {
    let kind = match input {
        Input::Gyro => "gyro",
        Input::Attitude => "attitude",
    };
    if unit == 0 {
        kind.to_string()
    } else {
        format!("{kind}{}", unit + 1)
    }
}

/// An open raw log and its file name.
struct Log {
    name: String,
    w: BufWriter<File>,
}

fn logs(dir: &Path, input: Input, n: usize) -> Result<Vec<Log>, String> {
    (0..n)
        .map(|u| {
            let name = format!("{}.log", unit_name(input, u));
            Ok(Log {
                w: create(dir, &name)?,
                name,
            })
        })
        .collect()
}

/// Runs the simulation into `dir` (created if missing) and says how many lines it wrote.
pub fn write_run(cfg: SimConfig, dir: &Path) -> Result<Written, String> {
    let sim = Simulator::new(cfg)?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut gyros = logs(dir, Input::Gyro, cfg.gyros)?;
    let mut atts = logs(dir, Input::Attitude, cfg.receivers)?;
    let mut truth = create(dir, "truth.csv")?;
    let io = |name: &str, e: std::io::Error| format!("{}: {e}", dir.join(name).display());
    let header = if cfg.gyros > 1 {
        TRUTH_HEADER_GYROS
    } else {
        TRUTH_HEADER
    };
    writeln!(truth, "{header}").map_err(|e| io("truth.csv", e))?;
    let gyro_names: Vec<String> = (0..cfg.gyros).map(|u| unit_name(Input::Gyro, u)).collect();
    let mut n = Written::default();
    for ev in sim {
        match ev.input {
            Input::Gyro => {
                let log = &mut gyros[ev.unit];
                log_line(&mut log.w, ev.t, &ev.line).map_err(|e| io(&log.name, e))?;
                if let Some(t) = &ev.truth {
                    let name = (cfg.gyros > 1).then(|| gyro_names[ev.unit].as_str());
                    truth_row(&mut truth, t, name).map_err(|e| io("truth.csv", e))?;
                }
                n.gyro_lines += 1;
            }
            Input::Attitude => {
                let log = &mut atts[ev.unit];
                log_line(&mut log.w, ev.t, &ev.line).map_err(|e| io(&log.name, e))?;
                n.attitude_lines += 1;
            }
        }
    }
    for log in gyros.iter_mut().chain(atts.iter_mut()) {
        log.w.flush().map_err(|e| io(&log.name, e))?;
    }
    truth.flush().map_err(|e| io("truth.csv", e))?;
    Ok(n)
}

/// `gyrofix simulate ...`.
pub fn run(args: &SimulateArgs) -> Result<(), String> {
    let n = write_run(args.config(), &args.out)?;
    let units = if (args.gyros, args.receivers) == (1, 1) {
        String::new()
    } else {
        format!(" ({} gyros, {} receivers)", args.gyros, args.receivers)
    };
    say!(
        "simulate: {} {} h, seed {}{units}: {} gyro lines, {} attitude lines in {}",
        args.scenario,
        args.hours,
        args.seed,
        n.gyro_lines,
        n.attitude_lines,
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: SimulateArgs,
    }

    #[test]
    fn parses_the_documented_flags() {
        let c = Cli::parse_from([
            "gyrofix",
            "--scenario",
            "drake",
            "--hours",
            "1.5",
            "--seed",
            "7",
            "--out",
            "/tmp/x",
            "--gyro-hz",
            "10",
            "--attitude-hz",
            "1",
            "--attitude-format",
            "seapath",
            "--no-faults",
        ]);
        let cfg = c.args.config();
        assert_eq!(cfg.scenario, Scenario::Drake);
        assert_eq!(
            (cfg.hours, cfg.seed, cfg.gyro_hz, cfg.attitude_hz),
            (1.5, 7, 10.0, 1.0)
        );
        assert_eq!(cfg.attitude_format, AttitudeKind::Seapath);
        assert!(!cfg.faults);
        let d = Cli::parse_from(["gyrofix", "--out", "o"]).args.config();
        assert_eq!(d, SimConfig::default());
        assert!(Cli::try_parse_from(["gyrofix", "--out", "o", "--scenario", "grid"]).is_err());
    }

    #[test]
    fn parses_the_gyro_response_flags() {
        let c = Cli::parse_from([
            "gyrofix",
            "--out",
            "o",
            "--gyro-response",
            "0.5",
            "--gyro-delay",
            "0.4",
            "--gyro-settle",
            "10min",
            "--attitude-latency",
            "0.35",
        ]);
        let cfg = c.args.config();
        assert_eq!(
            (
                cfg.gyro_lag_s,
                cfg.gyro_delay_s,
                cfg.gyro_settle_s,
                cfg.attitude_latency_s
            ),
            (0.5, 0.4, 600.0, 0.35)
        );
        assert_eq!(parse_settle("1h 30min"), Ok(5400.0));
        assert!(parse_settle("10").unwrap_err().contains("10min"));
        // Out of range: parsed, and the configuration says what is wrong.
        let far = Cli::parse_from(["gyrofix", "--out", "o", "--gyro-delay", "6"]);
        assert_eq!(
            write_run(far.args.config(), Path::new("/nonexistent/never")).unwrap_err(),
            "gyro_delay_s must be in [0, 5], not 6"
        );
    }

    #[test]
    fn writes_logs_and_truth() {
        let dir = std::env::temp_dir().join(format!("gyrofix-sim-{}", std::process::id()));
        let args = SimulateArgs {
            scenario: Scenario::Box,
            hours: 0.05,
            seed: 3,
            out: dir.clone(),
            gyro_hz: 5.0,
            attitude_hz: 2.0,
            attitude_format: AttitudeKind::Ashtech,
            no_faults: true,
            gyros: 1,
            receivers: 1,
            gyro_fail: None,
            gyro_response: 0.8,
            gyro_delay: 0.0,
            gyro_settle: 0.0,
            attitude_latency: 0.2,
        };
        run(&args).unwrap();
        let gyro = std::fs::read_to_string(dir.join("gyro.log")).unwrap();
        let truth = std::fs::read_to_string(dir.join("truth.csv")).unwrap();
        let att = std::fs::read_to_string(dir.join("attitude.log")).unwrap();
        let g: Vec<&str> = gyro.lines().collect();
        let tr: Vec<&str> = truth.lines().collect();
        assert_eq!(g.len(), 900);
        assert_eq!(tr.len(), 901);
        assert_eq!(tr[0], TRUTH_HEADER);
        for (gl, tl) in g.iter().zip(&tr[1..]) {
            let (ts, sentence) = gl.split_once(' ').unwrap();
            assert!(crate::time::parse_iso(ts.as_bytes()).is_some(), "{gl}");
            assert!(
                sentence.starts_with("$HEHDT,") && crate::sim::nmea::checksum_ok(sentence),
                "{gl}"
            );
            let cols: Vec<&str> = tl.split(',').collect();
            assert_eq!(cols.len(), 7);
            assert_eq!(cols[0], ts);
            assert_eq!(
                cols[2].parse::<f64>().unwrap(),
                sentence[7..13].parse::<f64>().unwrap(),
                "{gl}"
            );
        }
        assert!(att
            .lines()
            .all(|l| l.len() > 28 && l.as_bytes()[27] == b' '));
        assert!(!gyro.contains('\r'));
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        files.sort();
        assert_eq!(files, ["attitude.log", "gyro.log", "truth.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn parses_the_unit_flags() {
        let c = Cli::parse_from([
            "gyrofix",
            "--out",
            "o",
            "--gyros",
            "2",
            "--receivers",
            "2",
            "--gyro-fail",
            "1,0.5",
        ]);
        let cfg = c.args.config();
        assert_eq!((cfg.gyros, cfg.receivers), (2, 2));
        assert_eq!(cfg.gyro_fail, Some((1.0, 0.5)));
        assert_eq!(parse_gyro_fail(" 2.5 , 3 "), Ok((2.5, 3.0)));
        for bad in ["1", "1;2", "a,2", "1,", "1,inf"] {
            assert_eq!(
                parse_gyro_fail(bad).unwrap_err(),
                format!("expected START_H,HOURS (hours into the run, then how long), not {bad:?}")
            );
        }
        for bad in ["-1,2", "1,0", "1,-2"] {
            assert!(
                parse_gyro_fail(bad).unwrap_err().contains("0 or more"),
                "{bad}"
            );
        }
        let e = Cli::try_parse_from(["gyrofix", "--out", "o", "--gyro-fail", "x"])
            .err()
            .unwrap();
        assert!(e.to_string().contains("START_H,HOURS"), "{e}");
        // Three gyros parse, and the configuration says what is wrong.
        let three = Cli::parse_from(["gyrofix", "--out", "o", "--gyros", "3"]);
        assert_eq!(
            write_run(three.args.config(), Path::new("/nonexistent/never")).unwrap_err(),
            "gyros must be 1 or 2, not 3"
        );
        assert_eq!(unit_name(Input::Gyro, 0), "gyro");
        assert_eq!(unit_name(Input::Attitude, 1), "attitude2");
    }

    #[test]
    fn two_gyros_and_two_receivers_write_four_logs_and_name_the_gyro_in_the_truth() {
        let dir = std::env::temp_dir().join(format!("gyrofix-sim2-{}", std::process::id()));
        let one = SimConfig {
            hours: 0.05,
            seed: 3,
            ..SimConfig::default()
        };
        let n = write_run(
            SimConfig {
                gyros: 2,
                receivers: 2,
                gyro_fail: Some((0.02, 0.01)),
                ..one
            },
            &dir,
        )
        .unwrap();
        let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
        let (g1, g2, a1, a2, truth) = (
            read("gyro.log"),
            read("gyro2.log"),
            read("attitude.log"),
            read("attitude2.log"),
            read("truth.csv"),
        );
        // 180 s at 5 Hz, less 36 s of failure for the primary.
        assert_eq!((g1.lines().count(), g2.lines().count()), (720, 900));
        assert_eq!(n.gyro_lines, 1620);
        assert_eq!(
            n.attitude_lines as usize,
            a1.lines().count() + a2.lines().count()
        );
        assert!(a2.lines().count() > 300, "{}", a2.lines().count());
        assert!(g2.lines().all(|l| l[28..].starts_with("$HEHDT,")));
        let rows: Vec<&str> = truth.lines().collect();
        assert_eq!(rows[0], TRUTH_HEADER_GYROS);
        assert_eq!(rows.len(), 1 + 1620);
        // Each gyro's rows in its own log's order and with its own printed heading.
        for (name, log) in [("gyro", &g1), ("gyro2", &g2)] {
            let mine: Vec<Vec<&str>> = rows[1..]
                .iter()
                .map(|r| r.split(',').collect::<Vec<&str>>())
                .filter(|c| c[7] == name)
                .collect();
            assert_eq!(mine.len(), log.lines().count(), "{name}");
            for (c, l) in mine.iter().zip(log.lines()) {
                assert_eq!(c.len(), 8);
                assert_eq!(c[0], &l[..27]);
                assert_eq!(
                    c[2].parse::<f64>().unwrap(),
                    l[35..41].parse::<f64>().unwrap()
                );
            }
        }
        // The primary's log is as a one-gyro run writes it, up to the failure.
        let solo = dir.join("solo");
        write_run(one, &solo).unwrap();
        let s1 = std::fs::read_to_string(solo.join("gyro.log")).unwrap();
        let before: Vec<&str> = s1.lines().take(360).collect();
        assert_eq!(g1.lines().take(360).collect::<Vec<_>>(), before);
        assert_eq!(
            std::fs::read_to_string(solo.join("truth.csv"))
                .unwrap()
                .lines()
                .next(),
            Some(TRUTH_HEADER)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
