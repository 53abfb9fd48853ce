"""A coarse triangle mesh of the vehicle for viewers: a hull of revolution with its fins (pure).

In ``base_link`` (FLU: x forward, y left, z up; origin at the centre of gravity) [m]. The
fins sit where the model's lever arms put them: the bow planes ``M_db / Z_db`` ahead of the
centre of gravity (1.34 m), the stern planes ``M_ds / Z_ds`` behind it (1.15 m), the rudder
``N_dr / Y_dr`` behind it (2.27 m). The hull's size (4.5 m long, 0.7 m across) is an
illustration: the seed gives the mass and inertias, not the hull's lines.

>>> triangles = vehicle_triangles()
>>> len(triangles) % 3, len(triangles) // 3 > 100
(0, True)
"""

from __future__ import annotations

import math

from infante_sim.params import InfanteParameters, load_parameters

HULL_LENGTH_M = 4.5
HULL_RADIUS_M = 0.35
#: (x [m] along the body, radius as a fraction of the hull's): nose ellipse, cylinder, tail cone.
PROFILE = ((2.0, 0.0), (1.85, 0.55), (1.6, 0.85), (1.2, 1.0), (-1.2, 1.0), (-1.9, 0.7), (-2.5, 0.15))
SIDES = 12


def fin_stations(params: InfanteParameters) -> dict[str, float]:
    """Where the fins act, x in base_link [m], from the model's force and moment coefficients."""
    return {"bow": abs(params.M_db / params.Z_db), "stern": -abs(params.M_ds / params.Z_ds),
            "rudder": -abs(params.N_dr / params.Y_dr)}


def vehicle_triangles(params: InfanteParameters | None = None) -> list[tuple[float, float, float]]:
    """The mesh as a flat list of vertices, three per triangle (a TRIANGLE_LIST marker's points) [m]."""
    params = params or load_parameters()
    out: list[tuple[float, float, float]] = []
    rings = []
    for x, fraction in PROFILE:
        r = HULL_RADIUS_M * fraction
        rings.append([(x, r * math.cos(2 * math.pi * k / SIDES), r * math.sin(2 * math.pi * k / SIDES))
                      for k in range(SIDES)])
    for a, b in zip(rings[:-1], rings[1:]):
        for k in range(SIDES):
            k1 = (k + 1) % SIDES
            out += [a[k], b[k], b[k1], a[k], b[k1], a[k1]]
    tail = (PROFILE[-1][0] - 0.05, 0.0, 0.0)
    for k in range(SIDES):
        out += [rings[-1][k], tail, rings[-1][(k + 1) % SIDES]]
    stations = fin_stations(params)
    span, chord = 0.35, 0.25
    for name in ("bow", "stern"):  # horizontal planes, both sides
        x = stations[name]
        r = HULL_RADIUS_M * _radius_fraction(x)
        for side in (1.0, -1.0):
            out += _quad((x + chord / 2, side * r, 0.0), (x - chord / 2, side * r, 0.0),
                         (x - chord / 2, side * (r + span), 0.0), (x + chord / 2, side * (r + span), 0.0))
    x = stations["rudder"]
    r = HULL_RADIUS_M * _radius_fraction(x)
    for side in (1.0, -1.0):  # the rudder above and below
        out += _quad((x + chord / 2, 0.0, side * r), (x - chord / 2, 0.0, side * r),
                     (x - chord / 2, 0.0, side * (r + span)), (x + chord / 2, 0.0, side * (r + span)))
    return out


def _radius_fraction(x: float) -> float:
    """The hull's radius fraction at ``x`` [m] (linear between the profile's stations)."""
    for (x0, f0), (x1, f1) in zip(PROFILE[:-1], PROFILE[1:]):
        if x1 <= x <= x0:
            return f0 + (f1 - f0) * (x0 - x) / (x0 - x1)
    return PROFILE[-1][1]


def _quad(a, b, c, d) -> list[tuple[float, float, float]]:
    """Two triangles of the quad a-b-c-d, and the same two facing the other way (a fin seen from both sides)."""
    return [a, b, c, a, c, d, a, c, b, a, d, c]
