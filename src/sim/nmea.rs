//! Writing the sentences the instruments send: fixed-point numbers by integer arithmetic (so that
//! a printed heading never reads `360.00` and equals the truth the simulator records bit for bit),
//! and the `*hh` checksum, computed here (XOR of the bytes between `$` and `*`) so that the
//! simulator depends on nothing in `sentence` at run time.

use std::fmt::Write;

/// XOR of the bytes between the leading `$`/`!` and the `*` (or the end).
pub fn checksum(sentence: &[u8]) -> u8 {
    let body = match sentence.first() {
        Some(b'$') | Some(b'!') => &sentence[1..],
        _ => sentence,
    };
    body.iter()
        .take_while(|&&b| b != b'*')
        .fold(0, |acc, &b| acc ^ b)
}

/// Appends `*HH` (uppercase) to a sentence that starts with `$`.
pub fn finish(line: &mut String) {
    let c = checksum(line.as_bytes());
    let _ = write!(line, "*{c:02X}");
}

/// Whether `line` ends in a `*hh` that matches its body (case-insensitive).
pub fn checksum_ok(line: &str) -> bool {
    let Some(star) = line.rfind('*') else {
        return false;
    };
    let hex = &line[star + 1..];
    hex.len() == 2 && u8::from_str_radix(hex, 16).ok() == Some(checksum(&line.as_bytes()[..star]))
}

/// `value` rounded to `decimals` as an integer count of units (round half away from zero).
pub fn units(value: f64, decimals: u32) -> i64 {
    (value * 10f64.powi(decimals as i32)).round() as i64
}

/// Appends `units / 10^decimals` with exactly `decimals` digits after the point and the integer
/// part zero-padded to `int_width` digits; a minus sign for negative values.
pub fn push_units(out: &mut String, units: i64, decimals: u32, int_width: usize) {
    let scale = 10i64.pow(decimals);
    if units < 0 {
        out.push('-');
    }
    let a = units.unsigned_abs();
    let (int, frac) = (a / scale as u64, a % scale as u64);
    let _ = write!(out, "{int:0int_width$}");
    if decimals > 0 {
        let _ = write!(out, ".{frac:0w$}", w = decimals as usize);
    }
}

/// Appends `value` with `decimals` digits (no zero padding of the integer part).
pub fn push_fixed(out: &mut String, value: f64, decimals: u32) {
    push_units(out, units(value, decimals), decimals, 1);
}

/// A heading in [0, 360) rounded to `decimals`, as integer units modulo 360°, so that 359.996
/// prints as `000.00` rather than `360.00`.
pub fn heading_units(heading: f64, decimals: u32) -> i64 {
    let full = 360 * 10i64.pow(decimals);
    units(heading, decimals).rem_euclid(full)
}

/// Appends a heading, integer part zero-padded to `int_width` (3 for `048.15`, 1 for `48.15`).
pub fn push_heading(out: &mut String, heading: f64, decimals: u32, int_width: usize) {
    push_units(out, heading_units(heading, decimals), decimals, int_width);
}

/// Appends `hhmmss` + `.` + `decimals` digits of the UTC time of day of `t` (microseconds).
pub fn push_hhmmss(out: &mut String, t: crate::time::Micros, decimals: u32) {
    let us = t.rem_euclid(crate::time::MICROS_PER_DAY);
    let div = 10i64.pow(6 - decimals);
    // Round to the printed resolution without carrying into the next day.
    let u = ((us + div / 2) / div).min(crate::time::MICROS_PER_DAY / div - 1);
    let per_s = 10i64.pow(decimals);
    let (s, frac) = (u / per_s, u % per_s);
    let _ = write!(out, "{:02}{:02}{:02}", s / 3600, (s / 60) % 60, s % 60);
    if decimals > 0 {
        let _ = write!(out, ".{frac:0w$}", w = decimals as usize);
    }
}

/// Appends an NMEA `ddmm.mmmmmm,H` latitude or `dddmm.mmmmmm,H` longitude.
pub fn push_angle(out: &mut String, deg: f64, lat: bool, decimals: u32) {
    let (pos, neg, dwidth) = if lat { ('N', 'S', 2) } else { ('E', 'W', 3) };
    let a = deg.abs();
    // Minutes in integer units so that 59.9999996' rounds into the next degree, not to 60'.
    let per_min = 10i64.pow(decimals);
    let total = (a * 60.0 * per_min as f64).round() as i64;
    let (d, m) = (total / (60 * per_min), total % (60 * per_min));
    let _ = write!(out, "{d:0dwidth$}");
    push_units(out, m, decimals, 2);
    out.push(',');
    out.push(if deg < 0.0 { neg } else { pos });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_match_the_shared_vectors() {
        for s in [
            "$HEHDT,274.07,T*19",
            "$GPHDT,274.07,T*03",
            "$PASHR,ATT,88536.0000,345.9640,0.0390,-0.9052,0.0024,0.0144,0*0E",
            "$PASHR,ATT,333631.0000,,,,,,*30",
            "$PASHR,183944.821,74.52,T,-1.63,1.51,0.14,0.020,0.020,0.012,2,1*05",
            "$PSXN,23,0.58,-1.09,218.83,0.78*1F",
            "$PSXN,20,1,0,0,0*3A",
            "$GPVTG,213.66,T,,M,9.4,N,,K,A*1E",
            "$HEHDT,218.19,T*1c",
        ] {
            assert!(checksum_ok(s), "{s}");
            let star = s.rfind('*').unwrap();
            let mut l = s[..star].to_string();
            finish(&mut l);
            assert_eq!(l.to_ascii_uppercase(), s.to_ascii_uppercase());
        }
        assert!(!checksum_ok("$HEHDT,274.07,T*03"));
        assert!(!checksum_ok("$HEHDT,274.07,T"));
        assert!(!checksum_ok("$HEHDT,274.07,T*1"));
    }

    #[test]
    fn fixed_point_formatting() {
        let mut s = String::new();
        push_heading(&mut s, 359.996, 2, 3);
        s.push(' ');
        push_heading(&mut s, 48.15, 2, 3);
        s.push(' ');
        push_heading(&mut s, -0.004, 2, 3);
        s.push(' ');
        push_fixed(&mut s, -0.90524, 4);
        s.push(' ');
        push_fixed(&mut s, -0.00004, 4);
        s.push(' ');
        push_fixed(&mut s, 88536.5, 4);
        assert_eq!(s, "000.00 048.15 000.00 -0.9052 0.0000 88536.5000");
    }

    #[test]
    fn times_and_positions() {
        let mut s = String::new();
        push_hhmmss(&mut s, 67_184_821_000, 3);
        s.push(' ');
        push_hhmmss(&mut s, crate::time::MICROS_PER_DAY - 1, 2);
        s.push(' ');
        push_angle(&mut s, -22.00186785, true, 6);
        s.push(' ');
        push_angle(&mut s, -17.9393372, false, 6);
        s.push(' ');
        push_angle(&mut s, 66.99999999999, true, 4);
        assert_eq!(
            s,
            "183944.821 235959.99 2200.112071,S 01756.360232,W 6700.0000,N"
        );
    }
}
