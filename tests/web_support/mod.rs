//! Clients of the daemon's web page for the tests and the latency bench: plain HTTP/1.1 over
//! std's TcpStream, a live page's event stream, and headless Chromium driven over its
//! DevTools pipe (`--remote-debugging-pipe`: JSON messages ending in NUL on fds 3 and 4, so no
//! WebSocket client and no package is needed).
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::SeqCst};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// The address the daemon says it serves the page on (`listen = "127.0.0.1:0"` picks a port).
pub fn listen_addr(log: &str) -> Option<SocketAddr> {
    log.lines()
        .filter(|l| l.contains("web page"))
        .find_map(|l| l.split("listen=").nth(1))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|a| a.parse().ok())
}

/// A response: status, headers (names lower-cased), body.
#[derive(Debug)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// Sends `raw` (a whole request) and reads the answer to the end (the request says
/// `Connection: close`).
pub fn exchange(addr: SocketAddr, raw: &[u8]) -> std::io::Result<Reply> {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(5))?;
    s.set_read_timeout(Some(Duration::from_secs(20)))?;
    s.write_all(raw)?;
    let mut buf = Vec::new();
    s.read_to_end(&mut buf)?;
    parse(&buf).ok_or_else(|| std::io::Error::other(format!("not HTTP: {buf:?}")))
}

fn parse(buf: &[u8]) -> Option<Reply> {
    let end = buf.windows(4).position(|w| w == b"\r\n\r\n")?;
    let head = std::str::from_utf8(&buf[..end]).ok()?;
    let mut lines = head.split("\r\n");
    let status = lines.next()?.split(' ').nth(1)?.parse().ok()?;
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let mut body = buf[end + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v.contains("chunked"))
    {
        body = unchunk(&body);
    }
    Some(Reply {
        status,
        headers,
        body,
    })
}

fn unchunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(i) = b.windows(2).position(|w| w == b"\r\n") {
        let n = usize::from_str_radix(std::str::from_utf8(&b[..i]).unwrap_or("0").trim(), 16)
            .unwrap_or(0);
        if n == 0 || b.len() < i + 2 + n {
            break;
        }
        out.extend_from_slice(&b[i + 2..i + 2 + n]);
        b = &b[(i + 4 + n).min(b.len())..];
    }
    out
}

