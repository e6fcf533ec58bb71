//! A byte framer for serial streams: arbitrary chunks in, complete candidate sentences out.
//!
//! ```text
//! ..garbage..$HEHDT,218.53,T*12\r\n$HEHDT,218.53,T*12\n$PSXN,20,1,0,0,0*3A\r ..
//!            \________________/     \________________/  \_________________/
//!                 sentence               sentence             sentence
//! ```
//! A sentence runs from `$` or `!` up to, not including, the next CR or LF (CR LF, LF alone and CR
//! alone all end a line). The framer never fails and never ends the stream, because a serial line
//! carries whatever the adapter, a reconnect or a wrong baud rate produces (`LinesCodec` gives up on
//! one non-UTF-8 byte: docs/design.md §7). What it drops it counts, in [`FramerStats`]:
//!
//! - `garbage_bytes`: bytes outside any sentence, except CR, LF, space and tab, which are the
//!   normal padding between sentences;
//! - `partial`: a sentence cut short by a new `$`/`!` (a lost line end) or by [`Framer::reset`];
//! - `bad_bytes`: a sentence dropped on a control or non-ASCII byte, counted once per sentence
//!   (that byte). What follows on the same line is outside a sentence, so garbage until a `$`;
//! - `overlong`: a sentence longer than `max_len`, counted once, and the rest of its line is
//!   skipped uncounted, `$` included, up to the next CR or LF.
//!
//! Every `$`/`!` that starts a sentence therefore ends up in exactly one of `sentences`, `partial`,
//! `bad_bytes` or `overlong`, or is still pending. What comes out is only framed: `parse` decides
//! whether it is a sentence.

/// Counters of what the framer emitted and dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Sentences emitted.
    pub sentences: u64,
    /// Bytes outside any sentence, line ends and blanks not counted.
    pub garbage_bytes: u64,
    /// Sentences dropped for being longer than `max_len` (once per line).
    pub overlong: u64,
    /// Sentences dropped for a control or non-ASCII byte (once per sentence).
    pub bad_bytes: u64,
    /// Sentences cut short by a new start character or by `reset`.
    pub partial: u64,
}

/// Bytes that continue a sentence: printable ASCII except the start characters. A table, because
/// this test runs once per byte of input.
const IN_BODY: [bool; 256] = {
    let mut t = [false; 256];
    let mut b = 0x20;
    while b <= 0x7e {
        t[b] = b != b'$' as usize && b != b'!' as usize;
        b += 1;
    }
    t
};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Between sentences.
    Idle,
    /// Inside a sentence; its bytes from earlier chunks are in `buf[..len]`.
    InSentence,
    /// In an overlong line, up to its line end.
    Skip,
}

/// Turns a byte stream into sentences with a buffer allocated once, in [`Framer::new`].
pub struct Framer {
    buf: Box<[u8]>,
    len: usize,
    state: State,
    stats: FramerStats,
}

impl Framer {
    /// A sane maximum: the standard says 82 characters with CR LF, but longer sentences exist in
    /// the wild (the `$PASHR,POS` in sentences.tsv is 103).
    pub const DEFAULT_MAX_LEN: usize = 160;

    /// A framer that accepts sentences of up to `max_len` bytes, from `$` to before the line end
    /// (at least 1: the start character). Its buffer, `max_len` bytes, is allocated here, once,
    /// and never grows.
    pub fn new(max_len: usize) -> Self {
        Framer {
            buf: vec![0; max_len.max(1)].into_boxed_slice(),
            len: 0,
            state: State::Idle,
            stats: FramerStats::default(),
        }
    }

