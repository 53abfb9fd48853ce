"""Closed-loop runs on the pure core: simulator + guidance + autopilot, no ROS (no rclpy).

The same loop the ROS stack runs in lockstep, without the middleware: for tuning, fast
tests and Monte Carlo. The autopilot acts every ``autopilot.sample_time_s`` (a multiple of
the simulator step) on the measurement at that instant, and its command is held.
"""

from __future__ import annotations

import math

import numpy as np

from infante_control.guidance.core import Guidance
from infante_missions.metrics import run_metrics
from infante_ros.samples import OdometrySample
from infante_sim.simulator import Simulator


def autopilot_measurement(sim: Simulator) -> OdometrySample:
    """What an autopilot node is given: the navigation sample with the depth sensor's depth."""
    m = sim.measure()
    return m.odometry().with_depth(m.depth)


def run(sim: Simulator, autopilot, guidance: Guidance, duration_s: float) -> dict:
    """Run for ``duration_s`` [s]; returns series dicts and metrics (like a bag would give)."""
    ratio = autopilot.sample_time_s / sim.dt
    every = int(round(ratio))
    if every < 1 or abs(ratio - every) > 1e-9:
        raise ValueError(f"autopilot period {autopilot.sample_time_s} s is not a multiple of the step {sim.dt} s")
    steps = int(round(duration_s / sim.dt))
    odo, sp_rows, cmd_rows, act_rows, status = [], [], [], [], []
    for k in range(steps + 1):
        meas = autopilot_measurement(sim)
        s = sim.state
        odo.append((meas.time, s[0], s[1], s[2], s[3], s[4], s[5], meas.u, meas.v, meas.w,
                    meas.p, meas.q, meas.r))
        act_rows.append((meas.time, s[12], s[13], s[14], s[15]))
        if k % every == 0:
            setpoint = guidance.update(meas.time, meas.x, meas.y)
            command = autopilot.step(meas, setpoint)
            sim.apply_command((command.bow, command.stern, command.rudder, command.thrust))
            sp_rows.append((meas.time, setpoint.depth_m, setpoint.pitch_rad, setpoint.heading_rad,
                            setpoint.surge_speed_mps, setpoint.cross_track_error_m))
            cmd_rows.append((meas.time, command.bow, command.stern, command.rudder, command.thrust))
            status.append((meas.time, command.solve_time_us, command.iterations,
                           command.max_slack if math.isfinite(command.max_slack) else 0.0,
                           1.0 if command.mode != "tracking" else 0.0))
        if k < steps:
            sim.step()
    cols = {"odometry": ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"),
            "setpoint": ("t", "depth_m", "pitch_rad", "heading_rad", "surge_speed_mps", "cross_track_error_m"),
            "command": ("t", "bow", "stern", "rudder", "thrust"),
            "actuators": ("t", "bow", "stern", "rudder", "thrust"),
            "status": ("t", "solve_time_us", "iterations", "max_slack", "fallback")}
    rows = {"odometry": odo, "setpoint": sp_rows, "command": cmd_rows, "actuators": act_rows, "status": status}
    out = {key: {c: np.array([r[i] for r in rows[key]], dtype=float) for i, c in enumerate(names)}
           for key, names in cols.items()}
    out["metrics"] = run_metrics(out["odometry"], out["setpoint"], out["actuators"], out["command"],
                                 sim.params.fin_limit)
    out["metrics"]["max_slack"] = float(np.max(out["status"]["max_slack"])) if status else 0.0
    out["metrics"]["fallback_steps"] = int(np.sum(out["status"]["fallback"])) if status else 0
    return out