pub fn get(addr: SocketAddr, path: &str) -> Reply {
    exchange(
        addr,
        format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .unwrap_or_else(|e| panic!("GET {path}: {e}"))
}

/// A live page that reads its event stream as a browser does, and every `fetch_every` fetches
/// what a page fetches (the status and the four plots), until `stop`.
pub fn page_client(
    addr: SocketAddr,
    fetch_every: Duration,
    stop: Arc<AtomicBool>,
    events: Arc<AtomicU64>,
) {
    std::thread::spawn(move || {
        let Ok(mut s) = TcpStream::connect(addr) else {
            return;
        };
        let _ = s.set_read_timeout(Some(Duration::from_millis(500)));
        let _ = s.write_all(
            format!("GET /events HTTP/1.1\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n")
                .as_bytes(),
        );
        let mut r = BufReader::new(s);
        let mut line = String::new();
        let mut next_fetch = Instant::now() + fetch_every;
        while !stop.load(SeqCst) {
            line.clear();
            match r.read_line(&mut line) {
                Ok(0) => return,
                Ok(_) => {
                    if line.starts_with("data: ") {
                        events.fetch_add(1, SeqCst);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => return,
            }
            if Instant::now() >= next_fetch {
                next_fetch += fetch_every;
                for p in [
                    "/api/status",
                    "/plot/heading.svg?hours=6",
                    "/plot/correction.svg?hours=6",
                    "/plot/fig4.svg?hours=6",
                    "/plot/rates.svg?hours=6",
                ] {
                    let _ = exchange(
                        addr,
                        format!("GET {p} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n")
                            .as_bytes(),
                    );
                }
            }
        }
    });
}

/// Headless Chromium with its own profile in `profile` and nothing of its own on the network;
/// the caller adds what to do with the page.
pub fn headless(browser: &Path, profile: &Path) -> Command {
    std::fs::create_dir_all(profile).unwrap();
    let mut c = Command::new(browser);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// Chromium, or None.
pub fn chromium() -> Option<PathBuf> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(o) = Command::new("sh")
            .arg("-c")
            .arg(format!("command -v {name}"))
            .output()
        {
            let p = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if o.status.success() && !p.is_empty() {
                return Some(PathBuf::from(p));
            }
        }
    }
    None
}

/// Headless Chromium on one page, driven over the DevTools pipe.
pub struct Browser {
    child: Child,
    to: std::fs::File,
    from: mpsc::Receiver<serde_json::Value>,
    id: u64,
    session: String,
    _profile: PathBuf,
}

impl Browser {
    pub fn launch(browser: &Path, profile: &Path) -> Browser {
        use std::os::fd::{AsRawFd, FromRawFd, IntoRawFd};
        use std::os::unix::process::CommandExt;
        let (cmd_r, cmd_w) = nix::unistd::pipe().expect("pipe");
        let (resp_r, resp_w) = nix::unistd::pipe().expect("pipe");
        let (a, b) = (cmd_r.as_raw_fd(), resp_w.as_raw_fd());
        let mut c = headless(browser, profile);
        c.args([
            "--hide-scrollbars",
            "--window-size=1200,2200",
            "--remote-debugging-pipe",
        ])
        .arg("about:blank")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(profile.join("chromium.stderr")).unwrap());
        // The pipe's ends on fds 3 (commands in) and 4 (answers out), by way of fds above 10 so
        // that neither dup2 clobbers the other.
        unsafe {
            c.pre_exec(move || {
                let hi_a = nix::fcntl::fcntl(a, nix::fcntl::FcntlArg::F_DUPFD(10))?;
                let hi_b = nix::fcntl::fcntl(b, nix::fcntl::FcntlArg::F_DUPFD(10))?;
                nix::unistd::dup2(hi_a, 3)?;
                nix::unistd::dup2(hi_b, 4)?;
                Ok(())
            });
        }
        let child = c.spawn().expect("spawn chromium");
        drop(cmd_r);
        drop(resp_w);
        let to = unsafe { std::fs::File::from_raw_fd(cmd_w.into_raw_fd()) };
        let mut from_file = unsafe { std::fs::File::from_raw_fd(resp_r.into_raw_fd()) };
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let mut chunk = [0u8; 65536];
            loop {
                match from_file.read(&mut chunk) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => buf.extend_from_slice(&chunk[..n]),
                }
                while let Some(i) = buf.iter().position(|&c| c == 0) {
                    let msg: Vec<u8> = buf.drain(..=i).collect();
                    if let Ok(v) = serde_json::from_slice(&msg[..msg.len() - 1]) {
                        if tx.send(v).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        let mut b = Browser {
            child,
            to,
            from: rx,
            id: 0,
            session: String::new(),
            _profile: profile.to_owned(),
        };
        let targets = b.call("Target.getTargets", serde_json::json!({}));
        let page = targets["targetInfos"]
            .as_array()
            .and_then(|t| t.iter().find(|t| t["type"] == "page"))
            .map(|t| t["targetId"].as_str().unwrap().to_string())
            .expect("no page target");
        let s = b.call(
            "Target.attachToTarget",
            serde_json::json!({"targetId": page, "flatten": true}),
        );
        b.session = s["sessionId"].as_str().expect("session").to_string();
        b
    }

    /// Sends a command (to the page once attached) and waits for its answer.
    pub fn call(&mut self, method: &str, params: serde_json::Value) -> serde_json::Value {
        self.id += 1;
        let mut msg = serde_json::json!({"id": self.id, "method": method, "params": params});
        if !self.session.is_empty() {
            msg["sessionId"] = self.session.clone().into();
        }
        let mut bytes = serde_json::to_vec(&msg).unwrap();
        bytes.push(0);
        self.to.write_all(&bytes).expect("write to chromium");
        let end = Instant::now() + Duration::from_secs(60);
        loop {
            let left = end.saturating_duration_since(Instant::now());
            let v = self
                .from
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("chromium did not answer {method}"));
            if v["id"] == self.id {
                if let Some(e) = v.get("error") {
                    panic!("{method}: {e}");
                }
                return v["result"].clone();
            }
        }
    }

    pub fn navigate(&mut self, url: &str) {
        self.call("Page.enable", serde_json::json!({}));
        self.call("Page.navigate", serde_json::json!({"url": url}));
    }

    /// The value of a JavaScript expression in the page.
    pub fn eval(&mut self, expr: &str) -> serde_json::Value {
        let r = self.call(
            "Runtime.evaluate",
            serde_json::json!({"expression": expr, "returnByValue": true}),
        );
        r["result"]["value"].clone()
    }

    /// Waits until `expr` is true in the page.
    pub fn wait_for(&mut self, expr: &str, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if self.eval(expr) == serde_json::Value::Bool(true) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        false
    }

    /// A PNG of the whole page.
    pub fn screenshot(&mut self) -> Vec<u8> {
        let r = self.call(
            "Page.captureScreenshot",
            serde_json::json!({"format": "png", "captureBeyondViewport": true}),
        );
        base64(r["data"].as_str().expect("screenshot data"))
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0);
    for c in s.bytes().filter_map(val) {
        acc = (acc << 6) | c as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    out
}

/// Distinct colours in a PNG and the share of its pixels that are not white: a page that drew
/// nothing has one colour.
pub fn png_colours(png: &[u8]) -> (usize, f64) {
    let dec = png::Decoder::new(png);
    let mut r = dec.read_info().expect("png");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("png frame");
    let ch = info.color_type.samples();
    let px = &buf[..info.buffer_size()];
    let mut colours = std::collections::HashSet::new();
    let (mut n, mut not_white) = (0usize, 0usize);
    for p in px.chunks(ch) {
        n += 1;
        if p.iter().take(3).any(|&v| v < 240) {
            not_white += 1;
        }
        if colours.len() < 10_000 {
            colours.insert(p.to_vec());
        }
    }
    (colours.len(), not_white as f64 / n.max(1) as f64)
}
