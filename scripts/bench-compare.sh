#!/usr/bin/env bash
# gyrofix against the alternatives, one run on this machine, printed as a markdown table:
# - parsing an HDT line: gyrofix's parser, the `nmea` crate (criterion, benches/parse.rs) and
#   pynmea2 (scripts/pynmea2_parse.py);
# - replay of a multi-million-line log (simulated box survey, 48 h, gyro 20 Hz, attitude 10 Hz):
#   `gyrofix replay` against `wc -l` on the same files (the cost of reading them) and against
#   the straightforward Python pairing (scripts/naive_pairing.py); run as root, both also from
#   a cold page cache (read from the disk, as logs not touched since they were copied are);
# - peak RSS of `gyrofix replay` over a 1-day and a 30-day log (simulator default rates), which
#   must be about equal. The 30-day log is ~2.3 GB: with less than 8 GB free on the disk a 10-day
#   log is used instead, and the table says so. Both are deleted afterwards.
#
#   scripts/bench-compare.sh > bench.md     (progress on stderr; ~5 min on 2 cores)
#
# Env: BENCH_DIR (scratch, default $CARGO_TARGET_DIR or target, /bench-compare), LONG_DAYS (30),
# RUNS (9: best of how many rounds of wc -l and the replay), PGO (1: a row for a
# profile-guided build as well).
# Needs python3 with pynmea2 (installed with pip if missing) and GNU time (apt if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
target=${CARGO_TARGET_DIR:-target}
dir=${BENCH_DIR:-$target/bench-compare}
bin=$target/release/gyrofix
mkdir -p "$dir"
log() { echo "bench-compare: $*" >&2; }
fmt_rate() { awk -v n="$1" -v s="$2" 'BEGIN { r = n / s; if (r >= 1e6) printf "%.2f M", r / 1e6; else printf "%.0f k", r / 1e3 }'; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { r = a / b; printf (r < 1 ? "%.2f" : "%.1f"), r }'; }
replay_row() { # what wall cpu -> a row of the replay table (the ratio to gyrofix's wall, $t_gf)
  echo "| $1 | $2 | $3 | $(fmt_rate "$lines" "$2") | $(fmt_rate "$lines" "$3") | $(ratio "$2" "$t_gf") |"
}

python3 -c 'import pynmea2' 2>/dev/null || pip install --quiet pynmea2
if [ ! -x /usr/bin/time ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq time
fi

load0=$(cut -d' ' -f1-3 /proc/loadavg)
log "building"
cargo build --release --quiet
cargo bench --bench parse --no-run --quiet 2>/dev/null
# With PGO=1, the same program built with profile-guided optimisation too
# (scripts/build-pgo.sh: needs llvm-profdata of rustc's LLVM, and 5 more minutes).
pgo_bin=""
pgo_note=""
if [ "${PGO:-0}" = 1 ]; then
  log "PGO build (scripts/build-pgo.sh)"
  if ! pgo_bin=$(bash scripts/build-pgo.sh); then
    pgo_bin=""
    pgo_note="not built: scripts/build-pgo.sh found no llvm-profdata for rustc's LLVM"
  fi
fi

# --- Parsing -------------------------------------------------------------------------------
log "parse benches (criterion)"
crit=$(cargo bench --bench parse --quiet -- --warm-up-time 1 --measurement-time 3 \
  --output-format bencher '^(parse/hdt|frame\+parse/hdt|nmea crate/hdt)$' 2>/dev/null)
ns_of() { # criterion's bencher line "test NAME ... bench:   23 ns/iter (+/- 0)" -> 23
  echo "$crit" | awk -v p="test $1 ... bench:" 'index($0, p) == 1 {
    split(substr($0, length(p) + 1), a, " "); gsub(",", "", a[1]); print a[1] }'
}
ns_parse=$(ns_of parse/hdt)
ns_frame=$(ns_of frame+parse/hdt)
ns_nmea=$(ns_of "nmea crate/hdt")
log "pynmea2"
py=$(python3 scripts/pynmea2_parse.py --n 200000)
ns_py=$(echo "$py" | awk '{ print $3 }')
pyver=$(python3 -c 'import pynmea2, sys; print(pynmea2.version, "on Python", sys.version.split()[0])')
nmeaver=$(awk '/^name = "nmea"$/ { getline; gsub(/[^0-9.]/, ""); print; exit }' Cargo.lock)

# --- Replay --------------------------------------------------------------------------------
run="$dir/box-48h"
if [ ! -s "$run/gyro.log" ]; then
  log "simulating 48 h at 20/10 Hz"
  "$bin" simulate --scenario box --hours 48 --gyro-hz 20 --attitude-hz 10 --out "$run" >&2
fi
files=("$run/gyro.log" "$run/attitude.log")
lines=$(cat "${files[@]}" | wc -l)
mb=$(du -cm "${files[@]}" | tail -1 | cut -f1)
timed() { # "$@" once -> "wall cpu" seconds (cpu = user + sys); its stdout to $TIMED_OUT
  # Wall from bash's microsecond clock: /usr/bin/time's 10 ms steps are a fifth of `wc -l`.
  local f t0 t1
  f=$(mktemp)
  t0=$EPOCHREALTIME
  /usr/bin/time -o "$f" -f "%U %S" "$@" >"${TIMED_OUT:-/dev/null}" 2>/dev/null
  t1=$EPOCHREALTIME
  awk -v a="$t0" -v b="$t1" '{ printf "%.3f %.3f\n", b - a, $1 + $2 }' "$f"
  rm -f "$f"
}
# This machine's speed wanders by ±20 % from run to run, and by up to 1.5× over tens of
# minutes (a shared host): the best of several runs is the figure that repeats, and the runs
# of `wc -l` and of the replay take turns, so that a ratio is of runs in the same minute.
# RUNS (default 9) sets how many rounds.
runs=${RUNS:-9}
better() { # "wall cpu" of the faster of two ("" is slower than anything)
  awk -v a="$1" -v r="$2" 'BEGIN { split(a, x, " "); split(r, y, " ");
    print (a == "" || y[1] < x[1]) ? r : a }'
}
rargs=(replay --gyro "$run/gyro.log" --attitude "$run/attitude.log")
csv_md5() { "$1" "${rargs[@]}" 2>/dev/null | md5sum | cut -c1-12; }
replayed=$("$bin" "${rargs[@]}" 2>&1 >/dev/null |
  sed -n 's/.*gyro_lines=\([0-9]*\) attitude_lines=\([0-9]*\).*/\1 \2/p' | awk '{ print $1 + $2 }')
