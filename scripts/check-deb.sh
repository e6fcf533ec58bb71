#!/bin/sh
# Builds the Debian package (scripts/build-deb.sh) and checks it: its metadata and file list
# (dpkg-deb), lintian (errors fail, warnings are printed), and install, upgrade with an edited
# configuration, remove and purge into a throwaway root (dpkg --root with the maintainer scripts
# run chrootless: they honour DPKG_ROOT and leave the running system alone, which is checked).
# Needs cargo-deb (installed here if missing), dpkg-deb, lintian and systemd-sysusers.
set -eu
cd "$(dirname "$0")/.."

fail() { echo "check-deb: FAIL: $*" >&2; exit 1; }
passed=0
step() { echo "check-deb: $*"; passed=$((passed + 1)); }

command -v cargo-deb >/dev/null 2>&1 || cargo install cargo-deb --locked
deb=$(sh scripts/build-deb.sh | tail -n 1)
[ -f "$deb" ] || fail "no package built ($deb)"
step "built $deb ($(du -k "$deb" | cut -f1) KiB)"

# --- metadata and contents -------------------------------------------------------------------
info=$(dpkg-deb --info "$deb")
echo "$info" | grep -q '^ Package: gyrofix$' || fail "Package: $info"
echo "$info" | grep -q '^ Depends: .*systemd' || fail "Depends lacks systemd: $info"
conffiles=$(dpkg-deb --info "$deb" conffiles)
[ "$conffiles" = /etc/gyrofix/gyrofix.toml ] || fail "conffiles: '$conffiles'"
contents=$(dpkg-deb --contents "$deb" | awk '{print $1, $NF}')
has() { # MODE PATH
    echo "$contents" | grep -qx -- "$1 $2" || fail "$2 missing or not $1 in: $contents"
}
has -rwxr-xr-x ./usr/bin/gyrofix
has -rw-r--r-- ./etc/gyrofix/gyrofix.toml
has -rw-r--r-- ./usr/lib/systemd/system/gyrofix.service
has -rw-r--r-- ./usr/lib/sysusers.d/gyrofix.conf
for page in gyrofix gyrofix-run gyrofix-status gyrofix-replay gyrofix-fit gyrofix-check-config; do
    has -rw-r--r-- "./usr/share/man/man1/$page.1.gz"
done
has -rw-r--r-- ./usr/share/bash-completion/completions/gyrofix
has -rw-r--r-- ./usr/share/zsh/vendor-completions/_gyrofix
has -rw-r--r-- ./usr/share/fish/vendor_completions.d/gyrofix.fish
has -rw-r--r-- ./usr/share/doc/gyrofix/copyright
has -rw-r--r-- ./usr/share/doc/gyrofix/changelog.Debian.gz
step "dpkg-deb: metadata, conffiles and $(echo "$contents" | wc -l) entries as expected"

# --- lintian ---------------------------------------------------------------------------------
if command -v lintian >/dev/null 2>&1; then
    root_opt=
    [ "$(id -u)" = 0 ] && root_opt=--allow-root
    lint=$(lintian $root_opt --tag-display-limit 0 "$deb" 2>&1) || true
    step "lintian says:"
    echo "${lint:-(nothing)}" | sed 's/^/    /'
    if echo "$lint" | grep -q '^E: '; then fail "lintian errors"; fi
else
    fail "lintian is not installed (apt-get install lintian)"
fi

# --- install, upgrade, remove, purge in a throwaway root -------------------------------------
root=$(mktemp -d)
work=$(mktemp -d)
trap 'rm -rf "$root" "$work"' EXIT
mkdir -p "$root/var/lib/dpkg/info" "$root/var/lib/dpkg/updates" "$root/etc"
: > "$root/var/lib/dpkg/status"
: > "$root/var/lib/dpkg/available"
host_before=$(cat /etc/passwd /etc/group; ls -la /etc/systemd/system/multi-user.target.wants 2>/dev/null || true)
dpkg_root() {
    dpkg --root="$root" --force-not-root --force-script-chrootless --force-depends \
        --log=/dev/null "$@" >"$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log"; fail "dpkg $*"; }
}

dpkg_root -i "$deb"
[ -x "$root/usr/bin/gyrofix" ] || fail "install: no /usr/bin/gyrofix"
"$root/usr/bin/gyrofix" check-config "$root/etc/gyrofix/gyrofix.toml" >/dev/null ||
    fail "install: the shipped configuration does not check"
grep -q '^gyrofix:x:[0-9]*:[0-9]*:gyrofix daemon:/var/lib/gyrofix:' "$root/etc/passwd" ||
    fail "install: no gyrofix user: $(cat "$root/etc/passwd" 2>&1)"
grep -q '^dialout:.*gyrofix' "$root/etc/group" || fail "install: gyrofix not in dialout"
[ -L "$root/etc/systemd/system/multi-user.target.wants/gyrofix.service" ] ||
    fail "install: the unit is not enabled"
