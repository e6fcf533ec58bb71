#!/usr/bin/env bash
# Merges what fuzzing grew (fuzz/corpus/<target>, git-ignored) into the committed kept corpus
# (fuzz/corpus-kept/<target>): libFuzzer's merge adds only the inputs that reach something the
# kept ones do not, so the directory grows by a few files and nothing already committed moves.
# FRESH=1 instead minimises the whole set again (the smallest set of inputs with all the
# coverage of both: after the code changed a lot, at the cost of replacing many files). Run
# after a long campaign, then commit fuzz/corpus-kept.
#
#   scripts/fuzz-keep.sh             # every target
#   scripts/fuzz-keep.sh engine      # one
#   FRESH=1 scripts/fuzz-keep.sh engine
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
  mkdir -p "$kept" "fuzz/corpus/$t"
  before=$(find "$kept" -type f | wc -l)
  if [ "${FRESH:-0}" = 1 ]; then
    # Into an empty directory: the merge writes only what it keeps, so inputs that the code no
    # longer needs drop out too.
    into=$(mktemp -d)
    from=("$kept" "fuzz/corpus/$t" "fuzz/seeds/$t")
  else
    into=$kept
    from=("fuzz/corpus/$t" "fuzz/seeds/$t")
  fi
  cargo fuzz run --sanitizer "$san" "$t" "$into" "${from[@]}" -- \
    -merge=1 -dict=fuzz/nmea.dict 2>&1 | grep -E '^MERGE-OUTER: .*new files' >&2 || true
  n=$(find "$into" -type f | wc -l)
  if [ "$into" != "$kept" ]; then
    [ "$n" -gt 0 ] || { echo "fuzz-keep: $t: the merge kept nothing; $kept left as it was" >&2; exit 1; }
    rm -rf "$kept"
    mv "$into" "$kept"
    chmod 755 "$kept"
  fi
  echo "fuzz-keep: $t: $before -> $n inputs, $(cat "$kept"/* | wc -c) bytes"
done
