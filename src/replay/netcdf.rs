//! `gyrofix replay --format netcdf --out FILE`: the replay's rows as a CF-1.8 time series in a
//! NetCDF-3 file (64-bit offset), for xarray, MATLAB's `ncread` and CODAS alike.
//!
//! Written with the `netcdf3` crate (pure Rust; byteorder and nom its only dependencies) rather
//! than by linking libnetcdf through the `netcdf` crate: libnetcdf brings HDF5, a C toolchain
//! and a shared library the Debian package would have to depend on, for a format (NetCDF-4/HDF5)
//! this output does not need: a time series of a few variables is what NetCDF-3 was made for,
//! and every NetCDF reader reads it (scipy, netCDF4, MATLAB, ncdump). What NetCDF-3 lacks here:
//! 64-bit integers (the time is seconds as a double, which gives the microsecond back for
//! centuries around 1970) and compression (a 30-day cruise at 10 Hz is about 1 GB uncompressed).
//!
//! The crate writes a whole variable at once, so the rows are gathered in memory (42 bytes a
//! row) and written when the replay ends, into `FILE.part`, renamed to `FILE` once complete: a
//! failed replay leaves no half-written file under the name asked for. A value not known (the
//! speed error without position and speed) is NaN, which every reader shows as missing; it is
//! not declared as `_FillValue` because netcdf3 0.6.1 finds its variables by comparing their
//! attributes, and an attribute holding NaN never compares equal (the write fails).
//!
//! Variables, on the dimension `time` (one per corrected gyro sentence, as the CSV's rows):
//!
//! | variable | type | units | standard_name |
//! | --- | --- | --- | --- |
//! | `time` | double | `seconds since 1970-01-01 00:00:00` | `time` |
//! | `gyro_heading` | double | `degree` | `platform_orientation` |
//! | `correction` | double | `degree` | — (a-ghdg: GPS − gyro) |
//! | `corrected_heading` | double | `degree` | `platform_orientation` |
//! | `uncertainty` | double | `degree` | `platform_orientation standard_error` |
//! | `speed_error` | double | `degree` | — (NaN where not known) |
//! | `source` | byte | — (a flag) | — ; `flag_values` 0 1 2 3 4, `flag_meanings` `gps estimator model none backup` |
//! | `gyro_index` | byte | — (a flag) | — ; the gyro behind the row: `flag_values` 0 1 ..., `flag_meanings` the gyros' names |
//!
//! The CSV's `gyro` column is a name, awkward in NetCDF-3 (a text variable is a character
//! array): here it is `gyro_index`, a flag like `source`, and the global attribute `gyros`
//! lists the names in priority order (one gyro given no name: `gyro`).

use super::sink::RowSink;
use super::ReplayCounts;
use crate::engine::{Corrected, Source};
use crate::time::{iso_string, Micros};
use netcdf3::{DataSet, FileWriter, Version};
use std::path::{Path, PathBuf};

/// What the file says about where it came from (global attributes).
#[derive(Clone, Debug, Default)]
pub struct Meta {
    pub gyro_files: Vec<PathBuf>,
    pub attitude_files: Vec<PathBuf>,
    /// The configuration file given, if one was.
    pub config_file: Option<PathBuf>,
    /// Its text, or a note that the built-in defaults applied.
    pub config_text: String,
    /// Every setting in force, defaults included (`{:#?}` of the configuration).
    pub config_effective: String,
    /// The command line.
    pub command: String,
}

/// The `source` flag's values, in [`Source`]'s order.
pub const FLAG_MEANINGS: &str = "gps estimator model none backup";

fn flag(s: Source) -> i8 {
    match s {
        Source::Gps => 0,
        Source::Estimator => 1,
        Source::Model => 2,
        Source::None => 3,
        Source::Backup => 4,
    }
}

/// The rows, gathered for the file.
pub struct Netcdf {
    path: PathBuf,
    meta: Meta,
    time: Vec<Micros>,
    gyro: Vec<f64>,
    correction: Vec<f64>,
    corrected: Vec<f64>,
    uncertainty: Vec<f64>,
    speed_error: Vec<f64>,
    source: Vec<i8>,
    /// The gyros' names, in priority order, and each row's gyro.
    gyros: Vec<String>,
    gyro_index: Vec<i8>,
}