    /// Feeds `bytes` and calls `f` with each sentence completed by them, in order. A sentence
    /// that lies wholly inside `bytes` is passed straight from it, without a copy; only one cut
    /// by a chunk boundary goes through the internal buffer.
    pub fn push(&mut self, bytes: &[u8], mut f: impl FnMut(&[u8])) {
        let max_len = self.buf.len();
        let n = bytes.len();
        let mut i = 0;
        // Where the current sentence's bytes in this chunk begin; its earlier bytes (from previous
        // chunks) are in buf[..len]. A sentence carried over continues at 0.
        let mut seg = 0;
        while i < n {
            match self.state {
                State::Idle => {
                    let b = bytes[i];
                    i += 1;
                    if b == b'$' || b == b'!' {
                        self.state = State::InSentence;
                        self.len = 0;
                        seg = i - 1;
                    } else if !matches!(b, b'\r' | b'\n' | b' ' | b'\t') {
                        self.stats.garbage_bytes += 1;
                    }
                }
                State::Skip => {
                    let b = bytes[i];
                    i += 1;
                    if b == b'\r' || b == b'\n' {
                        self.state = State::Idle;
                    }
                }
                State::InSentence => {
                    let mut j = i;
                    while j < n && IN_BODY[usize::from(bytes[j])] {
                        j += 1;
                    }
                    let total = self.len + (j - seg);
                    if total > max_len {
                        self.stats.overlong += 1;
                        self.state = State::Skip;
                        i = j;
                        continue;
                    }
                    if j == n {
                        self.buf[self.len..total].copy_from_slice(&bytes[seg..n]);
                        self.len = total;
                        i = n;
                        continue;
                    }
                    match bytes[j] {
                        b'\r' | b'\n' => {
                            self.stats.sentences += 1;
                            self.state = State::Idle;
                            if self.len == 0 {
                                f(&bytes[seg..j]);
                            } else {
                                self.buf[self.len..total].copy_from_slice(&bytes[seg..j]);
                                self.len = 0;
                                f(&self.buf[..total]);
                            }
                        }
                        b'$' | b'!' => {
                            self.stats.partial += 1;
                            self.len = 0;
                            seg = j;
                        }
                        _ => {
                            self.stats.bad_bytes += 1;
                            self.state = State::Idle;
                            self.len = 0;
                        }
                    }
                    i = j + 1;
                }
            }
        }
        // A start character that was the chunk's last byte has not been scanned, so not kept.
        if self.state == State::InSentence && self.len == 0 && seg < n {
            self.buf[..n - seg].copy_from_slice(&bytes[seg..]);
            self.len = n - seg;
        }
    }

    /// Drops a sentence in progress (counted `partial`), for when the line was reopened and what
    /// comes next cannot continue it. An overlong line being skipped is forgotten too.
    pub fn reset(&mut self) {
        if self.state == State::InSentence {
            self.stats.partial += 1;
        }
        self.state = State::Idle;
        self.len = 0;
    }

    pub fn stats(&self) -> &FramerStats {
        &self.stats
    }
}

