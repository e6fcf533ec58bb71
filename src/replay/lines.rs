//! A raw log read a line at a time without copying: large reads into one buffer, lines found
//! with `memchr` and handed out as ranges of it, then split into the timestamp and the sentence.
//!
//! Reading a log is the floor under a replay's speed (`wc -l` does nothing else), so the bytes
//! are never moved except the one partial line at the end of each read.

use crate::sentence::checksum::trim_end;
use crate::time::{IsoParser, Micros};
use std::io::{ErrorKind, Read};
use std::ops::Range;

/// `2026-12-13T09:17:54.123456Z`, as the daemon writes it.
const STAMP_LEN: usize = 27;

/// Bytes read at a time; also the longest line kept (a longer one is not a log line).
const BUFFER: usize = 1 << 18;

/// Lines of a byte stream, as ranges of an internal buffer valid until the next call.
pub struct LineReader<R> {
    src: R,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    /// Inside a line longer than the buffer, which is dropped up to its newline.
    skipping: bool,
    overlong: u64,
}

impl<R: Read> LineReader<R> {
    pub fn new(src: R) -> Self {
        Self::with_capacity(src, BUFFER)
    }

    /// A reader whose buffer (and longest line) is `cap` bytes.
    pub fn with_capacity(src: R, cap: usize) -> Self {
        LineReader {
            src,
            buf: vec![0; cap.max(2)],
            start: 0,
            end: 0,
            eof: false,
            skipping: false,
            overlong: 0,
        }
    }

    /// The next line without its `\n` (the last line may have none). A read error ends the
    /// stream as the end of the file would: a replay reports what it could read.
    pub fn next_line(&mut self) -> Option<Range<usize>> {
        loop {
            if let Some(i) = memchr::memchr(b'\n', &self.buf[self.start..self.end]) {
                let line = self.start..self.start + i;
                self.start += i + 1;
                if self.skipping {
                    self.skipping = false;
                    continue;
                }
                return Some(line);
            }
            if self.eof {
                let rest = self.start..self.end;
                self.start = self.end;
                if std::mem::take(&mut self.skipping) || rest.is_empty() {
                    return None;
                }
                return Some(rest);
            }
            if self.start > 0 {
                self.buf.copy_within(self.start..self.end, 0);
                self.end -= self.start;
                self.start = 0;
            }
            if self.end == self.buf.len() {
                if !self.skipping {
                    self.overlong += 1;
                }
                self.skipping = true;
                self.end = 0;
            }
            match self.src.read(&mut self.buf[self.end..]) {
                Ok(0) => self.eof = true,
                Ok(n) => self.end += n,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => self.eof = true,
            }
        }
    }

    /// The bytes of a range [`LineReader::next_line`] returned.
    pub fn bytes(&self, r: Range<usize>) -> &[u8] {
        &self.buf[r]
    }

    /// Lines dropped for being longer than the buffer.
    pub fn overlong(&self) -> u64 {
        self.overlong
    }
}

/// One raw-log line, `<UTC time> <sentence>`, as ranges of the reader's buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stamped {
    pub t: Micros,
    pub stamp: Range<usize>,
    pub sentence: Range<usize>,
}

/// The stamped lines of one log: blank lines are skipped, lines without a timestamp that
/// parses (or too long to be a log line) are counted as bad.
pub struct LogLines<R> {
    reader: LineReader<R>,
    iso: IsoParser,
    bad: u64,
}

impl<R: Read> LogLines<R> {
    pub fn new(src: R) -> Self {
        LogLines {
            reader: LineReader::new(src),
            iso: IsoParser::default(),
            bad: 0,
        }
    }

    pub fn next_line(&mut self) -> Option<Stamped> {
        loop {
            let r = self.reader.next_line()?;
            let line = trim_end(self.reader.bytes(r.clone()));
            let end = line.len();
            if end == 0 {
                continue;
            }
            // The raw log's own stamp is 27 bytes: look there before searching.
            let sp = if line.get(STAMP_LEN) == Some(&b' ') {
                STAMP_LEN
            } else if let Some(sp) = memchr::memchr(b' ', line) {
                sp
            } else {
                self.bad += 1;
                continue;
            };
            let Some(t) = self.iso.parse(&line[..sp]) else {
                self.bad += 1;
                continue;
            };
            let start = sp + 1 + line[sp + 1..].iter().take_while(|&&b| b == b' ').count();
            return Some(Stamped {
                t,
                stamp: r.start..r.start + sp,
                sentence: r.start + start..r.start + end,
            });
        }
    }