step "install: binary, configuration, user gyrofix in dialout, unit enabled (not started)"

# The admin edits the configuration; the service wrote state and raw logs.
echo '# edited on the ship' >> "$root/etc/gyrofix/gyrofix.toml"
mkdir -p "$root/var/lib/gyrofix" "$root/var/log/gyrofix"
echo 'version = 1' > "$root/var/lib/gyrofix/state.toml"
echo '2026-12-13T09:17:54.123456Z $HEHDT,274.07,T*19' > "$root/var/log/gyrofix/gyro-2026-12-13.log"

# An upgrade: the same package as version -2, its conffile unchanged upstream.
dpkg-deb -R "$deb" "$work/pkg"
sed -i 's/^Version: \(.*\)-1$/Version: \1-2/' "$work/pkg/DEBIAN/control"
dpkg-deb --root-owner-group -b "$work/pkg" "$work/gyrofix-upgrade.deb" >/dev/null
dpkg_root -i "$work/gyrofix-upgrade.deb"
grep -q '^Version: .*-2$' "$root/var/lib/dpkg/status" || fail "upgrade: not at -2"
grep -q '^# edited on the ship$' "$root/etc/gyrofix/gyrofix.toml" ||
    fail "upgrade: the edited configuration was replaced"
[ -f "$root/var/lib/gyrofix/state.toml" ] || fail "upgrade: state lost"
[ "$(grep -c '^gyrofix:' "$root/etc/passwd")" = 1 ] || fail "upgrade: user duplicated"
step "upgrade: edited configuration kept, state kept, one gyrofix user"

# An upgrade whose shipped configuration changed too: the admin's copy stays (confold), the new
# one lands beside it as .dpkg-dist.
rm -rf "$work/pkg"
dpkg-deb -R "$deb" "$work/pkg"
sed -i 's/^Version: \(.*\)-1$/Version: \1-3/' "$work/pkg/DEBIAN/control"
echo '# a new upstream comment' >> "$work/pkg/etc/gyrofix/gyrofix.toml"
if [ -f "$work/pkg/DEBIAN/md5sums" ]; then
    sed -i '/ etc\/gyrofix\/gyrofix.toml$/d' "$work/pkg/DEBIAN/md5sums"
    (cd "$work/pkg" && md5sum etc/gyrofix/gyrofix.toml) >> "$work/pkg/DEBIAN/md5sums"
fi
dpkg-deb --root-owner-group -b "$work/pkg" "$work/gyrofix-upgrade3.deb" >/dev/null
dpkg_root --force-confold -i "$work/gyrofix-upgrade3.deb"
grep -q '^# edited on the ship$' "$root/etc/gyrofix/gyrofix.toml" ||
    fail "upgrade with a new conffile: the edited configuration was replaced"
[ -f "$root/etc/gyrofix/gyrofix.toml.dpkg-dist" ] || fail "upgrade: no .dpkg-dist"
rm -f "$root/etc/gyrofix/gyrofix.toml.dpkg-dist"
step "upgrade with a changed conffile (confold): edited configuration kept, new one as .dpkg-dist"

dpkg_root -r gyrofix
[ ! -e "$root/usr/bin/gyrofix" ] || fail "remove: binary still there"
[ ! -e "$root/usr/lib/systemd/system/gyrofix.service" ] || fail "remove: unit still there"
grep -q '^# edited on the ship$' "$root/etc/gyrofix/gyrofix.toml" || fail "remove: configuration gone"
[ -f "$root/var/lib/gyrofix/state.toml" ] || fail "remove: state gone"
[ -f "$root/var/log/gyrofix/gyro-2026-12-13.log" ] || fail "remove: raw logs gone"
step "remove: binary and unit gone; configuration, state and raw logs kept"

dpkg_root -P gyrofix
[ ! -e "$root/etc/gyrofix/gyrofix.toml" ] || fail "purge: configuration still there"
[ ! -e "$root/etc/gyrofix" ] || fail "purge: /etc/gyrofix still there"
[ ! -e "$root/var/lib/gyrofix" ] || fail "purge: /var/lib/gyrofix still there"
[ ! -e "$root/var/log/gyrofix" ] || fail "purge: /var/log/gyrofix still there"
[ ! -e "$root/etc/systemd/system/multi-user.target.wants/gyrofix.service" ] ||
    fail "purge: enablement symlink still there"
! grep -q '^Package: gyrofix$' "$root/var/lib/dpkg/status" || fail "purge: still known to dpkg"
step "purge: configuration, state, raw logs and enablement gone"

host_after=$(cat /etc/passwd /etc/group; ls -la /etc/systemd/system/multi-user.target.wants 2>/dev/null || true)
[ "$host_before" = "$host_after" ] || fail "the maintainer scripts touched the running system"
step "the running system was not touched"
echo "check-deb: $passed passed, 0 failed"
