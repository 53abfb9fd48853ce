"""Closed-loop runs on the pure core: simulator + guidance + autopilot, no ROS (no rclpy).

The same loop the ROS stack runs in lockstep, without the middleware: for tuning, fast
tests and Monte Carlo. The autopilot acts every ``autopilot.sample_time_s`` (a multiple of
the simulator step) on the measurement at that instant, and its command is held.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from infante_control.guidance.core import Guidance
from infante_missions.metrics import first_lap_length, run_metrics
from infante_ros.frames import wrap_angle
from infante_ros.samples import ActuatorSample, OdometrySample
from infante_sim.simulator import Simulator


def autopilot_measurement(sim: Simulator) -> OdometrySample:
    """What an autopilot node is given: navigation, the depth sensor's depth, the speed log's speed.

    The speed is the forward speed through the water (the schedule's variable). The yaw is
    wrapped to (-pi, pi], as a node gets it through the odometry's quaternion (the
    simulator's own yaw keeps counting the laps of a circle).
    """
    m = sim.measure()
    sample = m.odometry().with_depth(m.depth).with_water_speed(m.nu_water[0])
    return dataclasses.replace(sample, psi=wrap_angle(sample.psi))


@dataclasses.dataclass(frozen=True)
class FinUpset:
    """A foreign command on one fin: ``fin`` held at ``value_rad`` from ``start_s`` for ``duration_s``.

    While it lasts it overrides the autopilot's command to that fin at every simulator step (as
    a second publisher at the simulator's rate would); the other fins stay the autopilot's.
    """

    fin: str  # "bow" | "stern" | "rudder"
    value_rad: float
    start_s: float
    duration_s: float

    def active(self, t: float) -> bool:
        """True while the upset holds the fin at sim time ``t`` [s]."""
        return self.start_s <= t < self.start_s + self.duration_s


_FIN_INDEX = {"bow": 0, "stern": 1, "rudder": 2}


def run(sim: Simulator, autopilot, guidance: Guidance, duration_s: float, upset: FinUpset | None = None) -> dict:
    """Run for ``duration_s`` [s]; returns series dicts and metrics (like a bag would give).

    The autopilot is given the measured fin positions (``actuators``) with every measurement, as
    the nodes are; ``upset`` overrides one fin for a while (see :class:`FinUpset`).
    """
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
            setpoint = guidance.update(meas.time, meas.x, meas.y, math.atan2(meas.v, meas.u))  # crab over ground
            command = autopilot.step(meas, setpoint, ActuatorSample(meas.time, s[12], s[13], s[14], s[15], "sim"))
            sim.apply_command((command.bow, command.stern, command.rudder, command.thrust))
            sp_rows.append((meas.time, setpoint.depth_m, setpoint.pitch_rad, setpoint.heading_rad,
                            setpoint.surge_speed_mps, setpoint.cross_track_error_m, setpoint.along_track_m,
                            setpoint.los_target_north_m, setpoint.los_target_east_m, setpoint.path_leg,
                            setpoint.yaw_rate_ff_rad_s))
            cmd_rows.append((meas.time, command.bow, command.stern, command.rudder, command.thrust))
            status.append((meas.time, command.solve_time_us, command.iterations,
                           command.max_slack if math.isfinite(command.max_slack) else 0.0,
                           1.0 if command.mode != "tracking" else 0.0))
        if upset is not None and upset.active(meas.time):
            foreign = list(sim.command)
            foreign[_FIN_INDEX[upset.fin]] = upset.value_rad
            sim.apply_command(foreign)  # after it, the foreign command holds until the autopilot's next
        if k < steps:
            sim.step()
    cols = {"odometry": ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"),
            "setpoint": ("t", "depth_m", "pitch_rad", "heading_rad", "surge_speed_mps", "cross_track_error_m",
                         "along_track_m", "los_target_north_m", "los_target_east_m", "path_leg", "yaw_rate_ff_rad_s"),
            "command": ("t", "bow", "stern", "rudder", "thrust"),
            "actuators": ("t", "bow", "stern", "rudder", "thrust"),
            "status": ("t", "solve_time_us", "iterations", "max_slack", "fallback")}
    rows = {"odometry": odo, "setpoint": sp_rows, "command": cmd_rows, "actuators": act_rows, "status": status}
    out = {key: {c: np.array([r[i] for r in rows[key]], dtype=float) for i, c in enumerate(names)}
           for key, names in cols.items()}
    path = guidance.path
    out["metrics"] = run_metrics(out["odometry"], out["setpoint"], out["actuators"], out["command"],
                                 sim.params.fin_limit,
                                 path_length_m=first_lap_length([p[:2] for p in guidance.path_points()])
                                 if path is not None else None)
    out["metrics"]["max_slack"] = float(np.max(out["status"]["max_slack"])) if status else 0.0
    out["metrics"]["fallback_steps"] = int(np.sum(out["status"]["fallback"])) if status else 0
    return out
