//! The read-only web page for the lab screens (`[web] listen`): whether the heading going to
//! the ADCP is good, live, with plots of the last hours, and `/api/status`, `/api/series`,
//! `/metrics` for scripts and the ship's monitoring. See docs/web.md.
//!
//! **It never costs the heading.** The server reads what the engine task already publishes: the
//! latest [`Snapshot`] on its `watch` channel (a replace, never a wait, as for the status socket)
//! and a tap of the corrected headings (one `try_send` per heading into a bounded queue: a full
//! queue drops the row for the plots, never waits). Everything else happens here, on a tokio
//! runtime of its own on one thread (`gyrofix-web`), so that the daemon's two workers, which carry
//! the heading, never wait behind a burst of web work (measured: with the server's tasks on those
//! workers, 50 pages took the heading's p99 latency from 0.3–3 ms to 8 ms): one feed task turns
//! each snapshot into one server-sent event and offers it to every page; one sampler task keeps
//! the plotted series ([`series`], bounded, allocated at start); the plots are drawn on the web
//! thread itself, one at a time, once per new point, and served to every client from a cache.
//!
//! **Bounded.** At most [`MAX_CONNECTIONS`] connections (more are closed at once) and
//! [`MAX_EVENT_CLIENTS`] live pages; request heads of [`MAX_HEAD`] bytes and 32 headers, within
//! [`HEAD_TIMEOUT`]; a target of [`MAX_TARGET`] bytes; no request body is read. A page whose
//! event queue ([`EVENT_QUEUE`] events) is full has fallen behind and is dropped, its socket
//! send buffer kept small ([`SEND_BUFFER`]) so that a stalled one fills it soon. A connection
//! lives at most [`CONNECTION_LIFETIME`] ([`EVENT_LIFETIME`] for a live page, which the browser
//! then reopens).
//!
//! **Read-only.** GET and HEAD only; the routes are a fixed table and the page's files are in
//! the binary, so there is no path to traverse; no CORS header (same origin only), a strict
//! Content-Security-Policy, no caching of live data. It listens on the one address configured.

mod draw;
pub mod metrics;
pub mod plot;
pub mod series;
pub mod view;

use crate::daemon::clock::Clock;
use crate::daemon::status::Snapshot;
use crate::daemon::Shutdown;
use crate::engine::{Corrected, StepRecord};
use bytes::Bytes;
use draw::{plot_svg, warm_up, Scratch};
use http_body::{Frame, SizeHint};
use hyper::header::{HeaderValue, ALLOW, CACHE_CONTROL, CONTENT_TYPE};
use hyper::{Method, Request, Response, StatusCode};
use hyper_util::rt::{TokioIo, TokioTimer};
use series::{Sampler, Series, Step};
use std::collections::HashMap;
use std::convert::Infallible;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, watch, Notify, Semaphore};
use tokio::time::{Instant, MissedTickBehavior};
use tracing::{debug, info, warn};

/// Connections served at once (50 screens with a live stream and a fetch each, and room).
pub const MAX_CONNECTIONS: usize = 128;
/// Live pages (event streams) at once.
pub const MAX_EVENT_CLIENTS: usize = 100;
/// Events a page may be behind before it is dropped (a second each).
pub const EVENT_QUEUE: usize = 8;
/// Bytes of a request's head (hyper's smallest read buffer).
pub const MAX_HEAD: usize = 8192;
/// Bytes of a request's target (path and query).
pub const MAX_TARGET: usize = 1024;
/// A request's head must arrive within this.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(10);
/// A connection is closed after this (a live page's after [`EVENT_LIFETIME`]).
pub const CONNECTION_LIFETIME: Duration = Duration::from_secs(120);
pub const EVENT_LIFETIME: Duration = Duration::from_secs(3600);
/// The kernel's send buffer of each connection, bytes: a stalled client fills it, and then its
/// queue, within tens of seconds.
pub const SEND_BUFFER: usize = 64 * 1024;
/// Corrected headings the tap holds for the sampler (a second of 20 Hz is 20).
pub const TAP_QUEUE: usize = 1024;
/// Good GPS steps waiting for the sampler (one a minute by default; a tick offers a few).
pub const STEP_QUEUE: usize = 64;
/// Windows the page offers, hours.
pub const WINDOWS: [u32; 2] = [6, 24];

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE_CSS: &str = include_str!("assets/style.css");

