//! `gyrofix replay --format netcdf --out FILE` read back with Python's xarray
//! (tests/netcdf_check.py): every variable equals the CSV of the same replay, row by row, with
//! CF-1.8's attributes. Needs python3 with xarray and scipy (scripts/test.sh installs them); a
//! missing one fails the test with one line naming the pip package, never skips it.

mod common;

use common::Scratch;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/nbp1406")
        .join(name)
}

fn replay(gyro: &Path, att: &Path, extra: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gyrofix"))
        .arg("replay")
        .arg("--gyro")
        .arg(gyro)
        .arg("--attitude")
        .arg(att)
        .args(extra)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// tests/netcdf_check.py on `nc` against `csv`, with `env` added; its output.
fn run_check(nc: &Path, csv: &Path, env: &[(&str, &Path)]) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/netcdf_check.py");
    let mut c = Command::new("python3");
    c.arg(script).arg(nc).arg(csv);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output()
        .unwrap_or_else(|e| panic!("python3: {e}; install python3 (apt-get install python3)"))
}

/// The check passes, or the test fails with what it said (a missing module: its one line).
fn check(nc: &Path, csv: &Path) -> String {
    let o = run_check(nc, csv, &[]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    match o.status.code() {
        Some(0) => out,
        Some(2) => panic!("{}", out.trim()),
        _ => panic!("the NetCDF differs from the CSV:\n{out}{}", stderr(&o)),
    }
}

/// The CSV and the NetCDF of one replay of `gyro` and `att`, checked against each other.
fn both(s: &Scratch, gyro: &Path, att: &Path, extra: &[&str]) -> (PathBuf, String) {
    let extra: Vec<&std::ffi::OsStr> = extra.iter().map(std::ffi::OsStr::new).collect();
    let csv = replay(gyro, att, &extra);
    assert!(csv.status.success(), "{}", stderr(&csv));
    let csv_path = s.path("rows.csv");
    std::fs::write(&csv_path, &csv.stdout).unwrap();
    let nc = s.path("rows.nc");
    let mut args = extra.clone();
    args.extend([
        "--format".as_ref(),
        "netcdf".as_ref(),
        "--out".as_ref(),
        nc.as_os_str(),
    ]);
    let o = replay(gyro, att, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "nothing on stdout");
    // The same summary either way.
    assert_eq!(stderr(&o), stderr(&csv));
    assert!(!s.path("rows.nc.part").exists());
    let said = check(&nc, &csv_path);
    (nc, said)
}

#[test]
fn the_netcdf_has_every_row_of_the_csv() {
    let s = Scratch::new("nbp");
    // The S330 has position and speed: the speed error column is filled.
    let (gyro, att) = (
        data("NBP1406_gyr1-2014-08-01"),
        data("NBP1406_s330-2014-08-01"),
    );
    let (nc, said) = both(&s, &gyro, &att, &[]);
    assert_eq!(said.trim(), "ok: 5000 rows");
    let bytes = std::fs::read(&nc).unwrap();
    assert_eq!(&bytes[..4], b"CDF\x02", "NetCDF-3, 64-bit offset");
    let text = String::from_utf8_lossy(&bytes);
    for attr in [
        "CF-1.8",
        "NBP1406_gyr1-2014-08-01",
        "NBP1406_s330-2014-08-01",
        "built-in defaults",
    ] {
        assert!(text.contains(attr), "{attr}");
    }
    let s330 = s.path("s330.nc");
    std::fs::rename(&nc, &s330).unwrap();
    // Another attitude file (the Seapath: GPS rows and the estimator's).
    let (_, said) = both(&s, &gyro, &data("NBP1406_seap-2014-08-01"), &[]);
    assert_eq!(said.trim(), "ok: 5000 rows");
    // The check sees a difference: the S330 replay's file against the Seapath replay's CSV.
    let o = run_check(&s330, &s.path("rows.csv"), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("row "));
}

#[test]
fn the_netcdf_of_a_usap_log_names_its_format_and_configuration() {
    let s = Scratch::new("usap");
    let usap = s.path("NBP1406_gyr1.dat");
    let text = std::fs::read_to_string(data("NBP1406_gyr1-2014-08-01")).unwrap();
    // 2014-08-01 is day 213.
    let rewritten: String = text
        .lines()
        .map(|l| format!("14+213:{} {}\n", &l[11..23], &l[28..]))
        .collect();
    std::fs::write(&usap, rewritten).unwrap();
    let cfg = s.path("gyrofix.toml");
    std::fs::write(&cfg, "# the test's configuration\n").unwrap();
    let cfg_arg = cfg.to_str().unwrap();
    let att = data("NBP1406_seap-2014-08-01");
    let (nc, said) = both(&s, &usap, &att, &["--config", cfg_arg]);
    assert_eq!(said.trim(), "ok: 5000 rows");
    let text = String::from_utf8_lossy(&std::fs::read(&nc).unwrap()).into_owned();
    assert!(text.contains("NBP1406_gyr1.dat: usap"), "time_formats");
    assert!(text.contains("# the test's configuration"), "configuration");
    assert!(text.contains(cfg_arg), "config_file");
}

#[test]
fn a_replay_without_rows_is_an_empty_netcdf() {
    let s = Scratch::new("empty");
    let gyro = s.path("empty.log");
    std::fs::write(&gyro, "").unwrap();
    // A silent gyro beside a working GPS would get the backup heading, as the daemon does.
    let cfg = s.path("gyrofix.toml");
    std::fs::write(&cfg, "[policy]\nbackup = \"none\"\n").unwrap();
    let att = data("NBP1406_seap-2014-08-01");
    let (_, said) = both(&s, &gyro, &att, &["--config", cfg.to_str().unwrap()]);
    assert_eq!(said.trim(), "ok: 0 rows");
}

#[test]
fn netcdf_needs_a_file() {
    let o = replay(
        &data("NBP1406_gyr1-2014-08-01"),
        &data("NBP1406_seap-2014-08-01"),
        &["--format".as_ref(), "netcdf".as_ref()],
    );
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        stderr(&o),
        "gyrofix: --format netcdf needs --out FILE (NetCDF is not written to a pipe)\n"
    );
}

#[test]
fn a_missing_python_module_is_one_line_naming_the_package() {
    // An xarray that is not there: a module of that name that fails to import as a missing
    // one does.
    let s = Scratch::new("nomodule");
    std::fs::write(
        s.path("xarray.py"),
        "raise ModuleNotFoundError(\"No module named 'xarray'\", name='xarray')\n",
    )
    .unwrap();
    let o = run_check(&s.path("x.nc"), &s.path("x.csv"), &[("PYTHONPATH", &s.0)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "netcdf_check.py: Python module xarray missing: python3 -m pip install xarray\n"
    );
}
