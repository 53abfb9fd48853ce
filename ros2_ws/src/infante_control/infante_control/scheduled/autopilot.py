"""The gain-scheduled autopilot: velocity-form H-infinity loops scheduled on speed.

Depth and heading loops scheduled on forward speed, and the PI surge loop (no rclpy).

Vertical loop: the depth setpoint first passes a reference model, a rate limiter at
``U sin(DIVE_PITCH_RAD)`` (the depth rate the vehicle can hold at a moderate pitch), giving
z_cmd; measurements [z - z_cmd, theta, q] and error z - z_cmd. A ramp of z_cmd followed at its
own rate is then an equilibrium of the velocity form, so long dives (the seed's 200 m) are a
steady descent instead of a saturated transient.
Heading loop: measurements [psi - psi_ref, r - r_ff] (error coordinates, so a circle at a
constant turn rate is an equilibrium), error psi - psi_ref. Scheduling variable: the
measured forward speed, clipped to the bank's range.
"""

from __future__ import annotations

import time

import numpy as np

from infante_control.common.autopilot import Command, HeadingUnwrapper, validate_measurement, validate_setpoint
from infante_control.common.surge import SurgeController
from infante_control.scheduled.bank import load_bank
from infante_control.scheduled.velocity_form import VelocityFormLoop
from infante_ros.samples import ActuatorSample, OdometrySample
from infante_sim.params import InfanteParameters

DEPTH_ERROR_LIMIT_M = 2.0
HEADING_ERROR_LIMIT_RAD = 0.5
DIVE_PITCH_RAD = 0.25


class GsAutopilot:
    """The gain-scheduled depth, heading and surge autopilot (see the module docstring)."""

    name = "gs"

    def __init__(self, params: InfanteParameters, bank: dict | None = None, sample_time_s: float = 0.1,
                 initial_speed: float = 2.0):
        self.params = params
        self.bank = bank if bank is not None else load_bank(params=params)
        self.sample_time_s = sample_time_s
        lim, rate = params.fin_limit, params.fin_rate_limit
        v = self.bank["loops"]["vertical"]
        h = self.bank["loops"]["heading"]
        self.vertical = VelocityFormLoop(v["points"], 3, 2, v["spec"]["filter_rad_s"], sample_time_s, lim, rate,
                                         DEPTH_ERROR_LIMIT_M)
        self.heading = VelocityFormLoop(h["points"], 2, 1, h["spec"]["filter_rad_s"], sample_time_s, lim, rate,
                                        HEADING_ERROR_LIMIT_RAD)
        self.surge = SurgeController(params.X_uu, params.thrust_min, params.thrust_max, sample_time_s)
        self.unwrap = HeadingUnwrapper()
        self.speed_range = (self.bank["speeds"][0], self.bank["speeds"][-1])
        self.scheduled_speed = initial_speed
        self.depth_command: float | None = None

    def step(self, meas: OdometrySample, setpoint, actuators: ActuatorSample | None = None) -> Command:
        """Fin and thrust command for one sample (raises MeasurementError or SetpointError on a bad input)."""
        start = time.perf_counter()
        validate_measurement(meas)
        validate_setpoint(setpoint, self.params.depth_rating)
        speed = min(max(meas.u, self.speed_range[0]), self.speed_range[1])
        self.scheduled_speed = speed
        if self.depth_command is None:
            self.depth_command = meas.z
        max_step = max(speed, 0.5) * np.sin(DIVE_PITCH_RAD) * self.sample_time_s
        self.depth_command += min(max(setpoint.depth_m - self.depth_command, -max_step), max_step)
        e_z = meas.z - self.depth_command
        fins, sat_v = self.vertical.step(speed, (e_z, meas.theta, meas.q), e_z)
        psi = self.unwrap.update(meas.psi)
        e_psi = psi - self.unwrap.reference(setpoint.heading_rad)
        rudder, sat_h = self.heading.step(speed, (e_psi, meas.r - setpoint.yaw_rate_ff_rad_s), e_psi)
        thrust = self.surge.step(setpoint.surge_speed_mps, meas.u)
        elapsed = (time.perf_counter() - start) * 1e6
        return Command(bow=float(fins[0]), stern=float(fins[1]), rudder=float(rudder[0]), thrust=thrust,
                       mode="tracking", solver_status="n/a", solve_time_us=elapsed, scheduled_speed=speed,
                       active_constraints=int(sat_v) + int(sat_h))
