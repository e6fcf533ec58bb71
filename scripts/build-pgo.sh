#!/usr/bin/env bash
# A profile-guided release build of gyrofix (rustc's -Cprofile-generate / -Cprofile-use), for
# replaying long logs: the branch layout and inlining follow a real replay's profile instead of
# the compiler's guesses. The result is the same program (the same CSV, byte for byte); only the
# code layout differs. Measured in README ("Against the alternatives").
#
#   scripts/build-pgo.sh            # prints the binary's path: $target/pgo/use/release/gyrofix
#
# Training: the instrumented build replays three simulated runs, none of them the benchmark's
# log (a 48-h box survey, seed 1): a 4-h box survey with Ashtech attitude (seed 7), a 1-h Drake
# Passage run with POS MV (seed 8), and a 1-h box with Seapath (seed 9), gyro 20 Hz, attitude
# 10 Hz. Only the replay is trained: the daemon's code keeps the compiler's own layout (it
# handles 30 lines a second).
#
# Needs llvm-profdata of the same LLVM major version as rustc's (`rustc -vV`): rustup's
# llvm-tools component, or Debian's llvm-<major> (apt.llvm.org). Without it the script stops
# and says which one to install. Env: CARGO_TARGET_DIR (target).
set -euo pipefail
cd "$(dirname "$0")/.."
target=$(realpath -m "${CARGO_TARGET_DIR:-target}")
dir=$target/pgo
log() { echo "build-pgo: $*" >&2; }

major=$(rustc -vV | sed -n 's/^LLVM version: \([0-9]*\).*/\1/p')
profdata=""
sysroot=$(rustc --print sysroot)
for p in "$sysroot"/lib/rustlib/*/bin/llvm-profdata "llvm-profdata-$major" llvm-profdata; do
  if command -v "$p" >/dev/null 2>&1 &&
    "$p" --version 2>/dev/null | grep -q "LLVM version $major\."; then
    profdata=$p
    break
  fi
done
if [ -z "$profdata" ]; then
  log "no llvm-profdata for LLVM $major (rustc's); install rustup's llvm-tools component" \
    "or the llvm-$major package"
  exit 1
fi

rm -rf "$dir/profiles" "$dir/train"
log "instrumented build"
RUSTFLAGS="-Cprofile-generate=$dir/profiles" cargo build --release --quiet --target-dir "$dir/gen"
log "training: replays of three simulated runs"
train() { # scenario hours seed attitude-format
  "$dir/gen/release/gyrofix" simulate --scenario "$1" --hours "$2" --seed "$3" \
    --attitude-format "$4" --gyro-hz 20 --attitude-hz 10 --out "$dir/train/$3" >/dev/null 2>&1
}
train box 4 7 ashtech
train drake 1 8 posmv
train box 1 9 seapath
# The simulator's own profile would weigh in too: only the replays' are kept (each run adds
# its counts to the same profile file).
rm -rf "$dir/profiles"
for run in "$dir"/train/*; do
  "$dir/gen/release/gyrofix" replay --gyro "$run/gyro.log" --attitude "$run/attitude.log" \
    >/dev/null 2>&1
done
"$profdata" merge -o "$dir/replay.profdata" "$dir/profiles"
# Named by its content: cargo rebuilds when RUSTFLAGS change, not when a file they name does.
prof=$dir/replay-$(md5sum <"$dir/replay.profdata" | cut -c1-12).profdata
mv "$dir/replay.profdata" "$prof"
log "optimised build"
# A function the profile never saw is not an error: most of the daemon's are not trained.
RUSTFLAGS="-Cprofile-use=$prof -Cllvm-args=-pgo-warn-missing-function=false" \
  cargo build --release --quiet --target-dir "$dir/use"
rm -rf "$dir/train"
echo "$dir/use/release/gyrofix"
