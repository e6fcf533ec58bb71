//! A raw log read a line at a time without copying: large reads into one buffer, lines found
//! with `memchr` and handed out as ranges of it, then split into the timestamp and the sentence.
//!
//! Reading a log is the floor under a replay's speed (`wc -l` does nothing else), so the bytes
//! are never moved except the one partial line at the end of each read.
//!
//! A log whose first line ends in a CR alone (an old Mac's, some terminal loggers') is split at
//! CRs instead: the line end is decided once, from the first one read, so reading costs the same.
//! A read error ends the file and is kept, for the replay to fail with once it has finished what
//! it read: an error on a disk or NFS must not pass for the end of the file.

use super::stamp::{Split, StampWriter, TimeFormat, Timer};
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
    /// The byte lines end with: `\n`, or `\r` for a file whose first line ends in a CR alone.
    delim: u8,
    /// Whether `delim` is known: the first line end has been read.
    decided: bool,
    /// The last byte looked at for `delim` was a CR: a `\n` next makes it CR LF.
    after_cr: bool,
    /// A byte read ahead to decide `delim` when the CR was the full buffer's last: it goes in
    /// first when there is room.
    peeked: Option<u8>,
    error: Option<std::io::Error>,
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
            delim: b'\n',
            decided: false,
            after_cr: false,
            peeked: None,
            error: None,
        }
    }

    /// The next line without its line end (the last line may have none). A read error ends the
    /// stream, dropping the partial line before it, and is kept: [`LineReader::error`].
    pub fn next_line(&mut self) -> Option<Range<usize>> {
        loop {
            if let Some(i) = memchr::memchr(self.delim, &self.buf[self.start..self.end]) {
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
                if self.after_cr {
                    // Whether the first line ends at that CR, and so fits, is the next byte's
                    // to say: it is read aside.
                    self.peek_after_cr();
                    continue;
                }
                if !self.skipping {
                    self.overlong += 1;
                }
                self.skipping = true;
                self.end = 0;
            }
            if let Some(b) = self.peeked.take() {
                self.buf[self.end] = b;
                self.end += 1;
                continue;
            }
            match self.src.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    if self.after_cr {
                        self.delim = b'\r';
                    }
                }
                Ok(n) => {
                    self.end += n;
                    if !self.decided {
                        self.decide(self.end - n);
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => {
                    // What is in the buffer is a line cut short: not handed out as one.
                    self.start = self.end;
                    self.skipping = false;
                    self.error = Some(e);
                    self.eof = true;
                }
            }
        }
    }

    /// Looks for the first line end in the bytes read from `from`: a CR not followed by a LF
    /// makes CR the line end. Runs only until the first line end is read.
    #[cold]
    fn decide(&mut self, from: usize) {
        let new = &self.buf[from..self.end];
        let (at, first) = if std::mem::take(&mut self.after_cr) {
            (0, b'\r')
        } else {
            match memchr::memchr2(b'\n', b'\r', new) {
                Some(i) => (i + 1, new[i]),
                None => return,
            }
        };
        if first == b'\n' {
            self.decided = true;
        } else if let Some(&next) = new.get(at) {
            self.decided = true;
            if next != b'\n' {
                self.delim = b'\r';
            }
        } else {
            self.after_cr = true; // the read ended on the CR: the next byte decides
        }
    }

    /// Reads the byte after a CR that ended the full buffer, before the first line end was
    /// known, and decides by it: anything but a LF (or the end of the file) makes CR the line
    /// end. The byte waits in `peeked`.
    #[cold]
    fn peek_after_cr(&mut self) {
        let mut b = [0u8];
        match self.src.read(&mut b) {
            Ok(0) => self.eof = true,
            Ok(_) => self.peeked = Some(b[0]),
            Err(e) if e.kind() == ErrorKind::Interrupted => return,
            Err(e) => {
                self.start = self.end;
                self.error = Some(e);
                self.eof = true;
            }
        }
        self.after_cr = false;
        self.decided = true;
        if self.peeked != Some(b'\n') {
            self.delim = b'\r';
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

    /// The read error that ended the stream early, if one did.
    pub fn error(&self) -> Option<&std::io::Error> {
        self.error.as_ref()
    }

    /// Whether lines end in a CR alone here.
    pub fn cr_lines(&self) -> bool {
        self.delim == b'\r'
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
    /// The start of the first bad line: a warning about a file of bad lines shows what they are.
    first_bad: Option<Vec<u8>>,
    /// The reader of a file in another format than ISO 8601 (`stamp`), and its lines dropped
    /// for coming before any time the file gives.
    timer: Option<Timer>,
    untimed: u64,
    /// The readers of other stamped layouts, for a line of one in an ISO 8601 file.
    others: Option<Box<Timer>>,
    /// The stamp text of the last line of such a file: its time as gyrofix writes it.
    synth: StampWriter,
}

/// Bytes of the first bad line kept.
const SAMPLE: usize = 100;

impl<R: Read> LogLines<R> {
    pub fn new(src: R) -> Self {
        LogLines {
            reader: LineReader::new(src),
            iso: IsoParser::default(),
            bad: 0,
            first_bad: None,
            timer: None,
            untimed: 0,
            others: None,
            synth: StampWriter::default(),
        }
    }

    /// The lines of a file in `timer`'s format (`None`: ISO 8601, as [`LogLines::new`]).
    pub fn with_timer(src: R, timer: Option<Timer>) -> Self {
        LogLines {
            timer,
            ..Self::new(src)
        }
    }

    pub fn next_line(&mut self) -> Option<Stamped> {
        if self.timer.is_some() {
            return self.next_timed();
        }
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
            } else if let Some(sp) = stamp_end(line) {
                sp
            } else {
                if let Some(s) = self.other_stamp(r.start, end) {
                    return Some(s);
                }
                continue;
            };
            let Some(t) = self.iso.parse(&line[..sp]) else {
                if let Some(s) = self.other_stamp(r.start, end) {
                    return Some(s);
                }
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

    /// A line of an ISO 8601 file without an ISO 8601 stamp (at `start`, `end` bytes): read by a
    /// stamp of another layout (USAP, SCS) if it has one, else counted as bad.
    #[cold]
    #[inline(never)]
    fn other_stamp(&mut self, start: usize, end: usize) -> Option<Stamped> {
        let line = &self.reader.bytes(start..start + end);
        let other = self
            .others
            .get_or_insert_with(|| Box::new(Timer::new(TimeFormat::Usap, 0).expect("usap")));
        if let Split::Timed { t, sentence } = other.split(line) {
            self.synth.write(t);
            return Some(Stamped {
                t,
                stamp: start..start,
                sentence: start + sentence..start + end,
            });
        }
        self.bad += 1;
        self.first_bad.get_or_insert_with(|| sample(line));
        None
    }

    /// [`LogLines::next_line`] for a file in one of `stamp`'s formats. The stamp range is
    /// empty: [`LogLines::stamp_text`] is the line's time as gyrofix writes it.
    fn next_timed(&mut self) -> Option<Stamped> {
        let timer = self.timer.as_mut().expect("a timed file");
        loop {
            let r = self.reader.next_line()?;
            let line = trim_end(self.reader.bytes(r.clone()));
            let end = line.len();
            if end == 0 {
                continue;
            }
            match timer.split(line) {
                Split::Timed { t, sentence } => {
                    self.synth.write(t);
                    return Some(Stamped {
                        t,
                        stamp: r.start..r.start,
                        sentence: r.start + sentence..r.start + end,
                    });
                }
                Split::Time => {}
                Split::Untimed => self.untimed += 1,
                Split::Bad => {
                    self.bad += 1;
                    self.first_bad.get_or_insert_with(|| sample(line));
                }
            }
        }
    }

    /// The bytes of a range of a [`Stamped`] line.
    pub fn bytes(&self, r: Range<usize>) -> &[u8] {
        self.reader.bytes(r)
    }

    /// The timestamp text of the line [`LogLines::next_line`] returned last: the log's own for
    /// ISO 8601, the line's time as gyrofix writes it (`2014-08-01T00:00:00.183000Z`) for the
    /// other formats, whose stamps have no year, or are on a line of their own, or are missing.
    pub fn stamp_text(&self, s: &Stamped) -> &[u8] {
        if s.stamp.is_empty() {
            self.synth.text()
        } else {
            self.reader.bytes(s.stamp.clone())
        }
    }

    /// The file's time format.
    pub fn format(&self) -> TimeFormat {
        self.timer.as_ref().map_or(TimeFormat::Iso, Timer::format)
    }

    /// Lines dropped for coming before the first time the file gives (plain, UHDAS).
    pub fn untimed(&self) -> u64 {
        self.untimed
    }

    /// Lines that were not `<time> <sentence>`.
    pub fn bad_lines(&self) -> u64 {
        self.bad + self.reader.overlong()
    }

    /// The read error that ended the log early, if one did.
    pub fn read_error(&self) -> Option<&std::io::Error> {
        self.reader.error()
    }

    /// The start of the first line without a timestamp that parses.
    pub fn first_bad(&self) -> Option<&[u8]> {
        self.first_bad.as_deref()
    }

    /// Whether the log's lines end in a CR alone.
    pub fn cr_lines(&self) -> bool {
        self.reader.cr_lines()
    }
}

#[cold]
fn sample(line: &[u8]) -> Vec<u8> {
    line[..line.len().min(SAMPLE)].to_vec()
}

/// Where the timestamp of a line not in the raw log's own layout ends: at the first space, or,
/// for a stamp with a space for the `T` (`2014-08-01 00:00:01Z`), at the first space after it.
fn stamp_end(line: &[u8]) -> Option<usize> {
    let from = if line.len() > 11 && line[4] == b'-' && line[10] == b' ' {
        11
    } else {
        0
    };
    memchr::memchr(b' ', &line[from..]).map(|i| from + i)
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
        assert_eq!(l.first_bad(), Some(&b"no-stamp $X"[..]));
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
            // Lines end where the first line does: at LF (also after a CR), or at a CR alone.
            let delim = match data.iter().position(|&b| b == b'\n' || b == b'\r') {
                Some(i) if data[i] == b'\r' && data.get(i + 1) != Some(&b'\n') => b'\r',
                _ => b'\n',
            };
            let mut want: Vec<Vec<u8>> = data.split(|&b| b == delim).map(|l| l.to_vec()).collect();
            if data.last().is_none_or(|&b| b == delim) {
                want.pop();
            }
            let long = want.iter().filter(|l| l.len() >= cap).count() as u64;
            want.retain(|l| l.len() < cap);
            prop_assert_eq!(got, want);
            prop_assert_eq!(r.overlong(), long);
            prop_assert_eq!(r.cr_lines(), delim == b'\r');
        }
    }

    /// Hands out `data`, then fails as a disk or NFS read would.
    struct FailsAfter<'a>(&'a [u8]);
    impl Read for FailsAfter<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.0.is_empty() {
                return Err(std::io::Error::from_raw_os_error(5)); // EIO
            }
            let n = buf.len().min(self.0.len()).min(7);
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn a_read_error_ends_the_lines_and_is_kept() {
        let data =
            b"2014-08-01T00:00:00.183000Z $A\n2014-08-01T00:00:01.183000Z $B\n2014-08-01T00:0";
        let mut l = LogLines::new(FailsAfter(data));
        let mut got = Vec::new();
        while let Some(s) = l.next_line() {
            got.push(l.bytes(s.sentence).to_vec());
        }
        // The line cut short by the error is not a line, nor a bad one.
        assert_eq!(got, vec![b"$A".to_vec(), b"$B".to_vec()]);
        assert_eq!(l.bad_lines(), 0);
        assert_eq!(l.read_error().map(|e| e.raw_os_error()), Some(Some(5)));
        // Without an error there is none to report.
        let mut ok = LogLines::new(&data[..60]);
        while ok.next_line().is_some() {}
        assert!(ok.read_error().is_none());
    }

    #[test]
    fn cr_line_endings_split_at_the_cr() {
        let data = b"2014-08-01T00:00:00.183000Z $A\r2014-08-01T00:00:01.183000Z $B\r\r2014-08-01T00:00:02Z $C";
        for chunk in [1, 2, 30, 31, 100] {
            let mut l = LogLines::new(Trickle(data, chunk));
            let mut got = Vec::new();
            while let Some(s) = l.next_line() {
                got.push(l.bytes(s.sentence).to_vec());
            }
            assert_eq!(got, [&b"$A"[..], b"$B", b"$C"], "reads of {chunk}");
            assert!(l.cr_lines());
            assert_eq!(l.bad_lines(), 0);
        }
        // The first CR the last byte of a full buffer: the byte after it decides. (The lines are
        // those of `any_bytes_any_reads`'s model; a line must be shorter than the buffer.)
        for (data, lines, over) in [
            (&b"aaa\ra"[..], &[&b"aaa"[..], b"a"][..], 0),
            (b"aaa\r\na", &[b"a"], 1),
            (b"aaa\r", &[b"aaa"], 0),
        ] {
            let mut r = LineReader::with_capacity(Trickle(data, 1), 4);
            let mut got = Vec::new();
            while let Some(l) = r.next_line() {
                got.push(r.bytes(l).to_vec());
            }
            assert_eq!(got, lines, "{:?}", String::from_utf8_lossy(data));
            assert_eq!(r.overlong(), over);
        }
        // CR LF is LF's.
        let mut l =
            LogLines::new(&b"2014-08-01T00:00:00.183000Z $A\r\n2014-08-01T00:00:01Z $B\r\n"[..]);
        assert!(l.next_line().is_some() && l.next_line().is_some() && l.next_line().is_none());
        assert!(!l.cr_lines());
    }

    #[test]
    fn a_stamp_with_a_space_for_the_t_and_no_fraction_is_read() {
        let data =
            b"2014-08-01 00:00:01Z $HEHDT,1.0,T*00\n2014-08-01 00:00:01.5Z  $B\n2014-08-01 $C\n";
        let mut l = LogLines::new(&data[..]);
        let a = l.next_line().unwrap();
        assert_eq!(l.bytes(a.stamp.clone()), b"2014-08-01 00:00:01Z");
        assert_eq!(l.bytes(a.sentence.clone()), b"$HEHDT,1.0,T*00");
        assert_eq!(a.t, 1_406_851_201_000_000);
        let b = l.next_line().unwrap();
        assert_eq!(b.t - a.t, 500_000);
        assert_eq!(l.bytes(b.sentence), b"$B");
        assert!(l.next_line().is_none());
        assert_eq!(l.bad_lines(), 1);
    }
}
