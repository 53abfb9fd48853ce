"""What every script imports first: a Ctrl-C before it is ready is one line and exit 130, never a traceback.

Importing this module installs a SIGINT handler that writes ``<script>: interrupted while starting``
and ends the process at once (nothing has been made yet); it also takes SIGINT back when the
process inherited it ignored (a background job of a non-interactive shell), which would lose
it. :func:`ready` then hands SIGINT to Python's own handling (a KeyboardInterrupt, which
``_common.exit_with`` turns into one line and exit 130), once the script's own handlers can act.
A script started outside the environment (``make setup`` not run, or ``scripts/env.sh`` not
sourced) is told so in one line, exit 2, instead of a ModuleNotFoundError's traceback. It imports
nothing but the standard library's ``os``, ``signal``, ``sys`` and ``importlib.util``.
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum, frame) -> None:
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "python"
    os.write(2, f"{name}: interrupted while starting; nothing was done\n".encode())
    os._exit(130)


signal.signal(signal.SIGINT, _interrupted_while_starting)


def _environment_missing() -> bool:
    """Whether the stack's packages cannot be imported here (make setup not run, or env.sh not sourced)."""
    import importlib.util

    return importlib.util.find_spec("infante_core") is None


if _environment_missing():  # one line, not a ModuleNotFoundError's traceback from the first import of the stack
    _name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "python"
    os.write(2, f"{_name}: the INFANTE environment is not active here: run `make setup` once, then "
                "`source scripts/env.sh` (or use the Makefile's targets)\n".encode())
    sys.exit(2)


#: After a Ctrl-C, how long a script has to end by its KeyboardInterrupt before it is ended at once [s].
WATCHDOG_S = 10.0
#: When the first Ctrl-C came (time.monotonic()), None before.
interrupted_at: float | None = None


def _end_now() -> None:
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "python"
    os.write(2, f"{name}: interrupted\n".encode())
    os._exit(130)


def ready() -> None:
    """From now on a Ctrl-C is a KeyboardInterrupt, whatever disposition the process inherited.

    Python cannot raise a KeyboardInterrupt everywhere it lands: in a finalizer or a callback it
    is printed ("Exception ignored in ...") and lost, and inside a compiled (numba) call it comes
    out as a SystemError. So the first Ctrl-C also starts a watchdog: a script that has not ended
    :data:`WATCHDOG_S` seconds later is ended at once, one line and exit 130; and a lost
    KeyboardInterrupt is not printed (the watchdog ends the script instead), nor is what another
    thread breaks on after a Ctrl-C (a process pool's manager thread on its cancelled futures). A script that needs
    longer to finish its work after a Ctrl-C (a bag to close) installs its own SIGINT handler.
    """
    import threading
    import time

    def on_sigint(signum, frame) -> None:
        global interrupted_at
        if interrupted_at is None:
            interrupted_at = time.monotonic()
            watchdog = threading.Timer(WATCHDOG_S, _end_now)
            watchdog.daemon = True
            watchdog.start()
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    default_hook = sys.__unraisablehook__

    def unraisable(report) -> None:
        if report.exc_type is not None and issubclass(report.exc_type, KeyboardInterrupt):
            return  # lost where it landed: the watchdog ends the script
        default_hook(report)

    sys.unraisablehook = unraisable
    default_thread_hook = threading.excepthook

    def thread_exception(args) -> None:
        if interrupted_at is not None:
            return  # a thread that broke because of the Ctrl-C (a pool's manager, its futures cancelled)
        default_thread_hook(args)

    threading.excepthook = thread_exception


def exit_at_once(code: list) -> None:
    """From now on a Ctrl-C ends the process at once with ``code[0]`` (the work is done; teardown is all that is left).

    A KeyboardInterrupt that lands while ``sys.exit`` unwinds would otherwise replace its SystemExit,
    and CPython ends a process whose KeyboardInterrupt escaped by killing itself with SIGINT (exit -2).
    The interpreter's finalization then puts SIGINT back to its default action (the signal module's
    own teardown), after which a Ctrl-C would kill the process the same way: so the last act of the
    ``atexit`` handlers (registered here, they run first) is to ignore SIGINT for the few
    milliseconds the process has left.
    """
    import atexit
    def handler(signum, frame) -> None:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001, S110 - a closed stream: nothing to flush
                pass
        value = code[0]
        os._exit(value if isinstance(value, int) else 0 if value is None else 1)

    signal.signal(signal.SIGINT, handler)
    atexit.register(signal.signal, signal.SIGINT, signal.SIG_IGN)
