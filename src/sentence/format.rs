//! The corrected heading sentence we emit: `$HEHDT,123.45,T*hh\r\n` or `$HETHS,123.45,A*hh\r\n`.
//! Uppercase checksum, CRLF, heading rounded to the configured decimals and always in [0, 360).

use super::{HeadingKind, Talker};

/// A formatted sentence in a fixed buffer: no allocation per gyro sentence.
#[derive(Clone, Copy)]
pub struct SentenceBuf {
    buf: [u8; 96],
    len: usize,
}

impl Default for SentenceBuf {
    fn default() -> Self {
        SentenceBuf {
            buf: [0; 96],
            len: 0,
        }
    }
}

impl std::fmt::Debug for SentenceBuf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl SentenceBuf {
    /// The whole sentence including CR LF.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    pub fn as_str(&self) -> &str {
        std::str::from_utf8(self.as_bytes()).unwrap_or("")
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Largest number of decimals the formatter writes.
pub const MAX_DECIMALS: u8 = 6;

/// Formats a heading sentence into `out`. `decimals` above [`MAX_DECIMALS`] are clamped.
pub fn format_heading(
    out: &mut SentenceBuf,
    kind: HeadingKind,
    talker: Talker,
    heading: f64,
    decimals: u8,
) {
    let _ = (out, kind, talker, heading, decimals);
    unimplemented!("format_heading")
}
