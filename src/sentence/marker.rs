//! Lines gyrofix itself writes into its raw logs, beside the sentences it received: what a replay
//! must know about the run that the stamps cannot tell. They begin with `#`, which no NMEA
//! sentence does and which the framer never hands on from a serial line, so a received byte
//! stream cannot forge one.
//!
//! ```text
//!          1         2
//!          |         |
//! #GYROFIX,CLOCKSTEP,+600.000123
//! ```
//! 1. what the line marks; `CLOCKSTEP` is the one kind so far.
//! 2. seconds the PC's clock jumped forward just before the next line, as the daemon measured it
//!    against its monotonic clock (signed, microseconds).
//!
//! Why a marker: the stamps of a step forward look exactly like a silence of that length, which
//! the engine takes as a gyro restart (`restart_gap`). The daemon knows better, and so must a
//! replay, or it would no longer reproduce the live output.
//!
//! A line that starts `#GYROFIX,` but is not a marker this version knows is `Ignored` (a later
//! version may add kinds); any other `#` line is `Malformed`.

use super::field::f64_field;
use super::{Reject, Sentence};

/// What every marker line starts with.
pub const PREFIX: &str = "#GYROFIX,";
const CLOCK_STEP: &str = "CLOCKSTEP,";

/// The marker line for a forward step of `seconds`, without line end.
pub fn clock_step_line(seconds: f64) -> String {
    let mut v = Vec::new();
    push_clock_step(&mut v, seconds);
    String::from_utf8(v).expect("ASCII")
}

/// [`clock_step_line`] into `buf` (cleared first), for callers that must not allocate.
pub fn push_clock_step(buf: &mut Vec<u8>, seconds: f64) {
    use std::io::Write;
    buf.clear();
    let _ = write!(buf, "{PREFIX}{CLOCK_STEP}{seconds:+.6}");
}

/// Parses a line starting with `#`.
pub fn parse(line: &[u8]) -> Result<Sentence, Reject> {
    let Some(rest) = line.strip_prefix(PREFIX.as_bytes()) else {
        return Err(Reject::Malformed);
    };
    if !rest.iter().all(|b| b.is_ascii_graphic()) {
        return Err(Reject::Malformed);
    }
    match rest.strip_prefix(CLOCK_STEP.as_bytes()) {
        Some(v) => f64_field(v).map(|seconds| Sentence::ClockStep { seconds }),
        None => Ok(Sentence::Ignored),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{parse as parse_sentence, ParseOptions};
    use super::*;

    fn p(s: &str) -> Result<Sentence, Reject> {
        parse_sentence(s.as_bytes(), ParseOptions::default())
    }

    #[test]
    fn a_clock_step_reads_back_what_was_written() {
        for s in [600.000123, 0.5, 86_400.0, 1e-6] {
            let line = clock_step_line(s);
            assert_eq!(p(&line), Ok(Sentence::ClockStep { seconds: s }), "{line}");
        }
        assert_eq!(
            clock_step_line(600.000123),
            "#GYROFIX,CLOCKSTEP,+600.000123"
        );
        // As the raw log holds it, CR LF and all (parse trims the line end).
        assert_eq!(
            p("#GYROFIX,CLOCKSTEP,+3.250000\r\n"),
            Ok(Sentence::ClockStep { seconds: 3.25 })
        );
    }

    #[test]
    fn other_hash_lines_are_not_markers() {
        assert_eq!(p("#GYROFIX,CLOCKSTEP,"), Err(Reject::BadField));
        assert_eq!(p("#GYROFIX,CLOCKSTEP,+6x"), Err(Reject::BadField));
        assert_eq!(p("#GYROFIX,CLOCKSTEP,+6 0"), Err(Reject::Malformed));
        assert_eq!(p("#GYROFIX,SOMETHINGNEW,1"), Ok(Sentence::Ignored));
        assert_eq!(p("#HEHDT,1.0,T*00"), Err(Reject::Malformed));
        assert_eq!(p("#"), Err(Reject::Malformed));
        assert_eq!(p("# comment"), Err(Reject::Malformed));
    }
}
