"""Statistics of Monte Carlo campaigns (pure): the success fraction's confidence interval.

The campaigns themselves (files, dispersions, runs, the engine) are :mod:`infante_missions.campaign`
and :mod:`infante_missions.campaign_engine`.
"""

from __future__ import annotations

import math

from infante_core.errors import InputError


def wilson_interval(successes: int, runs: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a success fraction (95 % by default); well behaved at 0 and 100 %.

    Wilson, J. Am. Stat. Assoc. 22 (1927). A plain normal interval p +/- z sqrt(p (1 - p) / n)
    collapses to a point when every run succeeds; Wilson's does not.

    >>> [round(v, 4) for v in wilson_interval(200, 200)]
    [0.9812, 1.0]
    >>> [round(v, 4) for v in wilson_interval(188, 200)]
    [0.8981, 0.9653]
    """
    if runs < 1 or not 0 <= successes <= runs:
        raise InputError(f"need 0 <= successes <= runs and runs >= 1, got {successes} of {runs}")
    p = successes / runs
    denom = 1.0 + z * z / runs
    centre = (p + z * z / (2 * runs)) / denom
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / denom
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    return (0.0 if successes == 0 else low), (1.0 if successes == runs else high)  # exact at the ends
