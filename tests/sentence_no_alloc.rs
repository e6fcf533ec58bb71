//! The hot path allocates nothing: framing, parsing and formatting every line of the NBP1406 logs
//! is watched by a counting allocator. (Its own test binary, so the allocator watches nobody
//! else's tests.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use gyrofix::sentence::format::{format_heading, SentenceBuf};
use gyrofix::sentence::framer::Framer;
use gyrofix::sentence::{parse, HeadingKind, ParseOptions, Sentence, ThsMode};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        System.alloc(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn framing_parsing_and_formatting_do_not_allocate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nbp1406");
    let mut stream = Vec::new();
    for name in [
        "NBP1406_gyr1-2014-08-01",
        "NBP1406_s330-2014-08-01",
        "NBP1406_seap-2014-08-01",
        "NBP1406_adcp-2014-08-01",
    ] {
        for line in std::fs::read_to_string(dir.join(name)).unwrap().lines() {
            stream.extend_from_slice(line.split_once(' ').unwrap().1.as_bytes());
            stream.extend_from_slice(b"\r\n");
        }
        // Some garbage and broken lines as well, which take the dropping paths.
        stream.extend_from_slice(
            b"\xff\x00garbage$HEHDT,21$HEHDT,2\x808.0,T*00\r\n$PASHR,ATT,,,,,,,*00\r\n",
        );
    }
    let mut framer = Framer::new(Framer::DEFAULT_MAX_LEN);
    let mut out = SentenceBuf::default();
    let (mut parsed, mut written) = (0u64, 0u64);

    // The counter sees allocations at all.
    let probe = allocations();
    drop(std::hint::black_box(vec![0u8; 16]));
    assert_eq!(allocations(), probe + 1);

    let before = allocations();
    for chunk in stream.chunks(64) {
        framer.push(chunk, |line| {
            if let Ok(s) = parse(line, ParseOptions::default()) {
                parsed += 1;
                if let Sentence::Hdt { talker, heading } = s {
                    format_heading(&mut out, HeadingKind::Hdt, talker, heading + 1.234, 2);
                    format_heading(
                        &mut out,
                        HeadingKind::Ths(ThsMode::Estimated),
                        talker,
                        heading,
                        6,
                    );
                    written += u64::from(!out.is_empty());
                }
            }
        });
    }
    let during = allocations() - before;

    assert_eq!(during, 0, "{during} allocations on the hot path");
    assert!(parsed > 15_000, "{parsed}");
    assert!(written > 5_000, "{written}");
    assert!(
        framer.stats().partial > 0
            && framer.stats().bad_bytes > 0
            && framer.stats().garbage_bytes > 0
    );
}
