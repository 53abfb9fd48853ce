#!/usr/bin/env bash
# What `make setup` needs from the machine before it installs anything; one line per missing item,
# naming the package to install on Debian/Ubuntu and on Fedora; exit 1 if anything is missing.
# Supported Python: 3.11 to 3.13 (the ROS 2 Jazzy wheels on PyPI exist for 3.10-3.14; the lock's numpy 2.4 and Sphinx 9 need 3.11).
set -uo pipefail
py="${PYTHON:-python3}"
missing=0
need() { printf 'setup: missing %s (Debian/Ubuntu: apt-get install %s; Fedora: dnf install %s)\n' "$1" "$2" "$3" >&2; missing=1; }

if ! command -v "$py" >/dev/null 2>&1; then
  need "a Python interpreter '$py'" "python3" "python3"
else
  version="$("$py" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null)"
  case "$version" in
    3.11|3.12|3.13) ;;
    *) printf 'setup: Python %s (%s) is not supported: use 3.11 to 3.13 (set PYTHON=/path/to/python3.X)\n' \
         "${version:-unknown}" "$py" >&2; missing=1 ;;
  esac
  "$py" -c 'import venv' 2>/dev/null || need "the Python venv module" "python3-venv" "python3-libs"
  "$py" -c 'import ensurepip' 2>/dev/null || need "the Python ensurepip module" "python3-venv" "python3-libs"
  include="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])' 2>/dev/null)"
  [ -f "${include:-/nonexistent}/Python.h" ] || need "the Python headers (Python.h in ${include:-?})" \
    "python3-dev" "python3-devel"
fi
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || need "a C compiler" "gcc" "gcc"
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || need "a C++ compiler" "g++" "gcc-c++"
command -v make >/dev/null 2>&1 || need "make" "make" "make"
exit "$missing"