impl Netcdf {
    pub fn new(path: &Path, meta: Meta) -> Netcdf {
        Netcdf {
            path: path.to_path_buf(),
            meta,
            time: Vec::new(),
            gyro: Vec::new(),
            correction: Vec::new(),
            corrected: Vec::new(),
            uncertainty: Vec::new(),
            speed_error: Vec::new(),
            source: Vec::new(),
            gyros: vec![super::units::DEFAULT_GYRO.into()],
            gyro_index: Vec::new(),
        }
    }

    fn write(&self, counts: &ReplayCounts) -> Result<(), String> {
        let e =
            |e: &dyn std::fmt::Debug| format!("{}: writing the NetCDF: {e:?}", self.path.display());
        let ds = self.data_set(counts).map_err(|x| e(&x))?;
        let part = part_path(&self.path);
        let _ = std::fs::remove_file(&part);
        let mut w = FileWriter::create_new(&part).map_err(|x| e(&x))?;
        w.set_def(&ds, Version::Offset64Bit, 0).map_err(|x| e(&x))?;
        if !self.time.is_empty() {
            let secs: Vec<f64> = self.time.iter().map(|&t| seconds(t)).collect();
            w.write_var_f64("time", &secs).map_err(|x| e(&x))?;
            for (name, v) in self.columns() {
                w.write_var_f64(name, v).map_err(|x| e(&x))?;
            }
            w.write_var_i8("source", &self.source).map_err(|x| e(&x))?;
            w.write_var_i8("gyro_index", &self.gyro_index)
                .map_err(|x| e(&x))?;
        }
        w.close().map_err(|x| e(&x))?;
        std::fs::rename(&part, &self.path).map_err(|x| e(&x))
    }

