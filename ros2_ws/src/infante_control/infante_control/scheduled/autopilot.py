"""The gain-scheduled autopilot: velocity-form H-infinity loops scheduled on speed.

Depth and heading loops scheduled on forward speed, and the PI surge loop (no rclpy).

Vertical loop: the depth setpoint first passes a reference model (the MPC's depth profile,
:mod:`infante_control.common.depth_reference`, rate ``U sin(DIVE_PITCH_RAD)`` and acceleration
``DIVE_ACCEL_MPS2``), giving z_ref, its rate, and the glide pitch theta_ref = -asin(z_ref' / U)
that flies that rate; measurements [z - z_ref, theta - theta_ref,
q - theta_ref'] (error coordinates: the rate damping does not resist a commanded pitch change)
and integrated errors
[z - z_ref, theta - theta_ref]. The pitch integrator fixes the fin split (no neutral mode): at
every equilibrium the pitch is its reference, so an upset or a saturation cannot leave the hull
pitched with the fins crossed. A long dive (the seed's 200 m) is a steady glide at the pitch
the fins can hold, not a saturated transient with the bow plane on its stop.
Heading loop: measurements [psi - psi_ref, r - r_ff] (error coordinates, so a circle at a
constant turn rate is an equilibrium), error psi - psi_ref. Scheduling variable: the forward
speed through the water (the speed log's; over ground only when there is no reading), clipped to
the bank's range: the fins' authority follows the dynamic pressure, which a current does not change.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
from infante_core.samples import ActuatorSample, OdometrySample

from infante_control.common.autopilot import (
    Command,
    HeadingUnwrapper,
    direct_horizontal,
    validate_measurement,
    validate_setpoint,
)
from infante_control.common.depth_reference import DepthReferenceModel, DepthReferenceSettings
from infante_control.common.surge import SurgeController
from infante_control.scheduled.bank import load_bank
from infante_control.scheduled.velocity_form import VelocityFormLoop
from infante_sim.linearize import horizontal_plane
from infante_sim.params import InfanteParameters

#: Saturation of the depth and pitch loops' integrated errors [m, rad]: it bounds the depth rate the
#: integrators can command in a long manoeuvre (the seed's 200 m dive). The heading loop's integrated
#: error is not saturated: a limit there (0.5 rad until 2026-12) never acted, because a heading error
#: that large saturates the rudder and the anti-windup has already cut the integrator's input (a 20 s
#: rudder held at -0.4 rad and heading steps up to 3 rad flew the same with 0.5 or 5 rad).
DEPTH_ERROR_LIMIT_M = 2.0
PITCH_ERROR_LIMIT_RAD = 0.2
#: Glide pitch of the depth profile's cruise rate [rad] and the profile's acceleration at 2 m/s
#: [m/s^2] (it scales with U^2, the fins' authority).
DIVE_PITCH_RAD = 0.25
DIVE_ACCEL_MPS2 = 0.05
#: Cap on the pitch reference [rad] (above the cruise glide, so the profile's rate is flown).
MAX_PITCH_REFERENCE_RAD = 0.3
#: Time constant of the low-pass on the measured speed that the schedule and the depth profile
#: use [s]: the schedule assumes a slowly varying speed, and the profile's rate limit (U times a
#: constant) would otherwise carry the speed log's noise into the pitch reference and its rate.
SPEED_FILTER_S = 2.0


@functools.lru_cache(maxsize=16)
def steady_turn_rudder_per_yaw_rate(params: InfanteParameters, speeds: tuple[float, ...]) -> tuple[float, ...]:
    """The rudder [rad] per yaw rate [rad/s] of a steady turn at each speed [m/s].

    From the linear horizontal model: sway and yaw at equilibrium, ``A [v; r] + B delta = 0``.
    """
    out = []
    for speed in speeds:
        lm = horizontal_plane(params, speed)
        A, B = lm.A[:2, :2], lm.B[:2, 0]
        r_per_delta = float(-np.linalg.solve(A, B)[1])
        out.append(1.0 / r_per_delta)
    return tuple(out)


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
        # the depth loop measures depth, pitch and pitch rate (the seed's three), and the heave velocity
        # when its bank was designed with it (``measured`` holds w's index, 0)
        self.measures_heave = 0 in v["spec"]["measured"]
        self.vertical = VelocityFormLoop(v["points"], len(v["spec"]["measured"]), 2, None, sample_time_s, lim, rate,
                                         (DEPTH_ERROR_LIMIT_M, PITCH_ERROR_LIMIT_RAD), n_int=2)
        self.heading = VelocityFormLoop(h["points"], 2, 1, None, sample_time_s, lim, rate, math.inf)
        speeds = tuple(float(p["speed"]) for p in h["points"])
        self._turn_speeds = np.array(speeds)
        self._rudder_per_yaw_rate = np.array(steady_turn_rudder_per_yaw_rate(params, speeds))
        self.rudder_ff = 0.0
        self.depth_reference = DepthReferenceModel(DepthReferenceSettings(
            max_rate_per_speed=float(np.sin(DIVE_PITCH_RAD)), max_accel_mps2=DIVE_ACCEL_MPS2,
            max_dive_pitch_rad=MAX_PITCH_REFERENCE_RAD, accel_reference_speed_mps=2.0), sample_time_s)
        self.surge = SurgeController(params.X_uu, params.thrust_min, params.thrust_max, sample_time_s)
        self.unwrap = HeadingUnwrapper()
        self.speed_range = (self.bank["speeds"][0], self.bank["speeds"][-1])
        self.scheduled_speed = initial_speed
        self.filtered_speed: float | None = None
        self.depth_command: float | None = None
        self.pitch_command = 0.0

    def step(self, meas: OdometrySample, setpoint, actuators: ActuatorSample | None = None) -> Command:
        """Fin and thrust command for one sample (raises MeasurementError or SetpointError on a bad input)."""
        start = time.perf_counter()
        validate_measurement(meas)
        validate_setpoint(setpoint, self.params.depth_rating)
        measured = min(max(meas.scheduling_speed_mps, self.speed_range[0]), self.speed_range[1])
        if self.filtered_speed is None:
            self.filtered_speed = measured
        self.filtered_speed += (measured - self.filtered_speed) * min(self.sample_time_s / SPEED_FILTER_S, 1.0)
        speed = self.scheduled_speed = self.filtered_speed
        self.depth_command, _ = self.depth_reference.step(setpoint.depth_m, meas.z, speed)
        pitch_command = self.depth_reference.dive_pitch_rad(speed)
        pitch_rate_command = (pitch_command - self.pitch_command) / self.sample_time_s
        self.pitch_command = pitch_command
        e_z, e_theta = meas.z - self.depth_command, meas.theta - pitch_command
        outputs = (e_z, e_theta, meas.q - pitch_rate_command) + ((meas.w,) if self.measures_heave else ())
        fins, sat_v = self.vertical.step(speed, outputs, (e_z, e_theta))
        psi = self.unwrap.update(meas.psi)
        direct = direct_horizontal(setpoint, self.params)
        if direct is None:
            e_psi = psi - self.unwrap.reference(setpoint.heading_rad)
            # the steady-turn rudder of the yaw-rate feed-forward, moved at most half the fin rate per
            # sample: the loop's integrator then holds only what the model misses (a turn's lag gone)
            target = float(np.interp(speed, self._turn_speeds, self._rudder_per_yaw_rate)) \
                * setpoint.yaw_rate_ff_rad_s
            step = 0.5 * self.params.fin_rate_limit * self.sample_time_s
            self.rudder_ff += min(max(target - self.rudder_ff, -step), step)
            rudder_out, sat_h = self.heading.step(speed, (e_psi, meas.r - setpoint.yaw_rate_ff_rad_s), e_psi,
                                                  (self.rudder_ff,))
            rudder = float(rudder_out[0])
            thrust = self.surge.step(setpoint.surge_speed_mps, meas.scheduling_speed_mps)
        else:  # a path follower flies the rudder and the thrust itself: the scheduled loops keep the planes
            (rudder, thrust), sat_h = direct, False
        elapsed = (time.perf_counter() - start) * 1e6
        return Command(bow=float(fins[0]), stern=float(fins[1]), rudder=rudder, thrust=thrust,
                       mode="tracking", solver_status="n/a", solve_time_us=elapsed, scheduled_speed=speed,
                       active_constraints=int(sat_v) + int(sat_h))
