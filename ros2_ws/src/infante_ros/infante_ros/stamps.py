"""Stamp hygiene shared by every node (pure, no rclpy): no single message can silence a node.

A message stamped ahead of the node's clock by more than :data:`MAX_LEAD_S` is refused and
counted; it never becomes "the latest", so the good messages after it are taken. Refusals are
logged once per burst (the first of a run of refusals, then again only after a good message).
"""

from __future__ import annotations

import math

#: How far [s] of sim time a stamp may lead the node's clock: /clock and the data it stamps are
#: published together, and a node may process the data before the clock (one lockstep burst, 0.1 s).
MAX_LEAD_S = 1.0


class StampGate:
    """Judges stamps against the node's clock, counts refusals, and says when to log.

    Parameters
    ----------
    what : str
        The input's name, for the messages ("odometry", "setpoint", ...).
    max_lead_s : float
        Largest accepted lead of a stamp over the clock [s].

    Examples
    --------
    >>> gate = StampGate("odometry")
    >>> gate.refusal(2_000_000.0, now=10.0)
    'odometry stamped 2000000.000 s is 1999990.000 s ahead of the clock (10.000 s; at most 1 s)'
    >>> gate.refused, gate.should_log()
    (1, True)
    >>> gate.refusal(2_000_001.0, now=10.0) is not None, gate.should_log()  # same burst: logged once
    (True, False)
    >>> gate.refusal(10.1, now=10.0) is None  # a good one ends the burst
    True
    """

    def __init__(self, what: str, max_lead_s: float = MAX_LEAD_S):
        self.what = what
        self.max_lead_s = max_lead_s
        self.refused = 0
        self._in_burst = False
        self._logged_burst = False

    def refusal(self, stamp: float, now: float) -> str | None:
        """None for an acceptable stamp [s]; else the reason (and the refusal is counted)."""
        if not math.isfinite(stamp) or stamp < 0.0:
            reason = f"{self.what} stamp {stamp!r} is not a valid sim time"
        elif stamp > now + self.max_lead_s:
            reason = (f"{self.what} stamped {stamp:.3f} s is {stamp - now:.3f} s ahead of the clock "
                      f"({now:.3f} s; at most {self.max_lead_s:g} s)")
        else:
            self._in_burst = self._logged_burst = False
            return None
        self.refused += 1
        self._in_burst = True
        return reason

    def should_log(self) -> bool:
        """True once per burst of refusals (call after a refusal)."""
        if self._in_burst and not self._logged_burst:
            self._logged_burst = True
            return True
        return False
