//! For unit tests: what the daemon's code logs on this thread, as text.
//!
//! One global subscriber, set once, writes each event to the buffer of the thread that logged
//! it. A scoped (`set_default`) subscriber per test raced the other test threads for
//! tracing's callsite cache, so now and then a test saw nothing logged at all.

use std::cell::RefCell;
use std::sync::{Arc, Mutex, Once};

/// The journal lines logged so far, one a line.
#[derive(Clone, Default)]
pub struct Captured(Arc<Mutex<Vec<u8>>>);

impl Captured {
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
    }
}

thread_local! {
    static SINK: RefCell<Option<Captured>> = const { RefCell::new(None) };
}

/// Writes to this thread's buffer, if a test is capturing on it; otherwise nowhere.
struct ThreadSink;

impl std::io::Write for ThreadSink {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        SINK.with(|s| {
            if let Some(c) = s.borrow().as_ref() {
                c.0.lock().unwrap().extend_from_slice(b);
            }
        });
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Stops the capture on this thread when dropped.
pub struct Guard;

impl Drop for Guard {
    fn drop(&mut self) {
        SINK.with(|s| *s.borrow_mut() = None);
    }
}

/// Captures what is logged on this thread (a current-thread runtime's tasks too) until the
/// guard is dropped.
pub fn capture() -> (Guard, Captured) {
    static INIT: Once = Once::new();
    INIT.call_once(|| {
        let sub = tracing_subscriber::fmt()
            .with_ansi(false)
            .with_max_level(tracing::Level::DEBUG)
            .with_writer(|| ThreadSink)
            .finish();
        // Another global subscriber (none is set in the unit tests) would only mean no capture.
        let _ = tracing::subscriber::set_global_default(sub);
    });
    let c = Captured::default();
    SINK.with(|s| *s.borrow_mut() = Some(c.clone()));
    (Guard, c)
}
