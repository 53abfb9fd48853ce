"""One range per physical quantity, used by every parameter, scenario field and input check.

Pure data (no rclpy). A node's parameter descriptor, a scenario's validation and an
autopilot's input check that concern the same quantity take their bounds from here, so a
value one place accepts is never refused by another. Units in the names.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Range(NamedTuple):
    """A closed interval ``[low, high]`` in the unit its name carries."""

    low: float
    high: float

    def contains(self, value: float) -> bool:
        """True for a finite value within the bounds.

        Examples
        --------
        >>> SPEED_MPS.contains(2.0), SPEED_MPS.contains(4.0), SPEED_MPS.contains(float("nan"))
        (True, False, False)
        """
        return math.isfinite(value) and self.low <= value <= self.high


#: Forward speed through the water the plant family is linearized over, and the range of every
#: initial or scheduled speed [m/s].
SPEED_MPS = Range(0.5, 3.0)
#: Forward speed guidance may command: the gain-scheduled bank's design range [m/s].
COMMANDED_SPEED_MPS = Range(1.0, 2.5)
#: The speed a fleet's consensus may ask of a virtual target [m/s]: the formation's speed with its
#: correction stays inside the plant family's speed range; a guidance refuses anything outside it.
FORMATION_SPEED_MPS = SPEED_MPS
#: A physically plausible depth, positive down (the deepest ocean) [m]. The vehicle's own depth
#: rating (``InfanteParameters.depth_rating``) is stricter and is checked where the plant is known.
DEPTH_M = Range(0.0, 11000.0)
#: A compass heading (NED yaw) given as a setting [rad].
HEADING_RAD = Range(-math.pi, math.pi)
#: A start position north or east of the run's origin [m] (a fleet's vehicles start apart).
POSITION_M = Range(-100000.0, 100000.0)
#: A mean ocean current component, horizontal / vertical [m/s].
CURRENT_HORIZONTAL_MPS = Range(-3.0, 3.0)
CURRENT_VERTICAL_MPS = Range(-1.0, 1.0)
