"""The DVL's four beams over a seabed: their ranges, the altitude and bottom lock (pure core, no rclpy).

A Janus DVL's four beams point down and out at ``beam_angle_rad`` (30 deg) from the unit's axis,
forward, starboard, aft and port (body FRD; the unit mounted looking down). Each beam's slant range
is where its ray from the unit meets the seabed (:class:`infante_sim.seabed.Seabed`), found by
iterating the ray's depth against the seabed's depth under the point it reaches (a fixed point that
converges while the seabed's slope along the beam is below the beam's own, ``cot(30 deg + tilt)``,
which a survey's slopes are). A beam whose range exceeds the unit's (``bottom_lock_range`` over the
beam's cosine) or that points at or above the horizon has no return. The altitude is the mean of
the returning beams' vertical extents; bottom lock needs three beams (a three-beam solution, as the
units give it) and is lost otherwise.
"""

from __future__ import annotations

import math

import numpy as np
from infante_core.frames import body_to_ned

BEAM_ANGLE_RAD = math.radians(30.0)
#: the beams' azimuths about the unit's axis [rad]: forward, starboard, aft, port
BEAM_AZIMUTHS_RAD = (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)
MIN_BEAMS_FOR_LOCK = 3


def beam_directions(angle_rad: float = BEAM_ANGLE_RAD) -> np.ndarray:
    """The four beams' unit vectors, body FRD (4, 3)."""
    s, c = math.sin(angle_rad), math.cos(angle_rad)
    return np.array([[s * math.cos(a), s * math.sin(a), c] for a in BEAM_AZIMUTHS_RAD])


def beam_directions_ned(euler, angle_rad: float = BEAM_ANGLE_RAD) -> np.ndarray:
    """The four beams' unit vectors in NED for a body attitude ``euler`` (phi, theta, psi) [rad] (4, 3)."""
    return np.array([body_to_ned(tuple(euler), tuple(b)) for b in beam_directions(angle_rad)])


def beam_ranges(seabed, position_ned, euler, max_slant_range_m: float, angle_rad: float = BEAM_ANGLE_RAD,
                iterations: int = 30) -> np.ndarray:
    """Each beam's slant range [m] to the seabed from ``position_ned`` with attitude ``euler`` (NaN: no return).

    The four beams iterate together (one interpolation of four points per iteration) until every
    range moves by less than a millimetre.
    """
    p = np.asarray(position_ned, dtype=float)
    d = beam_directions_ned(euler, angle_rad)
    down = d[:, 2]
    looking = down > 1e-3  # at or above the horizon: no seabed ahead of it
    safe = np.where(looking, down, 1.0)
    r = np.maximum((seabed.depth_at(np.full(4, p[0]), np.full(4, p[1])) - p[2]) / safe, 0.0)
    for _ in range(iterations):
        points = p + r[:, None] * d
        new = np.maximum((seabed.depth_at(points[:, 0], points[:, 1]) - p[2]) / safe, 0.0)
        done = bool(np.all(np.abs(new - r) < 1e-3))
        r = new
        if done:
            break
    return np.where(looking & (r > 0.0) & (r <= max_slant_range_m), r, np.nan)


def altitude_and_lock(seabed, position_ned, euler, bottom_lock_range_m: float,
                      angle_rad: float = BEAM_ANGLE_RAD) -> tuple[float, bool, np.ndarray]:
    """(altitude [m] or NaN, bottom lock, the four slant ranges) of the unit at ``position_ned``.

    The altitude: the mean vertical extent (NED) of the beams that return; lock: at least
    :data:`MIN_BEAMS_FOR_LOCK` of them, each within ``bottom_lock_range_m / cos(angle)`` of slant range.
    """
    ranges = beam_ranges(seabed, position_ned, euler, bottom_lock_range_m / math.cos(angle_rad), angle_rad)
    returning = np.isfinite(ranges)
    if not returning.any():
        return math.nan, False, ranges
    vertical = beam_directions_ned(euler, angle_rad)[:, 2]
    altitude = float(np.mean(ranges[returning] * vertical[returning]))
    return altitude, int(returning.sum()) >= MIN_BEAMS_FOR_LOCK, ranges
