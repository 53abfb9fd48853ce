"""The project's error base: what a user can cause (pure Python, no rclpy).

Every error that a bad input given to the stack raises (a parameter, a file, a scenario, a bag,
a value out of its range, a matrix of the wrong shape) is an :class:`InfanteError`; its message
names the field and the value in one line. The scripts and nodes print exactly those as one
line and exit 2. Anything else that escapes is a bug and keeps its traceback (exit 1): a numpy
broadcast error, a ``LinAlgError``, a ``KeyError`` are never dressed up as "bad input".

The typed errors of each package (``ScenarioError``, ``BagReadError``, ``MeasurementError``...)
derive from it, and from ``ValueError`` (or ``RuntimeError``) as before, so a caller that
catches those still does.
"""

from __future__ import annotations


class InfanteError(Exception):
    """Base of every error a user can cause; the message says what and where, in one line."""


class InputError(InfanteError, ValueError):
    """A value, setting or matrix given to the stack that it cannot take; the message names it.

    Examples
    --------
    >>> issubclass(InputError, ValueError), isinstance(InputError("x"), InfanteError)
    (True, True)
    """


def printable(text, limit: int = 80) -> str:
    r"""``text`` (a string from the wire) as a log line may show it: quoted, control characters escaped, cut.

    A newline, a carriage return, an ANSI escape or a NUL in a field someone else wrote would
    otherwise forge log lines or repaint a terminal; ``repr`` escapes them all. At most ``limit``
    characters of the text are shown.

    Examples
    --------
    >>> printable("mpc")
    "'mpc'"
    >>> printable("gs\n[ERROR] forged\x1b[2J\x00")
    "'gs\\n[ERROR] forged\\x1b[2J\\x00'"
    >>> printable("x" * 100, limit=5)
    "'xxxxx'... (100 characters)"
    """
    text = str(text)
    shown = repr(text[:limit])
    return shown if len(text) <= limit else f"{shown}... ({len(text)} characters)"
