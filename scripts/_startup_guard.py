#!/usr/bin/env python3
"""Install the virtual environment's start-up SIGINT guard (run by ``scripts/setup.sh``; idempotent).

A script's own first import (``_early``) makes a Ctrl-C one line and exit 130, but the
interpreter has work to do before it: the virtual environment's ``.pth`` start-up hooks
(``ros_wheels_bootstrapper.pth`` alone takes tens of milliseconds). A SIGINT there was a
KeyboardInterrupt traceback from inside the hook, and one inherited as ignored (a background
job of a non-interactive shell) was lost: the script ran on until killed.

Two ``.pth`` files bracket the hooks (site processes them in name order; they use the builtin
``_signal``, already loaded, since ``import signal`` alone costs 10 ms):

* ``00_infante_sigint.pth``, first: SIGINT ends the process at once with one line,
  ``<script>: interrupted while starting; nothing was done``, and exit 130; the disposition the
  process inherited (Python's default, or ignored) is kept, and handed through the environment
  (``_INFANTE_SIGINT_INHERITED``) to the interpreter that ``ros_wheels_bootstrapper.pth``
  re-executes: an exec resets a caught signal to its default, which would turn an inherited
  "ignored" into "default".
* ``zz_infante_sigint.pth``, last: for any program but this repository's scripts (``python -c``,
  pytest, a user's own program in the environment) the inherited disposition comes back,
  exactly as it was (and the variable is removed); a script of ``scripts/`` keeps the guard until
  its ``_early`` import takes over, so nothing between the hooks and that import loses a SIGINT either.

What no hook can reach: the interpreter's own start-up before site runs its hooks (about 25 ms
on this machine). A SIGINT there ends the process by the signal (the shell says 130) or, if
Python's handler is already in, fails the start-up with its own traceback; one inherited as
ignored is discarded by the kernel before any code of the process runs.

Usage: ``_startup_guard.py`` (installs into this interpreter's site-packages),
``_startup_guard.py --check`` (exit 1 unless installed and current), ``--which`` (prints the
SIGINT handler this script found when it began: ``_infante_interrupted`` while the guard holds),
``--self-interrupt`` (sends itself SIGINT as a script still starting would get it: one line, 130).
"""

from __future__ import annotations

import _signal  # first: what the guard left is read before anything else runs

_HANDLER_AT_START = _signal.getsignal(_signal.SIGINT)

import os  # noqa: E402
import sys  # noqa: E402
import sysconfig  # noqa: E402
from pathlib import Path  # noqa: E402

FIRST, LAST = "00_infante_sigint.pth", "zz_infante_sigint.pth"

_FIRST_CODE = '''\
import _signal, os, sys
if not hasattr(sys, "_infante_startup_sigint"):
    def _infante_interrupted(signum, frame):
        name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] not in ("", "-c", "-m") else "python"
        os.write(2, (name + ": interrupted while starting; nothing was done\\n").encode())
        os._exit(130)
    inherited = os.environ.get("_INFANTE_SIGINT_INHERITED")
    if inherited == "ignored":
        previous = _signal.SIG_IGN
    else:
        previous = _signal.getsignal(_signal.SIGINT)
        if inherited is None:
            os.environ["_INFANTE_SIGINT_INHERITED"] = "ignored" if previous == _signal.SIG_IGN else "default"
    sys._infante_startup_sigint = (previous, _infante_interrupted)
    _signal.signal(_signal.SIGINT, _infante_interrupted)
'''

_LAST_CODE = '''\
import _signal, os, sys
saved = getattr(sys, "_infante_startup_sigint", None)
os.environ.pop("_INFANTE_SIGINT_INHERITED", None)
main = os.path.realpath(sys.argv[0]) if sys.argv and sys.argv[0] not in ("", "-c", "-m") else ""
if saved is not None and os.path.dirname(main) != {scripts!r}:
    del sys._infante_startup_sigint
    if _signal.getsignal(_signal.SIGINT) is saved[1]:
        _signal.signal(_signal.SIGINT, saved[0])
'''


def _pth_line(code: str) -> str:
    """One ``.pth`` line that runs ``code`` (site executes lines that start with ``import``)."""
    return f"import sys; exec({code!r})\n"


def wanted(scripts_dir: Path) -> dict[str, str]:
    """The two files' contents for the scripts in ``scripts_dir``."""
    return {FIRST: _pth_line(_FIRST_CODE),
            LAST: _pth_line(_LAST_CODE.format(scripts=os.path.realpath(scripts_dir)))}


def main(argv: list[str]) -> int:
    if "--which" in argv:
        print(getattr(_HANDLER_AT_START, "__name__", repr(_HANDLER_AT_START)))
        return 0
    if "--self-interrupt" in argv:
        os.kill(os.getpid(), _signal.SIGINT)
        return 0  # only when nothing caught it
    site = Path(sysconfig.get_paths()["purelib"])
    files = wanted(Path(__file__).resolve().parent)
    stale = [name for name, text in files.items()
             if not (site / name).is_file() or (site / name).read_text() != text]
    if "--check" in argv:
        if stale:
            print(f"_startup_guard.py: {', '.join(stale)} missing or stale in {site}", file=sys.stderr)
        return 1 if stale else 0
    for name in stale:
        (site / name).write_text(files[name])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
