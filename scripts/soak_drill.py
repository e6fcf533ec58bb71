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
- two outputs, as on the ship: UDP to 127.0.0.1, where a listener records every datagram, and
  serial onto a pty the drill opens (the daemon opens its slave through a symlink, as it would the
  ADCP's /dev/serial/by-id/... line), where a reader thread records every line. Each sentence is
  kept with its receive time and checked: valid checksum, an HDT, at most 82 characters with its
  CR LF, a heading in [0, 360). Outside the kill window the two outputs must carry the same
  sentences: each one on one has a twin on the other (same text, received within 1 s);
- RSS from /proc/PID/status every 5 s (with its anonymous and file-backed parts).

Faults: a line unplugged (symlink removed, pty closed: the line hangs up) and replugged 10 s later
(a new pty, a new symlink), every few minutes, alternating gyro and attitude; the clock stepped
+600 s and 30 s later back; the raw-log disk filled (a file eats the tmpfs) and freed; SIGHUP;
kill -9 and a restart 5 s later.

Accounting: the raw logs are matched, in order, against the lines sent (same input, same text,
the daemon's stamp no earlier than the send time less the known clock offset). A sent line that
is not in the raw log is lost, and is charged to the fault window its send time falls in, or to
"outside any window". Only the full-disk and the kill windows may lose lines.

Outputs, each of the two alike: sentences received and invalid ones (must be none); for every
fault the time from its end to the next sentence on that output ("resumed"), and within 30 s of
recovery a sentence for at least 90 % of the gyro lines sent; the longest silence outside the
fault windows and the largest burst. Then the two against each other: the UDP sentences with no
serial twin and the serial ones with no UDP twin, outside the kill window (must be none).

RSS: its value at 5, 10, 20, 30, 45 and 60 min of the run, split into anonymous (heap, stacks:
what a leak grows) and file-backed (the pages of the binary and libraries touched so far), and a
verdict on the growth of its anonymous part over the second half of the first daemon's life
(start to kill -9, 70-75 % of the run; the restarted daemon's RSS starts over): PASS under 1 % of
RSS (RSS_BOUND says why). The file-backed part is reported, not judged: it is the binary's and the
libraries' pages, bounded by their size, and it steps up by the kernel's 64-kB fault-around when a
fault first runs code that no earlier moment did (the 2026-12-20 drill: +64 kB in one step at the
full disk, on an RSS that was otherwise +32 kB).
A drill under 20 min is not judged: its second half would be the warm-up and the first of each
fault, whose code and buffers are paged in then (a 6-minute drill: +116 kB in 2 minutes, half of
it file-backed).
"""

import argparse
import datetime as dt
import errno
import json
import os
import select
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
MAX_LATENCY_S = 0.5  # a raw-log stamp is at most this long after the line was sent (seen: 0.15 s)
TWIN_S = 1.0  # a sentence on one output and its twin on the other arrive this close
# RSS: reported at these minutes of the run, and its anonymous part judged over the second half
# of the first daemon's life (if it lived this long): it passes if that grew by less than
# RSS_BOUND of the RSS.
# The smallest leak a sentence can make, one 32-byte malloc chunk per attitude record (10 Hz),
# is 1.15 MB/h: in the 22 min of a 60-minute drill's judged half, 430 kB or 6 % of the ~7 MB.
# What the daemon's RSS does without a leak, glibc's arenas touching more of their pages as
# transient allocations fragment them, levelled off at a few tens of kB there. Slower leaks (a
# block a step, a minute) are below what an RSS of 4 kB pages can show in an hour: the engine
# soak's counting allocator is the check for those.
RSS_MARKS_MIN = (5, 10, 20, 30, 45, 60)
RSS_MIN_LIFE_S = 14 * 60  # every drill of 20 min or more (kill -9 at 75 %), none shorter
RSS_BOUND = 0.01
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


def sentence_ok(s):
    """A corrected sentence as the ADCP must get it (`s` without its CR LF): valid checksum, an
    HDT, at most 82 characters with the CR LF, a heading in [0, 360)."""
    if len(s) + 2 > 82 or not checksum_ok(s) or s[3:6] != "HDT":
        return False
    try:
        h = float(s.split(",")[1])
    except (ValueError, IndexError):
        return False
    return 0.0 <= h < 360.0


class OutputRecorder(threading.Thread):
    """What arrives on one of the daemon's outputs: every valid sentence with its receive time
    (CLOCK_REALTIME), the first invalid ones and how many."""

    def __init__(self, name):
        super().__init__(daemon=True)
        self.label = name
        self.got = []  # [(receive realtime, sentence)]
        self.bad = []  # the first 20 invalid ones
        self.n_bad = 0
        self.stop = threading.Event()

    def record(self, now, s, whole=True):
        """`whole`: the sentence arrived ended by its CR LF (and alone, for a datagram)."""
        if whole and sentence_ok(s):
            self.got.append((now, s))
            return
        self.n_bad += 1
        if len(self.bad) < 20:
            self.bad.append(s)


class UdpListener(OutputRecorder):
    def __init__(self):
        super().__init__("udp")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.5)
        self.port = self.sock.getsockname()[1]

    def run(self):
        while not self.stop.is_set():
            try:
                data = self.sock.recv(2048)
            except socket.timeout:
                continue
            now = time.time()
            # One sentence per datagram, ended by CR LF.
            text = data.decode("ascii", "replace")
            self.record(now, text[:-2], text.endswith("\r\n") and text.count("\r\n") == 1)


class SerialOutput(OutputRecorder):
    """The daemon's serial output: a pty whose slave the daemon opens through `link`; the drill
    reads the master and cuts the bytes into lines at CR LF."""

    def __init__(self, link):
        super().__init__("serial")
        self.link = link
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        # The drill keeps the slave open too: while the daemon is killed the line stays up (no
        # EIO on the master), as the ADCP's serial line would.
        try:
            os.unlink(link)
        except FileNotFoundError:
            pass
        os.symlink(os.ttyname(self.slave), link)

    def run(self):
        buf = b""
        while True:
            r, _, _ = select.select([self.master], [], [], 0.5)
            if not r:
                if self.stop.is_set():
                    break
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                time.sleep(0.05)
                continue
            now = time.time()
            *done, buf = (buf + data).split(b"\r\n")
            for s in done:
                self.record(now, s.decode("ascii", "replace"))
        if buf:
            # A sentence cut short when the drill stopped reading.
            self.record(time.time(), buf.decode("ascii", "replace"), whole=False)

    def close(self):
        try:
            os.unlink(self.link)
        except FileNotFoundError:
            pass
        os.close(self.master)
        os.close(self.slave)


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

    def memory(self):
        """(VmRSS, RssAnon, RssFile) in kB: all of it, the daemon's own memory (heap, stacks),
        the pages of the binary and libraries it has touched."""
        if not self.proc or self.proc.poll() is not None:
            return None
        v = {}
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                for line in f:
                    k, _, rest = line.partition(":")
                    if k in ("VmRSS", "RssAnon", "RssFile"):
                        v[k] = int(rest.split()[0])
        except (OSError, ValueError, IndexError):
            return None
        return (v["VmRSS"], v["RssAnon"], v["RssFile"]) if len(v) == 3 else None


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
    ap.add_argument("--web-clients", type=int, default=0,
                    help="live web pages on [web] listen for the whole drill (scripts/soak_web.py)")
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
    ser = SerialOutput(os.path.join(work, "adcp"))
    ser.start()
    config = os.path.join(work, "gyrofix.toml")
    web_port = None
    if a.web_clients > 0:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            web_port = s.getsockname()[1]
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

# The ADCP's serial line, formatted as the UDP output so the two can be compared sentence by
# sentence (a pty does not pace at the baud rate).
[[output]]
kind = "serial"
port = "{ser.link}"
baud = 4800
sentence = "hdt"
talker = "GP"

[log]
dir = "{a.logdir}"

[state]
path = "{os.path.join(work, 'state.toml')}"
interval = "10s"

[status]
# In the drill's directory: not the host's /run/gyrofix/status.sock.
socket = "{os.path.join(work, 'status.sock')}"
""" + (f"""
[web]
listen = "127.0.0.1:{web_port}"
""" if web_port else ""))
    daemon = Daemon(a.bin, config, work)
    feeder = None
    rss = []  # (realtime, pid, RSS kB, anonymous kB, file-backed kB)
    faults = []  # dicts
    open_faults = {}
    web = None
    try:
        daemon.start()
        time.sleep(1.0)
        t0 = time.monotonic()
        wall0 = time.time()
        feeder = Feeder(events, lines, t0)
        feeder.start()
        if web_port:
            web = subprocess.Popen(
                [sys.executable, os.path.join(os.path.dirname(os.path.abspath(__file__)), "soak_web.py"),
                 "--port", str(web_port), "--clients", str(a.web_clients), "--seconds", str(total)],
                stdout=subprocess.PIPE, text=True)
        plan = schedule(total)
        log("schedule: " + ", ".join(f"{k}{'(' + x + ')' if x else ''}@{t:.0f}s" for t, k, x in plan))
        next_rss = 0.0
        fill_path = os.path.join(a.logdir, "fill")
        while True:
            el = time.monotonic() - t0
            if el >= next_rss:
                m = daemon.memory()
                if m is not None:
                    rss.append((time.time(), daemon.proc.pid) + m)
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
                    open_faults["kill"] = dict(fault="kill -9, restart 5 s later", start=now, loss_ok=True,
                                              kill=True)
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
        if web:
            try:
                out, _ = web.communicate(timeout=60)
                a.web_result = out.strip().splitlines()[-1] if out.strip() else "no result"
            except subprocess.TimeoutExpired:
                web.kill()
                a.web_result = "the web clients did not finish"
        time.sleep(2.0)  # what is in flight reaches the raw log (flushed within 0.5 s)
        m = daemon.memory()
        if m is not None:
            rss.append((time.time(), daemon.proc.pid) + m)
    finally:
        if feeder:
            feeder.stop.set()
        if web and web.poll() is None:
            web.kill()
        daemon.stop()
        udp.stop.set()
        ser.stop.set()
        for l in lines.values():
            l.unplug()
    udp.join(timeout=2)
    ser.join(timeout=2)
    ser.close()
    wall_end = time.time()
    report(a, work, feeder, {"udp": udp, "serial": ser}, daemon, rss, faults, wall0, wall_end)


def checksum_ok(text):
    """`$...*hh` with the right checksum: every line the drill sends is one."""
    star = text.rfind("*")
    if text[:1] not in ("$", "!") or star < 0 or len(text) != star + 3:
        return False
    try:
        want = int(text[star + 1:], 16)
    except ValueError:
        return False
    x = 0
    for ch in text[1:star]:
        x ^= ord(ch)
    return x == want


def read_raw(logdir):
    raw = {"gyro": [], "attitude": []}
    # Lines that do not parse, or whose sentence is not whole (its checksum wrong or gone): a
    # fragment left by a write the full disk or a kill cut short ("fragments"), or such a
    # fragment with the next line appended to it ("merged": that next line is lost to a replay,
    # a bug fixed in the raw-log writer). A fragment's stamp is often whole: it used to be
    # counted as a line matching nothing sent.
    malformed = {"fragments": 0, "merged": 0, "markers": []}
    for name in sorted(os.listdir(logdir)):
        inp = "gyro" if name.startswith("gyro") else "attitude" if name.startswith("attitude") else None
        if inp is None:
            continue
        with open(os.path.join(logdir, name), "rb") as f:
            for line in f:
                line = line.decode("ascii", "replace").rstrip("\n")
                try:
                    stamp, text = line.split(" ", 1)
                    t = parse_iso(stamp)
                    if text.startswith("#GYROFIX,CLOCKSTEP,"):
                        # The daemon's own mark of a step of the clock forward (no sentence).
                        malformed["markers"].append((inp, t, float(text.rsplit(",", 1)[1])))
                        continue
                    if not checksum_ok(text):
                        raise ValueError("not a whole sentence")
                    raw[inp].append((t, text))
                except ValueError:
                    stamps = line.count("Z") if line[:2] == "20" else 0
                    malformed["merged" if stamps >= 2 and "$" in line else "fragments"] += 1
    return raw, malformed


def match(sent, raw):
    """Matches raw-log lines to sent lines in order. Returns (matched flags, raw lines matching
    nothing, the matched raw lines' stamps less the clock offset).

    From the end backwards, each raw line takes the latest line sent with its text not after
    its stamp (within MAX_LATENCY_S), before the one the next raw line took. A 0.1° gyro repeats
    a heading for several lines, and this charges a loss among repeats to the earliest of them,
    which is where losses are: before a replugged line was open again, before the disk had
    room. Matching forwards gets one edge or the other wrong: taking the latest, two lines of
    one text that a late daemon stamped together both want the same sent line and an earlier
    one shows as lost; taking the earliest, the first line logged after a reopen takes a line
    sent before it and the logged one shows as lost after the recovery. Failing a line not after
    the stamp, the one closest after it within a second (clock granularity)."""
    matched = [False] * len(sent)
    stamps = []
    stray = 0
    hi = len(sent)  # the next raw line (later in the log) took sent[hi]
    global STEPPED_STAMPS
    for stamp, text in reversed(raw):
        ref = sent[hi - 1][0] if hi > 0 else stamp
        off = min((0, CLOCK_STEP_S), key=lambda o: abs(stamp - o - ref))
        s = stamp - off
        k = hi - 1
        while k >= 0 and sent[k][0] > s + 1.0:
            k -= 1
        after = k  # sent[k] is the last one within a second after the stamp
        while k >= 0 and sent[k][0] > s + 0.002:
            k -= 1
        found = None
        q = k
        while q >= 0 and sent[q][0] >= s - MAX_LATENCY_S:
            if sent[q][1] == text:
                found = q
                break
            q -= 1
        if found is None:
            for q in range(k + 1, after + 1):
                if sent[q][1] == text:
                    found = q
                    break
        if found is None:
            stray += 1
            continue
        matched[found] = True
        STEPPED_STAMPS += off != 0
        stamps.append(s)
        hi = found
    stamps.reverse()
    return matched, stray, stamps


def twins(a, b, tol=TWIN_S):
    """Pairs the sentences of two outputs, in order: a twin has the same text and was received
    within `tol` s. Returns the receive times of the sentences of `a`, then of `b`, that have no
    twin, and the receive-time differences b − a of the twins."""
    used = [False] * len(b)
    lone_a, dts = [], []
    j = 0
    for t, text in a:
        while j < len(b) and b[j][0] < t - tol:
            j += 1
        k = j
        while k < len(b) and b[k][0] <= t + tol and b[k][1] != text:
            k += 1
        if k < len(b) and b[k][0] <= t + tol:
            used[k] = True
            dts.append(b[k][0] - t)
            j = k + 1  # in order: what b had before this twin has none
        else:
            lone_a.append(t)
    lone_b = [b[k][0] for k in range(len(b)) if not used[k]]
    return lone_a, lone_b, dts


def rss_verdict(rss, wall0, kill_at):
    """The report's RSS lines and the verdict (None: nothing to judge): RSS at the marks of the
    run, and its growth over the second half of the first daemon's life, from the start to the
    kill -9 (the restarted daemon is a new process whose RSS starts over)."""
    out = []
    if not rss:
        return ["RSS: no samples"], None
    pids = []
    for r in rss:
        if r[1] not in pids:
            pids.append(r[1])
    name = {pid: chr(ord("a") + i) for i, pid in enumerate(pids)}
    end_min = (rss[-1][0] - wall0) / 60
    marks = [m for m in RSS_MARKS_MIN if m <= end_min + 0.1]
    at = []
    for m in marks:
        before = [r for r in rss if r[0] - wall0 <= m * 60 + 1]
        if before:
            at.append((f"{m} min", before[-1]))
    at.append((f"end {end_min:.1f}", rss[-1]))
    p = out.append
    p("RSS, kB        " + "".join(f"{label:>10}" for label, _ in at))
    for what, i in (("all", 2), ("anonymous", 3), ("file-backed", 4)):
        p(f"  {what:<13}" + "".join(f"{r[i]:>10}" for _, r in at))
    p("  daemon       " + "".join(f"{name[r[1]]:>10}" for _, r in at)
      + "   (a: the first" + (f", killed at {(kill_at - wall0) / 60:.1f} min; b: restarted)"
                              if kill_at else ")"))
    first = [r for r in rss if r[1] == pids[0]]
    life = first[-1][0] - first[0][0]
    if life < RSS_MIN_LIFE_S:
        p(f"RSS growth: not judged, the first daemon ran {life / 60:.1f} min (a drill of 20 min "
          "or more is judged)")
        return out, None
    mid = min(first, key=lambda r: abs(r[0] - (first[0][0] + first[-1][0]) / 2))
    end = first[-1]
    grow = end[2] - mid[2]
    anon = end[3] - mid[3]
    per_h = anon / ((end[0] - mid[0]) / 3600)
    bound = RSS_BOUND * mid[2]
    ok = anon < bound
    p(f"RSS growth over the second half of the first daemon's life, {(mid[0] - wall0) / 60:.1f} to "
      f"{(end[0] - wall0) / 60:.1f} min: {mid[2]} -> {end[2]} kB, {grow:+d} kB (file-backed "
      f"{end[4] - mid[4]:+d}: code pages first run, not judged); anonymous {mid[3]} -> {end[3]} kB, "
      f"{anon:+d} kB, {per_h:+.0f} kB/h; bound {RSS_BOUND * 100:g} % of RSS = {bound:.0f} kB: "
      f"{'PASS' if ok else 'FAIL'}")
    return out, ok


def report(a, work, feeder, outputs, daemon, rss, faults, wall0, wall_end):
    raw, malformed = read_raw(a.logdir)
    lost_times = []
    logged_times = {}
    strays = {}
    n_sent = {}
    for inp in ("gyro", "attitude"):
        sent = feeder.sent[inp]
        n_sent[inp] = len(sent)
        # What was sent, kept so that the accounting can be redone on the results afterwards.
        with open(os.path.join(work, f"sent-{inp}.tsv"), "w") as f:
            for t, text in sent:
                f.write(f"{t:.6f}\t{text}\n")
        m, stray, stamped = match(sent, raw[inp])
        strays[inp] = stray
        logged_times[inp] = sorted(stamped)
        lost_times += [(sent[i][0], inp) for i, ok in enumerate(m) if not ok]
    out = {k: sorted(t for t, _ in o.got) for k, o in outputs.items()}

    import bisect

    def count(ts, lo, hi):
        return bisect.bisect_left(ts, hi) - bisect.bisect_left(ts, lo)

    def first_after(ts, t):
        i = bisect.bisect_left(ts, t)
        return ts[i] if i < len(ts) else None

    gyro_sent_t = [t for t, _ in feeder.sent["gyro"]]
    rows = []
    windows = []
    kill_windows = []
    for f in sorted(faults, key=lambda f: f["start"]):
        lo, hi = f["start"] - 2, f["end"] + SETTLE_S
        windows.append((lo, hi))
        if f.get("kill"):
            kill_windows.append((lo, hi))
        lost = sum(1 for t, _ in lost_times if lo <= t < hi)
        # Resumed: the first sentence on each output after the fault's end.
        res = {k: first_after(ts, f["end"]) for k, ts in out.items()}
        # Recovered: every output flowing again and the raw log taking the affected line(s) again.
        inputs = [f["input"]] if "input" in f else ["gyro", "attitude"]
        # By the raw log's own stamps: the line a stamp was matched to may be an earlier one of
        # the same text (a 0.1° gyro repeats), sent before the daemon had the line open again.
        r = [first_after(logged_times[i], f["end"]) for i in inputs]
        got = list(res.values()) + r
        rec = None if None in got else max(got) - f["end"]
        # Output resumed: 30 s after recovery, each output had a sentence for at least 90 % of
        # the gyro lines sent.
        resumed = rec is not None
        if rec is not None:
            a0 = f["end"] + rec
            n_in = count(gyro_sent_t, a0, a0 + 30)
            resumed = n_in > 0 and all(count(ts, a0, a0 + 30) >= 0.9 * n_in for ts in out.values())
        win = "/".join(str(count(ts, lo, hi)) for ts in out.values()) + f"/{count(gyro_sent_t, lo, hi)}"
        # A replugged line loses what the instrument sends before the daemon has it open again
        # (nobody is listening; the daemon discards what waited on the line before the open):
        # allowed until the first line is received, never after.
        lost_after = sum(1 for t, _ in lost_times
                         if rec is not None and f["end"] + rec <= t < hi)
        allowed = lost == 0 or f.get("loss_ok") or ("input" in f and lost_after == 0)
        ok = resumed and rec is not None and rec <= RECOVER_MAX_S and allowed
        rows.append(dict(
            fault=f["fault"], at=f["start"] - wall0, dur=f["end"] - f["start"],
            rec=rec, resumed={k: None if t is None else t - f["end"] for k, t in res.items()},
            lost=lost if not lost or "input" not in f else f"{lost} ({lost_after} after)",
            out=win, verdict="PASS" if ok else "FAIL",
        ))
    outside = [t for t, _ in lost_times if not any(lo <= t < hi for lo, hi in windows)]

    def in_any(t, ws):
        return any(lo <= t < hi for lo, hi in ws)

    # Per output: the longest silence outside the fault windows, and bursts: at 20 Hz a 100 ms
    # window holds 2 or 3 sentences; many more means lines that waited somewhere (in the pty
    # while the daemon was down) went out at once, late.
    gap, burst = {}, {}
    for k, ts in out.items():
        gaps = [(b - a_, a_) for a_, b in zip(ts, ts[1:]) if not in_any(a_, windows)]
        gap[k] = max(gaps) if gaps else (0, 0)
        n, at, j = 0, 0.0, 0
        for i, t in enumerate(ts):
            while ts[j] < t - 0.1:
                j += 1
            if i - j + 1 > n:
                n, at = i - j + 1, t
        burst[k] = (n, at)
    # The two outputs carry the same sentences, outside the kill window (a kill -9 may cut one
    # output's last sentence and not the other's).
    lone_u, lone_s, dts = twins(outputs["udp"].got, outputs["serial"].got)
    lone_u = [t for t in lone_u if not in_any(t, kill_windows)]
    lone_s = [t for t in lone_s if not in_any(t, kill_windows)]
    dts.sort()

    lines = []
    p = lines.append
    p(f"gyrofix daemon soak drill: ran {(wall_end - wall0) / 60:.1f} min "
      f"({time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(wall0))}Z to "
      f"{time.strftime('%H:%M:%S', time.gmtime(wall_end))}Z), 20 Hz gyro + 10 Hz attitude, "
      "outputs UDP and serial")
    p("")
    p(f"{'fault':<28} {'at':>7} {'lasted':>6} {'recovered':>9} {'udp resumed':>11} {'serial resumed':>14} "
      f"{'lost in window':>15} {'udp/serial/gyro in window':>25}  verdict")

    def secs(x):
        return "never" if x is None else f"{x:.2f} s"

    for r in rows:
        p(f"{r['fault']:<28} {r['at']:>6.0f}s {r['dur']:>5.0f}s {secs(r['rec']):>9} "
          f"{secs(r['resumed']['udp']):>11} {secs(r['resumed']['serial']):>14} {r['lost']:>15} "
          f"{r['out']:>25}  {r['verdict']}")
    verdict_out = "PASS" if not outside else "FAIL"
    p(f"{'outside every fault window':<28} {'':>7} {'':>6} {'':>9} {'':>11} {'':>14} {len(outside):>15} "
      f"{'':>25}  {verdict_out}")
    p("")
    p("recovered: both outputs and the raw log of the affected line(s) taking sentences again; "
      "resumed: the first sentence on that output after the fault's end")
    p("lost in window: raw-log lines missing among those sent from 2 s before the fault to 10 s "
      "after it ended; for an unplug, (n after) the daemon had the line open again")
    p(f"lines sent: gyro {n_sent['gyro']}, attitude {n_sent['attitude']}; "
      f"not sendable (line unplugged): gyro {feeder.unsent['gyro']}, attitude {feeder.unsent['attitude']}")
    p(f"raw-log lines: gyro {len(raw['gyro'])}, attitude {len(raw['attitude'])}; "
      f"matching nothing sent: gyro {strays['gyro']}, attitude {strays['attitude']}")
    p(f"torn raw-log lines: {malformed['fragments']} fragments left by a cut-short write, "
      f"{malformed['merged']} merged with the next line (must be 0)")
    p(f"raw-log lines stamped by the clock stepped +{CLOCK_STEP_S} s: {STEPPED_STAMPS}")
    # Every step forward marked once, in the gyro log, with its size (the restarted daemon has no
    # earlier reading to compare with, and none of the steps is at a restart).
    fwd = sum(1 for f in faults if f["fault"].startswith("clock step +"))
    marks = malformed["markers"]
    markers_ok = (len(marks) == fwd and all(i == "gyro" for i, _, _ in marks)
                  and all(abs(s - CLOCK_STEP_S) < 1.0 for _, _, s in marks))
    p(f"clock-step markers in the raw logs: {len(marks)} for {fwd} steps forward "
      + "".join(f"[{i} +{s:.3f} s] " for i, _, s in marks)
      + f"(one each, in the gyro log, of the step's size): {'PASS' if markers_ok else 'FAIL'}")
    p(f"lines lost: {len(lost_times)} in all, {len(outside)} outside the fault windows")
    for t in sorted(outside)[:20]:
        inp = next(i for tt, i in lost_times if tt == t)
        p(f"  lost outside: {inp} sent at {t - wall0:.3f} s")
    for k, o in outputs.items():
        bad = f" e.g. {o.bad[:3]!r}" if o.bad else ""
        p(f"{k} output: {len(o.got)} sentences received, {o.n_bad} invalid (must be 0){bad}; "
          f"longest gap outside fault windows {gap[k][0]:.2f} s; "
          f"largest burst {burst[k][0]} sentences in 100 ms at {burst[k][1] - wall0:.0f} s")
    p(f"udp vs serial, outside the kill window: {len(lone_u)} udp sentences without a serial twin, "
      f"{len(lone_s)} serial without a udp twin (must be 0); serial received after udp by "
      + (f"{dts[len(dts) // 2] * 1000:.1f} ms median, {dts[-1] * 1000:.1f} ms at most"
         if dts else "(no twins)"))
    by_pid = {}
    for t, pid, kb, _, _ in rss:
        by_pid.setdefault(pid, []).append((t, kb))
    for pid, s in by_pid.items():
        kbs = [k for _, k in s]
        # "start" is after the first minute, once buffers and the engine's windows are full.
        warm = [k for t, k in s if t - s[0][0] >= 60] or kbs
        p(f"RSS pid {pid}: first {kbs[0]} kB, after 1 min {warm[0]} kB, end {kbs[-1]} kB, "
          f"max {max(kbs)} kB over {(s[-1][0] - s[0][0]) / 60:.1f} min ({len(s)} samples)")
    kill_at = next((f["start"] for f in faults if f.get("kill")), None)
    if getattr(a, "web_result", None):
        p(f"web pages ({a.web_clients}, scripts/soak_web.py): {a.web_result}")
    rss_lines, rss_ok = rss_verdict(rss, wall0, kill_at)
    for line in rss_lines:
        p(line)
    all_pass = (all(r["verdict"] == "PASS" for r in rows) and not outside
                and not any(o.n_bad for o in outputs.values()) and not lone_u and not lone_s
                and malformed["merged"] == 0 and markers_ok and rss_ok is not False)
    p(f"overall: {'PASS' if all_pass else 'FAIL'}")
    text = "\n".join(lines)
    print(text, flush=True)
    with open(os.path.join(work, "report.txt"), "w") as f:
        f.write(text + "\n")
    with open(os.path.join(work, "rss.csv"), "w") as f:
        f.write("unix_time,pid,rss_kb,rss_anon_kb,rss_file_kb\n")
        for t, pid, kb, anon, file_ in rss:
            f.write(f"{t:.1f},{pid},{kb},{anon},{file_}\n")
    with open(os.path.join(work, "faults.json"), "w") as f:
        json.dump(rows, f, indent=1)
    sys.exit(0 if all_pass else 1)


if __name__ == "__main__":
    main()
