//! An output's task: takes sentences from its queue and writes them to its sink (serial line,
//! UDP, stdout, a writer or a channel), never a stale one, reopening a lost serial port; see
//! the module documentation of [`super`] for the rules.

use super::queue::{OutputCounters, OutputQueue, LINE_USE_WARN, LINE_WAIT_MAX};
use super::OutputSink;
use crate::daemon::input::{open_serial, wait_backoff, Waited};
use crate::daemon::limit::RateLimit;
use crate::daemon::line_budget::LineBudget;
use crate::daemon::Shutdown;
use crate::sentence::format::SentenceBuf;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use std::time::Duration;
use tokio::io::{AsyncWrite, AsyncWriteExt};
use tokio::time::Instant;
use tracing::{info, warn};

/// A serial output's line: the wire time of what was written, and the warnings about it.
struct Line {
    baud: u32,
    budget: LineBudget,
    slow_warn: RateLimit,
    busy_warn: RateLimit,
}

impl Line {
    fn new(baud: u32) -> Line {
        Line {
            baud,
            budget: LineBudget::new(baud, Instant::now()),
            slow_warn: RateLimit::new(Duration::from_secs(600)),
            busy_warn: RateLimit::new(Duration::from_secs(3600)),
        }
    }

    /// `len` bytes written at `now`; at the end of each minute, its share of the line.
    fn wrote(&mut self, name: &str, c: &OutputCounters, now: Instant, len: usize) {
        let Some(used) = self.budget.wrote(now, len) else {
            return;
        };
        c.line_use_permille
            .store((used * 1000.0).round() as u64, Relaxed);
        if used > LINE_USE_WARN {
            if let Some(n) = self.busy_warn.check() {
                warn!(
                    output = %name,
                    baud = self.baud,
                    line_use_pct = (used * 100.0).round(),
                    suppressed = n,
                    "line nearly full: a faster gyro or more decimals will drop sentences"
                );
            }
        }
    }
}

pub struct OutputTask {
    pub name: String,
    pub sink: OutputSink,
    pub queue: Arc<OutputQueue>,
    pub stale_after: Duration,
    /// Told once the first attempt to open the output has been made, for `READY=1`.
    pub ready: Option<tokio::sync::oneshot::Sender<()>>,
}

enum Writer {
    Serial(tokio_serial::SerialStream),
    Stdout(tokio::io::Stdout),
    Other(Box<dyn AsyncWrite + Send + Sync + Unpin>),
}