if [ -n "$pgo_bin" ] && [ "$(csv_md5 "$bin")" != "$(csv_md5 "$pgo_bin")" ]; then
  log "the PGO build's CSV differs from the release build's"
  exit 1
fi
log "wc -l and gyrofix replay${pgo_bin:+ (release and PGO builds)}, $runs rounds"
b_wc="" b_gf="" b_pgo=""
for _ in $(seq "$runs"); do
  b_wc=$(better "$b_wc" "$(timed wc -l "${files[@]}")")
  b_gf=$(better "$b_gf" "$(timed "$bin" "${rargs[@]}")")
  [ -z "$pgo_bin" ] || b_pgo=$(better "$b_pgo" "$(timed "$pgo_bin" "${rargs[@]}")")
done
read -r t_wc c_wc <<<"$b_wc"
read -r t_gf c_gf <<<"$b_gf"
# From disk too, when this user may empty the page cache (root): logs not read since they were
# copied off the ship come from the disk, and then the disk is the floor. Three rounds; the
# warm figures above stay the ones the target is judged on.
cold_rows=""
cold_line=""
drop() { sync && echo 3 >/proc/sys/vm/drop_caches; }
if [ -w /proc/sys/vm/drop_caches ] && drop 2>/dev/null; then
  log "wc -l and gyrofix replay from a cold page cache, 3 rounds"
  b_cwc="" b_cgf=""
  for _ in 1 2 3; do
    drop
    b_cwc=$(better "$b_cwc" "$(timed wc -l "${files[@]}")")
    drop
    b_cgf=$(better "$b_cgf" "$(timed "$bin" "${rargs[@]}")")
  done
  read -r t_cwc c_cwc <<<"$b_cwc"
  read -r t_cgf c_cgf <<<"$b_cgf"
  cold_rows=$'\n'$(replay_row "\`wc -l\`, the page cache emptied first (read from the disk)" "$t_cwc" "$c_cwc")
  cold_rows+=$'\n'$(replay_row "\`gyrofix replay\`, the page cache emptied first" "$t_cgf" "$c_cgf")
  cold_line=" From the disk (page cache emptied before each run, best of 3): $(awk -v a="$t_cgf" -v b="$t_cwc" 'BEGIN { printf "%.1f×", a / b }') \`wc -l\`'s time."
fi
log "naive_pairing.py (one run)"
read -r t_py c_py < <(TIMED_OUT="$dir/naive.out" timed python3 scripts/naive_pairing.py "${files[@]}")
naive=$(cat "$dir/naive.out")

# --- Memory --------------------------------------------------------------------------------
long_days=${LONG_DAYS:-30}
avail_gb=$(df -BG --output=avail "$dir" | tail -1 | tr -dc 0-9)
note=""
if [ "$long_days" -ge 30 ] && [ "$avail_gb" -lt 8 ]; then
  long_days=10
  note=" (only ${avail_gb} GB free: 10 days instead of 30)"
