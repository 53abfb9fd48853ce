#!/usr/bin/env bash
# Prove the README's set-up on a bare Debian: build a minimal root with debootstrap, clone this
# repository into it, and run there the prerequisite check (without python3-dev: it must stop at
# once naming python3-dev), then the README's two commands, `make demo` and `make test`, printing
# the time of each. Not part of `make test` (it downloads a few hundred MB); run it whenever the
# set-up changes, as root:
#
#   scripts/check_fresh_machine.sh [bookworm|trixie] [--quick]     (--quick: the demo at 60 s)
#
# Clean-up unmounts /proc, /dev/pts and /dev from the root BEFORE removing anything (a rm -rf
# through a bound /dev would delete the host's devices), and removes the root only when nothing
# is mounted below it any more.
set -euo pipefail
suite="${1:-bookworm}"
quick=0
[ "${2:-}" = "--quick" ] && quick=1
case "$suite" in bookworm|trixie) ;; *) echo "usage: $0 [bookworm|trixie] [--quick]" >&2; exit 2 ;; esac
[ "$(id -u)" = 0 ] || { echo "$0: must run as root (debootstrap, chroot, mount)" >&2; exit 2; }
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
root="$(mktemp -d /var/tmp/infante-"$suite".XXXXXX)"
say() { printf '[fresh %s] %s\n' "$suite" "$*"; }

cleanup() {
  local m
  for m in dev/pts dev proc sys; do
    if mountpoint -q "$root/$m" 2>/dev/null; then umount "$root/$m" || umount -l "$root/$m"; fi
  done
  if grep -q " $root/" /proc/mounts; then
    say "something is still mounted below $root: left in place, remove it by hand"
  else
    rm -rf --one-file-system "$root"
  fi
}
trap cleanup EXIT

if ! command -v debootstrap >/dev/null 2>&1; then
  say "installing debootstrap"
  apt-get update -qq && apt-get install -y -qq debootstrap >/dev/null
fi

SECONDS=0
say "debootstrap $suite (minbase + python3 python3-venv g++ make git ca-certificates) into $root"
debootstrap --variant=minbase --include=python3,python3-venv,g++,make,git,ca-certificates \
  "$suite" "$root" "$mirror" >"$root.debootstrap.log" 2>&1 || { tail -20 "$root.debootstrap.log"; exit 1; }
rm -f "$root.debootstrap.log"
say "root ready in ${SECONDS} s"
mount -t proc proc "$root/proc"
mount --bind /dev "$root/dev"
mount --bind /dev/pts "$root/dev/pts"
cp /etc/resolv.conf "$root/etc/resolv.conf"
# This machine's trust store (a network behind a TLS-inspecting proxy needs its CA): a bare machine
# elsewhere trusts the registries with Debian's own ca-certificates.
cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/ca-certificates.crt"
printf '[global]\ncert = /etc/ssl/certs/ca-certificates.crt\n' > "$root/etc/pip.conf"
git clone --quiet "$repo" "$root/work/infante"

in_root() {
  chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 TERM=dumb /bin/bash -c "cd /work/infante && $1"
}

say "python $(in_root 'python3 -c "import sys; print(sys.version.split()[0])"')"
SECONDS=0
if in_root "make setup" >"$root/setup-no-dev.log" 2>&1; then
  say "FAILED: make setup went through without python3-dev"; exit 1
fi
if ! grep -q "python3-dev" "$root/setup-no-dev.log"; then
  cat "$root/setup-no-dev.log"; say "FAILED: the missing headers were not named"; exit 1
fi
say "without python3-dev: stopped after ${SECONDS} s naming it: $(grep -m1 python3-dev "$root/setup-no-dev.log")"
in_root "apt-get install -y -qq python3-dev >/dev/null"

SECONDS=0
in_root "make setup" >"$root/setup.log" 2>&1 || { tail -30 "$root/setup.log"; say "FAILED: make setup"; exit 1; }
say "make setup: ${SECONDS} s"
SECONDS=0
if [ "$quick" = 1 ]; then
  demo="source scripts/env.sh && python scripts/run_mission.py --scenario circle_depth --controller both --out out/demo --duration 60"
else
  demo="make demo"
fi
in_root "$demo" >"$root/demo.log" 2>&1 || { tail -30 "$root/demo.log"; say "FAILED: the demo"; exit 1; }
say "demo ($demo): ${SECONDS} s; $(grep -c 'bag (' "$root/demo.log") bags"
SECONDS=0
in_root "make test" >"$root/test.log" 2>&1 || { tail -30 "$root/test.log"; say "FAILED: make test"; exit 1; }
say "make test: ${SECONDS} s: $(grep -E '[0-9]+ passed' "$root/test.log" | tail -1)"
say "passed"