impl OutputTask {
    /// Writes sentences until shutdown. Long because each arm is the whole life of one kind of
    /// sink (for a serial port: open, write, reopen with backoff), and reads best in one place.
    pub async fn run(mut self, mut shutdown: Shutdown) {
        let sink = std::mem::replace(&mut self.sink, OutputSink::Stdout);
        match sink {
            OutputSink::Udp { addr } => self.run_udp(addr, &mut shutdown).await,
            OutputSink::Channel(tx) => {
                self.ready();
                loop {
                    let (_, s) = tokio::select! {
                        x = self.next() => x,
                        _ = shutdown.wait() => return,
                    };
                    if tx.try_send(s.as_bytes().to_vec()).is_ok() {
                        self.queue.counters.written.fetch_add(1, Relaxed);
                    } else {
                        self.queue.counters.errors.fetch_add(1, Relaxed);
                    }
                }
            }
            OutputSink::Stdout => {
                self.ready();
                self.write_loop(
                    Writer::Stdout(tokio::io::stdout()),
                    &mut shutdown,
                    &mut RateLimit::new(Duration::from_secs(60)),
                    &mut false,
                    None,
                )
                .await;
            }
            OutputSink::Writer(w) => {
                self.ready();
                self.write_loop(
                    Writer::Other(w),
                    &mut shutdown,
                    &mut RateLimit::new(Duration::from_secs(60)),
                    &mut false,
                    None,
                )
                .await;
            }
            OutputSink::Serial { path, baud } => {
                let mut backoff = Duration::from_millis(100);
                let mut failing = false;
                let mut first = true;
                let mut limit = RateLimit::new(Duration::from_secs(60));
                // The next write starts with CR LF (see the module documentation). Kept across
                // reopens: it is set by a write abandoned or failed on the port before, and cleared
                // by the first write that completes. Not set at startup: a leading CR LF would be
                // harmless to an NMEA reader (an empty line is ignored), but nothing this process
                // wrote can be torn yet, and a daemon that never meets a fault sends exactly one
                // line per sentence (the soak drill counts an empty line as an invalid sentence).
                let mut resync = false;
                let mut line = Line::new(baud);
                loop {
                    match open_serial(&path, baud) {
                        Ok(p) => {
                            // A new port: nothing of ours waits in its buffer.
                            line.budget.cleared(Instant::now());
                            if failing {
                                info!(output = %self.name, "open again");
                            } else if first {
                                info!(output = %self.name, "open");
                            }
                            failing = false;
                            first = false;
                            self.ready();
                            let before = self.queue.counters.written.load(Relaxed);
                            if self
                                .write_loop(
                                    Writer::Serial(p),
                                    &mut shutdown,
                                    &mut limit,
                                    &mut resync,
                                    Some(&mut line),
                                )
                                .await
                            {
                                return;
                            }
                            // A port that opens but cannot be written is retried ever more slowly;
                            // one that worked for a while is reopened at once.
                            if self.queue.counters.written.load(Relaxed) != before {
                                backoff = Duration::from_millis(100);
                            }
                            if shutdown.sleep(backoff).await {
                                return;
                            }
                            backoff = (backoff * 2).min(Duration::from_secs(5));
                        }
                        Err(e) => {
                            if !failing {
                                warn!(output = %self.name, error = %e, "cannot open; retrying with backoff up to 5s");
                                failing = true;
                            }
                            self.ready();
                            // Sentences queued meanwhile would be stale when it comes back.
                            self.queue.drop_all_stale();
                            match wait_backoff(&path, backoff, &mut shutdown).await {
                                Waited::Shutdown => return,
                                Waited::Appeared => backoff = Duration::from_millis(100),
                                Waited::Elapsed => {
                                    backoff = (backoff * 2).min(Duration::from_secs(5))
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    fn ready(&mut self) {
        if let Some(r) = self.ready.take() {
            let _ = r.send(());
        }
    }

    /// The next sentence that is still fresh.
    async fn next(&self) -> (Instant, SentenceBuf) {
        loop {
            let (at, s) = self.queue.pop().await;
            if at.elapsed() <= self.stale_after {
                return (at, s);
            }
            self.queue.counters.dropped_stale.fetch_add(1, Relaxed);
        }
    }

    /// Writes until shutdown (true) or a write error (false). Write errors are warned about at
    /// most once a minute; a blocked port is told once when it blocks and once when it writes again.
    ///
    /// `resync`: the wire may hold a torn sentence, so the next write starts with CR LF. Set here
    /// when a write is abandoned (and, on a serial port, when one fails), cleared when one
    /// completes; the caller keeps it across reopens of the port.
    ///
    /// Long because one write's steps (the line budget, the bounded write, the flush of a torn
    /// sentence, the counters) share the sentence's deadline and are clearest in order.
    async fn write_loop(
        &self,
        mut w: Writer,
        shutdown: &mut Shutdown,
        limit: &mut RateLimit,
        resync: &mut bool,
        mut line: Option<&mut Line>,
    ) -> bool {
        // Set when a write ran out of time, until one completes: the "blocked" and "writing
        // again" warnings, once each per blocked stretch on this open port.
        let mut blocked = false;
        loop {
            let (at, s) = tokio::select! {
                x = self.next() => x,
                _ = shutdown.wait() => return true,
            };
            // When the sentence becomes stale: its write must be over by then.
            let fresh_until = at + self.stale_after;
            // After an abandoned or failed write, start on a fresh line (see the module
            // documentation). Only then: one `write` per sentence otherwise.
            let fresh_line;
            let bytes = if *resync {
                fresh_line = [b"\r\n".as_slice(), s.as_bytes()].concat();
                &fresh_line[..]
            } else {
                s.as_bytes()
            };
            let now = Instant::now();
            if let Some(l) = line.as_deref_mut() {
                if l.budget.wait(now) > LINE_WAIT_MAX
                    || l.budget.sent_by(now, bytes.len()) > fresh_until
                {
                    self.queue.counters.dropped_line.fetch_add(1, Relaxed);
                    if let Some(n) = l.slow_warn.check() {
                        warn!(
                            output = %self.name,
                            baud = l.baud,
                            line_bytes_per_s = l.baud / 10,
                            wait_max_s = LINE_WAIT_MAX.as_secs_f64(),
                            suppressed = n,
                            "line too slow for the sentences: dropping those that would wait \
                             longer than wait_max_s on it (raise the baud rate, or send fewer \
                             decimals)"
                        );
                    }
                    continue;
                }
            }
            let r = tokio::select! {
                r = tokio::time::timeout_at(fresh_until, async {
                    match &mut w {
                        Writer::Serial(p) => p.write_all(bytes).await,
                        // tokio's stdout writes from a blocking thread, which abandoning the write
                        // does not stop: those bytes still go out, late (stdout is for the demo and
                        // pipes, not for the ADCP).
                        Writer::Stdout(o) => {
                            o.write_all(bytes).await?;
                            o.flush().await
                        }
                        Writer::Other(o) => {
                            o.write_all(bytes).await?;
                            o.flush().await
                        }
                    }
                }) => r,
                _ = shutdown.wait() => return true,
            };
            match r {
                Ok(Ok(())) => {
                    self.queue.counters.written.fetch_add(1, Relaxed);
                    *resync = false;
                    if let Some(l) = line.as_deref_mut() {
                        l.wrote(&self.name, &self.queue.counters, now, bytes.len());
                    }
                    if blocked {
                        info!(output = %self.name, "writing again");
                        blocked = false;
                    }
                }
                Ok(Err(e)) => {
                    self.queue.counters.errors.fetch_add(1, Relaxed);
                    if let Some(n) = limit.check() {
                        warn!(output = %self.name, error = %e, suppressed = n, "write failed");
                    }
                    if matches!(w, Writer::Serial(_)) {
                        // Reopened next: the first sentence on it starts on a fresh line.
                        *resync = true;
                        return false;
                    }
                    // stdout or a writer that failed: nothing to reopen; keep draining the queue.
                    let _ = shutdown.sleep(Duration::from_secs(1)).await;
                }
                Err(_elapsed) => {
                    // Not written within `stale_after` of being queued: stale, dropped.
                    self.queue.counters.dropped_stale.fetch_add(1, Relaxed);
                    if let Writer::Serial(p) = &w {
                        use tokio_serial::SerialPort;
                        // Everything in the kernel's buffer was queued before this sentence.
                        let _ = p.clear(tokio_serial::ClearBuffer::Output);
                    }
                    if let Some(l) = line.as_deref_mut() {
                        l.budget.cleared(Instant::now());
                    }
                    *resync = true;
                    if !blocked {
                        warn!(
                            output = %self.name,
                            stale_after_s = self.stale_after.as_secs_f64(),
                            "blocked: sentences not written within stale_after are dropped"
                        );
                        blocked = true;
                    }
                }
            }
        }
    }

    async fn run_udp(&mut self, addr: std::net::SocketAddr, shutdown: &mut Shutdown) {
        let bind: std::net::SocketAddr = if addr.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let sock = loop {
            match tokio::net::UdpSocket::bind(bind).await {
                Ok(s) => break s,
                Err(e) => {
                    warn!(output = %self.name, error = %e, "cannot create socket; retrying");
                    self.ready();
                    if shutdown.sleep(Duration::from_secs(5)).await {
                        return;
                    }
                }
            }
        };
        if addr.ip().is_multicast() {
            // Stay on the ship's network segment; loop back so a listener on this PC hears it.
            if addr.is_ipv4() {
                let _ = sock.set_multicast_ttl_v4(1);
                let _ = sock.set_multicast_loop_v4(true);
            }
        }
        info!(output = %self.name, "open");
        self.ready();
        let mut limit = RateLimit::new(Duration::from_secs(60));
        loop {
            let (_, s) = tokio::select! {
                x = self.next() => x,
                _ = shutdown.wait() => return,
            };
            // A datagram socket never blocks for long; a full send buffer is an error (dropped).
            match sock.try_send_to(s.as_bytes(), addr) {
                Ok(_) => {
                    self.queue.counters.written.fetch_add(1, Relaxed);
                }
                Err(e) => {
                    self.queue.counters.errors.fetch_add(1, Relaxed);
                    if let Some(n) = limit.check() {
                        warn!(output = %self.name, error = %e, suppressed = n, "send failed; sentence dropped");
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sentence::format::format_heading;
    use crate::sentence::{HeadingKind, Talker};
    use std::sync::atomic::AtomicU64;
    use tokio::io::AsyncReadExt;

    fn hdt(h: f64) -> SentenceBuf {
        let mut b = SentenceBuf::default();
        format_heading(&mut b, HeadingKind::Hdt, Talker(*b"HE"), h, 2);
        b
    }

    /// A write that cannot finish within `stale_after` of its sentence being queued is abandoned
    /// half-way (a torn sentence on the wire), counted stale, and the next sentence starts on a
    /// fresh line, so the reader's parser drops the torn one instead of gluing it to the next.
    #[tokio::test(start_paused = true)]
    async fn a_write_outlasting_its_freshness_is_dropped_and_the_next_starts_on_a_fresh_line() {
        // Room for 10 bytes: the first sentence's write stops after them until someone reads.
        let (w, mut r) = tokio::io::duplex(10);
        let queue = OutputQueue::new(8);
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let task = OutputTask {
            name: "test".into(),
            sink: OutputSink::Writer(Box::new(w)),
            queue: queue.clone(),
            stale_after: Duration::from_secs(2),
            ready: None,
        };
        let h = tokio::spawn(task.run(Shutdown::new(stop_rx)));
        let (first, second) = (hdt(100.0), hdt(101.0));
        queue.push(first);
        tokio::time::sleep(Duration::from_millis(1900)).await;
        let c = &queue.counters;
        assert_eq!(
            c.dropped_stale.load(Relaxed),
            0,
            "given up before stale_after"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
        assert_eq!(c.dropped_stale.load(Relaxed), 1);
        assert_eq!(c.written.load(Relaxed), 0);

        queue.push(second);
        let mut want = first.as_bytes()[..10].to_vec();
        want.extend_from_slice(b"\r\n");
        want.extend_from_slice(second.as_bytes());
        let mut got = vec![0u8; want.len()];
        r.read_exact(&mut got).await.unwrap();
        assert_eq!(
            String::from_utf8_lossy(&got),
            String::from_utf8_lossy(&want)
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
        assert_eq!(c.written.load(Relaxed), 1);

        // Written again: no more CR LF in front.
        let third = hdt(102.0);
        queue.push(third);
        let mut got = vec![0u8; third.len()];
        r.read_exact(&mut got).await.unwrap();
        assert_eq!(got, third.as_bytes());
        stop_tx.send(true).unwrap();
        h.await.unwrap();
    }

    /// A serial output on a pseudo-terminal at 4800 baud, fed `hz` sentences a second for
    /// `secs` seconds of paused time; returns the counters and the lines that came out.
    async fn feed_a_4800_baud_line(hz: u32, secs: u32) -> (Arc<OutputQueue>, Vec<String>) {
        let period = Duration::from_secs(1) / hz;
        on_a_4800_baud_line((0..hz * secs).map(|k| period * k)).await
    }

    /// A serial output on a pseudo-terminal at 4800 baud, given a 20-byte HDT at each of `at`
    /// (from the start, in paused time).
    async fn on_a_4800_baud_line(
        at: impl Iterator<Item = Duration>,
    ) -> (Arc<OutputQueue>, Vec<String>) {
        use std::io::Read;
        use std::os::fd::AsFd;
        let p = nix::pty::openpty(None, None).unwrap();
        let mut t = nix::sys::termios::tcgetattr(p.slave.as_fd()).unwrap();
        nix::sys::termios::cfmakeraw(&mut t);
        nix::sys::termios::tcsetattr(p.slave.as_fd(), nix::sys::termios::SetArg::TCSANOW, &t)
            .unwrap();
        let path = nix::unistd::ttyname(p.slave.as_fd()).unwrap();
        let queue = OutputQueue::new(8);
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let task = OutputTask {
            name: "adcp".into(),
            sink: OutputSink::Serial { path, baud: 4800 },
            queue: queue.clone(),
            stale_after: Duration::from_secs(2),
            ready: None,
        };
        let h = tokio::spawn(task.run(Shutdown::new(stop_rx)));
        // Read as the ADCP would, or the pty fills (about 20 KB) and writes block.
        let mut master = std::fs::File::from(p.master);
        let read = Arc::new(AtomicU64::new(0));
        let reader = std::thread::spawn({
            let read = read.clone();
            move || {
                let mut out = Vec::new();
                let mut buf = [0u8; 4096];
                // Ends with EIO when the output closes its end and the test drops the slave.
                while let Ok(n @ 1..) = master.read(&mut buf) {
                    out.extend_from_slice(&buf[..n]);
                    read.fetch_add(n as u64, Relaxed);
                }
                out
            }
        });
        // Paused time jumps ahead whenever every task waits, a write to a full pty too: so that
        // no write ever waits (and times out in jumped time) on a reader thread the machine is
        // slow to run, the feed waits, without letting time pass, while 8 KB are unread.
        let unread =
            |limit: u64| queue.counters.written.load(Relaxed) * 20 > read.load(Relaxed) + limit;
        let start = Instant::now();
        for (k, t) in at.enumerate() {
            tokio::time::sleep_until(start + t).await;
            while unread(8192) {
                tokio::task::yield_now().await;
            }
            // 100.0 to 299.9: 20 bytes each.
            queue.push(hdt(100.0 + (k % 2000) as f64 / 10.0));
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
        while unread(0) {
            tokio::task::yield_now().await;
        }
        stop_tx.send(true).unwrap();
        h.await.unwrap();
        drop(p.slave);
        let text = String::from_utf8(reader.join().unwrap()).unwrap();
        (queue, text.lines().map(str::to_owned).collect())
    }

    /// 20 Hz of 20-byte HDTs is 83 % of a 4800-baud line: all of it goes out, and the share is
    /// reported once a minute has passed.
    #[tokio::test(start_paused = true)]
    async fn a_line_that_carries_the_rate_drops_nothing_and_reports_its_use() {
        let (queue, lines) = feed_a_4800_baud_line(20, 61).await;
        let c = &queue.counters;
        assert_eq!(c.dropped_line.load(Relaxed), 0);
        assert_eq!(c.written.load(Relaxed), 20 * 61);
        assert_eq!(lines.len(), 20 * 61);
        let used = c.line_use_permille.load(Relaxed) as f64 / 1000.0;
        assert!((used - 4000.0 / 4800.0).abs() < 0.005, "{used}");
    }

    /// Sentences that arrive together after a stall go out together while the last of them
    /// waits no more than LINE_WAIT_MAX on the line: at 4800 baud, seven of eight.
    #[tokio::test(start_paused = true)]
    async fn a_burst_goes_out_as_far_as_the_line_carries_it_in_time() {
        let (queue, lines) = on_a_4800_baud_line(std::iter::repeat_n(Duration::ZERO, 8)).await;
        let c = &queue.counters;
        // The seventh waits 6 × 41.67 ms = 250.0 ms, the eighth 291.7 ms.
        assert_eq!(c.written.load(Relaxed), 7);
        assert_eq!(c.dropped_line.load(Relaxed), 1);
        assert_eq!(lines.len(), 7);
        // Once the line has drained, the next one goes out.
        let (queue, _) = on_a_4800_baud_line(
            std::iter::repeat_n(Duration::ZERO, 7).chain([Duration::from_millis(292)]),
        )
        .await;
        assert_eq!(queue.counters.written.load(Relaxed), 8);
    }

    /// 30 Hz of them is 125 % of the line. The output sends what the line carries (24 a second)
    /// and drops the rest as they come, so none waits more than LINE_WAIT_MAX behind the others:
    /// without the model the pty would take all 30 and a real UART would fall further behind
    /// every second (1.25 s after 5 s).
    #[tokio::test(start_paused = true)]
    async fn a_line_too_slow_for_the_rate_sends_what_it_carries_and_never_backs_up() {
        let (queue, lines) = feed_a_4800_baud_line(30, 10).await;
        let c = &queue.counters;
        let (written, dropped) = (c.written.load(Relaxed), c.dropped_line.load(Relaxed));
        assert_eq!(written + dropped, 300);
        assert_eq!(lines.len() as u64, written);
        assert!(
            lines.iter().all(|l| crate::sentence::checksum::split(l.as_bytes())
                .is_ok_and(|s| s.is_valid())),
            "{lines:?}"
        );
        // 10 s of the line hold 240 sentences, and the last of them waits LINE_WAIT_MAX at most.
        let wire = 20.0 * 10.0 / 4800.0;
        let most = (10.0 + LINE_WAIT_MAX.as_secs_f64()) / wire;
        assert!(
            (written as f64) <= most + 1.0 && (written as f64) >= 10.0 / wire - 1.0,
            "written {written}, dropped {dropped}, at most {most}"
        );
        assert_eq!(c.dropped_stale.load(Relaxed), 0);
    }
}
