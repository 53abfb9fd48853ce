"""Stamp hygiene and refusal logging shared by every node (pure, no rclpy): no message can silence a node.

A message stamped ahead of the node's clock by more than :data:`MAX_LEAD_S` is refused and
counted; it never becomes "the latest", so the good messages after it are taken. Refusals are
logged through one :class:`TokenBucket` per node: a few at once, then at most one a second
with the count of those left out, whatever the mix of inputs (alternating two bad inputs
cannot flood the log, as it could when each input logged "once per burst").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from infante_core.errors import InputError

#: How far [s] of sim time a stamp may lead the node's clock. /clock and the data it stamps are
#: published together; a node may process a lockstep burst's data before its clock, one command
#: period (0.1 s) at most. A setpoint or odometry sample stamped further ahead is not the stack's.
MAX_LEAD_S = 0.25


class TokenBucket:
    """A rate limit on log lines: ``burst`` at once, then ``rate_per_s`` on average (wall time).

    Parameters
    ----------
    rate_per_s : float
        Lines refilled per second of wall time (> 0).
    burst : int
        Lines allowed at once (>= 1).
    clock : callable
        Seconds, monotonic (``time.monotonic``; a test passes its own).

    Examples
    --------
    >>> t = [0.0]
    >>> bucket = TokenBucket(rate_per_s=1.0, burst=2, clock=lambda: t[0])
    >>> [bucket.allow() for _ in range(4)]
    [(True, 0), (True, 0), (False, 0), (False, 0)]
    >>> t[0] = 1.0
    >>> bucket.allow()  # one line again, and the two left out are counted
    (True, 2)
    """

    def __init__(self, rate_per_s: float = 1.0, burst: int = 5, clock: Callable[[], float] = time.monotonic):
        if not (math.isfinite(rate_per_s) and rate_per_s > 0) or int(burst) < 1:
            raise InputError(f"a token bucket needs rate_per_s > 0 and burst >= 1, got {rate_per_s!r}, {burst!r}")
        self.rate_per_s = float(rate_per_s)
        self.burst = int(burst)
        self._clock = clock
        self._tokens = float(self.burst)
        self._last = clock()
        self._suppressed = 0
        self.suppressed_total = 0

    def allow(self) -> tuple[bool, int]:
        """(whether to log this line, how many lines were left out since the last one logged)."""
        now = self._clock()
        self._tokens = min(float(self.burst), self._tokens + (now - self._last) * self.rate_per_s)
        self._last = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            left_out, self._suppressed = self._suppressed, 0
            return True, left_out
        self._suppressed += 1
        self.suppressed_total += 1
        return False, 0


class RefusalLog:
    """A node's one rate-limited channel for refusal warnings (a :class:`TokenBucket` in front of ``warn``).

    Examples
    --------
    >>> lines, t = [], [0.0]
    >>> log = RefusalLog(lines.append, TokenBucket(1.0, 1, clock=lambda: t[0]))
    >>> log("rejected a"); log("rejected b"); log("rejected a")
    >>> t[0] = 5.0
    >>> log("rejected b")
    >>> lines
    ['rejected a', 'rejected b (2 more refusals not logged)']
    """

    def __init__(self, warn: Callable[[str], object], bucket: TokenBucket | None = None):
        self._warn = warn
        self.bucket = bucket if bucket is not None else TokenBucket()

    def __call__(self, message: str) -> None:
        """Log ``message`` if the bucket allows it (then with the count of the lines left out before it)."""
        allowed, left_out = self.bucket.allow()
        if allowed:
            self._warn(message + (f" ({left_out} more refusals not logged)" if left_out else ""))


class StampGate:
    """Judges stamps against the node's clock and counts refusals.

    Parameters
    ----------
    what : str
        The input's name, for the messages ("odometry", "setpoint", ...).
    max_lead_s : float
        Largest accepted lead of a stamp over the clock [s].

    Examples
    --------
    >>> warnings = []
    >>> gate = StampGate("odometry")
    >>> gate.refuse(2_000_000.0, now=10.0, warn=warnings.append)
    True
    >>> gate.refuse(-1.0, now=10.0, warn=warnings.append)  # before the run began
    True
    >>> gate.refuse(10.1, now=10.0, warn=warnings.append), gate.refused
    (False, 2)
    >>> warnings[0][:56], warnings[1]
    ('rejected odometry stamped 2000000.000 s is 1999990.000 s', 'rejected odometry stamp -1.0 is not a valid sim time')
    """

    def __init__(self, what: str, max_lead_s: float = MAX_LEAD_S):
        self.what = what
        self.max_lead_s = max_lead_s
        self.refused = 0

    def refusal(self, stamp: float, now: float) -> str | None:
        """None for an acceptable stamp [s]; else the reason."""
        if not math.isfinite(stamp) or stamp < 0.0:
            return f"{self.what} stamp {stamp!r} is not a valid sim time"
        if stamp > now + self.max_lead_s:
            return (f"{self.what} stamped {stamp:.3f} s is {stamp - now:.3f} s ahead of the clock "
                    f"({now:.3f} s; at most {self.max_lead_s:g} s)")
        return None

    def refuse(self, stamp: float, now: float, warn: Callable[[str], object]) -> bool:
        """True for a stamp to refuse: counted, and ``warn`` called with the reason (rate-limit ``warn``)."""
        reason = self.refusal(stamp, now)
        if reason is None:
            return False
        self.refused += 1
        warn(f"rejected {reason}")
        return True
