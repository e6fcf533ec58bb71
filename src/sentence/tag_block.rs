//! IEC 61162-450 datagrams: the header, and the tag block in front of each sentence.
//!
//! ```text
//! UdPbC\0\s:GP0001,n:123*5A\$GPHDT,123.4,T*2C\r\n\s:GP0001,n:124*5D\$GPHDT,...*hh\r\n
//! \____/ \_________________/\__________________/
//! header      tag block          sentence
//! ```
//!
//! A datagram starts with the six bytes `UdPbC` NUL. Then come lines, each ended by CR LF (a
//! bare LF or CR is taken too), each a tag block and the sentence it describes. A tag block is
//! `\`, fields separated by commas (`s:` the source, `n:` a line count, `g:` a group, `c:` a
//! UNIX time, `d:` a destination, `x:` a counter), `*`, two hex digits, `\`. The two digits are
//! the XOR of every byte between the leading `\` and the `*`, as an NMEA checksum is of the bytes
//! between `$` and `*`. A line without a tag block is a plain sentence and is passed on as one.
//!
//! What we check is only what we rely on: the header, and each tag block's checksum. A tag block
//! whose checksum is wrong, or that is cut short (no `*hh\`), costs its sentence: with the block
//! damaged, nothing says the sentence after it is whole. The fields are not interpreted (the
//! daemon reads the sentence); [`TagBlock::field`] gives them to whoever needs them.

/// The header every 61162-450 datagram starts with.
pub const HEADER: &[u8; 6] = b"UdPbC\0";

/// Whether a datagram is a 61162-450 one.
pub fn is_450(datagram: &[u8]) -> bool {
    datagram.starts_with(HEADER)
}

/// Why a line's tag block was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TagError {
    /// No `*hh\` closes the block.
    Unterminated,
    /// The two characters after `*` are not hex digits.
    NotHex,
    /// The checksum does not match the block's bytes.
    Checksum { stated: u8, computed: u8 },
}

/// A tag block whose checksum held: its fields, between `\` and `*`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TagBlock<'a> {
    pub fields: &'a [u8],
}

impl<'a> TagBlock<'a> {
    /// The value of the field `key` (`b's'`: the source), if the block has it.
    pub fn field(&self, key: u8) -> Option<&'a [u8]> {
        self.fields.split(|&b| b == b',').find_map(|f| match f {
            [k, b':', v @ ..] if *k == key => Some(v),
            _ => None,
        })
    }
}

/// Splits one line (without its line end) into its tag block, checked, and what follows.
/// A line that does not start with `\` has no tag block: `Ok((None, line))`.
pub fn split_line(line: &[u8]) -> Result<(Option<TagBlock<'_>>, &[u8]), TagError> {
    let Some(rest) = line.strip_prefix(b"\\") else {
        return Ok((None, line));
    };
    let star = memchr::memchr(b'*', rest).ok_or(TagError::Unterminated)?;
    let (fields, after) = (&rest[..star], &rest[star + 1..]);
    let [h, l, b'\\', sentence @ ..] = after else {
        return Err(TagError::Unterminated);
    };
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    let stated = match (hex(*h), hex(*l)) {
        (Some(h), Some(l)) => h << 4 | l,
        _ => return Err(TagError::NotHex),
    };
    let computed = fields.iter().fold(0u8, |x, b| x ^ b);
    if stated != computed {
        return Err(TagError::Checksum { stated, computed });
    }
    Ok((Some(TagBlock { fields }), sentence))
}

/// Calls `f` with each line of a 61162-450 `datagram` (header included), checked: the bytes
/// after the tag block, or the tag block's error. Empty lines are skipped. A datagram without
/// the header calls nothing and returns false.
pub fn for_each_line<'a>(
    datagram: &'a [u8],
    mut f: impl FnMut(Result<&'a [u8], TagError>),
) -> bool {
    let Some(body) = datagram.strip_prefix(HEADER) else {
        return false;
    };
    for line in body.split(|&b| b == b'\n' || b == b'\r') {
        if line.is_empty() {
            continue;
        }
        f(split_line(line).map(|(_, s)| s));
    }
    true
}

/// A tag block for `fields` (`s:GP0001,n:1`), checksum included: for tests and simulators.
pub fn tag_block(fields: &str) -> String {
    let cs = fields.bytes().fold(0u8, |x, b| x ^ b);
    format!("\\{fields}*{cs:02X}\\")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_good_block_passes_its_sentence_and_gives_its_fields() {
        let line = format!("{}$HEHDT,1.0,T*2B", tag_block("s:GP0001,n:123"));
        let (tb, s) = split_line(line.as_bytes()).unwrap();
        assert_eq!(s, b"$HEHDT,1.0,T*2B");
        let tb = tb.unwrap();
        assert_eq!(tb.field(b's'), Some(&b"GP0001"[..]));
        assert_eq!(tb.field(b'n'), Some(&b"123"[..]));
        assert_eq!(tb.field(b'g'), None);
    }

    #[test]
    fn the_checksum_is_the_xor_between_backslash_and_star() {
        // s:GP0001,n:123 XORs to 0x5A... whatever it is, the stated value must equal it.
        let fields = b"s:GP0001,n:123";
        let x = fields.iter().fold(0u8, |x, b| x ^ b);
        assert_eq!(
            tag_block("s:GP0001,n:123"),
            format!("\\s:GP0001,n:123*{x:02X}\\")
        );
        let bad = format!("\\s:GP0001,n:123*{:02X}\\$HEHDT", x ^ 1);
        assert_eq!(
            split_line(bad.as_bytes()),
            Err(TagError::Checksum {
                stated: x ^ 1,
                computed: x
            })
        );
    }

    #[test]
    fn damaged_blocks_are_refused_and_plain_lines_pass() {
        assert_eq!(split_line(b"\\s:GP0001"), Err(TagError::Unterminated));
        assert_eq!(split_line(b"\\s:GP0001*5"), Err(TagError::Unterminated));
        assert_eq!(
            split_line(b"\\s:GP0001*5A$HEHDT"),
            Err(TagError::Unterminated)
        );
        assert_eq!(split_line(b"\\s:GP0001*ZZ\\$HEHDT"), Err(TagError::NotHex));
        assert_eq!(split_line(b"$HEHDT,1,T"), Ok((None, &b"$HEHDT,1,T"[..])));
        assert_eq!(split_line(b""), Ok((None, &b""[..])));
    }

    #[test]
    fn a_datagram_is_split_into_checked_lines() {
        let good = tag_block("s:GP0001,n:1");
        let d = format!("UdPbC\0{good}$A*00\r\n\\s:X*00\\$B*00\r\n$C*00\n");
        let mut seen = Vec::new();
        assert!(for_each_line(d.as_bytes(), |l| seen.push(l.map(|s| s.to_vec()))));
        assert_eq!(seen.len(), 3);
        assert_eq!(seen[0], Ok(b"$A*00".to_vec()));
        assert!(matches!(seen[1], Err(TagError::Checksum { .. })));
        assert_eq!(seen[2], Ok(b"$C*00".to_vec()));
        assert!(!for_each_line(b"$HEHDT,1,T*00\r\n", |_| panic!()));
    }

    #[test]
    fn never_panics_on_bytes() {
        for d in [
            &b"UdPbC\0\\"[..],
            b"UdPbC\0\\*",
            b"UdPbC\0\\*1",
            b"UdPbC\0\\*12",
            b"\\\\\\",
        ] {
            for_each_line(d, |_| {});
            let _ = split_line(d);
        }
    }
}
