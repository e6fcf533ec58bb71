#!/usr/bin/env bash
# The replay of a 30-day cruise in each time format gyrofix reads (docs/formats.md): a 20 Hz
# gyro, a 10 Hz Ashtech receiver with a VTG once a second, 80 M lines, written by
# `benches/replay.rs` in each format in turn and replayed (best of 3), then removed again
# (about 4 GB a format). Prints one Markdown table; docs/formats.md keeps the dated runs.
#
# Env: DAYS (30), FORMATS ("iso usap scs uhdas plain").
set -euo pipefail
cd "$(dirname "$0")/.."
days=${DAYS:-30}
lines=$((days * 86400 * 31))
tmp=${CARGO_TARGET_DIR:-target}/tmp
cargo bench --bench replay --no-run >/dev/null 2>&1
echo "| format | sentences | MB | wall s (best of 3) | M sentences/s | peak RSS KiB |"
echo "| --- | ---: | ---: | ---: | ---: | ---: |"
for fmt in ${FORMATS:-iso usap scs uhdas plain}; do
  out=$(REPLAY_FORMAT=$fmt REPLAY_LINES=$lines REPLAY_STAGES=0 cargo bench --bench replay 2>/dev/null | grep '^replay:')
  # replay: N sentences (M MB) in S s = R M sentences/s, peak RSS K KiB
  echo "$out" | awk -v f="$fmt" '{ gsub(/[()]/, ""); printf "| %s | %s | %s | %s | %s | %s |\n", f, $2, $4, $7, $10, $15 }'
  rm -f "$tmp"/bench-gyro-"$lines"* "$tmp"/bench-attitude-"$lines"*
done
echo
echo "$(date -u +%Y-%m-%d), $(nproc) cores, commit $(git rev-parse --short HEAD), load average $(cut -d' ' -f1-3 /proc/loadavg). Command: \`scripts/bench-formats.sh\`."
