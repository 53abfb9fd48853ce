"""Control-performance metrics from time series (pure numpy, no rclpy).

Depth is positive down [m]; times [s]; fins [rad]. A *step* is every instant where the
commanded depth changes by more than ``min_step_m``; each step is judged on its own segment
(up to the next step or the end), and the run reports the worst step:

- overshoot [%]: largest excursion past the new setpoint, in the step's direction, over ``|step|``,
  anywhere in the segment: a current that pushes the vehicle past the setpoint a minute after
  the step counts as overshoot too;
- first-peak overshoot [%]: the same over the first overshoot lobe only (from the step until the
  depth, having passed the setpoint, comes back to it; the whole segment if it never does): the
  step response's own overshoot, what a wander later in the segment does not change;
- wander [m]: the largest ``|error|`` after the depth first comes within the settling band: what the
  disturbances (a current, noise) do to a settled vehicle, not the step response;
- rise time [s]: from 10% to 90% of the step;
- settling time [s]: from the step until the error stays within ``band`` (2%) of ``|step|``;
  NaN if it never settles within the segment;
- steady-state error [m]: mean ``|error|`` over the last ``steady_window_s`` of the segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from infante_sim.turning import fit_circle


def hold(t_query: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Zero-order hold of ``values`` (sampled at ``t``) at ``t_query``; before the first sample, the first value."""
    if len(t) == 0:
        return np.full(len(t_query), np.nan)
    index = np.searchsorted(t, t_query, side="right") - 1
    return values[np.clip(index, 0, len(t) - 1)]


@dataclass(frozen=True)
class StepMetrics:
    """Response metrics of one depth step (times [s], depths [m], overshoot [%])."""

    time_s: float
    from_m: float
    to_m: float
    overshoot_pct: float
    rise_time_s: float
    settling_time_s: float
    steady_state_error_m: float
    first_peak_overshoot_pct: float = math.nan
    wander_m: float = math.nan


def step_metrics(t: np.ndarray, depth: np.ndarray, t_ref: np.ndarray, depth_ref: np.ndarray, band: float = 0.02,
                 min_step_m: float = 0.5, steady_window_s: float = 10.0,
                 min_segment_s: float = 20.0) -> list[StepMetrics]:
    """Metrics of every setpoint step (see the module docstring).

    A step whose segment (to the next step or the end of the run) is shorter than
    ``min_segment_s`` is not judged: there is no response to judge yet.
    """
    ref = hold(t, t_ref, depth_ref)
    changes = (np.nonzero(np.abs(np.diff(ref)) > min_step_m)[0] + 1).tolist()  # where the held setpoint jumps
    results = []
    bounds = changes + [len(t)]
    for k, start in enumerate(changes):
        end = bounds[k + 1]
        seg_t, seg_y = t[start:end] - t[start], depth[start:end]
        if seg_t[-1] < min_segment_s:
            continue
        before, after = ref[start - 1], ref[start]
        step = after - before
        direction = math.copysign(1.0, step)
        progress = (seg_y - before) / step
        past = (seg_y - after) * direction  # > 0: beyond the new setpoint
        overshoot = max(0.0, float(np.max(past))) / abs(step) * 100.0
        crossed = np.nonzero(past > 0)[0]
        if len(crossed):
            back = np.nonzero(past[crossed[0]:] <= 0)[0]
            lobe = past[crossed[0]:crossed[0] + back[0]] if len(back) else past[crossed[0]:]
            first_peak = float(np.max(lobe)) / abs(step) * 100.0
        else:
            first_peak = 0.0
        inside_band = np.nonzero(np.abs(seg_y - after) <= band * abs(step))[0]
        wander = float(np.max(np.abs(seg_y[inside_band[0]:] - after))) if len(inside_band) else math.nan
        above10 = np.nonzero(progress >= 0.1)[0]
        above90 = np.nonzero(progress >= 0.9)[0]
        rise = float(seg_t[above90[0]] - seg_t[above10[0]]) if len(above10) and len(above90) else math.nan
        outside = np.nonzero(np.abs(seg_y - after) > band * abs(step))[0]
        if len(outside) == 0:
            settle = 0.0
        elif outside[-1] == len(seg_y) - 1:
            settle = math.nan
        else:
            settle = float(seg_t[outside[-1] + 1])
        window = seg_t >= seg_t[-1] - steady_window_s
        sse = float(np.mean(np.abs(seg_y[window] - after)))
        results.append(StepMetrics(float(t[start]), float(before), float(after), overshoot, rise, settle, sse,
                                   first_peak, wander))
    return results


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else math.nan


