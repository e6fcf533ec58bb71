#!/usr/bin/env python3
"""Times pynmea2 on the HDT line that benches/parse.rs times gyrofix and the nmea crate on.

    python3 scripts/pynmea2_parse.py [--line '$HEHDT,218.19,T*1c'] [--n 200000]

Prints one line: `pynmea2 hdt: <ns> ns/sentence (<n> sentences, best of 5)`. pynmea2.parse with
check=True verifies the checksum, as gyrofix does, and returns the heading as a string field that
we turn into a float, so both ends do the same work.
"""
import argparse
import time

import pynmea2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--line", default="$HEHDT,218.19,T*1c")
    ap.add_argument("--n", type=int, default=200_000)
    args = ap.parse_args()
    line = args.line
    msg = pynmea2.parse(line, check=True)
    assert abs(float(msg.heading) - 218.19) < 1e-9 or args.line != "$HEHDT,218.19,T*1c"
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(args.n):
            float(pynmea2.parse(line, check=True).heading)
        best = min(best, time.perf_counter() - t0)
    print(f"pynmea2 hdt: {best / args.n * 1e9:.0f} ns/sentence ({args.n} sentences, best of 5)")


if __name__ == "__main__":
    main()
