#!/usr/bin/env python3
"""The daemon soak drill: the real `gyrofix run` for MINUTES at 20 Hz gyro + 10 Hz attitude over
pseudo-terminals, with faults on a schedule, then a table of what happened.

Run it through scripts/soak.sh, which builds the release binary, mounts the small tmpfs for the
raw logs and cleans up (this script assumes the mount exists and does not touch it).

What it does:
- `gyrofix simulate --scenario box --no-faults` writes the lines; a feeder thread replays them in
  real time on two ptys (openpty; the slave reachable through a symlink, like
  /dev/serial/by-id/...), and records every line it wrote with its send time (CLOCK_REALTIME).
- the daemon runs under libfaketime with file-based control (FAKETIME_TIMESTAMP_FILE,
  FAKETIME_NO_CACHE, monotonic not faked), so its wall clock can be stepped while tokio's timers
  keep real monotonic time, as on a real PC whose clock NTP or an operator steps;
- its one output is UDP to 127.0.0.1: a listener records every datagram and checks it;
- RSS from /proc/PID/status every 5 s.

Faults: a line unplugged (symlink removed, pty closed: the line hangs up) and replugged 10 s later
(a new pty, a new symlink), every few minutes, alternating gyro and attitude; the clock stepped
+600 s and 30 s later back; the raw-log disk filled (a file eats the tmpfs) and freed; SIGHUP;
kill -9 and a restart 5 s later.

Accounting: the raw logs are matched, in order, against the lines sent (same input, same text,
the daemon's stamp no earlier than the send time less the known clock offset). A sent line that
is not in the raw log is lost, and is charged to the fault window its send time falls in, or to
"outside any window". Only the full-disk and the kill windows may lose lines.
"""

import argparse
import datetime as dt
import errno
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import tty

FAKETIME_LIB = "/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1"
CLOCK_STEP_S = 600
UNPLUG_S = 10
SETTLE_S = 10  # after a fault ends, lines sent this long still belong to its window
RECOVER_MAX_S = 15
STEPPED_STAMPS = 0  # raw-log lines stamped by the stepped clock: proof the step reached the daemon


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def parse_iso(s):
    # 2026-12-13T09:17:54.123456Z
    return dt.datetime.fromisoformat(s.replace("Z", "+00:00")).timestamp()


def checksum_ok(s):
    if not s.startswith("$") or "*" not in s:
        return False
    body, cs = s[1:].rsplit("*", 1)
    x = 0
    for b in body.encode():
        x ^= b
    return cs == f"{x:02X}"


class Line:
    """One serial line: a pty whose slave is reached through `link`."""

    def __init__(self, link):
        self.link = link
        self.master = None
        self.slave = None
        self.lock = threading.Lock()

    def plug(self):
        with self.lock:
            m, s = os.openpty()
            tty.setraw(s)
            name = os.ttyname(s)
            try:
                os.unlink(self.link)
            except FileNotFoundError:
                pass
            os.symlink(name, self.link)
            os.set_blocking(m, False)
            self.master, self.slave = m, s

    def unplug(self):
        with self.lock:
            try:
                os.unlink(self.link)
            except FileNotFoundError:
                pass
            for fd in (self.master, self.slave):
                if fd is not None:
                    os.close(fd)
            self.master = self.slave = None

    def write(self, data):
        """True when the whole line went onto the line."""
        with self.lock:
            if self.master is None:
                return False
            try:
                n = os.write(self.master, data)
            except OSError:
                return False
            return n == len(data)


class Feeder(threading.Thread):
    def __init__(self, events, lines, t0):
        super().__init__(daemon=True)
        self.events = events  # [(sim_t, input, line)]
        self.lines = lines
        self.t0 = t0
        self.sent = {"gyro": [], "attitude": []}  # [(send realtime, text)]
        self.unsent = {"gyro": 0, "attitude": 0}
        self.stop = threading.Event()

    def run(self):
        base = self.events[0][0]
        for st, inp, text in self.events:
            if self.stop.is_set():
                return
            due = self.t0 + (st - base)
            d = due - time.monotonic()
            if d > 0:
                time.sleep(d)
            data = (text + "\r\n").encode()
            now = time.time()
            if self.lines[inp].write(data):
                self.sent[inp].append((now, text))
            else:
                self.unsent[inp] += 1


