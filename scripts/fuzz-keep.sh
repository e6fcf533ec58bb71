#!/usr/bin/env bash
# Merges what fuzzing grew (fuzz/corpus/<target>, git-ignored) into the committed kept corpus
# (fuzz/corpus-kept/<target>): libFuzzer's merge keeps the smallest set of inputs with all the
# coverage of both, so the kept corpus grows only by inputs that reach something new. Run after a
# long campaign, then commit fuzz/corpus-kept.
#
#   scripts/fuzz-keep.sh             # every target
#   scripts/fuzz-keep.sh engine      # one
set -euo pipefail
cd "$(dirname "$0")/.."
export RUSTC_BOOTSTRAP=1
san=${FUZZ_SANITIZER:-none}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(framer parse parse_family engine)
CARGO_TARGET_DIR=$(realpath -m "${FUZZ_TARGET_DIR:-${CARGO_TARGET_DIR:-target}/fuzz}")
export CARGO_TARGET_DIR
for t in "${targets[@]}"; do
  kept="fuzz/corpus-kept/$t"
  new=$(mktemp -d)
  mkdir -p "$kept" "fuzz/corpus/$t"
  before=$(find "$kept" -type f | wc -l)
  # Into an empty directory: the merge writes only what it keeps, so inputs that the code no
  # longer needs drop out too.
  cargo fuzz run --sanitizer "$san" "$t" "$new" "$kept" "fuzz/corpus/$t" "fuzz/seeds/$t" -- \
    -merge=1 -dict=fuzz/nmea.dict 2>&1 | grep -E '^MERGE-OUTER: .*(new files|files in)' >&2 || true
  n=$(find "$new" -type f | wc -l)
  [ "$n" -gt 0 ] || { echo "fuzz-keep: $t: the merge kept nothing; $kept left as it was" >&2; exit 1; }
  rm -rf "$kept"
  mv "$new" "$kept"
  chmod 755 "$kept"
  echo "fuzz-keep: $t: $before -> $n inputs, $(cat "$kept"/* | wc -c) bytes"
done