const CSP: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; \
                   connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// A tap of the corrected headings for the plots, and the receiver the server reads. `also`:
/// a tap already asked for (the demo's scorer), which still gets every row: a small task
/// copies each into both, dropping where either is full.
pub fn tap(
    also: Option<mpsc::Sender<Corrected>>,
) -> (mpsc::Sender<Corrected>, mpsc::Receiver<Corrected>) {
    let (tx, rx) = mpsc::channel(TAP_QUEUE);
    match also {
        None => (tx, rx),
        Some(other) => {
            let (in_tx, mut in_rx) = mpsc::channel::<Corrected>(TAP_QUEUE);
            tokio::spawn(async move {
                while let Some(c) = in_rx.recv().await {
                    let _ = other.try_send(c);
                    let _ = tx.try_send(c);
                }
            });
            (in_tx, rx)
        }
    }
}

/// What the server reads from the daemon.
pub struct Feeds {
    /// The engine task's snapshots (the status socket's).
    pub snapshots: watch::Receiver<Arc<Snapshot>>,
    /// The tap of corrected headings ([`tap`]).
    pub rows: mpsc::Receiver<Corrected>,
    pub clock: Arc<dyn Clock>,
    /// The good GPS steps the engine closes, for the live Fig. 4.
    pub steps: mpsc::Receiver<StepRecord>,
}

/// The web server. Binds now (so a failure is reported at start), serves in [`Server::run`].
pub struct Server {
    listener: std::net::TcpListener,
    addr: SocketAddr,
}

impl Server {
    /// Binds `listen` (`address:port`). `Err` says why there is no web page; the daemon runs on.
    pub fn bind(listen: &str) -> Result<Server, String> {
        let addr: SocketAddr = listen
            .parse()
            .map_err(|_| format!("[web] listen {listen:?} is not address:port"))?;
        let listener = std::net::TcpListener::bind(addr).map_err(|e| format!("{addr}: {e}"))?;
        listener
            .set_nonblocking(true)
            .map_err(|e| format!("{addr}: {e}"))?;
        let addr = listener.local_addr().unwrap_or(addr);
        Ok(Server { listener, addr })
    }

