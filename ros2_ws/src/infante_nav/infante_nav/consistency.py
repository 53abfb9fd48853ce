"""How good and how honest a navigation run was: drift, errors, NEES against its chi-square band (no rclpy).

NEES (normalized estimation error squared) e' P^-1 e over the n = 7 navigation states is
chi-square with n degrees of freedom when the filter is consistent; one run's 95 % band is
[chi2.ppf(0.025, n), chi2.ppf(0.975, n)] (Bar-Shalom, Li and Kirubarajan 2001, ch. 5).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2

from infante_nav.ekf import NAV_STATES


def nees_band(dof: int = len(NAV_STATES), probability: float = 0.95) -> tuple[float, float]:
    """The two-sided chi-square band of one sample's NEES.

    >>> [round(v, 2) for v in nees_band(7)]
    [1.69, 16.01]
    """
    tail = (1.0 - probability) / 2.0
    return float(chi2.ppf(tail, dof)), float(chi2.ppf(1.0 - tail, dof))


def distance_travelled(north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """The horizontal distance travelled up to each sample [m]."""
    steps = np.hypot(np.diff(north), np.diff(east))
    return np.concatenate([[0.0], np.cumsum(steps)])


def navigation_metrics(truth: dict, estimate: dict, min_distance_m: float = 100.0, fix_settle_s: float = 5.0) -> dict:
    """The navigation figures of one run.

    ``truth`` and ``estimate``: series with ``t, x, y, z, psi`` (NED [m], [rad]) at the same
    instants; ``estimate`` also ``nees`` and ``sigma_x, sigma_y`` [m]. Returns:

    - ``drift_final_pct``: what dead reckoning added to the horizontal error by the end (the error
      less the start's, as a vector), as % of the distance travelled;
    - ``drift_max_pct``: the largest such drift / distance so far, once ``min_distance_m`` is travelled;
    - ``horizontal_error_final_m``: the error at the end, the start's included;
    - ``depth_error_rms_m``, ``heading_error_rms_deg``, ``horizontal_error_max_m``;
    - ``nees_in_band_fraction`` (95 % band, 7 dof), ``nees_mean``;
    - ``outside_3sigma_fraction``: the share of samples with a horizontal axis outside its 3 sigma;
    - with ``gnss_fixes_fused`` in ``estimate`` (the running count): ``gnss_first_fix_s`` and
      ``horizontal_error_after_fix_m``, the error ``fix_settle_s`` after the first fix (NaN without one).
    """
    north, east = np.asarray(truth["x"]), np.asarray(truth["y"])
    ex = np.asarray(estimate["x"]) - north
    ey = np.asarray(estimate["y"]) - east
    horizontal = np.hypot(ex, ey)
    drift = np.hypot(ex - ex[0], ey - ey[0])
    travelled = distance_travelled(north, east)
    far = travelled >= min_distance_m
    heading_error = np.angle(np.exp(1j * (np.asarray(estimate["psi"]) - np.asarray(truth["psi"]))))
    low, high = nees_band()
    nees = np.asarray(estimate["nees"])
    outside = ((np.abs(ex) > 3.0 * np.asarray(estimate["sigma_x"]))
               | (np.abs(ey) > 3.0 * np.asarray(estimate["sigma_y"])))
    total = float(travelled[-1]) if len(travelled) else 0.0
    first_fix = after_fix = math.nan
    fixes = np.asarray(estimate.get("gnss_fixes_fused", []))
    if len(fixes) and fixes[-1] > 0:
        t = np.asarray(estimate["t"])
        first_fix = float(t[np.argmax(fixes > 0)])
        later = t >= first_fix + fix_settle_s
        after_fix = float(horizontal[np.argmax(later)]) if later.any() else math.nan
    return {
        "gnss_first_fix_s": first_fix,
        "horizontal_error_after_fix_m": after_fix,
        "distance_travelled_m": total,
        "drift_final_pct": 100.0 * float(drift[-1]) / total if total > 0 else math.nan,
        "drift_max_pct": 100.0 * float(np.max(drift[far] / travelled[far])) if far.any() else math.nan,
        "horizontal_error_final_m": float(horizontal[-1]),
        "horizontal_error_max_m": float(np.max(horizontal)),
        "depth_error_rms_m": float(np.sqrt(np.mean((np.asarray(estimate["z"]) - np.asarray(truth["z"])) ** 2))),
        "heading_error_rms_deg": math.degrees(float(np.sqrt(np.mean(heading_error ** 2)))),
        "nees_in_band_fraction": float(np.mean((nees >= low) & (nees <= high))),
        "nees_mean": float(np.mean(nees)),
        "outside_3sigma_fraction": float(np.mean(outside)),
    }


def straight_leg_drift(segments, leg_index: np.ndarray, truth: dict, estimate: dict,
                       min_length_m: float = 100.0) -> list[dict]:
    """The dead-reckoning drift on each straight leg flown without a position fix (no rclpy, no guidance).

    ``segments`` the path's (``("line", n0, e0, n1, e1)``, ``("arc", ...)``), ``leg_index`` the leg the
    guidance was on at each sample; ``truth`` and ``estimate`` series ``x, y`` [m] (NED) at the same
    instants, ``estimate`` also ``gnss_fixes_fused`` (the running count). A leg counts from its first
    sample to the last whose true position is not yet past the line's end (the survey ends where its
    last line does); it is a dead-reckoned leg when no fix was fused over it. Its drift is the growth of
    the horizontal error over the leg, as a vector (what the leg added, not what it inherited), over
    the distance travelled on it. Legs shorter than ``min_length_m`` flown are left out.

    Returns per leg: ``leg``, ``distance_m``, ``drift_m``, ``drift_pct``, ``along_pct`` and
    ``cross_pct`` (the drift's components along and across the line, signed: + ahead, + right).
    """
    leg_index = np.asarray(leg_index).astype(int)
    ex = np.asarray(estimate["x"]) - np.asarray(truth["x"])
    ey = np.asarray(estimate["y"]) - np.asarray(truth["y"])
    fixes = np.asarray(estimate["gnss_fixes_fused"])
    north, east = np.asarray(truth["x"]), np.asarray(truth["y"])
    out = []
    for leg, segment in enumerate(segments):
        if segment[0] != "line":
            continue
        n0, e0, n1, e1 = (float(v) for v in segment[1:5])
        length = math.hypot(n1 - n0, e1 - e0)
        un, ue = (n1 - n0) / length, (e1 - e0) / length
        on = np.nonzero(leg_index == leg)[0]
        if len(on) < 2:
            continue
        along = (north[on] - n0) * un + (east[on] - e0) * ue
        on = on[along <= length]
        if len(on) < 2:
            continue
        a, b = int(on[0]), int(on[-1])
        if fixes[b] != fixes[a]:
            continue
        steps = np.hypot(np.diff(north[a:b + 1]), np.diff(east[a:b + 1]))
        distance = float(np.sum(steps))
        if distance < min_length_m:
            continue
        dn, de = float(ex[b] - ex[a]), float(ey[b] - ey[a])
        out.append({"leg": leg, "distance_m": distance, "drift_m": math.hypot(dn, de),
                    "drift_pct": 100.0 * math.hypot(dn, de) / distance,
                    "along_pct": 100.0 * (dn * un + de * ue) / distance,
                    "cross_pct": 100.0 * (-dn * ue + de * un) / distance})
    return out


def cep(values) -> tuple[float, float]:
    """CEP50 and CEP95 of radial errors: their 50th and 95th percentiles (linear interpolation).

    >>> cep([1.0, 2.0, 3.0, 4.0, 5.0])
    (3.0, 4.8)
    """
    v = np.asarray(values, dtype=float)
    return float(np.percentile(v, 50)), float(np.percentile(v, 95))


def averaged_nees_band(runs: int, dof: int = len(NAV_STATES), probability: float = 0.95) -> tuple[float, float]:
    """Bar-Shalom's band of the NEES averaged over ``runs`` Monte Carlo runs at one instant.

    N times the average is chi-square with N n degrees of freedom when the filter is consistent.

    >>> [round(v, 2) for v in averaged_nees_band(40)]
    [5.89, 8.21]
    """
    tail = (1.0 - probability) / 2.0
    return float(chi2.ppf(tail, runs * dof)) / runs, float(chi2.ppf(1.0 - tail, runs * dof)) / runs