impl Default for Framer {
    fn default() -> Self {
        Framer::new(Framer::DEFAULT_MAX_LEN)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn frame_chunks(framer: &mut Framer, chunks: &[&[u8]]) -> Vec<String> {
        let mut out = Vec::new();
        for c in chunks {
            framer.push(c, |s| out.push(String::from_utf8(s.to_vec()).unwrap()));
        }
        out
    }

    fn frame(input: &[u8]) -> (Vec<String>, FramerStats) {
        let mut framer = Framer::default();
        let out = frame_chunks(&mut framer, &[input]);
        (out, *framer.stats())
    }

    #[test]
    fn line_ends() {
        let (out, stats) = frame(b"$HEHDT,218.53,T*12\r\n$HEHDT,218.51,T*10\n$HEHDT,218.49,T*19\r$PSXN,20,1,0,0,0*3A\n\r");
        assert_eq!(
            out,
            [
                "$HEHDT,218.53,T*12",
                "$HEHDT,218.51,T*10",
                "$HEHDT,218.49,T*19",
                "$PSXN,20,1,0,0,0*3A"
            ]
        );
        assert_eq!(
            stats,
            FramerStats {
                sentences: 4,
                ..FramerStats::default()
            }
        );
    }

    #[test]
    fn unfinished_sentence_waits_for_its_line_end() {
        let mut framer = Framer::default();
        assert!(frame_chunks(&mut framer, &[b"$HEHDT,218.53,T*12"]).is_empty());
        assert_eq!(
            frame_chunks(&mut framer, &[b"\r\n"]),
            ["$HEHDT,218.53,T*12"]
        );
    }

    #[test]
    fn split_across_chunks() {
        let mut framer = Framer::default();
        let out = frame_chunks(
            &mut framer,
            &[
                b"$HE",
                b"HDT,218",
                b".53,T*12\r",
                b"\n$INHDT,218.26,T*1A",
                b"\r\n",
            ],
        );
        assert_eq!(out, ["$HEHDT,218.53,T*12", "$INHDT,218.26,T*1A"]);
    }

    #[test]
    fn garbage_between_sentences_is_counted_blanks_are_not() {
        let (out, stats) =
            frame(b"\xff\xfexx $HEHDT,218.53,T*12\r\n \t\r\n\x00$GPHDT,274.07,T*03\r\n");
        assert_eq!(out, ["$HEHDT,218.53,T*12", "$GPHDT,274.07,T*03"]);
        assert_eq!(stats.garbage_bytes, 5);
        assert_eq!(stats.sentences, 2);
    }

    #[test]
    fn a_new_start_drops_the_unfinished_sentence() {
        let (out, stats) = frame(b"$HEHDT,218$HEHDT,218.53,T*12\r\n!AIVDM,1$GPHDT,274.07,T*03\n");
        assert_eq!(out, ["$HEHDT,218.53,T*12", "$GPHDT,274.07,T*03"]);
        assert_eq!((stats.partial, stats.sentences), (2, 2));
    }

    #[test]
    fn bad_bytes_drop_the_sentence_and_the_rest_of_it_is_garbage() {
        let (out, stats) =
            frame(b"$HEHDT,21\xb08.53,T*12\r\n$HEHDT,2\t18.53,T*12\r\n$HEHDT,218.53,T*12\r\n");
        assert_eq!(out, ["$HEHDT,218.53,T*12"]);
        assert_eq!(stats.bad_bytes, 2);
        assert_eq!(
            stats.garbage_bytes,
            ("8.53,T*12".len() + "18.53,T*12".len()) as u64
        );
        // A sentence may follow binary junk on the same line.
        let (out, _) = frame(b"$\x80\x81$HEHDT,218.53,T*12\r\n");
        assert_eq!(out, ["$HEHDT,218.53,T*12"]);
    }

    #[test]
    fn overlong_counted_once_and_skipped_to_line_end() {
        let mut framer = Framer::new(20);
        let long = [b'$'; 1]
            .iter()
            .chain([b'A'; 100].iter())
            .copied()
            .collect::<Vec<_>>();
        let mut input = long.clone();
        input.extend_from_slice(b"$HEHDT,218.53,T*12\r\n$HEHDT,218.53,T*12\r\n");
        let out = frame_chunks(&mut framer, &[&input[..30], &input[30..]]);
        assert_eq!(out, ["$HEHDT,218.53,T*12"]);
        assert_eq!(
            *framer.stats(),
            FramerStats {
                sentences: 1,
                overlong: 1,
                ..FramerStats::default()
            }
        );
    }

    #[test]
    fn max_len_is_inclusive() {
        let line = b"$HEHDT,218.53,T*12";
        let mut framer = Framer::new(line.len());
        assert_eq!(
            frame_chunks(&mut framer, &[line, b"\r\n"]),
            ["$HEHDT,218.53,T*12"]
        );
        let mut framer = Framer::new(line.len() - 1);
        assert!(frame_chunks(&mut framer, &[line, b"\r\n"]).is_empty());
        assert_eq!(framer.stats().overlong, 1);
    }

    #[test]
    fn reset_drops_a_partial_sentence() {
        let mut framer = Framer::default();
        let out = frame_chunks(&mut framer, &[b"$HEHDT,218.5"]);
        assert!(out.is_empty());
        framer.reset();
        let out = frame_chunks(&mut framer, &[b"3,T*12\r\n$HEHDT,218.53,T*12\r\n"]);
        assert_eq!(out, ["$HEHDT,218.53,T*12"]);
        assert_eq!(framer.stats().partial, 1);
        assert_eq!(framer.stats().garbage_bytes, 6);
        framer.reset();
        assert_eq!(framer.stats().partial, 1);
    }

    /// The framing rules written out byte by byte, with nothing shared with `push`: the oracle for
    /// the property tests.
    fn reference(input: &[u8], max_len: usize) -> (Vec<Vec<u8>>, FramerStats, bool) {
        let mut stats = FramerStats::default();
        let mut out = Vec::new();
        let mut cur: Option<Vec<u8>> = None;
        let mut skipping = false;
        for &b in input {
            let line_end = b == b'\r' || b == b'\n';
            if skipping {
                skipping = !line_end;
                continue;
            }
            if b == b'$' || b == b'!' {
                if cur.is_some() {
                    stats.partial += 1;
                }
                cur = Some(vec![b]);
            } else if let Some(s) = cur.as_mut() {
                if line_end {
                    out.push(cur.take().unwrap());
                    stats.sentences += 1;
                } else if !(0x20..=0x7e).contains(&b) {
                    cur = None;
                    stats.bad_bytes += 1;
                } else if s.len() == max_len {
                    cur = None;
                    skipping = true;
                    stats.overlong += 1;
                } else {
                    s.push(b);
                }
            } else if !matches!(b, b'\r' | b'\n' | b' ' | b'\t') {
                stats.garbage_bytes += 1;
            }
        }
        (out, stats, cur.is_some())
    }

    /// Cuts `input` at the given points (taken modulo its length).
    fn chunks<'a>(input: &'a [u8], cuts: &[usize]) -> Vec<&'a [u8]> {
        let mut cuts: Vec<usize> = cuts.iter().map(|c| c % (input.len() + 1)).collect();
        cuts.sort_unstable();
        let mut out = Vec::new();
        let mut prev = 0;
        for c in cuts.into_iter().chain([input.len()]) {
            out.push(&input[prev..c]);
            prev = c;
        }
        out
    }

    fn sentence() -> impl Strategy<Value = Vec<u8>> {
        let random = proptest::collection::vec(0x20u8..0x7f, 0..60).prop_map(|body| {
            let body = body
                .into_iter()
                .map(|b| if b == b'$' || b == b'!' { b'x' } else { b });
            std::iter::once(b'$').chain(body).collect()
        });
        prop_oneof![
            Just(b"$HEHDT,218.53,T*12".to_vec()),
            Just(b"$PSXN,23,0.58,-1.09,218.83,0.78*1F".to_vec()),
            Just(b"!AIVDM,1,1,,B,15MgK45P3@G?fl0E`JbR0OwT0@MS,0*4D".to_vec()),
            random,
        ]
    }

    fn line_end() -> impl Strategy<Value = &'static [u8]> {
        prop_oneof![Just(&b"\r\n"[..]), Just(&b"\n"[..]), Just(&b"\r"[..])]
    }

    /// Bytes that are likely to upset a framer: start characters, line ends, control, high bytes.
    /// (Mapped from plain bytes rather than drawn from a union per byte: much faster to generate
    /// in a debug build, and it still shrinks.)
    fn nasty_bytes() -> impl Strategy<Value = Vec<u8>> {
        proptest::collection::vec(any::<u8>(), 0..300).prop_map(|v| {
            v.into_iter()
                .map(|b| match b {
                    0..=9 => b'$',
                    10..=14 => b'!',
                    15..=24 => b'\r',
                    25..=34 => b'\n',
                    35..=44 => b' ',
                    45..=160 => 0x20 + b % 95,
                    _ => b.wrapping_mul(37),
                })
                .collect()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1000))]

        #[test]
        fn chunking_does_not_matter(input in nasty_bytes(), cuts in proptest::collection::vec(any::<usize>(), 0..20), max_len in 1usize..100) {
            let mut whole = Framer::new(max_len);
            let expected = frame_chunks(&mut whole, &[&input]);
            let mut cut = Framer::new(max_len);
            let got = frame_chunks(&mut cut, &chunks(&input, &cuts));
            prop_assert_eq!(got, expected);
            prop_assert_eq!(cut.stats(), whole.stats());
        }

        #[test]
        fn agrees_with_the_byte_by_byte_rules(input in nasty_bytes(), cuts in proptest::collection::vec(any::<usize>(), 0..20), max_len in 1usize..100) {
            let (expected, expected_stats, pending) = reference(&input, max_len);
            let mut framer = Framer::new(max_len);
            let mut got = Vec::new();
            for c in chunks(&input, &cuts) {
                framer.push(c, |s| got.push(s.to_vec()));
            }
            prop_assert_eq!(got, expected);
            prop_assert_eq!(*framer.stats(), expected_stats);
            framer.reset();
            prop_assert_eq!(framer.stats().partial, expected_stats.partial + u64::from(pending));
        }

        #[test]
        fn counters_add_up(input in nasty_bytes(), max_len in 1usize..100) {
            let starts = input.iter().filter(|&&b| b == b'$' || b == b'!').count() as u64;
            // With room for everything, each start is emitted, cut short or spoilt by a bad byte.
            let mut roomy = Framer::new(400);
            let mut emitted = 0u64;
            roomy.push(&input, |s| emitted += s.len() as u64);
            roomy.reset();
            let s = *roomy.stats();
            prop_assert_eq!(s.sentences + s.partial + s.bad_bytes, starts);
            prop_assert_eq!(s.overlong, 0);
            prop_assert!(emitted + s.garbage_bytes <= input.len() as u64);
            // With a limit, some starts fall inside skipped lines and are not counted at all.
            let mut tight = Framer::new(max_len);
            tight.push(&input, |_| {});
            tight.reset();
            let t = *tight.stats();
            prop_assert!(t.sentences + t.partial + t.bad_bytes + t.overlong <= starts);
            // Skipping swallows bytes that would otherwise be garbage, never the other way round.
            prop_assert!(t.garbage_bytes <= s.garbage_bytes);
        }

        #[test]
        fn garbage_never_costs_a_sentence_after_a_line_end(
            parts in proptest::collection::vec((nasty_bytes(), line_end(), sentence(), line_end()), 1..10),
            cuts in proptest::collection::vec(any::<usize>(), 0..20),
        ) {
            let mut input = Vec::new();
            let mut sent = Vec::new();
            for (garbage, end1, s, end2) in &parts {
                input.extend_from_slice(garbage);
                input.extend_from_slice(end1);
                input.extend_from_slice(s);
                input.extend_from_slice(end2);
                sent.push(s.clone());
            }
            let mut framer = Framer::default();
            let mut got = Vec::new();
            for c in chunks(&input, &cuts) {
                framer.push(c, |s| got.push(s.to_vec()));
            }
            // Every sentence comes out, in order, among whatever the garbage itself framed.
            let mut it = got.iter();
            for s in &sent {
                prop_assert!(it.any(|g| g == s), "lost {:?}", String::from_utf8_lossy(s));
            }
        }

        #[test]
        fn random_bytes_never_panic(input in proptest::collection::vec(any::<u8>(), 0..2000), max_len in 0usize..200) {
            let mut framer = Framer::new(max_len);
            framer.push(&input, |s| assert!(s.len() <= max_len.max(1) && (s[0] == b'$' || s[0] == b'!')));
            framer.reset();
        }
    }

    #[test]
    fn nbp1406_logs_frame_line_for_line() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nbp1406");
        for name in [
            "NBP1406_gyr1-2014-08-01",
            "NBP1406_s330-2014-08-01",
            "NBP1406_seap-2014-08-01",
            "NBP1406_adcp-2014-08-01",
        ] {
            let text = std::fs::read_to_string(dir.join(name)).unwrap();
            let expected: Vec<&str> = text.lines().map(|l| l.split_once(' ').unwrap().1).collect();
            // As a serial line would carry them: CRLF, in 7-byte reads.
            let stream: Vec<u8> = expected
                .iter()
                .flat_map(|s| s.bytes().chain(*b"\r\n"))
                .collect();
            let mut framer = Framer::default();
            let mut got = Vec::new();
            for c in stream.chunks(7) {
                framer.push(c, |s| got.push(String::from_utf8(s.to_vec()).unwrap()));
            }
            assert_eq!(got, expected, "{name}");
            assert_eq!(
                *framer.stats(),
                FramerStats {
                    sentences: expected.len() as u64,
                    ..FramerStats::default()
                }
            );
        }
    }
}