    /// The bytes of a range of a [`Stamped`] line.
    pub fn bytes(&self, r: Range<usize>) -> &[u8] {
        self.reader.bytes(r)
    }

    /// Lines that were not `<time> <sentence>`.
    pub fn bad_lines(&self) -> u64 {
        self.bad + self.reader.overlong()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn lines_of(data: &[u8], cap: usize) -> (Vec<Vec<u8>>, u64) {
        let mut r = LineReader::with_capacity(data, cap);
        let mut out = Vec::new();
        while let Some(l) = r.next_line() {
            out.push(r.bytes(l).to_vec());
        }
        (out, r.overlong())
    }

    /// A reader that hands out at most `n` bytes per read, as a pipe or a serial line does.
    struct Trickle<'a>(&'a [u8], usize);
    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = self.1.min(buf.len()).min(self.0.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn splits_like_the_standard_library() {
        let data = b"a\nbb\n\nccc\r\nlast";
        let (got, over) = lines_of(data, 16);
        let want: Vec<Vec<u8>> = data.split(|&b| b == b'\n').map(|l| l.to_vec()).collect();
        assert_eq!(got, want);
        assert_eq!(over, 0);
    }

    #[test]
    fn a_line_longer_than_the_buffer_is_dropped_and_counted() {
        let mut data = b"short\n".to_vec();
        data.extend(std::iter::repeat_n(b'x', 100));
        data.extend_from_slice(b"\nafter\n");
        data.extend(std::iter::repeat_n(b'y', 100)); // overlong, and no newline before the end
        let (got, over) = lines_of(&data, 32);
        assert_eq!(got, vec![b"short".to_vec(), b"after".to_vec()]);
        assert_eq!(over, 2);
    }

    #[test]
    fn splits_stamp_and_sentence_and_counts_bad_lines() {
        let data = b"2014-08-01T00:00:00.183000Z $HEHDT,1.0,T*00\r\n\n   \nno-stamp $X\n\
                     junk\n2014-08-01T00:00:01Z   $B\n";
        let mut l = LogLines::new(&data[..]);
        let a = l.next_line().unwrap();
        assert_eq!(l.bytes(a.stamp.clone()), b"2014-08-01T00:00:00.183000Z");
        assert_eq!(l.bytes(a.sentence.clone()), b"$HEHDT,1.0,T*00");
        let b = l.next_line().unwrap();
        assert_eq!(b.t - a.t, 817_000);
        assert_eq!(l.bytes(b.sentence.clone()), b"$B");
        assert!(l.next_line().is_none());
        assert_eq!(l.bad_lines(), 2);
    }

    proptest! {
        /// Whatever the bytes and however the reads fall, the lines are those of `split`, except
        /// the empty tail after a final newline and the lines too long to hold.
        #[test]
        fn any_bytes_any_reads(
            data in proptest::collection::vec(proptest::sample::select(b"ab\n\r".to_vec()), 0..300),
            cap in 4usize..40,
            chunk in 1usize..50,
        ) {
            let mut r = LineReader::with_capacity(Trickle(&data, chunk), cap);
            let mut got = Vec::new();
            while let Some(l) = r.next_line() {
                got.push(r.bytes(l).to_vec());
            }
            let mut want: Vec<Vec<u8>> = data.split(|&b| b == b'\n').map(|l| l.to_vec()).collect();
            if data.last().is_none_or(|&b| b == b'\n') {
                want.pop();
            }
            let long = want.iter().filter(|l| l.len() >= cap).count() as u64;
            want.retain(|l| l.len() < cap);
            prop_assert_eq!(got, want);
            prop_assert_eq!(r.overlong(), long);
        }
    }
}
