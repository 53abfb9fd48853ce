#!/usr/bin/env bash
# The browser the report's test opens report.html in (tests/test_report_browser.py): Debian's
# chromium, pinned. `make test` runs this after scripts/setup.sh; once chromium is there it only
# checks the version and returns. Where it cannot install (not root, no apt-get, no registry),
# it says so in one line and the browser test is skipped with that reason; it never fails the set-up.
# INFANTE_BROWSER=0 skips it (the Docker image: the stack runs without a browser).
set -uo pipefail

want="156.0.8078.159-1~deb12u1"
log() { printf '[setup] %s\n' "$*"; }

if [ "${INFANTE_BROWSER:-1}" = 0 ]; then
  log "browser: skipped (INFANTE_BROWSER=0)"
  exit 0
fi
if [ -x /usr/bin/chromium ]; then
  log "browser: $(/usr/bin/chromium --version 2>/dev/null | head -1)"
  exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
  log "browser: no chromium, and no root apt-get to install it (apt-get install chromium): the report's browser test will be skipped"
  exit 0
fi
. /etc/os-release 2>/dev/null || true
if [ "${VERSION_CODENAME:-}" = bookworm ]; then
  pkg="chromium=$want"
else
  pkg="chromium"  # the pin is bookworm's; another release takes its own
fi
log "browser: installing $pkg (Debian; about 20 s)"
if ! { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$pkg"; } \
    > /tmp/infante-browser-install.log 2>&1; then
  log "browser: could not install $pkg (see /tmp/infante-browser-install.log): the report's browser test will be skipped"
fi
exit 0
