"""Sample-instant bookkeeping shared by the controller nodes (pure, no rclpy).

Controllers run in sim time at a sample period T: a step happens for the first odometry
sample whose stamp reaches the next multiple of T. In lockstep the simulator waits for the
command stamped with that instant, which makes whole runs deterministic.
"""

from __future__ import annotations

import math

from infante_core.errors import InputError


class SampleClock:
    """Decides which measurement times are control instants.

    Parameters
    ----------
    period : float
        Control period T [s] (> 0).
    """

    def __init__(self, period: float):
        if not (math.isfinite(period) and period > 0):
            raise InputError(f"control period must be > 0 s, got {period!r}")
        self.period = float(period)
        self.next_instant = 0.0
        self.last_time: float | None = None

    def is_due(self, time: float) -> bool:
        """True when ``time`` [s] reaches the next instant; then schedules the one after.

        Out-of-order or repeated times (``time`` <= the last one seen) are never due.

        Examples
        --------
        >>> clock = SampleClock(0.1)
        >>> [clock.is_due(t) for t in (0.0, 0.05, 0.1, 0.1, 0.25, 0.3)]
        [True, False, True, False, True, True]
        """
        if not math.isfinite(time) or (self.last_time is not None and time <= self.last_time):
            return False
        self.last_time = time
        if time + 1e-9 < self.next_instant:
            return False
        k = math.floor(time / self.period + 1e-9)
        self.next_instant = (k + 1) * self.period
        return True
