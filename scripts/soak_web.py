#!/usr/bin/env python3
"""Web pages for the soak drill (scripts/soak_drill.py --web-clients N): N live pages on the
daemon's [web] listen address, each reading its event stream as a browser does (and reopening
it 2 s after it is lost, as EventSource does), fetching /api/status and the four plots every
10 s, plus one page that asks for the stream and never reads it (the daemon must drop it, and
it asks again). Stops by itself after --seconds; prints one JSON line of what it counted.
Only 127.0.0.1 is ever asked."""

import argparse
import json
import socket
import threading
import time

FETCH = ["/api/status", "/plot/heading.svg?hours=6", "/plot/correction.svg?hours=6",
         "/plot/fig4.svg?hours=24", "/plot/rates.svg?hours=6", "/metrics"]


def get(port, path, timeout=10):
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while True:
            b = s.recv(65536)
            if not b:
                break
            data += b
    return int(data.split(b" ", 2)[1]) if data.startswith(b"HTTP/1.1 ") else 0


def page(port, end, c, lock):
    next_fetch = time.time() + 10
    while time.time() < end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
                s.sendall(b"GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
                s.settimeout(1)
                buf = b""
                while time.time() < end:
                    try:
                        b = s.recv(65536)
                    except socket.timeout:
                        b = None
                    if b == b"":
                        break
                    if b:
                        buf += b
                        # Whole lines only: an event split across reads counts once.
                        cut = buf.rfind(b"\n") + 1
                        with lock:
                            c["events"] += buf[:cut].count(b"data: ")
                        buf = buf[cut:]
                    if time.time() >= next_fetch:
                        next_fetch += 10
                        for p in FETCH:
                            st = get(port, p)
                            with lock:
                                c["fetches"] += 1
                                if st != 200:
                                    c["fetch_not_200"] += 1
        except OSError:
            with lock:
                c["connect_errors"] += 1
        with lock:
            c["reopened"] += 1
        time.sleep(2)


def stalled(port, end, c, lock):
    """A page that asks for the stream and never reads it, replaced every 120 s: the daemon must
    drop each (its gyrofix_web_dropped_slow_total counts them; the client cannot tell, its
    window being full)."""
    while time.time() < end:
        try:
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            s.settimeout(5)
            s.connect(("127.0.0.1", port))
            s.sendall(b"GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            with lock:
                c["stalled_opened"] += 1
            time.sleep(max(0, min(120, end - time.time())))
            s.close()
        except OSError:
            time.sleep(2)


def metric(text, name):
    for line in text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--seconds", type=float, required=True)
    a = ap.parse_args()
    end = time.time() + a.seconds
    c = {"clients": a.clients, "events": 0, "fetches": 0, "fetch_not_200": 0,
         "connect_errors": 0, "reopened": 0, "stalled_opened": 0}
    lock = threading.Lock()
    threads = [threading.Thread(target=page, args=(a.port, end, c, lock), daemon=True)
               for _ in range(a.clients)]
    threads.append(threading.Thread(target=stalled, args=(a.port, end, c, lock), daemon=True))
    for t in threads:
        t.start()
    for t in threads:
        t.join(max(0, end - time.time()) + 15)
    # What the daemon counted of its web clients.
    try:
        with socket.create_connection(("127.0.0.1", a.port), timeout=10) as s:
            s.sendall(b"GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
            data = b""
            while (b := s.recv(65536)):
                data += b
        text = data.decode(errors="replace")
        for k in ("gyrofix_web_dropped_slow_total", "gyrofix_web_refused_total",
                  "gyrofix_web_event_clients", "gyrofix_web_series_bytes"):
            c[k] = metric(text, k)
    except OSError as e:
        c["metrics_error"] = str(e)
    print(json.dumps(c), flush=True)


if __name__ == "__main__":
    main()
