#!/usr/bin/env bash
# The README's test command. On a fresh Debian 12 machine with only the Rust toolchain, as root:
# installs what the tests need, then runs every test and then the slow tier (the 24-h demo
# scenarios, marked #[ignore] in tests/demo.rs so that a developer's plain `cargo test` stays
# quick). Not root and a tool missing: says which packages to install and fails, because a test
# that cannot find its tool would fail or be skipped, and this command runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."

# What the tests use, by command and the Debian package that has it: socat (pseudo-terminals),
# gpsd (a real consumer of the output), systemd-analyze (the unit is verified), chromium (the
# report is rendered), a C compiler for linking (rustup does not bring one).
need=()
command -v socat >/dev/null || need+=(socat)
command -v gpsd >/dev/null || need+=(gpsd)
command -v systemd-analyze >/dev/null || need+=(systemd)
command -v chromium >/dev/null || command -v chromium-browser >/dev/null \
  || command -v google-chrome >/dev/null || need+=(chromium)
command -v cc >/dev/null || need+=(gcc libc6-dev)
command -v python3 >/dev/null || need+=(python3)

if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}"
  else
    echo "scripts/test.sh: missing tools; as root: apt-get install ${need[*]}" >&2
    exit 1
  fi
fi

# xarray and scipy (from PyPI): tests/netcdf.rs reads the replay's NetCDF back with them. A
# Debian python3 refuses pip (PEP 668) or has none: Debian's own packages of them then.
if ! python3 -c 'import xarray, scipy' 2>/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    python3 -m pip install --quiet xarray scipy || {
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        python3-xarray python3-scipy
    }
  else
    echo "scripts/test.sh: missing Python modules; python3 -m pip install xarray scipy" >&2
    exit 1
  fi
fi

export CARGO_TERM_COLOR=${CARGO_TERM_COLOR:-never}
# Every test, none skipped (chromium is there, so the rendering test runs).
cargo test
# The slow tier, optimised, as the README's tables were made: the ten 24-h scenario tests, the
# σ of every scenario and format, and the settling figure.
cargo test --release --test demo --test sigma --test settling -- --ignored
