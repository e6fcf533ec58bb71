//! gyrofix: a ship's gyrocompass heading corrected against a multi-antenna GPS attitude receiver
//! with the heading-dependent error model and estimator of Griffiths (1994), re-emitted as NMEA.
//!
//! - [`sentence`]: framing and parsing of the NMEA input, formatting of the output;
//! - [`engine`]: the pure correction engine (events with timestamps in, sentences out, no I/O);
//! - [`config`]: the TOML configuration shared by the daemon and the replay;
//! - [`replay`]: raw logs through the engine, as CSV;
//! - [`sim`]: a simulated ship and instruments with known truth, and the score against it;
//! - [`daemon`]: `gyrofix run`, the serial lines, outputs, raw logs and state around the engine;
//! - [`report`]: `gyrofix report`, the paper's figures and table from logs, as SVG and HTML;
//! - [`demo`]: `gyrofix demo`, the daemon's pipeline on the simulator, scored against its truth;
//! - [`cli`]: the subcommands behind the thin `main.rs`.

/// `eprintln!` that never panics: a message to the person at the terminal is not worth a
/// panic when stderr cannot be written (`2>/dev/full`, a closed pipe); it is dropped.
macro_rules! say {
    () => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr());
    }};
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// `eprint!` that never panics, as [`say!`].
macro_rules! say_part {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

pub mod angle;
pub mod cli;
pub mod config;
pub mod daemon;
pub mod demo;
pub mod engine;
pub mod replay;
pub mod report;
pub mod sentence;
pub mod sim;
pub mod time;
pub mod web;
