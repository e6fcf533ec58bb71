//! `gyrofix simulate`: writes a simulated run as the daemon's raw logs plus the truth.
//!
//! `DIR/gyro.log` and `DIR/attitude.log` hold one line per sentence in the raw-log format
//! (`1992-11-29T00:00:00.000123Z $HEHDT,181.20,T*1F`, LF); `DIR/truth.csv` one row per gyro line:
//! `time,true_heading,gyro_heading,true_correction,gps_available,speed_kn,latitude`. Streaming and
//! buffered: a month of simulated time writes in constant memory.

use crate::engine::Input;
use crate::sim::{AttitudeKind, Scenario, SimConfig, Simulator, Truth};
use crate::time::format_iso;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Write a simulated run (ship, gyro with its errors, GPS with outages) as raw logs plus the truth.
///
/// Writes DIR/gyro.log and DIR/attitude.log in the daemon's raw-log format, and DIR/truth.csv
/// (time, true_heading, gyro_heading, true_correction, gps_available, speed_kn, latitude), to try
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
            ..SimConfig::default()
        }
    }
}

/// What a run wrote.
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

fn truth_row(w: &mut impl Write, t: &Truth) -> std::io::Result<()> {
    let mut ts = [0u8; 27];
    format_iso(t.t, &mut ts);
    w.write_all(&ts)?;
    writeln!(
        w,
        ",{:.4},{:.2},{:.4},{},{:.2},{:.6}",
        t.true_heading, t.gyro_heading, t.true_correction, t.gps_available, t.speed_kn, t.latitude
    )
}

pub const TRUTH_HEADER: &str =
    "time,true_heading,gyro_heading,true_correction,gps_available,speed_kn,latitude";

/// Runs the simulation into `dir` (created if missing) and says how many lines it wrote.
pub fn write_run(cfg: SimConfig, dir: &Path) -> Result<Written, String> {
    let sim = Simulator::new(cfg)?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut gyro = create(dir, "gyro.log")?;
    let mut att = create(dir, "attitude.log")?;
    let mut truth = create(dir, "truth.csv")?;
    let io = |name: &str, e: std::io::Error| format!("{}: {e}", dir.join(name).display());
    writeln!(truth, "{TRUTH_HEADER}").map_err(|e| io("truth.csv", e))?;
    let mut n = Written::default();
    for ev in sim {
        match ev.input {
            Input::Gyro => {
                log_line(&mut gyro, ev.t, &ev.line).map_err(|e| io("gyro.log", e))?;
                if let Some(t) = &ev.truth {
                    truth_row(&mut truth, t).map_err(|e| io("truth.csv", e))?;
                }
                n.gyro_lines += 1;
            }
            Input::Attitude => {
                log_line(&mut att, ev.t, &ev.line).map_err(|e| io("attitude.log", e))?;
                n.attitude_lines += 1;
            }
        }
    }
    for (name, w) in [
        ("gyro.log", &mut gyro),
        ("attitude.log", &mut att),
        ("truth.csv", &mut truth),
    ] {
        w.flush().map_err(|e| io(name, e))?;
    }
    Ok(n)
}

/// `gyrofix simulate ...`.
pub fn run(args: &SimulateArgs) -> Result<(), String> {
    let n = write_run(args.config(), &args.out)?;
    say!(
        "simulate: {} {} h, seed {}: {} gyro lines, {} attitude lines in {}",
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
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