fi
rss_row() { # days -> "| ... |" row
  local days=$1 d="$dir/box-${1}d" out n size rss wall
  log "simulating $days days at default rates"
  "$bin" simulate --scenario box --hours $((days * 24)) --out "$d" >/dev/null
  n=$(cat "$d/gyro.log" "$d/attitude.log" | wc -l)
  size=$(du -cm "$d/gyro.log" "$d/attitude.log" | tail -1 | cut -f1)
  log "replaying $days days under /usr/bin/time -v"
  out=$(/usr/bin/time -v "$bin" replay --gyro "$d/gyro.log" --attitude "$d/attitude.log" 2>&1 >/dev/null)
  rss=$(echo "$out" | awk -F': ' '/Maximum resident set size/ { print $2 }')
  wall=$(echo "$out" | awk -F': ' '/Elapsed \(wall clock\)/ { print $2 }')
  rm -rf "$d"
  echo "$days $n $size $rss $wall"
}
read -r d1 n1 s1 r1 w1 < <(rss_row 1)
read -r d2 n2 s2 r2 w2 < <(rss_row "$long_days")

rate_verdict=$(awk -v n="$lines" -v t="$t_gf" 'BEGIN { r = n / t / 1e6;
  printf "%s (%.2f M/s)", (r >= 2) ? "met" : "NOT met", r }')
within_10x() { # wall s -> "met (8.1×)" against wc -l's
  awk -v a="$1" -v b="$t_wc" 'BEGIN { printf "%s (%.1f×)", (a / b <= 10) ? "met" : "NOT met", a / b }'
}
wc_verdict=$(within_10x "$t_gf")
if [ -n "$pgo_bin" ]; then
  read -r t_pgo c_pgo <<<"$b_pgo"
  pgo_row=$'\n'$(replay_row "\`gyrofix replay\`, PGO build (\`scripts/build-pgo.sh\`; the same CSV, checked)" "$t_pgo" "$c_pgo")
  pgo_line=" With the PGO build: **$(within_10x "$t_pgo")**."
else
  pgo_row=${pgo_note:+$'\n'"| \`gyrofix replay\`, PGO build | $pgo_note | | | | |"}
  pgo_line=""
fi

# --- Table ---------------------------------------------------------------------------------
cpu=$(awk -F': ' '/model name/ { print $2; exit }' /proc/cpuinfo)
load=$(cut -d' ' -f1-3 /proc/loadavg)
cat <<TABLE
### gyrofix against the alternatives

$(date -u +%Y-%m-%d), $(nproc) cores ($cpu), $(rustc --version | cut -d' ' -f1-2), commit $(git rev-parse --short HEAD), load average at the end $load (at start $load0: other work shares these cores). Command: \`${pgo_bin:+PGO=1 }scripts/bench-compare.sh\`.

**Parsing** one HDT line, \`\$HEHDT,218.19,T*1c\` (checksum checked, heading as a number)

| parser | ns/sentence | sentences/s | gyrofix parse is × faster |
| --- | ---: | ---: | ---: |
| gyrofix \`sentence::parse\` | $ns_parse | $(fmt_rate 1e9 "$ns_parse") | 1.0 |
| gyrofix framer + parse (with CR LF, as from the wire) | $ns_frame | $(fmt_rate 1e9 "$ns_frame") | $(ratio "$ns_frame" "$ns_parse") |
| \`nmea\` crate $nmeaver (\`parse_str\`) | $ns_nmea | $(fmt_rate 1e9 "$ns_nmea") | $(ratio "$ns_nmea" "$ns_parse") |
| pynmea2 $pyver | $ns_py | $(fmt_rate 1e9 "$ns_py") | $(ratio "$ns_py" "$ns_parse") |

**Replay** of a simulated box survey, 48 h, gyro 20 Hz, Ashtech attitude 10 Hz with GGA/VTG: $lines lines, $mb MB (best of $runs rounds, each \`wc -l\` then each build's replay; Python once)

| what | wall s | CPU s | sentences/s (wall) | sentences/CPU-s | wall ÷ gyrofix's |
| --- | ---: | ---: | ---: | ---: | ---: |
$(replay_row "\`wc -l\` on both logs (the cost of reading them)" "$t_wc" "$c_wc")
$(replay_row "\`gyrofix replay\` (CSV to /dev/null; $replayed sentences)" "$t_gf" "$c_gf")$pgo_row$cold_rows
$(replay_row "\`scripts/naive_pairing.py\` (pairing + running mean only: $naive)" "$t_py" "$c_py")

Targets (docs/design.md §2), on wall time: ≥ 2 M sentences/s: **$rate_verdict** (the replay reads and parses each file on its own thread and runs the engine on another: see sentences/CPU-s for one core's worth); within 10× of \`wc -l\` (release build, as \`cargo build --release\` gives it): **$wc_verdict**.$pgo_line$cold_line

**Memory**: peak RSS of \`gyrofix replay\` (\`/usr/bin/time -v\`), simulator default rates (gyro 5 Hz, attitude 2 Hz)$note

| log | lines | MB | peak RSS (KiB) | wall (m:ss) |
| --- | ---: | ---: | ---: | ---: |
| $d1 day | $n1 | $s1 | $r1 | $w1 |
| $d2 days | $n2 | $s2 | $r2 | $w2 |

Peak RSS ratio, $d2 days ÷ $d1 day: **$(ratio "$r2" "$r1")** (flat in log length: $(awk -v a="$r2" -v b="$r1" 'BEGIN { print (a / b <= 1.2) ? "yes" : "NO" }')).
TABLE