class UdpListener(threading.Thread):
    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.5)
        self.port = self.sock.getsockname()[1]
        self.times = []
        self.bad = []
        self.stop = threading.Event()

    def run(self):
        while not self.stop.is_set():
            try:
                data = self.sock.recv(2048)
            except socket.timeout:
                continue
            now = time.time()
            for s in data.decode("ascii", "replace").split("\r\n"):
                if not s:
                    continue
                ok = checksum_ok(s) and s[3:6] == "HDT"
                if ok:
                    try:
                        h = float(s.split(",")[1])
                        ok = 0.0 <= h < 360.0
                    except ValueError:
                        ok = False
                if ok:
                    self.times.append(now)
                elif len(self.bad) < 20:
                    self.bad.append(s)
                else:
                    self.bad.append(None)


class Daemon:
    def __init__(self, binary, config, work):
        self.binary, self.config, self.work = binary, config, work
        self.proc = None
        self.instances = []  # [(pid, start realtime)]
        self.ft_file = os.path.join(work, "faketime.rc")
        self.set_clock_offset(0)

    def set_clock_offset(self, s):
        tmp = self.ft_file + ".tmp"
        with open(tmp, "w") as f:
            f.write(f"{s:+d}\n")
        os.replace(tmp, self.ft_file)

    def start(self):
        env = dict(os.environ)
        env.update(
            LD_PRELOAD=FAKETIME_LIB,
            FAKETIME_TIMESTAMP_FILE=self.ft_file,
            FAKETIME_NO_CACHE="1",
            FAKETIME_DONT_FAKE_MONOTONIC="1",
            RUST_LOG=env.get("RUST_LOG", "info"),
        )
        err = open(os.path.join(self.work, "daemon.stderr"), "ab")
        self.proc = subprocess.Popen(
            [self.binary, "run", "--config", self.config],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=err,
            stderr=err,
            start_new_session=True,
        )
        err.close()
        self.instances.append((self.proc.pid, time.time()))
        with open(os.path.join(self.work, "daemon.pid"), "w") as f:
            f.write(f"{self.proc.pid}\n")
        log(f"daemon started, pid {self.proc.pid}")

    def kill9(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()

    def hup(self):
        self.proc.send_signal(signal.SIGHUP)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def rss_kb(self):
        if not self.proc or self.proc.poll() is not None:
            return None
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1])
        except OSError:
            return None
        return None


