#!/usr/bin/env python3
"""The straightforward pairing a UHDAS user writes, as the baseline for gyrofix replay.

    python3 scripts/naive_pairing.py GYRO_LOG ATTITUDE_LOG

Reads both raw logs (`<ISO time>Z <sentence>` per line), keeps every gyro HDT/THS heading with
its time, and for each good Ashtech `$PASHR,ATT` record (checksum right, flag 0, brms <= 0.2,
mrms <= 0.015) interpolates the gyro heading at the record's arrival time (angle-aware, not
across a gap of more than 2 s), forms a-ghdg = wrap180(GPS - gyro), and keeps a running mean.
No steps, no model, no estimator: far less than gyrofix does, which is the point of comparing.
Prints `lines=<n> pairs=<n> mean_aghdg=<deg>`.
"""
import bisect
import sys
from datetime import datetime


def ok_checksum(s):
    star = s.rfind("*")
    if star < 0:
        return False
    x = 0
    for c in s[1:star]:
        x ^= ord(c)
    try:
        return x == int(s[star + 1 : star + 3], 16)
    except ValueError:
        return False


def wrap180(x):
    return (x + 180.0) % 360.0 - 180.0


def stamp(ts):
    return datetime.fromisoformat(ts.replace("Z", "+00:00")).timestamp()


def main():
    gyro_path, att_path = sys.argv[1], sys.argv[2]
    lines = 0
    gt, gh = [], []
    with open(gyro_path) as f:
        for line in f:
            lines += 1
            ts, _, s = line.rstrip("\n").partition(" ")
            if not ok_checksum(s):
                continue
            fields = s[: s.rfind("*")].split(",")
            if fields[0][3:] not in ("HDT", "THS") or not fields[1]:
                continue
            try:
                gt.append(stamp(ts))
                gh.append(float(fields[1]))
            except ValueError:
                continue
    pairs, mean = 0, 0.0
    with open(att_path) as f:
        for line in f:
            lines += 1
            ts, _, s = line.rstrip("\n").partition(" ")
            if not s.startswith("$PASHR,ATT") or not ok_checksum(s):
                continue
            fields = s[: s.rfind("*")].split(",")
            try:
                heading, mrms, brms, flag = (float(fields[3]), float(fields[6]),
                                             float(fields[7]), int(fields[8]))
                t = stamp(ts)
            except (ValueError, IndexError):
                continue
            if flag != 0 or brms > 0.2 or mrms > 0.015:
                continue
            i = bisect.bisect_left(gt, t)
            if i == 0 or i >= len(gt) or gt[i] - gt[i - 1] > 2.0:
                continue
            w = (t - gt[i - 1]) / (gt[i] - gt[i - 1])
            g = (gh[i - 1] + w * wrap180(gh[i] - gh[i - 1])) % 360.0
            pairs += 1
            mean += (wrap180(heading - g) - mean) / pairs
    print(f"lines={lines} pairs={pairs} mean_aghdg={mean:.4f}")


if __name__ == "__main__":
    main()