def _worst(values: list[float]) -> float:
    """The largest value; NaN (never settled) counts as the worst."""
    if not values:
        return math.nan
    return math.nan if any(math.isnan(v) for v in values) else max(values)


def run_metrics(odometry: dict, setpoint: dict, actuators: dict, command: dict, fin_limit: float,
                settle_band: float = 0.02, path_length_m: float | None = None, leg_settle_s: float = 30.0) -> dict:
    """All metrics of one run, snake case with units in the names.

    Parameters
    ----------
    odometry : dict with arrays t, z, theta (at least)
    setpoint : dict with arrays t, depth_m (and cross_track_error_m)
    actuators : dict with arrays t, bow, stern, rudder (actual positions)
    command : dict with arrays t, bow, stern, rudder (commanded)
    fin_limit : float
        Deflection limit [rad]; "in saturation" means within 1% of it.
    path_length_m : float, optional
        Length of the path (one lap of a circle) [m]: the cross-track error once the vehicle has
        travelled that far along it (setpoint ``along_track_m``) gives ``cross_track_rms_steady_m``
        and ``cross_track_max_steady_m`` (None, null in JSON, when the run is shorter).
    leg_settle_s : float
        On waypoint legs (setpoint ``path_leg``), the time after each leg starts that the leg
        figures leave out [s] (see :func:`leg_metrics`).
    """
    t, z = odometry["t"], odometry["z"]
    out: dict[str, float | int | list] = {"duration_s": float(t[-1] - t[0]) if len(t) else 0.0}
    if len(setpoint.get("t", [])) and len(t):
        ref = hold(t, setpoint["t"], setpoint["depth_m"])
        err = np.abs(z - ref)
        out["depth_iae_m_s"] = float(np.sum(0.5 * (err[1:] + err[:-1]) * np.diff(t)))
        out["depth_error_max_m"] = float(np.max(err))
        steps = step_metrics(t, z, setpoint["t"], setpoint["depth_m"], band=settle_band)
        out["depth_steps"] = len(steps)
        out["depth_overshoot_pct"] = max((s.overshoot_pct for s in steps), default=0.0)
        out["depth_overshoot_m"] = max((s.overshoot_pct / 100 * abs(s.to_m - s.from_m) for s in steps), default=0.0)
        out["depth_overshoot_first_peak_pct"] = max((s.first_peak_overshoot_pct for s in steps), default=0.0)
        out["depth_wander_m"] = _worst([s.wander_m for s in steps]) if steps else 0.0
        out["rise_time_s"] = _worst([s.rise_time_s for s in steps])
        out["settling_time_s"] = _worst([s.settling_time_s for s in steps])
        out["steady_state_error_m"] = max((s.steady_state_error_m for s in steps),
                                          default=float(np.mean(err[t >= t[-1] - 10.0])))
        if "cross_track_error_m" in setpoint and len(setpoint["cross_track_error_m"]):
            out["cross_track_rms_m"] = _rms(setpoint["cross_track_error_m"])
            out["cross_track_max_m"] = float(np.max(np.abs(setpoint["cross_track_error_m"])))
            if path_length_m and "along_track_m" in setpoint:
                steady = np.abs(setpoint["along_track_m"]) >= path_length_m
                e = setpoint["cross_track_error_m"][steady]
                out["cross_track_rms_steady_m"] = _rms(e) if len(e) else math.nan
                out["cross_track_max_steady_m"] = float(np.max(np.abs(e))) if len(e) else math.nan
            if len(np.unique(setpoint.get("path_leg", []))) > 1:
                out.update(leg_metrics(setpoint["t"], setpoint["path_leg"], setpoint["cross_track_error_m"],
                                       leg_settle_s, setpoint.get("yaw_rate_ff_rad_s")))
    if len(t):
        out["pitch_max_abs_rad"] = float(np.max(np.abs(odometry["theta"])))
    # a held rudder (the seed's turning circle): the steady circle's diameter over the second half
    if len(actuators.get("t", [])) > 10 and "x" in odometry and len(t) > 10:
        half = t >= t[0] + 0.5 * (t[-1] - t[0])
        rudder = actuators["rudder"][actuators["t"] >= t[0] + 0.5 * (t[-1] - t[0])]
        if len(rudder) and abs(float(np.mean(rudder))) > 0.01 and float(np.std(rudder)) < 1e-6:
            out["turning_diameter_m"] = 2 * fit_circle(odometry["x"][half], odometry["y"][half])[2]
    for fin in ("bow", "stern", "rudder"):
        if len(actuators.get("t", [])) > 1:
            a_t, a = actuators["t"], actuators[fin]
            out[f"{fin}_rms_rad"] = _rms(a)
            out[f"{fin}_peak_rad"] = float(np.max(np.abs(a)))
            out[f"{fin}_rate_peak_rad_s"] = float(np.max(np.abs(np.diff(a) / np.diff(a_t))))
            saturated = np.abs(a) >= 0.99 * fin_limit
            out[f"{fin}_saturation_time_s"] = float(np.sum(np.diff(a_t)[saturated[:-1]]))
        if len(command.get("t", [])):
            out[f"{fin}_command_peak_rad"] = float(np.max(np.abs(command[fin])))
    return out


