"""Helpers shared by the scripts: domain and discovery defaults, safe output paths."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path

from infante_core.errors import InputError

REPO = Path(__file__).resolve().parent.parent


def configure_ros_environment(domain_id: int | None) -> None:
    """The loopback only by default (infante_ros.discovery.localhost_only); ROS_DOMAIN_ID if given (``--domain-id``).

    A bad ``--domain-id`` or ``ROS_DOMAIN_ID`` (the same range) is one line naming the program, the
    flag and the value, and exit 2.
    """
    from infante_ros.discovery import localhost_only, parse_domain

    localhost_only()  # 127.0.0.1 only, unless the user asked for more
    try:
        if domain_id is not None:
            os.environ["ROS_DOMAIN_ID"] = str(parse_domain(domain_id, "--domain-id"))
        elif os.environ.get("ROS_DOMAIN_ID", "").strip():
            parse_domain(os.environ["ROS_DOMAIN_ID"], "ROS_DOMAIN_ID")
    except InputError as exc:
        print(f"{Path(sys.argv[0]).name}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")


def safe_child(base: Path, name: str) -> Path:
    """``base / name`` for a plain name only: no separators, no '..', nothing outside ``base``."""
    if not _SAFE_NAME.match(name) or ".." in name:
        raise InputError(f"name {name!r} is not a plain file name (letters, digits, '_', '-', '.')")
    path = (base / name).resolve()
    if base.resolve() not in path.parents:
        raise InputError(f"name {name!r} escapes the output directory {base}")
    return path


def output_file_problem(value: str | None, flag: str) -> str:
    """Why ``value`` cannot be written as an output file ("" when it can), checked before any work.

    Refuses an empty name, a directory, a parent that is missing or not a directory, and a
    parent this user cannot write into; the answer names the flag and the value.
    """
    if value is None:
        return ""
    if not value.strip():
        return f"{flag} '': give a file name"
    path = Path(value)
    if path.is_dir():
        return f"{flag} {value}: is a directory; give a file name"
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return f"{flag} {value}: its directory {parent} does not exist"
    if not os.access(parent, os.W_OK):
        return f"{flag} {value}: its directory {parent} is not writable"
    if path.exists() and not os.access(path, os.W_OK):
        return f"{flag} {value}: the file exists and is not writable"
    existed = path.exists()
    try:  # the permission bits are not the whole story (/proc, a read-only mount): open it, as the end will
        with open(path, "a", encoding="utf-8"):
            pass
    except OSError as exc:
        return f"{flag} {value}: cannot be written ({exc.strerror or exc})"
    finally:
        if not existed:
            with contextlib.suppress(OSError):
                path.unlink()
    return ""


def output_dir_problem(value: str | None, flag: str) -> str:
    """Why ``value`` cannot be an output directory ("" when it can): empty, a file, or unwritable."""
    if value is None:
        return ""
    if not value.strip():
        return f"{flag} '': give a directory"
    path = Path(value)
    if path.exists() and not path.is_dir():
        return f"{flag} {value}: is a file, not a directory"
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        return f"{flag} {value}: {probe} is not a writable directory"
    return ""


def _pool_worker_start() -> None:
    """A worker of :func:`process_pool`: a Ctrl-C is its parent's to take, and it dies with its parent."""
    import ctypes
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def process_pool(workers: int):
    """A ``ProcessPoolExecutor`` of ``workers`` whose workers leave the Ctrl-C to the script and die with it.

    Without it, a script ended by a Ctrl-C (or its watchdog) leaves its workers behind, one of them
    blocked for ever writing a result nobody reads. An exception out of its ``with`` block (a
    Ctrl-C) ends the workers at once instead of waiting for the runs under way.
    """
    from concurrent.futures import ProcessPoolExecutor

    class Pool(ProcessPoolExecutor):
        def __exit__(self, exc_type, exc, tb):
            if exc_type is None:
                return super().__exit__(exc_type, exc, tb)
            for worker in list((self._processes or {}).values()):  # a Ctrl-C: do not wait for the runs under way
                worker.terminate()
            self.shutdown(wait=False)
            return False

    return Pool(workers, initializer=_pool_worker_start)


def exit_with(main: Callable[[], int]) -> None:
    """``sys.exit(main())``, with a Ctrl-C that ``main`` does not handle as one line and exit 130, not a traceback.

    SIGINT goes to Python's own handling first (``_early.ready``): until then, a Ctrl-C while the
    script imported was already one line.
    """
    import _early

    _early.ready()
    code: list = [130]
    try:
        try:
            code[0] = main()
        finally:  # a Ctrl-C from here on cannot turn the exit into a KeyboardInterrupt (exit -2)
            _early.exit_at_once(code)
    except KeyboardInterrupt:
        code[0] = 130
        print(f"{Path(sys.argv[0]).name}: interrupted", file=sys.stderr)
    except BrokenPipeError:  # the reader went away (`| head`): quietly, as Python's docs advise for EPIPE
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        code[0] = 1
    except Exception as exc:  # noqa: BLE001 - after a Ctrl-C, what it broke on the way out is the interrupt
        # (inside a numba call it surfaces as a SystemError, inside numpy's import as an ImportError)
        if _early.interrupted_at is None and not isinstance(exc.__context__ or exc.__cause__, KeyboardInterrupt):
            from infante_core.errors import InfanteError

            if isinstance(exc, InfanteError):  # a file or an input the user can mend (from a worker too): one line
                print(f"{Path(sys.argv[0]).name}: {' '.join(str(exc).split())}", file=sys.stderr)
                sys.exit(2)
            raise
        code[0] = 130
        print(f"{Path(sys.argv[0]).name}: interrupted", file=sys.stderr)
    sys.exit(code[0])


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line (``<script>: <what>``) and exit 2, without the usage block."""

    def error(self, message: str):  # noqa: D102 - argparse's
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def number(low: float = -math.inf, high: float = math.inf, integer: bool = False, unit: str = ""):
    """An argparse ``type``: a finite number (a whole one with ``integer``) within [low, high], else one line.

    ``nan``, ``inf`` and a value out of its range are refused before any work, naming the value and the range.
    """
    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {'a whole number' if integer else 'a number'}, "
                                             f"got {text!r}") from None
        if not (math.isfinite(value) and low <= value <= high):
            bounds = f"[{low:g}, {high:g}]{' ' + unit if unit else ''}"
            raise argparse.ArgumentTypeError(f"must be {'a whole number' if integer else 'a finite number'} in "
                                             f"{bounds}, got {text!r}")
        return value

    return parse
