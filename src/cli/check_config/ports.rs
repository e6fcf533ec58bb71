//! The `[[output]]` serial ports, checked as the daemon's preflight checks the input ports, and
//! the lines of the `output[i]` keys findings are about.

use crate::config::{Config, OutputKind};
use crate::daemon::Finding;
use std::os::unix::fs::FileTypeExt;

/// What `gyrofix run` would meet opening each serial output's port: one that is not there is
/// waited for (the output retries its open), so it is a warning, in the words the inputs' have;
/// a regular file or a directory never opens as a serial line, so it is refused, as for an input.
/// A udp or stdout output opens no port, and a `port` left in one is not looked at.
pub(super) fn outputs(cfg: &Config) -> Vec<Finding> {
    let mut out = Vec::new();
    for (i, o) in cfg.output.iter().enumerate() {
        let Some(p) = o.port.as_ref().filter(|_| o.kind == OutputKind::Serial) else {
            continue;
        };
        let key = format!("output[{i}].port");
        match std::fs::metadata(p) {
            Err(_) => out.push(Finding {
                key,
                refused: false,
                message: format!(
                    "{} does not exist (yet): the daemon waits for it",
                    p.display()
                ),
            }),
            Ok(m) if !m.file_type().is_char_device() => out.push(Finding {
                key,
                refused: true,
                message: format!(
                    "{} is {}, not a serial device: a serial output's port is the line to the \
                     ADCP, like /dev/ttyUSB1 or /dev/serial/by-id/... (for a network or the \
                     terminal, kind = \"udp\" or \"stdout\")",
                    p.display(),
                    what_is(&m.file_type())
                ),
            }),
            Ok(_) => {}
        }
    }
    out
}

/// What a path that is not what it should be is instead, for a message.
pub(super) fn what_is(t: &std::fs::FileType) -> &'static str {
    if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a named pipe"
    } else if t.is_socket() {
        "a socket"
    } else {
        "neither a file nor a directory"
    }
}

/// Line of `output[i].key` (or of the `i`-th `[[output]]` header, for `output[i]` or a key the
/// file does not set), for a key inside an array of tables; `None` for other keys.
///
/// `config::find_key_line` looks for `[output[i]]`, a table no file has, so the daemon's findings
/// about outputs came without a line. `config::find_array_key_line` does this but is private to
/// src/config.rs, which is being split: this is the same walk, to be replaced by that one when
/// the split makes it visible.
pub(super) fn array_key_line(text: &str, dotted: &str) -> Option<usize> {
    let (array, rest) = dotted.split_once('[')?;
    let (index, key) = rest.split_once(']')?;
    let index: usize = index.parse().ok()?;
    let key = key.strip_prefix('.').unwrap_or(key);
    let header = format!("[[{array}]]");
    let mut seen = None;
    let mut header_line = None;
    for (n, raw) in text.lines().enumerate() {
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.starts_with('[') {
            if l.replace([' ', '\t'], "") == header {
                seen = Some(seen.map_or(0, |s| s + 1));
                if seen == Some(index) {
                    header_line = Some(n + 1);
                    continue;
                }
            }
            if header_line.is_some() {
                break;
            }
        } else if header_line.is_some()
            && !key.is_empty()
            && l.split('=').next().map(|k| k.trim().trim_matches('"')) == Some(key)
        {
            return Some(n + 1);
        }
    }
    header_line
}