def first_lap_length(points_xy) -> float | None:
    """A path's first lap or leg [m].

    A closed polyline's (or a helix's first turn's) length, else its first segment's (a waypoint
    path's first leg).

    >>> first_lap_length([(0, 0), (3, 4), (6, 0)])
    5.0
    >>> round(first_lap_length([(1, 0), (0, 1), (-1, 0), (0, -1), (1, 0), (0, 1)]), 3)
    5.657
    """
    p = np.asarray(points_xy, dtype=float)
    if len(p) < 2:
        return None
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    scale = max(float(np.max(np.linalg.norm(p - p[0], axis=1))), 1e-9)
    back = [i for i in range(2, len(p)) if np.linalg.norm(p[i] - p[0]) <= 1e-6 * scale]
    return float(np.sum(steps[:back[0]])) if back else float(steps[0])


def leg_metrics(t: np.ndarray, leg: np.ndarray, cross_track: np.ndarray, settle_s: float = 30.0,
                yaw_rate_ff: np.ndarray | None = None) -> dict:
    """Waypoint-leg figures from the setpoint series (time [s], leg index, signed cross-track [m]).

    ``cross_track_max_legs_m`` / ``cross_track_rms_legs_m``: over the straight legs' samples
    from ``settle_s`` after each starts (a segment is straight where guidance's yaw-rate
    feed-forward ``yaw_rate_ff`` is zero: not a rounded corner's arc; all of them when not
    given); ``turn_overshoot_max_m``: the furthest the vehicle went past a new segment's line
    after a turn (its cross-track beyond zero on the side away from where it joined; either side
    when it joined on the line); ``legs_flown``.

    >>> m = leg_metrics(np.arange(6.0), np.array([0, 0, 1, 1, 1, 1]), np.array([0, 0, 4.0, 1.0, -0.5, 0.1]), 0.5)
    >>> m["turn_overshoot_max_m"], m["cross_track_max_legs_m"], m["legs_flown"]
    (0.5, 1.0, 2)
    """
    t, leg, e = (np.asarray(a, dtype=float) for a in (t, leg, cross_track))
    straight = np.ones(len(t), bool) if yaw_rate_ff is None else np.asarray(yaw_rate_ff, dtype=float) == 0.0
    settled, overshoots = [], []
    for k in np.unique(leg):
        on = leg == k
        t_leg, e_leg = t[on], e[on]
        if np.mean(straight[on]) > 0.5:
            settled.append(e_leg[t_leg >= t_leg[0] + settle_s])
        if k > leg[0]:
            if abs(e_leg[0]) < 0.5:
                overshoots.append(float(np.max(np.abs(e_leg))))
            else:
                overshoots.append(max(0.0, float(np.max(-np.sign(e_leg[0]) * e_leg))))
    steady = np.concatenate(settled) if settled else np.array([])
    return {"cross_track_max_legs_m": float(np.max(np.abs(steady))) if len(steady) else math.nan,
            "cross_track_rms_legs_m": _rms(steady), "turn_overshoot_max_m": max(overshoots, default=0.0),
            "legs_flown": int(len(np.unique(leg)))}
