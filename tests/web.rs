//! The web page (`[web] listen`) against the real daemon on pseudo-terminals: the API says what
//! `gyrofix status --json` says, nothing a client sends changes the daemon or reaches outside
//! the fixed routes, bad clients are dropped, and headless Chromium shows the live status (and a
//! gyro that stops) as a watchstander would see it.

mod daemon_support;
mod web_support;

use daemon_support::*;
use gyrofix::daemon::status::Snapshot;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use web_support::*;

struct Rig {
    dir: Scratch,
    gyro: Pty,
    att: Pty,
    /// The ADCP's line, read so that it never fills.
    _out: Pty,
    _out_lines: Lines,
    cfg: PathBuf,
}

impl Rig {
    fn new(name: &str) -> Rig {
        let dir = Scratch::new(name);
        let gyro = Pty::new(&dir.path("gyro")).nonblocking();
        let att = Pty::new(&dir.path("att")).nonblocking();
        let out = Pty::new(&dir.path("out"));
        let out_lines = out.reader();
        let cfg = dir.path("gyrofix.toml");
        let outputs = format!(
            "[[output]]\nkind = \"serial\"\nport = \"{}/out\"\n\n[web]\nlisten = \"127.0.0.1:0\"\n",
            dir.0.display()
        );
        std::fs::write(&cfg, config(&dir.0, &outputs)).unwrap();
        Rig {
            dir,
            gyro,
            att,
            _out: out,
            _out_lines: out_lines,
            cfg,
        }
    }

    /// The daemon, fed, and the address of its page.
    fn start(&self) -> (Daemon, Feeder, SocketAddr) {
        let d = Daemon::start(&self.cfg, &self.dir.path("stderr.log"));
        let f = Feeder::start(
            Some(self.gyro.master.try_clone().unwrap()),
            Some(self.att.master.try_clone().unwrap()),
        );
        d.wait_for_log(Duration::from_secs(20), "no web page", |l| {
            listen_addr(l).is_some()
        });
        let addr = listen_addr(&d.log()).unwrap();
        (d, f, addr)
    }

