#!/usr/bin/env bash
# The daemon soak drill: the real release daemon for MINUTES (default 60) at 20 Hz gyro + 10 Hz
# attitude over ptys, with faults on a schedule (line unplugged/replugged every few minutes, the
# wall clock stepped ±600 s via libfaketime, the raw-log disk full, SIGHUP, kill -9 + restart),
# then a table of faults and outcomes, lost raw-log lines and RSS. The daemon has two outputs, UDP
# and serial (onto a pty the drill reads): each is checked sentence by sentence (checksum, length,
# heading), timed back after every fault, and the two must carry the same sentences. RSS is shown
# at 5..60 min and judged on its growth over the second half of the first daemon's life (PASS
# under 1 %; drills of 20 min or more). See scripts/soak_drill.py. SOAK_WEB_CLIENTS (default 20;
# 0 for none) live web pages read the daemon's [web] page for the whole drill, one stalled page
# beside them (scripts/soak_web.py): the RSS verdict holds with them.
#
#   scripts/soak.sh 5          # a short drill
#   nohup scripts/soak.sh 60 > soak.log 2>&1 &
#
# Needs: root (for the tmpfs mount), python3, libfaketime (apt-get install faketime).
# Results stay in $SOAK_OUT (default /tmp/gyrofix-soak-<time>): report.txt, rss.csv,
# faults.json, daemon.stderr, the raw logs are copied to raw-logs/.
# Not for CI: it takes as long as you ask it to.
set -euo pipefail

MINUTES="${1:-60}"
HERE="$(cd "$(dirname "$0")/.." && pwd)"
OUT="${SOAK_OUT:-/tmp/gyrofix-soak-$(date -u +%Y%m%dT%H%M%S)}"
LOGDIR="$OUT/log"
# The raw logs take ~2 kB/s at these rates (7.5 MB an hour): the tmpfs must hold the whole run,
# so that "disk full" happens when the drill says so, not by itself.
TMPFS_SIZE="${SOAK_TMPFS_SIZE:-32m}"

[ -e /usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1 ] || {
    echo "libfaketime missing: apt-get install faketime" >&2
    exit 2
}
[ "$(id -u)" = 0 ] || { echo "needs root for mount -t tmpfs" >&2; exit 2; }

cd "$HERE"
cargo build --release --bin gyrofix
TARGET="${CARGO_TARGET_DIR:-$HERE/target}"
mkdir -p "$OUT" "$LOGDIR"
# A copy: a later build must not replace the binary under a running drill.
cp "$TARGET/release/gyrofix" "$OUT/gyrofix"

DRILL_PID=""
cleanup() {
    set +e
    if [ -n "$DRILL_PID" ] && kill -0 "$DRILL_PID" 2>/dev/null; then
        kill -TERM "$DRILL_PID"
        for _ in $(seq 50); do kill -0 "$DRILL_PID" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$DRILL_PID" 2>/dev/null
    fi
    # The daemon runs in its own session: stop it by its recorded pid if the drill could not.
    if [ -f "$OUT/daemon.pid" ]; then
        pid="$(cat "$OUT/daemon.pid")"
        if kill -0 "$pid" 2>/dev/null && grep -q gyrofix "/proc/$pid/cmdline" 2>/dev/null; then
            kill -TERM "$pid"; sleep 2; kill -KILL "$pid" 2>/dev/null
        fi
    fi
    if mountpoint -q "$LOGDIR"; then
        mkdir -p "$OUT/raw-logs"
        cp -a "$LOGDIR"/gyro* "$LOGDIR"/attitude* "$OUT/raw-logs/" 2>/dev/null
        umount "$LOGDIR" || umount -l "$LOGDIR"
    fi
    echo "soak results in $OUT"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mount -t tmpfs -o size="$TMPFS_SIZE" tmpfs "$LOGDIR"
python3 "$HERE/scripts/soak_drill.py" --bin "$OUT/gyrofix" --work "$OUT" --logdir "$LOGDIR" \
    --minutes "$MINUTES" --web-clients "${SOAK_WEB_CLIENTS:-20}" &
DRILL_PID=$!
wait "$DRILL_PID"
