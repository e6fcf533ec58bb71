#!/usr/bin/env bash
# A short fuzz run of every cargo-fuzz target, for CI (.ci/run calls it when CI or FUZZ=1 is
# set). Long campaigns: the same command with a larger FUZZ_SECONDS, one target at a time
# (2 cores).
#
#   scripts/fuzz-smoke.sh            # every target, FUZZ_SECONDS (default 20) each
#   FUZZ_SECONDS=300 scripts/fuzz-smoke.sh engine     # a longer run of one target
#
# cargo-fuzz needs nightly flags (-Z sanitizer); RUSTC_BOOTSTRAP=1 lets the stable toolchain take
# them. A run starts from the committed seeds (fuzz/seeds/<target>) and kept corpus
# (fuzz/corpus-kept/<target>: what the long campaigns found, merged by scripts/fuzz-keep.sh), so
# it replays every kept input and then fuzzes from the coverage they reach. New corpus entries go
# to fuzz/corpus/<target> (git-ignored); a crash leaves its input in fuzz/artifacts/<target>/ and
# fails the script: copy it to tests/data/fuzz-regressions/<target>/ with the fix, where
# `cargo test` replays it.
set -euo pipefail
cd "$(dirname "$0")/.."
export RUSTC_BOOTSTRAP=1
secs=${FUZZ_SECONDS:-20}
# gyrofix has no unsafe code, so AddressSanitizer finds nothing that a panic would not, and it
# makes the engine target 2-3 times slower: off unless FUZZ_SANITIZER=address.
san=${FUZZ_SANITIZER:-none}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(framer parse parse_family engine)

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz-smoke: installing cargo-fuzz" >&2
  cargo install cargo-fuzz --locked --quiet
fi

# The fuzz crate is its own workspace; keep its build apart from the main one.
# Absolute, since cargo-fuzz runs cargo from fuzz/.
CARGO_TARGET_DIR=$(realpath -m "${FUZZ_TARGET_DIR:-${CARGO_TARGET_DIR:-target}/fuzz}")
export CARGO_TARGET_DIR
start=$(date +%s)
cargo fuzz build --sanitizer "$san"
echo "fuzz-smoke: built in $(($(date +%s) - start)) s" >&2

passed=0
failed=0
for t in "${targets[@]}"; do
  mkdir -p "fuzz/corpus/$t"
  log=$(mktemp)
  # The engine's kept corpus takes about 10 s just to replay (2 500 inputs of up to 3 000
  # lines): three times the time, so that it fuzzes too.
  t_secs=$secs
  [ "$t" != engine ] || t_secs=$((secs * 3))
  if cargo fuzz run --sanitizer "$san" "$t" "fuzz/corpus/$t" "fuzz/corpus-kept/$t" "fuzz/seeds/$t" -- \
    -max_total_time="$t_secs" -seed="${FUZZ_SEED:-1}" -dict=fuzz/nmea.dict -print_final_stats=1 >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$log" | tail -1)
    echo "fuzz-smoke: $t ok: $runs runs in ${t_secs} s, $cov"
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
    echo "fuzz-smoke: $t FAILED" >&2
    grep -v -E '^#[0-9]+' "$log" | tail -40 >&2
  fi
  rm -f "$log"
done
echo "fuzz-smoke: total $(($(date +%s) - start)) s"
echo "fuzz: $passed passed, $failed failed"
[ "$failed" = 0 ]