    fn columns(&self) -> [(&'static str, &[f64]); 5] {
        [
            ("gyro_heading", &self.gyro),
            ("correction", &self.correction),
            ("corrected_heading", &self.corrected),
            ("uncertainty", &self.uncertainty),
            ("speed_error", &self.speed_error),
        ]
    }

    fn data_set(&self, counts: &ReplayCounts) -> Result<DataSet, netcdf3::InvalidDataSet> {
        let mut ds = DataSet::new();
        // NetCDF-3 has no fixed dimension of length 0: an empty replay's is the record one.
        if self.time.is_empty() {
            ds.set_unlimited_dim("time", 0)?;
        } else {
            ds.add_fixed_dim("time", self.time.len())?;
        }
        let text = |ds: &mut DataSet, var: &str, attrs: &[(&str, &str)]| {
            attrs
                .iter()
                .try_for_each(|(k, v)| ds.add_var_attr_string(var, k, v))
        };
        ds.add_var_f64("time", &["time"])?;
        text(
            &mut ds,
            "time",
            &[
                ("standard_name", "time"),
                (
                    "long_name",
                    "time of the gyro sentence (its log line's UTC)",
                ),
                ("units", "seconds since 1970-01-01 00:00:00"),
                ("calendar", "standard"),
                ("axis", "T"),
            ],
        )?;
        let vars: [(&str, Option<&str>, &str); 5] = [
            (
                "gyro_heading",
                Some("platform_orientation"),
                "gyrocompass heading as received",
            ),
            (
                "correction",
                None,
                "correction applied to the gyro heading, GPS minus gyro (a-ghdg)",
            ),
            (
                "corrected_heading",
                Some("platform_orientation"),
                "corrected heading, gyro heading plus correction",
            ),
            (
                "uncertainty",
                Some("platform_orientation standard_error"),
                "one-sigma uncertainty of the correction",
            ),
            (
                "speed_error",
                None,
                "gyro speed error of Griffiths (1994) eq. 1, where position and speed are logged",
            ),
        ];
        for (name, standard, long) in vars {
            ds.add_var_f64(name, &["time"])?;
            if let Some(s) = standard {
                ds.add_var_attr_string(name, "standard_name", s)?;
            }
            text(&mut ds, name, &[("long_name", long), ("units", "degree")])?;
        }
        ds.add_var_attr_string(
            "corrected_heading",
            "ancillary_variables",
            "uncertainty source",
        )?;
        ds.add_var_attr_f64("gyro_heading", "valid_range", vec![0.0, 360.0])?;
        ds.add_var_attr_f64("corrected_heading", "valid_range", vec![0.0, 360.0])?;
        ds.add_var_i8("source", &["time"])?;
        text(
            &mut ds,
            "source",
            &[
                ("long_name", "source of the correction"),
                ("flag_meanings", FLAG_MEANINGS),
                (
                    "comment",
                    "gps: recent good GPS pairs; estimator: the last GPS correction blended with \
                     the error model; model: the error model alone; none: no correction yet, the \
                     gyro passes through. A flag, so without units (CF 1.8 section 3.5).",
                ),
            ],
        )?;
        ds.add_var_attr_i8("source", "flag_values", vec![0, 1, 2, 3, 4])?;
        ds.add_var_i8("gyro_index", &["time"])?;
        text(
            &mut ds,
            "gyro_index",
            &[
                (
                    "long_name",
                    "gyro behind the row (the one the output followed)",
                ),
                ("flag_meanings", &self.gyros.join(" ")),
                (
                    "comment",
                    "Index into the global attribute gyros, in priority order (0: the primary). \
                     A flag, so without units.",
                ),
            ],
        )?;
        let indices = (0..self.gyros.len()).map(|i| i as i8).collect();
        ds.add_var_attr_i8("gyro_index", "flag_values", indices)?;

        let m = &self.meta;
        let list = |v: &[PathBuf]| {
            v.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join("\n")
        };
        let mut globals: Vec<(&str, String)> = vec![
            ("Conventions", "CF-1.8".into()),
            (
                "title",
                "Gyrocompass heading corrected against a multi-antenna GPS".into(),
            ),
            (
                "source",
                format!("gyrofix {} replay", env!("CARGO_PKG_VERSION")),
            ),
            ("history", m.command.clone()),
            (
                "references",
                "Griffiths, G. (1994), Using 3DF GPS heading for improving underway ADCP data, \
                 J. Atmos. Oceanic Technol. 11, 1135-1143"
                    .into(),
            ),
            ("gyro_files", list(&m.gyro_files)),
            ("gyros", self.gyros.join(" ")),
            ("attitude_files", list(&m.attitude_files)),
            ("time_formats", formats(counts)),
            (
                "config_file",
                m.config_file
                    .as_ref()
                    .map_or("(none: the built-in defaults)".into(), |p| {
                        p.display().to_string()
                    }),
            ),
            ("configuration", m.config_text.clone()),
            ("configuration_effective", m.config_effective.clone()),
        ];
        if let (Some(first), Some(last)) = (self.time.first(), self.time.last()) {
            globals.push(("time_coverage_start", iso_string(*first)));
            globals.push(("time_coverage_end", iso_string(*last)));
        }
        for (k, v) in globals {
            // An empty text attribute is legal, but some readers trip on it.
            let v = if v.is_empty() { " ".to_string() } else { v };
            ds.add_global_attr_string(k, v)?;
        }
        Ok(ds)
    }
}

/// `path/to/g.log: usap` lines: each file's format, as read.
fn formats(counts: &ReplayCounts) -> String {
    counts
        .files
        .iter()
        .map(|f| format!("{}: {}", f.path.display(), f.format.name()))
        .collect::<Vec<_>>()
        .join("\n")
}

fn part_path(p: &Path) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(".part");
    PathBuf::from(s)
}

/// Microseconds since the epoch as seconds, the nearest double: for centuries around 1970 its
/// spacing is under a microsecond, so `round(seconds * 1e6)` gives the microseconds back.
fn seconds(t: Micros) -> f64 {
    t as f64 / 1e6
}

impl RowSink for Netcdf {
    fn start(&mut self, gyros: &[String]) {
        self.gyros = gyros.to_vec();
    }

    #[inline]
    fn push(&mut self, _: &[u8], gyro: usize, c: &Corrected) {
        self.gyro_index.push(gyro as i8);
        self.time.push(c.t);
        self.gyro.push(c.gyro_heading);
        self.correction.push(c.correction);
        self.corrected.push(c.corrected_heading);
        self.uncertainty.push(c.uncertainty);
        self.speed_error.push(c.speed_error.unwrap_or(f64::NAN));
        self.source.push(flag(c.source));
    }

    fn ok(&self) -> bool {
        true
    }

    fn finish(&mut self, counts: &ReplayCounts) -> Result<(), String> {
        self.write(counts)
    }
}