    /// The address it listens on (the port chosen, when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves until shutdown, on the runtime it is called on.
    pub async fn run(self, feeds: Feeds, mut shutdown: Shutdown) {
        let listener = match TcpListener::from_std(self.listener) {
            Ok(l) => l,
            Err(e) => {
                warn!("no web page: {}: {e}", self.addr);
                return;
            }
        };
        info!(listen = %self.addr, "web page");
        let Feeds {
            snapshots,
            rows,
            clock,
            steps,
        } = feeds;
        let shared = Arc::new(Shared {
            snapshots,
            clock,
            series: Mutex::new(Series::default()),
            generation: AtomicU64::new(0),
            clients: Mutex::new(Vec::new()),
            latest: Mutex::new(Bytes::new()),
            last_change: Mutex::new(Instant::now()),
            plots: Mutex::new(HashMap::new()),
            scratch: Mutex::new(Scratch {
                points: Vec::with_capacity(series::COLUMNS + 1),
                steps: Vec::with_capacity(series::STEPS),
            }),
            connections: AtomicUsize::new(0),
            dropped_slow: AtomicU64::new(0),
            refused: AtomicU64::new(0),
        });
        warm_up(&shared);
        let feed = tokio::spawn(feed(shared.clone(), shutdown.clone()));
        let sampler = tokio::spawn(sample(shared.clone(), rows, steps, shutdown.clone()));
        let slots = Arc::new(Semaphore::new(MAX_CONNECTIONS));
        loop {
            let conn = tokio::select! {
                c = listener.accept() => c,
                _ = shutdown.wait() => break,
            };
            match conn {
                Ok((stream, peer)) => {
                    let Ok(permit) = slots.clone().try_acquire_owned() else {
                        shared.refused.fetch_add(1, Relaxed);
                        debug!(%peer, "web: too many connections; closed");
                        continue;
                    };
                    let _ = socket2::SockRef::from(&stream).set_send_buffer_size(SEND_BUFFER);
                    let _ = stream.set_nodelay(true);
                    let shared = shared.clone();
                    let shutdown = shutdown.clone();
                    tokio::spawn(async move {
                        shared.connections.fetch_add(1, Relaxed);
                        connection(shared.clone(), stream, shutdown).await;
                        shared.connections.fetch_sub(1, Relaxed);
                        drop(permit);
                    });
                }
                Err(e) => {
                    // EMFILE and the like: do not spin.
                    debug!(error = %e, "web: accept failed");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            }
        }
        let _ = tokio::time::timeout(Duration::from_millis(100), async {
            let _ = feed.await;
            let _ = sampler.await;
        })
        .await;
    }
}

/// (plot, hours) → (generation, SVG): at most [`plot::NAMES`] × [`WINDOWS`] entries.
type PlotCache = HashMap<(&'static str, u32), (u64, Bytes)>;

struct Client {
    tx: mpsc::Sender<Bytes>,
    kill: Arc<Notify>,
}

struct Shared {
    snapshots: watch::Receiver<Arc<Snapshot>>,
    clock: Arc<dyn Clock>,
    series: Mutex<Series>,
    /// Points made so far: the plots' cache key.
    generation: AtomicU64,
    clients: Mutex<Vec<Client>>,
    /// The last event sent, for a page that has just connected.
    latest: Mutex<Bytes>,
    /// When the engine task last published.
    last_change: Mutex<Instant>,
    /// (plot, hours) → (generation, SVG).
    plots: Mutex<PlotCache>,
    /// Reused by every drawing (one at a time, on the web thread).
    scratch: Mutex<Scratch>,
    connections: AtomicUsize,
    dropped_slow: AtomicU64,
    refused: AtomicU64,
}

impl Shared {
    fn age_s(&self) -> f64 {
        self.last_change
            .lock()
            .map_or(0.0, |t| t.elapsed().as_secs_f64())
    }

    fn counts(&self) -> metrics::WebCounts {
        metrics::WebCounts {
            connections: self.connections.load(Relaxed),
            event_clients: self.clients.lock().map_or(0, |c| c.len()),
            dropped_slow: self.dropped_slow.load(Relaxed),
            refused_full: self.refused.load(Relaxed),
            series_bytes: self.series.lock().map_or(0, |s| s.bytes()),
        }
    }
}

/// One server-sent event per snapshot, offered to every page; a page that is [`EVENT_QUEUE`]
/// events behind is dropped. With no snapshot for more than a second and a half the same one
/// goes out again with its age, so that the page says the daemon has stalled.
async fn feed(shared: Arc<Shared>, mut shutdown: Shutdown) {
    let mut snaps = shared.snapshots.clone();
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut open = true;
    loop {
        tokio::select! {
            biased;
            _ = shutdown.wait() => break,
            r = snaps.changed(), if open => {
                if r.is_err() {
                    // The engine task has gone (the daemon is stopping): the ticks say so.
                    open = false;
                    continue;
                }
                if let Ok(mut t) = shared.last_change.lock() {
                    *t = Instant::now();
                }
                publish(&shared, 0.0);
            }
            _ = tick.tick() => {
                let age = shared.age_s();
                if age > 1.5 {
                    publish(&shared, age);
                }
            }
        }
    }
    // Close every stream, so that the pages notice at once.
    if let Ok(mut c) = shared.clients.lock() {
        c.clear();
    }
}

fn publish(shared: &Shared, age_s: f64) {
    let snap = shared.snapshots.borrow().clone();
    let doc = view::live(&snap, age_s, shared.generation.load(Relaxed));
    let ev = Bytes::from(format!("data: {doc}\n\n"));
    if let Ok(mut l) = shared.latest.lock() {
        *l = ev.clone();
    }
    let Ok(mut clients) = shared.clients.lock() else {
        return;
    };
    clients.retain(|c| match c.tx.try_send(ev.clone()) {
        Ok(()) => true,
        Err(mpsc::error::TrySendError::Full(_)) => {
            shared.dropped_slow.fetch_add(1, Relaxed);
            debug!("web: a page fell {EVENT_QUEUE} events behind; dropped");
            c.kill.notify_one();
            false
        }
        Err(mpsc::error::TrySendError::Closed(_)) => false,
    });
}

/// Keeps the plotted series: each corrected heading into the open bucket, each second a tick,
/// each good GPS step of the engine onto the live Fig. 4.
async fn sample(
    shared: Arc<Shared>,
    mut rows: mpsc::Receiver<Corrected>,
    mut steps: mpsc::Receiver<StepRecord>,
    mut shutdown: Shutdown,
) {
    let mut sampler = Sampler::default();
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.set_missed_tick_behavior(MissedTickBehavior::Delay);
    tick.tick().await;
    let mut open = true;
    loop {
        tokio::select! {
            biased;
            _ = shutdown.wait() => break,
            _ = tick.tick() => {
                let snap = shared.snapshots.borrow().clone();
                let now = shared.clock.utc();
                if let Ok(mut s) = shared.series.lock() {
                    sampler.tick(&snap, now, &mut s);
                    shared.generation.store(s.generation, Relaxed);
                }
            }
            r = rows.recv(), if open => match r {
                Some(c) => sampler.add(&c),
                None => open = false,
            },
            Some(r) = steps.recv() => {
                if let (Some(step), Ok(mut s)) = (Step::from_record(&r), shared.series.lock()) {
                    s.push_step(step);
                }
            }
        }
    }
}

/// The body of every response: all of it at once, or a page's event stream.
pub enum Body {
    Full(Option<Bytes>),
    Events(mpsc::Receiver<Bytes>),
}

impl http_body::Body for Body {
    type Data = Bytes;
    type Error = Infallible;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
        match self.get_mut() {
            Body::Full(b) => Poll::Ready(b.take().map(|b| Ok(Frame::data(b)))),
            Body::Events(rx) => rx.poll_recv(cx).map(|o| o.map(|b| Ok(Frame::data(b)))),
        }
    }

    fn is_end_stream(&self) -> bool {
        matches!(self, Body::Full(None))
    }

    fn size_hint(&self) -> SizeHint {
        match self {
            Body::Full(Some(b)) => SizeHint::with_exact(b.len() as u64),
            Body::Full(None) => SizeHint::with_exact(0),
            Body::Events(_) => SizeHint::default(),
        }
    }
}

/// One connection, until it ends, is dropped, outlives its lifetime, or the daemon stops.
async fn connection(shared: Arc<Shared>, stream: TcpStream, mut shutdown: Shutdown) {
    let kill = Arc::new(Notify::new());
    let events = Arc::new(AtomicBool::new(false));
    let (k, e) = (kill.clone(), events.clone());
    let svc = hyper::service::service_fn(move |req| {
        let (shared, kill, events) = (shared.clone(), k.clone(), e.clone());
        async move { Ok::<_, Infallible>(respond(&shared, req, &kill, &events).await) }
    });
    let conn = hyper::server::conn::http1::Builder::new()
        .timer(TokioTimer::new())
        .header_read_timeout(HEAD_TIMEOUT)
        .max_buf_size(MAX_HEAD)
        .max_headers(32)
        .serve_connection(TokioIo::new(stream), svc);
    let started = Instant::now();
    let lifetime = async {
        loop {
            tokio::time::sleep(Duration::from_secs(1)).await;
            let limit = if events.load(Relaxed) {
                EVENT_LIFETIME
            } else {
                CONNECTION_LIFETIME
            };
            if started.elapsed() > limit {
                break;
            }
        }
    };
    tokio::select! {
        _ = conn => {}
        _ = kill.notified() => {}
        _ = lifetime => {}
        _ = shutdown.wait() => {}
    }
}

fn reply(status: StatusCode, kind: &'static str, body: impl Into<Bytes>) -> Response<Body> {
    let mut r = Response::new(Body::Full(Some(body.into())));
    *r.status_mut() = status;
    let h = r.headers_mut();
    h.insert(CONTENT_TYPE, HeaderValue::from_static(kind));
    h.insert(CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        "x-content-type-options",
        HeaderValue::from_static("nosniff"),
    );
    h.insert("referrer-policy", HeaderValue::from_static("no-referrer"));
    h.insert("x-frame-options", HeaderValue::from_static("DENY"));
    h.insert("content-security-policy", HeaderValue::from_static(CSP));
    r
}

const TEXT: &str = "text/plain; charset=utf-8";
const JSON: &str = "application/json";

/// A query parameter's value (no percent-decoding: every value asked for is a number).
fn param<'a>(query: &'a str, key: &str) -> Option<&'a str> {
    query
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