def schedule(total):
    """[(at, kind, arg)] in seconds from the start of feeding."""
    if total < 1200:
        # A short drill: every kind of fault once or twice, windows apart.
        f = [(0.08, "unplug", "gyro"), (0.08, "replug", "gyro"),
             (0.20, "clock_fwd", None), (0.20, "clock_back", None),
             (0.38, "disk_full", None), (0.38, "disk_free", None),
             (0.50, "unplug", "attitude"), (0.50, "replug", "attitude"),
             (0.60, "sighup", None), (0.70, "kill9", None), (0.70, "restart", None),
             (0.82, "unplug", "gyro"), (0.82, "replug", "gyro"), (0.93, "sighup", None)]
        after = {"replug": UNPLUG_S, "clock_back": 30, "disk_free": 20, "restart": 5}
        return [(x * total + after.get(k, 0), k, a) for x, k, a in f]
    short = False
    main = [
        (0.25 * total, "clock_fwd", None),
        (0.25 * total + 30, "clock_back", None),
        (0.45 * total, "disk_full", None),
        (0.45 * total + (20 if short else 60), "disk_free", None),
        (0.60 * total, "sighup", None),
        (0.75 * total, "kill9", None),
        (0.75 * total + 5, "restart", None),
        (0.90 * total, "sighup", None),
    ]
    every = 60 if short else 180
    unplugs = []
    which = 0
    t = every / 2
    while t + UNPLUG_S <= total - 30:
        if t >= 20 and all(abs(t - m[0]) > 45 and abs(t + UNPLUG_S - m[0]) > 45 for m in main):
            inp = ("gyro", "attitude")[which % 2]
            which += 1
            unplugs += [(t, "unplug", inp), (t + UNPLUG_S, "replug", inp)]
        t += every
    return sorted(main + unplugs, key=lambda e: e[0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--logdir", required=True)
    ap.add_argument("--minutes", type=float, default=60)
    a = ap.parse_args()
    # soak.sh's trap sends SIGTERM: unwind through the finally blocks (daemon stopped, ptys closed).
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if a.minutes < 5:
        sys.exit("MINUTES must be at least 5: the fault windows would overlap")
    total = a.minutes * 60
    work = a.work

    # The lines: a box survey, 20 Hz gyro, 10 Hz Ashtech attitude (+ 1 Hz GGA/VTG), no damage.
    simdir = os.path.join(work, "sim")
    hours = total / 3600 + 0.05
    subprocess.run(
        [a.bin, "simulate", "--scenario", "box", "--hours", f"{hours:.4f}", "--out", simdir,
         "--gyro-hz", "20", "--attitude-hz", "10", "--no-faults"],
        check=True, stdout=subprocess.DEVNULL,
    )
    events = []
    for inp in ("gyro", "attitude"):
        with open(os.path.join(simdir, f"{inp}.log")) as f:
            for line in f:
                stamp, text = line.rstrip("\n").split(" ", 1)
                events.append((parse_iso(stamp), inp, text))
    events.sort(key=lambda e: e[0])
    base = events[0][0]
    events = [e for e in events if e[0] - base <= total]
    log(f"{len(events)} simulated lines for {total:.0f} s")

    lines = {"gyro": Line(os.path.join(work, "gyro")),
             "attitude": Line(os.path.join(work, "attitude"))}
    for l in lines.values():
        l.plug()
    udp = UdpListener()
    udp.start()
    config = os.path.join(work, "gyrofix.toml")
    with open(config, "w") as f:
        f.write(f"""[gyro]
port = "{lines['gyro'].link}"
baud = 38400
timeout = "5s"

[attitude]
port = "{lines['attitude'].link}"
baud = 38400
format = "ashtech"
timeout = "30s"

[[output]]
kind = "udp"
addr = "127.0.0.1:{udp.port}"
sentence = "hdt"
talker = "GP"

[log]
dir = "{a.logdir}"

[state]
path = "{os.path.join(work, 'state.toml')}"
interval = "10s"
""")
    daemon = Daemon(a.bin, config, work)
    feeder = None
    rss = []  # (realtime, pid, kB)
    faults = []  # dicts
    open_faults = {}
    try:
        daemon.start()
        time.sleep(1.0)
        t0 = time.monotonic()
        wall0 = time.time()
        feeder = Feeder(events, lines, t0)
        feeder.start()
        plan = schedule(total)
        log("schedule: " + ", ".join(f"{k}{'(' + x + ')' if x else ''}@{t:.0f}s" for t, k, x in plan))
        next_rss = 0.0
        fill_path = os.path.join(a.logdir, "fill")
        while True:
            el = time.monotonic() - t0
            if el >= next_rss:
                kb = daemon.rss_kb()
                if kb is not None:
                    rss.append((time.time(), daemon.proc.pid, kb))
                next_rss += 5.0
            if plan and el >= plan[0][0]:
                _, kind, arg = plan.pop(0)
                now = time.time()
                if kind == "unplug":
                    lines[arg].unplug()
                    open_faults[("unplug", arg)] = dict(fault=f"unplug {arg}", start=now, input=arg)
                elif kind == "replug":
                    lines[arg].plug()
                    f = open_faults.pop(("unplug", arg))
                    f["end"] = now
                    faults.append(f)
                elif kind == "clock_fwd":
                    daemon.set_clock_offset(CLOCK_STEP_S)
                    faults.append(dict(fault=f"clock step +{CLOCK_STEP_S}s", start=now, end=now))
                elif kind == "clock_back":
                    daemon.set_clock_offset(0)
                    faults.append(dict(fault=f"clock step -{CLOCK_STEP_S}s", start=now, end=now))
                elif kind == "disk_full":
                    n = 0
                    try:
                        with open(fill_path, "wb") as fh:
                            while True:
                                fh.write(b"\0" * 65536)
                                n += 65536
                    except OSError as e:
                        if e.errno != errno.ENOSPC:
                            raise
                    log(f"log disk filled ({n} bytes)")
                    open_faults["disk"] = dict(fault="log disk full", start=now, loss_ok=True)
                elif kind == "disk_free":
                    os.unlink(fill_path)
                    f = open_faults.pop("disk")
                    f["end"] = now
                    faults.append(f)
                elif kind == "sighup":
                    daemon.hup()
                    faults.append(dict(fault="SIGHUP", start=now, end=now))
                elif kind == "kill9":
                    daemon.kill9()
                    open_faults["kill"] = dict(fault="kill -9, restart 5 s later", start=now, loss_ok=True)
                elif kind == "restart":
                    daemon.start()
                    f = open_faults.pop("kill")
                    f["end"] = now
                    faults.append(f)
                log(f"fault: {kind} {arg or ''}")
                continue
            if el >= total + 1:
                break
            if daemon.proc.poll() is not None and "kill" not in open_faults:
                log(f"daemon exited unexpectedly: {daemon.proc.returncode}")
                faults.append(dict(fault="UNEXPECTED EXIT", start=time.time(), end=time.time()))
                break
            time.sleep(0.05)
        feeder.stop.set()
        feeder.join(timeout=5)
        time.sleep(2.0)  # what is in flight reaches the raw log (flushed within 0.5 s)
        kb = daemon.rss_kb()
        if kb is not None:
            rss.append((time.time(), daemon.proc.pid, kb))
    finally:
        if feeder:
            feeder.stop.set()
        daemon.stop()
        udp.stop.set()
        for l in lines.values():
            l.unplug()
    udp.join(timeout=2)
    wall_end = time.time()
    report(a, work, feeder, udp, daemon, rss, faults, wall0, wall_end)


def read_raw(logdir):
    raw = {"gyro": [], "attitude": []}
    # Lines that do not parse: a fragment left by a write the full disk or a kill cut short
    # ("fragments"), or such a fragment with the next line appended to it ("merged": that next
    # line is lost to a replay, a bug fixed in the raw-log writer).
    malformed = {"fragments": 0, "merged": 0}
    for name in sorted(os.listdir(logdir)):
        inp = "gyro" if name.startswith("gyro") else "attitude" if name.startswith("attitude") else None
        if inp is None:
            continue
        with open(os.path.join(logdir, name), "rb") as f:
            for line in f:
                line = line.decode("ascii", "replace").rstrip("\n")
                try:
                    stamp, text = line.split(" ", 1)
                    raw[inp].append((parse_iso(stamp), text))
                except ValueError:
                    stamps = line.count("Z") if line[:2] == "20" else 0
                    malformed["merged" if stamps >= 2 and "$" in line else "fragments"] += 1
    return raw, malformed


def match(sent, raw):
    """Matches raw-log lines to sent lines in order. Returns (matched flags, send times of the
    matched raw lines, raw lines matching nothing)."""
    matched = [False] * len(sent)
    got = []
    stray = 0
    ptr = 0
    global STEPPED_STAMPS
    for stamp, text in raw:
        ref = sent[min(ptr, len(sent) - 1)][0] if sent else stamp
        off = min((0, CLOCK_STEP_S), key=lambda o: abs(stamp - o - ref))
        s = stamp - off
        # The daemon stamps a line after the feeder took its send time, so the line is the latest
        # sent one with this text not after the stamp (a 0.1° gyro repeats a heading for several
        # lines: the earliest would charge a loss to the wrong line). Failing that, the earliest
        # within a second after (clock granularity, scheduling).
        j = ptr
        found = None
        while j < len(sent) and sent[j][0] <= s + 0.002:
            if sent[j][1] == text:
                found = j
            j += 1
        while found is None and j < len(sent) and sent[j][0] <= s + 1.0:
            if sent[j][1] == text:
                found = j
            j += 1
        if found is None:
            stray += 1
            continue
        matched[found] = True
        STEPPED_STAMPS += off != 0
        got.append(sent[found][0])
        ptr = found + 1
    return matched, got, stray


def report(a, work, feeder, udp, daemon, rss, faults, wall0, wall_end):
    raw, malformed = read_raw(a.logdir)
    lost_times = []
    received_times = {}
    strays = {}
    n_sent = {}
    for inp in ("gyro", "attitude"):
        sent = feeder.sent[inp]
        n_sent[inp] = len(sent)
        m, got, stray = match(sent, raw[inp])
        strays[inp] = stray
        received_times[inp] = got
        lost_times += [(sent[i][0], inp) for i, ok in enumerate(m) if not ok]
    out = sorted(udp.times)

    import bisect

    def count(ts, lo, hi):
        return bisect.bisect_left(ts, hi) - bisect.bisect_left(ts, lo)

    def first_after(ts, t):
        i = bisect.bisect_left(ts, t)
        return ts[i] if i < len(ts) else None

    gyro_sent_t = [t for t, _ in feeder.sent["gyro"]]
    rows = []
    windows = []
    for f in sorted(faults, key=lambda f: f["start"]):
        lo, hi = f["start"] - 2, f["end"] + SETTLE_S
        windows.append((lo, hi))
        lost = sum(1 for t, _ in lost_times if lo <= t < hi)
        # Recovered: output flowing again and the raw log taking the affected line(s) again.
        o = first_after(out, f["end"])
        inputs = [f["input"]] if "input" in f else ["gyro", "attitude"]
        r = [first_after(sorted(received_times[i]), f["end"]) for i in inputs]
        rec = None if o is None or None in r else max([o] + r) - f["end"]
        # Output resumed: 30 s after recovery, at least 90 % of the gyro lines sent got a sentence.
        if rec is not None:
            a0 = f["end"] + rec
            n_out = count(out, a0, a0 + 30)
            n_in = count(gyro_sent_t, a0, a0 + 30)
            resumed = n_in > 0 and n_out >= 0.9 * n_in
        else:
            n_out = n_in = 0
            resumed = False
        win_out = count(out, lo, hi)
        win_in = count(gyro_sent_t, lo, hi)
        # A replugged line loses what the instrument sends before the daemon has it open again
        # (nobody is listening; the daemon discards what waited on the line before the open):
        # allowed until the first line is received, never after.
        lost_after = sum(1 for t, _ in lost_times
                         if rec is not None and f["end"] + rec <= t < hi)
        allowed = lost == 0 or f.get("loss_ok") or ("input" in f and lost_after == 0)
        ok = resumed and rec is not None and rec <= RECOVER_MAX_S and allowed
        rows.append(dict(
            fault=f["fault"], at=f["start"] - wall0, dur=f["end"] - f["start"],
            rec=rec, lost=lost if not lost or "input" not in f else f"{lost} ({lost_after} after)",
            out=f"{win_out}/{win_in}",
            verdict="PASS" if ok else "FAIL",
        ))
    outside = [t for t, _ in lost_times if not any(lo <= t < hi for lo, hi in windows)]
    # Output gaps outside the windows: the longest silence of the UDP output.
    gaps = [(b - a_, a_) for a_, b in zip(out, out[1:]) if not any(lo <= a_ < hi for lo, hi in windows)]
    worst_gap = max(gaps) if gaps else (0, 0)

    # Bursts: at 20 Hz a 100 ms window holds 2 or 3 sentences; many more means lines that waited
    # somewhere (in the pty while the daemon was down) went out at once, late.
    burst, burst_at = 0, 0.0
    j = 0
    for i, t in enumerate(out):
        while out[j] < t - 0.1:
            j += 1
        if i - j + 1 > burst:
            burst, burst_at = i - j + 1, t
    lines = []
    p = lines.append
    p(f"gyrofix daemon soak drill: ran {(wall_end - wall0) / 60:.1f} min "
      f"({time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(wall0))}Z to "
      f"{time.strftime('%H:%M:%S', time.gmtime(wall_end))}Z), 20 Hz gyro + 10 Hz attitude")
    p("")
    p(f"{'fault':<30} {'at':>8} {'lasted':>7} {'recovered after':>16} {'lost in window':>15} {'out/gyro in window':>19}  verdict")
    for r in rows:
        rec = "never" if r["rec"] is None else f"{r['rec']:.2f} s"
        p(f"{r['fault']:<30} {r['at']:>7.0f}s {r['dur']:>6.0f}s {rec:>16} {r['lost']:>15} {r['out']:>19}  {r['verdict']}")
    verdict_out = "PASS" if not outside else "FAIL"
    p(f"{'outside every fault window':<30} {'':>8} {'':>7} {'':>16} {len(outside):>15} {'':>19}  {verdict_out}")
    p("")
    p(f"lines sent: gyro {n_sent['gyro']}, attitude {n_sent['attitude']}; "
      f"not sendable (line unplugged): gyro {feeder.unsent['gyro']}, attitude {feeder.unsent['attitude']}")
    p(f"raw-log lines: gyro {len(raw['gyro'])}, attitude {len(raw['attitude'])}; "
      f"matching nothing sent: gyro {strays['gyro']}, attitude {strays['attitude']}")
    p(f"torn raw-log lines: {malformed['fragments']} fragments left by a cut-short write, "
      f"{malformed['merged']} merged with the next line (must be 0)")
    p(f"raw-log lines stamped by the clock stepped +{CLOCK_STEP_S} s: {STEPPED_STAMPS}")
    p("lost in window: raw-log lines missing among those sent from 2 s before the fault to 10 s "
      "after it ended; for an unplug, (n after) the daemon had the line open again")
    p(f"lines lost: {len(lost_times)} in all, {len(outside)} outside the fault windows")
    p(f"output sentences: {len(out)} valid, {len(udp.bad)} invalid{(' e.g. ' + repr(udp.bad[:3])) if udp.bad else ''}; "
      f"longest output gap outside fault windows {worst_gap[0]:.2f} s; "
      f"largest burst {burst} sentences in 100 ms at {burst_at - wall0:.0f} s")
    by_pid = {}
    for t, pid, kb in rss:
        by_pid.setdefault(pid, []).append((t, kb))
    for pid, s in by_pid.items():
        kbs = [k for _, k in s]
        # "start" is after the first minute, once buffers and the engine's windows are full.
        warm = [k for t, k in s if t - s[0][0] >= 60] or kbs
        p(f"RSS pid {pid}: first {kbs[0]} kB, after 1 min {warm[0]} kB, end {kbs[-1]} kB, "
          f"max {max(kbs)} kB over {(s[-1][0] - s[0][0]) / 60:.1f} min ({len(s)} samples)")
    all_pass = (all(r["verdict"] == "PASS" for r in rows) and not outside and not udp.bad
                and malformed["merged"] == 0)
    p(f"overall: {'PASS' if all_pass else 'FAIL'}")
    text = "\n".join(lines)
    print(text, flush=True)
    with open(os.path.join(work, "report.txt"), "w") as f:
        f.write(text + "\n")
    with open(os.path.join(work, "rss.csv"), "w") as f:
        f.write("unix_time,pid,rss_kb\n")
        for t, pid, kb in rss:
            f.write(f"{t:.1f},{pid},{kb}\n")
    with open(os.path.join(work, "faults.json"), "w") as f:
        json.dump(rows, f, indent=1)
    sys.exit(0 if all_pass else 1)


if __name__ == "__main__":
    main()
