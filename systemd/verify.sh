#!/bin/sh
# Checks the unit: `systemd-analyze verify` must print nothing and the offline security score
# must be 2.0 or lower. verify wants ExecStart's binary to exist, so it runs against a scratch
# root holding the freshly built binary (argument 1) and the system's own units.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:?usage: systemd/verify.sh PATH/TO/gyrofix}
root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
mkdir -p "$root/usr/bin" "$root/bin" "$root/usr/lib/systemd" "$root/etc/systemd/system"
cp "$bin" "$root/usr/bin/gyrofix"
cp /bin/kill "$root/bin/kill"
cp -r /usr/lib/systemd/system "$root/usr/lib/systemd/"
cp "$here/gyrofix.service" "$root/etc/systemd/system/"
# --man=no: Documentation= names the man pages, which are on the ship once the package is
# installed but not here (tests/help.rs and scripts/check-deb.sh check those pages).
out=$(systemd-analyze verify --man=no --root="$root" gyrofix.service 2>&1) || { echo "$out"; exit 1; }
[ -z "$out" ] || { echo "systemd-analyze verify: $out"; exit 1; }
score=$(systemd-analyze security --offline=yes "$here/gyrofix.service" 2>&1 | sed -n 's/.*Overall exposure level for gyrofix.service: \([0-9.]*\).*/\1/p')
echo "systemd-analyze verify: clean; security exposure: $score"
awk -v s="$score" 'BEGIN { exit !(s != "" && s <= 2.0) }' || { echo "exposure $score is above 2.0"; exit 1; }