    fn status_json(&self) -> (Snapshot, String) {
        let o = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
            .args(["status", "--json", "--socket"])
            .arg(self.dir.path("status.sock"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
        let text = String::from_utf8(o.stdout).unwrap();
        (serde_json::from_str(&text).unwrap(), text)
    }
}

fn snapshot(addr: SocketAddr) -> Snapshot {
    let r = get(addr, "/api/status");
    assert_eq!(r.status, 200);
    serde_json::from_slice(&r.body).unwrap()
}

/// `/api/series`, once it answers 200 (a busy server says 503 and "try again").
fn series(addr: SocketAddr) -> serde_json::Value {
    for _ in 0..20 {
        let r = get(addr, "/api/series");
        if r.status == 200 {
            return serde_json::from_slice(&r.body).unwrap();
        }
        assert_eq!(r.status, 503, "{}", r.text());
        std::thread::sleep(Duration::from_millis(500));
    }
    panic!("/api/series stayed busy");
}

/// Waits for a correction from the GPS.
fn wait_gps(addr: SocketAddr) {
    assert!(
        wait_until(Duration::from_secs(40), || {
            let s = snapshot(addr);
            s.source == "gps" && s.emitting
        }),
        "no GPS correction: {:?}",
        snapshot(addr)
    );
}

#[test]
fn the_api_says_what_status_json_says_and_nothing_changes_the_daemon() {
    let rig = Rig::new("web-api");
    let (mut d, _f, addr) = rig.start();
    assert!(addr.ip().is_loopback(), "{addr}");
    wait_gps(addr);

    // /api/status is the document `gyrofix status --json` prints.
    let (cli, _) = rig.status_json();
    let web = snapshot(addr);
    assert_eq!(web.version, cli.version);
    assert_eq!(web.source, cli.source);
    assert_eq!(web.inputs.len(), cli.inputs.len());
    assert!((web.correction.unwrap() - cli.correction.unwrap()).abs() < 0.05);
    assert!(
        (web.correction.unwrap() - TRUE_CORRECTION).abs() < 0.1,
        "{web:?}"
    );
    let keys = |s: &str| -> Vec<String> {
        let v: serde_json::Value = serde_json::from_str(s).unwrap();
        v.as_object().unwrap().keys().cloned().collect()
    };
    assert_eq!(
        keys(&get(addr, "/api/status").text()),
        keys(&rig.status_json().1)
    );

    // The page and its files, none from elsewhere, under a strict policy, no CORS.
    let page = get(addr, "/");
    assert_eq!(page.status, 200);
    assert!(page.text().contains("<script src=\"/app.js\""));
    for p in ["/", "/app.js", "/style.css"] {
        let r = get(addr, p);
        assert_eq!(r.status, 200, "{p}");
        let t = r.text();
        assert!(
            !t.contains("http://") && !t.contains("https://"),
            "{p} names another host"
        );
        assert!(r.header("access-control-allow-origin").is_none());
        assert!(r
            .header("content-security-policy")
            .is_some_and(|c| c.contains("default-src 'none'")));
    }

    // Prometheus text.
    let m = get(addr, "/metrics");
    assert!(m
        .header("content-type")
        .unwrap()
        .starts_with("text/plain; version=0.0.4"));
    let m = m.text();
    for want in [
        "gyrofix_emitting 1\n",
        "gyrofix_source{source=\"gps\"} 1\n",
        "gyrofix_input_state{input=\"gyro\",state=\"open\"} 1\n",
        "gyrofix_web_event_clients ",
    ] {
        assert!(m.contains(want), "{want:?} not in\n{m}");
    }

    // The series fills: a point every 10 s, the rates about what the feeder plays.
    assert!(
        wait_until(Duration::from_secs(30), || {
            let v = series(addr);
            v["points"]
                .as_array()
                .is_some_and(|p| p.iter().any(|p| p["gyro_rate"].as_f64().is_some()))
        }),
        "no points with a rate"
    );
    let v = series(addr);
    let p = v["points"].as_array().unwrap().last().unwrap().clone();
    assert!(
        (p["gyro_rate"].as_f64().unwrap() - GYRO_HZ).abs() < 4.0,
        "{p}"
    );
    assert!(
        (p["correction"].as_f64().unwrap() - TRUE_CORRECTION).abs() < 0.2,
        "{p}"
    );
    // The live Fig. 4 carries the engine's good steps (2 s here): the robust mean a-ghdg the
    // feeder's GPS and gyro make, at the gyro's heading (100° ± 5° of yaw).
    let steps = v["steps"].as_array().unwrap();
    assert!(steps.len() >= 2, "{v}");
    for s in steps {
        let c = s["correction"].as_f64().unwrap();
        let h = s["heading"].as_f64().unwrap();
        assert!((c - TRUE_CORRECTION).abs() < 0.1, "{s}");
        assert!((94.9..=105.1).contains(&h), "{s}");
    }
    let future = get(addr, "/api/series?since=4102444800");
    let v: serde_json::Value = serde_json::from_slice(&future.body).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 0);
    assert_eq!(get(addr, "/api/series?since=yesterday").status, 400);
    for plot in ["heading", "correction", "fig4", "rates"] {
        for h in [6, 24] {
            let r = get(addr, &format!("/plot/{plot}.svg?hours={h}"));
            assert_eq!(r.status, 200);
            assert_eq!(r.header("content-type"), Some("image/svg+xml"));
            assert!(r.text().starts_with("<svg "));
        }
    }

    // Read-only, fixed routes, bounded requests.
    let before = snapshot(addr);
    for m in ["POST", "PUT", "DELETE", "PATCH", "OPTIONS"] {
        let r = exchange(
            addr,
            format!("{m} /api/status HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nConnection: close\r\n\r\n{{}}").as_bytes(),
        )
        .unwrap();
        assert_eq!(r.status, 405, "{m}");
        assert_eq!(r.header("allow"), Some("GET, HEAD"));
    }
    for p in [
        "/../../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/plot/../../etc/passwd.svg",
        "/plot/..%2fapp.js.svg",
        "/app.js/../../etc/passwd",
        "/assets/index.html",
    ] {
        let r = get(addr, p);
        assert!(
            r.status == 404 || r.status == 400,
            "{p}: {} {}",
            r.status,
            r.text()
        );
        assert!(!r.text().contains("root:"), "{p}");
    }
    let long = format!("/api/status?{}", "x".repeat(2000));
    assert_eq!(get(addr, &long).status, 414);
    let big = format!(
        "GET / HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\nConnection: close\r\n\r\n",
        "y".repeat(20_000)
    );
    // Refused with 431, or the connection closed: either way not served.
    if let Ok(r) = exchange(addr, big.as_bytes()) {
        assert_eq!(r.status, 431);
    }
    let after = snapshot(addr);
    assert_eq!(after.source, before.source);
    assert!(after.emitting);
    assert_eq!(after.engine_panics, 0);
    d.assert_running();
    d.term_ok();
}

#[test]
fn stalled_and_surplus_clients_are_dropped_and_the_heading_goes_on() {
    let rig = Rig::new("web-bounds");
    let (mut d, _f, addr) = rig.start();
    wait_gps(addr);
    // A page that asks for the stream and never reads: its small buffers fill, then its queue,
    // and it is dropped.
    let stalled = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
    stalled.set_recv_buffer_size(4096).unwrap();
    stalled.connect(&addr.into()).unwrap();
    let mut stalled: std::net::TcpStream = stalled.into();
    use std::io::Write;
    stalled
        .write_all(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    // More connections than the server takes: the surplus is closed at once.
    let mut many = Vec::new();
    for _ in 0..gyrofix::web::MAX_CONNECTIONS + 20 {
        if let Ok(s) = std::net::TcpStream::connect(addr) {
            many.push(s);
        }
    }
    std::thread::sleep(Duration::from_secs(1));
    // While they are held, one more is closed unanswered.
    assert!(exchange(
        addr,
        b"GET /metrics HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .is_err());
    drop(many);
    let m = get_retry(addr, "/metrics");
    let refused = metric(&m, "gyrofix_web_refused_total");
    assert!(refused >= 20.0, "refused {refused}\n{m}");
    let t = Instant::now();
    assert!(
        wait_until(Duration::from_secs(180), || metric(
            &get_retry(addr, "/metrics"),
            "gyrofix_web_dropped_slow_total"
        ) >= 1.0),
        "the stalled page was never dropped"
    );
    eprintln!(
        "stalled page dropped after {:.0} s",
        t.elapsed().as_secs_f64()
    );
    let s = snapshot(addr);
    assert!(s.emitting && s.source == "gps", "{s:?}");
    assert_eq!(s.outputs[0].dropped_full, 0, "{s:?}");
    drop(stalled);
    d.assert_running();
    d.term_ok();
}

fn get_retry(addr: SocketAddr, p: &str) -> String {
    for _ in 0..50 {
        if let Ok(r) = exchange(
            addr,
            format!("GET {p} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").as_bytes(),
        ) {
            return r.text();
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("no answer to {p}");
}

fn metric(text: &str, name: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
        .unwrap_or(f64::NAN)
}

fn browser_or_skip(test: &str) -> Option<PathBuf> {
    let b = chromium();
    if b.is_none() {
        if std::env::var_os("CI").is_some() {
            panic!("CI is set but chromium is not installed: {test} must run");
        }
        eprintln!(
            "\n\n*** SKIPPED {test}: chromium not found (apt-get install -y chromium) ***\n\n"
        );
    }
    b
}

/// Where the screenshots are kept.
fn keep(name: &str, png: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("web");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, png).unwrap();
    eprintln!("screenshot: {}", p.display());
    p
}

const PAGE_STATE: &str = r#"JSON.stringify({
    verdict: document.getElementById('verdict').className,
    verdictText: document.getElementById('verdict-text').textContent,
    conn: document.getElementById('conn').textContent,
    correction: document.getElementById('v-correction').textContent,
    source: (document.getElementById('f-source') || {}).textContent,
    fcorrection: (document.getElementById('f-correction') || {}).textContent,
    at: document.body.dataset.at || '',
    inputs: Array.from(document.querySelectorAll('#inputs .input')).map(e => [e.id, e.dataset.state, Array.from(e.querySelectorAll('.line')).map(l => l.textContent)]),
    outputs: Array.from(document.querySelectorAll('#outputs .line')).map(e => e.textContent),
    plots: Array.from(document.querySelectorAll('img.plot')).map(i => i.naturalWidth),
    resources: performance.getEntriesByType('resource').map(e => e.name),
})"#;

fn page_state(b: &mut Browser) -> serde_json::Value {
    serde_json::from_str(b.eval(PAGE_STATE).as_str().unwrap()).unwrap()
}

/// The numbers of a text like "+1.498° ± 0.012°".
fn numbers(s: &str) -> Vec<f64> {
    s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+'))
        .filter_map(|w| w.parse().ok())
        .collect()
}

#[test]
fn chromium_shows_the_live_status_as_status_json_says_it() {
    let Some(browser) = browser_or_skip("chromium_shows_the_live_status_as_status_json_says_it")
    else {
        return;
    };
    let rig = Rig::new("web-chromium");
    let (mut d, _f, addr) = rig.start();
    wait_gps(addr);
    let mut b = Browser::launch(&browser, &rig.dir.path("profile"));
    b.navigate(&format!("http://{addr}/"));
    assert!(
        b.wait_for(
            "document.getElementById('verdict').className === 'verdict good' && document.getElementById('conn').textContent.startsWith('live')",
            Duration::from_secs(30)
        ),
        "the page never showed a good live heading: {}",
        page_state(&mut b)
    );
    // It is live: the status time moves on.
    let first = page_state(&mut b)["at"].as_str().unwrap().to_string();
    assert!(
        b.wait_for(
            &format!("document.body.dataset.at !== {first:?}"),
            Duration::from_secs(5)
        ),
        "the page did not update"
    );
    // The page against `gyrofix status --json`, taken at the same moment.
    let page = page_state(&mut b);
    let (cli, _) = rig.status_json();
    let at = |s: &str| gyrofix::time::parse_iso(s.as_bytes()).unwrap() as f64 / 1e6;
    assert!(
        (at(page["at"].as_str().unwrap()) - at(&cli.at)).abs() < 3.0,
        "{page} vs {cli:?}"
    );
    let shown = numbers(page["correction"].as_str().unwrap());
    assert!(
        (shown[0] - cli.correction.unwrap()).abs() < 0.02,
        "{page} vs {cli:?}"
    );
    assert!(
        (shown[1] - cli.uncertainty.unwrap()).abs() < 0.02,
        "{page} vs {cli:?}"
    );
    assert_eq!(page["source"], "gps, emitting");
    let cli_fields = gyrofix::cli::status::fields(&cli);
    assert_eq!(cli_fields[0].1, "gps, emitting");
    // Each input's lines are `gyrofix status`'s, in its words.
    for i in &cli.inputs {
        let shown = page["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e[0] == format!("in-{}", i.name))
            .unwrap_or_else(|| panic!("no {} on the page: {page}", i.name));
        assert_eq!(shown[1], i.state.as_str());
        let want = gyrofix::cli::status::input_lines(i);
        assert_eq!(shown[2][0], want[0].as_str());
        // The counts move between the two snapshots; the words do not.
        assert!(shown[2][1]
            .as_str()
            .unwrap()
            .trim_start()
            .starts_with("lines "));
    }
    assert!(page["outputs"][0].as_str().unwrap().contains(": written "));
    // The plots came, and every resource the page loaded is the daemon's.
    assert!(
        b.wait_for(
            "Array.from(document.querySelectorAll('img.plot')).every(i => i.naturalWidth > 0)",
            Duration::from_secs(30)
        ),
        "plots missing: {}",
        page_state(&mut b)
    );
    let page = page_state(&mut b);
    for r in page["resources"].as_array().unwrap() {
        assert!(
            r.as_str().unwrap().starts_with(&format!("http://{addr}/")),
            "{r} is not the daemon's"
        );
    }
    // Two points with the lines' rates, so the screenshot shows lines in the plots.
    assert!(wait_until(Duration::from_secs(40), || {
        let v = series(addr);
        v["points"].as_array().is_some_and(|p| {
            p.iter()
                .filter(|p| p["gyro_rate"].as_f64().is_some())
                .count()
                >= 2
        })
    }));
    std::thread::sleep(Duration::from_secs(3));
    let png = b.screenshot();
    let path = keep("live.png", &png);
    let (colours, ink) = png_colours(&std::fs::read(&path).unwrap());
    assert!(
        colours > 20 && ink > 0.05,
        "blank screenshot: {colours} colours, {ink:.3} not white"
    );
    d.assert_running();
    d.term_ok();
}

#[test]
fn chromium_sees_the_gyro_stop() {
    let Some(browser) = browser_or_skip("chromium_sees_the_gyro_stop") else {
        return;
    };
    let rig = Rig::new("web-gyro-stop");
    let (mut d, f, addr) = rig.start();
    wait_gps(addr);
    let mut b = Browser::launch(&browser, &rig.dir.path("profile"));
    b.navigate(&format!("http://{addr}/"));
    assert!(
        b.wait_for(
            "document.getElementById('verdict').className === 'verdict good'",
            Duration::from_secs(30)
        ),
        "never good: {}",
        page_state(&mut b)
    );
    // The gyro falls silent.
    *f.gyro.lock().unwrap() = None;
    let t = Instant::now();
    assert!(
        b.wait_for(
            "document.getElementById('verdict').className === 'verdict bad' && document.getElementById('verdict-text').textContent.includes('NOT emitting')",
            Duration::from_secs(10)
        ),
        "the page did not say the heading stopped: {}",
        page_state(&mut b)
    );
    let said = t.elapsed();
    assert!(
        b.wait_for(
            "(document.getElementById('in-gyro') || {dataset: {}}).dataset.state === 'silent'",
            Duration::from_secs(10)
        ),
        "the gyro line is not shown silent: {}",
        page_state(&mut b)
    );
    eprintln!(
        "the page said NOT emitting {:.1} s after the gyro stopped",
        said.as_secs_f64()
    );
    let page = page_state(&mut b);
    let (cli, _) = rig.status_json();
    assert!(!cli.emitting);
    assert_eq!(
        page["source"].as_str().unwrap(),
        gyrofix::cli::status::fields(&cli)[0].1
    );
    keep("gyro-stopped.png", &b.screenshot());

    // The daemon stalls (SIGSTOP): the page says it has had no update within seconds.
    d.signal(nix::sys::signal::SIGSTOP);
    let stalled = b.wait_for(
        "document.getElementById('conn').className.includes('late') && document.getElementById('verdict-text').textContent.includes('no update from the daemon')",
        Duration::from_secs(10),
    );
    let state = page_state(&mut b);
    d.signal(nix::sys::signal::SIGCONT);
    assert!(
        stalled,
        "the page did not notice the daemon stalled: {state}"
    );

    // The daemon stops: the page says the connection is lost within seconds.
    d.term_ok();
    assert!(
        b.wait_for(
            "document.getElementById('conn').className.includes('lost') || document.getElementById('conn').className.includes('late')",
            Duration::from_secs(10)
        ),
        "the page did not notice the daemon gone: {}",
        page_state(&mut b)
    );
}

#[test]
fn a_listen_that_is_not_address_and_port_is_refused_by_check_config() {
    let dir = Scratch::new("web-config");
    for (listen, ok) in [
        ("8080", false),
        ("localhost:8080", false),
        ("127.0.0.1:8080", true),
        ("[::1]:8080", true),
        ("", true),
    ] {
        let p = dir.path("gyrofix.toml");
        std::fs::write(&p, format!("[web]\nlisten = {listen:?}\n")).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_gyrofix"))
            .arg("check-config")
            .arg(&p)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(!err.contains("web.listen"), ok, "{listen:?}: {err}");
    }
}