fn hours(query: &str) -> u32 {
    param(query, "hours")
        .and_then(|h| h.parse().ok())
        .filter(|h| WINDOWS.contains(h))
        .unwrap_or(WINDOWS[0])
}

async fn respond(
    shared: &Arc<Shared>,
    req: Request<hyper::body::Incoming>,
    kill: &Arc<Notify>,
    events: &AtomicBool,
) -> Response<Body> {
    let head = req.method() == Method::HEAD;
    let mut r = route(shared, &req, kill, events).await;
    if head {
        *r.body_mut() = Body::Full(None);
    }
    r
}

async fn route(
    shared: &Arc<Shared>,
    req: &Request<hyper::body::Incoming>,
    kill: &Arc<Notify>,
    events: &AtomicBool,
) -> Response<Body> {
    let target = req.uri().path_and_query().map_or("", |p| p.as_str());
    if target.len() > MAX_TARGET {
        return reply(StatusCode::URI_TOO_LONG, TEXT, "request target too long\n");
    }
    if req.method() != Method::GET && req.method() != Method::HEAD {
        let mut r = reply(
            StatusCode::METHOD_NOT_ALLOWED,
            TEXT,
            "read-only: GET and HEAD only\n",
        );
        r.headers_mut()
            .insert(ALLOW, HeaderValue::from_static("GET, HEAD"));
        return r;
    }
    let query = req.uri().query().unwrap_or("");
    match req.uri().path() {
        "/" | "/index.html" => reply(StatusCode::OK, "text/html; charset=utf-8", INDEX_HTML),
        "/app.js" => reply(StatusCode::OK, "text/javascript; charset=utf-8", APP_JS),
        "/style.css" => reply(StatusCode::OK, "text/css; charset=utf-8", STYLE_CSS),
        "/api/status" => {
            let snap = shared.snapshots.borrow().clone();
            let mut doc =
                serde_json::to_string(&*snap).unwrap_or_else(|_| r#"{"error":"internal"}"#.into());
            doc.push('\n');
            reply(StatusCode::OK, JSON, doc)
        }
        "/metrics" => {
            let snap = shared.snapshots.borrow().clone();
            let text = metrics::render(&snap, shared.age_s(), &shared.counts());
            reply(
                StatusCode::OK,
                "text/plain; version=0.0.4; charset=utf-8",
                text,
            )
        }
        "/events" => subscribe(shared, kill, events),
        "/api/series" => series_doc(shared, query).await,
        p => match p
            .strip_prefix("/plot/")
            .and_then(|n| n.strip_suffix(".svg"))
            .and_then(|n| plot::NAMES.iter().find(|m| **m == n))
        {
            Some(name) => plot_svg(shared, name, hours(query)).await,
            None => reply(StatusCode::NOT_FOUND, TEXT, "not found\n"),
        },
    }
}

fn subscribe(shared: &Arc<Shared>, kill: &Arc<Notify>, events: &AtomicBool) -> Response<Body> {
    let (tx, rx) = mpsc::channel(EVENT_QUEUE);
    {
        let Ok(mut clients) = shared.clients.lock() else {
            return reply(StatusCode::INTERNAL_SERVER_ERROR, TEXT, "internal\n");
        };
        if clients.len() >= MAX_EVENT_CLIENTS {
            return reply(
                StatusCode::SERVICE_UNAVAILABLE,
                TEXT,
                "too many live pages\n",
            );
        }
        // The browser reconnects 2 s after a lost stream; the latest event at once.
        let _ = tx.try_send(Bytes::from_static(b"retry: 2000\n\n"));
        if let Ok(l) = shared.latest.lock() {
            if !l.is_empty() {
                let _ = tx.try_send(l.clone());
            }
        }
        clients.push(Client {
            tx,
            kill: kill.clone(),
        });
    }
    events.store(true, Relaxed);
    let mut r = reply(StatusCode::OK, "text/event-stream", Bytes::new());
    *r.body_mut() = Body::Events(rx);
    r
}

/// Runs `f`, a drawing or a series document, on the web thread itself: it holds up only the
/// other pages, never the heading, and one thread that allocates keeps the memory flat (the
/// blocking pool's threads come and go, and each that allocates grows the heap).
fn heavy<T>(f: impl FnOnce() -> T) -> T {
    f()
}

/// `/api/series?since=UNIX_SECONDS` (or `hours=6|24`; default the last 6 h).
async fn series_doc(shared: &Arc<Shared>, query: &str) -> Response<Body> {
    let now = shared.clock.utc() as f64 / 1e6;
    let since = match param(query, "since") {
        Some(v) => match v.parse::<f64>() {
            Ok(s) if s.is_finite() => s,
            _ => {
                return reply(
                    StatusCode::BAD_REQUEST,
                    TEXT,
                    "since: Unix seconds (UTC), e.g. since=1766275200\n",
                )
            }
        },
        None => now - hours(query) as f64 * 3600.0,
    };
    let s = shared.clone();
    let doc = heavy(move || {
        let (points, steps) = match s.series.lock() {
            Ok(series) => series.since(since),
            Err(_) => Default::default(),
        };
        let snap = s.snapshots.borrow().clone();
        let m = &snap.model;
        let curve: Vec<(f64, f64)> = plot::model(&m.form, m.theta_m, m.theta_i)
            .map(|model| crate::report::svg::compass_curve(&model, 5).collect())
            .unwrap_or_default();
        let doc = serde_json::json!({
            "bucket_s": series::BUCKET_S,
            "now": now,
            "since": since,
            "points": points,
            "steps": steps,
            "model": {
                "form": m.form,
                "theta_m": m.theta_m,
                "theta_i": m.theta_i,
                "curve": curve,
            },
        });
        let mut text = doc.to_string();
        text.push('\n');
        text
    });
    reply(StatusCode::OK, JSON, doc)
}

/// Starts the web page of `[web] listen` for [`crate::daemon::run_with`]: binds, and runs the
/// server on its own thread and current-thread runtime.
/// A failure to bind is a warning: the heading goes on without the page. The receiver resolves
/// when the server has stopped (after the shutdown signal).
pub fn start(
    listen: &str,
    feeds: Feeds,
    shutdown: Shutdown,
) -> Option<tokio::sync::oneshot::Receiver<()>> {
    let server = match Server::bind(listen) {
        Ok(s) => s,
        Err(e) => {
            warn!("no web page: {e}");
            return None;
        }
    };
    let (done, stopped) = tokio::sync::oneshot::channel();
    let spawned = std::thread::Builder::new()
        .name("gyrofix-web".into())
        .spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .max_blocking_threads(1)
                .thread_name("gyrofix-web-draw")
                .build();
            match rt {
                Ok(rt) => rt.block_on(server.run(feeds, shutdown)),
                Err(e) => warn!("no web page: cannot start its runtime: {e}"),
            }
            let _ = done.send(());
        });
    match spawned {
        Ok(_) => Some(stopped),
        Err(e) => {
            warn!("no web page: cannot start its thread: {e}");
            None
        }
    }
}
