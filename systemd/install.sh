#!/usr/bin/env bash
# Install dq-admittance and fri-emulator as systemd services.
#
#   sudo systemd/install.sh            # build in release, install, reload systemd
#   DESTDIR=/tmp/stage systemd/install.sh --no-build --no-systemctl   # stage only (tests, packaging)
#
# Installs: /usr/local/bin/{dq-admittance,fri-emulator}, /etc/dq-admittance/*.toml (existing
# files are kept; the shipped version goes next to them as *.toml.dist), the two units in
# /etc/systemd/system, the docs in /usr/local/share/doc/dq-admittance, and a system user and
# group `dq-admittance` (members of the group may use `dq-admittance status|tare|clear-fault`).
set -euo pipefail

repo="$(cd "$(dirname "$0")/.." && pwd)"
destdir="${DESTDIR:-}"
build=1
systemctl_calls=1
for arg in "$@"; do
    case "$arg" in
        --no-build) build=0 ;;
        --no-systemctl) systemctl_calls=0 ;;
        -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
        *) echo "install.sh: unknown option '$arg'" >&2; exit 2 ;;
    esac
done

bin_dir="$destdir/usr/local/bin"
etc_dir="$destdir/etc/dq-admittance"
unit_dir="$destdir/etc/systemd/system"
doc_dir="$destdir/usr/local/share/doc/dq-admittance"
target_dir="${CARGO_TARGET_DIR:-$repo/target}"

if [ "$build" = 1 ]; then
    (cd "$repo" && cargo build --release --locked -p dq-admittance -p fri-emulator)
fi
for b in dq-admittance fri-emulator; do
    [ -x "$target_dir/release/$b" ] || { echo "install.sh: $target_dir/release/$b not built" >&2; exit 1; }
done

if [ -z "$destdir" ] && ! getent passwd dq-admittance >/dev/null; then
    useradd --system --user-group --no-create-home --home-dir /nonexistent \
        --shell /usr/sbin/nologin dq-admittance
fi

install -d -m 0755 "$bin_dir" "$unit_dir" "$doc_dir"
install -d -m 0750 "$etc_dir"
install -m 0755 "$target_dir/release/dq-admittance" "$target_dir/release/fri-emulator" "$bin_dir/"

for cfg in dq-admittance.toml fri-emulator.toml; do
    if [ -e "$etc_dir/$cfg" ]; then
        install -m 0640 "$repo/config/$cfg" "$etc_dir/$cfg.dist"
        echo "kept existing $etc_dir/$cfg (shipped version: $cfg.dist)"
    else
        install -m 0640 "$repo/config/$cfg" "$etc_dir/$cfg"
    fi
done
install -d -m 0750 "$etc_dir/scenarios"
install -m 0640 "$repo"/config/scenarios/*.toml "$etc_dir/scenarios/"
install -m 0644 "$repo/config/lwr4plus.urdf" "$etc_dir/"
[ -z "$destdir" ] && chgrp -R dq-admittance "$etc_dir"

install -m 0644 "$repo/systemd/dq-admittance.service" "$repo/systemd/fri-emulator.service" "$unit_dir/"
install -m 0644 "$repo"/docs/*.md "$doc_dir/"

if [ "$systemctl_calls" = 1 ] && [ -z "$destdir" ]; then
    systemctl daemon-reload
    echo "installed; start with: systemctl enable --now dq-admittance"
else
    echo "staged into ${destdir:-/}"
fi
