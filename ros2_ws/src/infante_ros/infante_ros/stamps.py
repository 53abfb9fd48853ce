"""Stamp hygiene shared by every node (pure, no rclpy): no single message can silence a node.

A message stamped ahead of the node's clock by more than :data:`MAX_LEAD_S` is refused and
counted; it never becomes "the latest", so the good messages after it are taken. Refusals are
logged once per burst (the first of a run of refusals, then again only after a good message).
"""

from __future__ import annotations

import math
from collections.abc import Callable

#: How far [s] of sim time a stamp may lead the node's clock: /clock and the data it stamps are
#: published together, and a node may process the data before the clock (one lockstep burst, 0.1 s).
MAX_LEAD_S = 1.0


class BurstLog:
    """Says when to log a run of refusals: its first one, and again only after a success.

    Examples
    --------
    >>> log = BurstLog()
    >>> [log.refused(), log.refused(), log.accepted(), log.refused()]
    [True, False, None, True]
    """

    def __init__(self):
        self._in_burst = False

    def refused(self) -> bool:
        """Note a refusal; True when it opens a burst (log it)."""
        first, self._in_burst = not self._in_burst, True
        return first

    def accepted(self) -> None:
        """Note a success: the next refusal opens a new burst."""
        self._in_burst = False


class StampGate:
    """Judges stamps against the node's clock, counts refusals, and logs them once per burst.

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
    >>> gate.refuse(2_000_001.0, now=10.0, warn=warnings.append)  # same burst: counted, logged once
    True
    >>> gate.refuse(10.1, now=10.0, warn=warnings.append), gate.refused
    (False, 2)
    >>> len(warnings), warnings[0][:56]
    (1, 'rejected odometry stamped 2000000.000 s is 1999990.000 s')
    """

    def __init__(self, what: str, max_lead_s: float = MAX_LEAD_S):
        self.what = what
        self.max_lead_s = max_lead_s
        self.refused = 0
        self._burst = BurstLog()

    def refusal(self, stamp: float, now: float) -> str | None:
        """None for an acceptable stamp [s]; else the reason."""
        if not math.isfinite(stamp) or stamp < 0.0:
            return f"{self.what} stamp {stamp!r} is not a valid sim time"
        if stamp > now + self.max_lead_s:
            return (f"{self.what} stamped {stamp:.3f} s is {stamp - now:.3f} s ahead of the clock "
                    f"({now:.3f} s; at most {self.max_lead_s:g} s)")
        return None

    def refuse(self, stamp: float, now: float, warn: Callable[[str], object]) -> bool:
        """True for a stamp to refuse: counted, and ``warn`` called with the reason once per burst."""
        reason = self.refusal(stamp, now)
        if reason is None:
            self._burst.accepted()
            return False
        self.refused += 1
        if self._burst.refused():
            warn(f"rejected {reason} (logged once per burst)")
        return True
