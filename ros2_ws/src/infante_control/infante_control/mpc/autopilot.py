"""The MPC autopilot: depth/pitch MPC, heading MPC and surge loop, on speed-following models.

Depth and pitch MPC on bow and stern planes, heading MPC on the rudder, PI surge loop on
thrust; the models follow the forward speed (no rclpy).

Vertical loop: states [w, q, z, theta] (deviations from trim at the scheduled speed),
inputs [delta_b, delta_s], measured [z, theta, q] (INFANTE does not measure heave velocity),
controlled [z, theta, q] with references [depth, pitch, 0], soft bounds on theta and q, and
a disturbance in heave and pitch acceleration estimated for offset-free tracking.
Heading loop: states [v, r, psi], input delta_r, measured [psi, r], controlled [psi, r]
with references [psi_ref, yaw-rate feed-forward], soft bound on r, yaw-acceleration
disturbance. The scheduled speed is the forward speed through the water (the speed log's; see
:attr:`~infante_core.samples.OdometrySample.scheduling_speed_mps`) snapped to a 0.05 m/s grid;
the models are re-linearized from the plant family when it moves to another grid point.

Depth reference (preset ``reference``, the ``tuned`` one has it, ``seed`` does not): the depth
setpoint passes a rate- and acceleration-limited profile with a dive-pitch feed-forward
(``depth_reference``); the MPC tracks the profile with its rate as preview. This keeps the plan
off its constraints in an ordinary depth change, so each warm-started QP takes a few ADMM
iterations instead of hundreds.

Reference governor: the depth reference the MPC sees is at most ``MAX_DEPTH_ERROR_M`` from
the measured depth. A soft constraint holds only while its exact-penalty weight exceeds the
constraint's multiplier, which grows with the tracking error; bounding the error keeps the
pitch bound effective in large manoeuvres (a 30 m or a 200 m depth change) without making
the QP stiffer.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from infante_core.errors import InputError
from infante_core.samples import ActuatorSample, OdometrySample

from infante_control.common.autopilot import (
    SPEED_GRID_STEP,
    Command,
    HeadingUnwrapper,
    PlantFamily,
    direct_horizontal,
    validate_measurement,
    validate_setpoint,
)
from infante_control.common.depth_reference import DepthReferenceModel, DepthReferenceSettings
from infante_control.common.surge import SurgeController
from infante_control.mpc.linear_mpc import LinearMpc, MpcResult
from infante_control.mpc.settings import MpcSettings, PlantModel, from_mapping
from infante_sim.params import InfanteParameters
from infante_sim.simulator import SAFE_COMMAND
from infante_sim.yaml_io import load_yaml

PRESETS_FILE = Path(__file__).resolve().parents[2] / "config" / "mpc_presets.yaml"
MAX_DEPTH_ERROR_M = 4.0


@dataclasses.dataclass(frozen=True)
class MpcPreset:
    """A named MPC configuration: vertical and heading settings, and an optional depth reference."""

    name: str
    description: str
    vertical: MpcSettings
    heading: MpcSettings
    reference: DepthReferenceSettings | None = None  # None: the raw setpoint (and the governor)


def preset_names(path: str | Path | None = None) -> list[str]:
    """The presets a presets file defines (default: the package's ``config/mpc_presets.yaml``)."""
    return sorted(_presets_document(path))


def _presets_document(path: str | Path | None) -> dict:
    path = Path(path) if path else _presets_file()
    document = load_yaml(path.read_text(encoding="utf-8"))
    if not isinstance(document, dict):
        raise InputError(f"{path}: expected a mapping of preset names, got {type(document).__name__}")
    return document


#: The keys of a preset's entry in the presets file.
PRESET_KEYS = ("description", "vertical", "heading", "reference")


def load_preset(name: str = "tuned", path: str | Path | None = None) -> MpcPreset:
    """A preset from ``config/mpc_presets.yaml``; raises InputError naming a bad, unknown or missing field."""
    document = _presets_document(path)
    if not isinstance(name, str) or name not in document:
        raise InputError(f"MPC preset must be one of {sorted(document)}, got {name!r}")
    entry = document[name]
    where = f"MPC preset '{name}'"
    if not isinstance(entry, dict):
        raise InputError(f"{where} must be a mapping of {', '.join(PRESET_KEYS)}, got {entry!r}")
    unknown = sorted(set(entry) - set(PRESET_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key(s) {unknown} (known: {', '.join(PRESET_KEYS)})")
    for key in ("vertical", "heading"):
        if key not in entry:
            raise InputError(f"{where}: missing key '{key}'")
    vertical = from_mapping(MpcSettings, entry["vertical"], f"{where}.vertical")
    heading = from_mapping(MpcSettings, entry["heading"], f"{where}.heading")
    raw_reference = entry.get("reference")
    reference = (None if raw_reference is None
                 else from_mapping(DepthReferenceSettings, raw_reference, f"{where}.reference"))
    return MpcPreset(name, str(entry.get("description", "")), vertical, heading, reference)


def _presets_file() -> Path:
    if PRESETS_FILE.is_file():
        return PRESETS_FILE
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("infante_control")) / "config" / "mpc_presets.yaml"


# measured/controlled/soft output maps
_C_VERT_MEAS = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [0, 1, 0, 0]], dtype=float)  # z, theta, q
_C_VERT_SOFT = np.array([[0, 0, 0, 1], [0, 1, 0, 0]], dtype=float)  # theta, q
_BD_VERT = np.array([[1, 0], [0, 1], [0, 0], [0, 0]], dtype=float)  # heave, pitch acceleration
_C_HEAD_MEAS = np.array([[0, 0, 1], [0, 1, 0]], dtype=float)  # psi, r
_C_HEAD_SOFT = np.array([[0, 1, 0]], dtype=float)  # r
_BD_HEAD = np.array([[0], [1], [0]], dtype=float)  # yaw acceleration


#: The status mode of each LinearMpc fallback ("safe" is handled on its own).
#: The heading MPC's part of a step whose rudder the setpoint gives (a path follower's): nothing solved.
_HEADING_LEFT_TO_GUIDANCE = MpcResult(u=np.zeros(1), status="solved", solved=True, iterations=0, solve_time_us=0.0,
                                      max_slack=0.0, active_constraints=0)

_MODE_OF_FALLBACK = {"": "tracking", "shifted_plan": "hold_plan", "hold": "hold_plan", "reinitialized": "reinitialized"}


class MpcAutopilot:
    """Parameters: plant parameters, a preset; ``initial_speed`` [m/s] picks the first model."""

    name = "mpc"

    def __init__(self, params: InfanteParameters, preset: MpcPreset, initial_speed: float = 2.0):
        self.params = params
        self.preset = preset
        self.family = PlantFamily(params)
        self.sample_time_s = preset.vertical.sample_time_s
        if abs(preset.heading.sample_time_s - self.sample_time_s) > 1e-12:
            raise InputError("vertical and heading MPC must share one sample time")
        self.scheduled_speed = self.family.snap(initial_speed)
        self.vertical = LinearMpc(self._vertical_model(self.scheduled_speed), preset.vertical)
        self.heading = LinearMpc(self._heading_model(self.scheduled_speed), preset.heading)
        self.surge = SurgeController(params.X_uu, params.thrust_min, params.thrust_max, self.sample_time_s)
        self.unwrap = HeadingUnwrapper()
        self._trim = self.family.trim_fins(self.scheduled_speed)
        self.depth_reference = (DepthReferenceModel(preset.reference, self.sample_time_s)
                                if preset.reference is not None else None)

    def _vertical_model(self, speed: float) -> PlantModel:
        A, B = self.family.vertical(speed)
        b0, s0 = self.family.trim_fins(speed)
        lim = self.params.fin_limit
        du = self.params.fin_rate_limit * self.preset.vertical.sample_time_s
        return PlantModel(A=A, B=B, B_d=_BD_VERT, C_meas=_C_VERT_MEAS, C_y=_C_VERT_MEAS, C_soft=_C_VERT_SOFT,
                          u_min=np.array([-lim - b0, -lim - s0]), u_max=np.array([lim - b0, lim - s0]),
                          du_max=np.array([du, du]))

    def _heading_model(self, speed: float) -> PlantModel:
        A, B = self.family.horizontal(speed)
        lim = self.params.fin_limit
        du = self.params.fin_rate_limit * self.preset.heading.sample_time_s
        return PlantModel(A=A, B=B, B_d=_BD_HEAD, C_meas=_C_HEAD_MEAS, C_y=_C_HEAD_MEAS, C_soft=_C_HEAD_SOFT,
                          u_min=np.array([-lim]), u_max=np.array([lim]), du_max=np.array([du]))

    def _reschedule(self, speed: float) -> None:
        # hysteresis of one grid step: a speed dithering across a grid boundary keeps its model
        if abs(speed - self.scheduled_speed) < SPEED_GRID_STEP:
            return
        snapped = self.family.snap(speed)
        if snapped == self.scheduled_speed:
            return
        old_trim = self._trim
        self.scheduled_speed = snapped
        self._trim = self.family.trim_fins(snapped)
        # keep the applied fins continuous: re-express u_prev about the new trim
        shift = np.array(old_trim) - np.array(self._trim)
        self.vertical.set_model(self._vertical_model(snapped))
        self.vertical.u_prev = self.vertical.u_prev + shift
        self.heading.set_model(self._heading_model(snapped))

    def predicted_path(self, meas: OdometrySample) -> list[tuple[float, float, float, float]]:
        """Where the last plans take the vehicle, from ``meas``'s position.

        (time ahead [s], north [m], east [m], depth [m]) per step of the depth loop's horizon, NED.

        The depth is the depth loop's prediction, the heading the heading loop's (held past its
        horizon), the track integrated at the measured forward speed. Empty before both loops
        have solved a plan.
        """
        vertical, heading = self.vertical.predicted_outputs(), self.heading.predicted_outputs()
        if vertical is None or heading is None:
            return []
        ts_v, ts_h = self.vertical.settings.sample_time_s, self.heading.settings.sample_time_s
        times_h = ts_h * np.arange(1, len(heading) + 1)
        north, east, out = meas.x, meas.y, []
        for k, y in enumerate(vertical):
            t = ts_v * (k + 1)
            psi = float(np.interp(t, times_h, heading[:, 0]))
            north += meas.u * math.cos(psi) * ts_v
            east += meas.u * math.sin(psi) * ts_v
            out.append((t, float(north), float(east), float(y[0])))
        return out

    def step(self, meas: OdometrySample, setpoint, actuators: ActuatorSample | None = None) -> Command:
        """Fin and thrust command for one sample.

        Parameters
        ----------
        meas : OdometrySample
            NED/FRD navigation sample (``z`` from the depth sensor).
        setpoint
            A guidance setpoint (GuidanceSetpoint field names).
        actuators : ActuatorSample, optional
            The measured fin positions [rad] now: the input the plant actually got. An override
            or a stuck fin is then seen by the estimator and the plan starts from it.

        Raises
        ------
        MeasurementError, SetpointError
            On a bad input (naming the field).
        """
        validate_measurement(meas)
        validate_setpoint(setpoint, self.params.depth_rating)
        self._reschedule(meas.scheduling_speed_mps)
        b0, s0 = self._trim
        applied_vert = applied_head = None
        if actuators is not None:
            applied_vert = np.array([actuators.bow - b0, actuators.stern - s0])
            applied_head = np.array([actuators.rudder])
        y_vert = np.array([meas.z, meas.theta, meas.q])
        z, speed = meas.z, meas.scheduling_speed_mps
        if self.depth_reference is None:
            depth_ref, depth_rate, pitch_ff = setpoint.depth_m, 0.0, 0.0
        else:
            depth_ref, depth_rate = self.depth_reference.step(setpoint.depth_m, z, speed)
            pitch_ff = self.depth_reference.dive_pitch_rad(speed)
        governed = z + min(max(depth_ref - z, -MAX_DEPTH_ERROR_M), MAX_DEPTH_ERROR_M)
        if governed != depth_ref and self.depth_reference is not None:
            self.depth_reference.shift(governed)  # the profile waits for the vehicle
        ref_vert = np.array([governed, setpoint.pitch_rad + pitch_ff, 0.0])
        rv = self.vertical.step(y_vert, ref_vert, np.array([depth_rate, 0.0, 0.0]) if depth_rate else None,
                                applied_vert)
        psi = self.unwrap.update(meas.psi)
        psi_ref = self.unwrap.reference(setpoint.heading_rad)
        ff = setpoint.yaw_rate_ff_rad_s
        direct = direct_horizontal(setpoint, self.params)
        if direct is None:
            rh = self.heading.step(np.array([psi, meas.r]), np.array([psi_ref, ff]), np.array([ff, 0.0]),
                                   applied_head)
            rudder = float(rh.u[0])
            thrust = self.surge.step(setpoint.surge_speed_mps, meas.scheduling_speed_mps)
        else:  # a path follower flies the rudder and the thrust itself: the vertical MPC keeps the planes
            rh = _HEADING_LEFT_TO_GUIDANCE
            rudder, thrust = direct
        fallback = rv.fallback or rh.fallback
        if "safe" in (rv.fallback, rh.fallback):
            bow, stern, rudder, safe_thrust = SAFE_COMMAND
            return Command(bow, stern, rudder, safe_thrust, mode="safe", solver_status=f"{rv.status}/{rh.status}",
                           solve_time_us=rv.solve_time_us + rh.solve_time_us, scheduled_speed=self.scheduled_speed,
                           fault_reason=f"QP not solved after the shifted plan and a cold start "
                                        f"({rv.status} / {rh.status}): safe command")
        mode = _MODE_OF_FALLBACK[fallback]
        return Command(
            bow=float(rv.u[0] + b0), stern=float(rv.u[1] + s0), rudder=rudder, thrust=thrust,
            mode=mode,
            solver_status=rv.status if rv.status != "solved" or rh.status == "solved" else f"heading:{rh.status}",
            solve_time_us=rv.solve_time_us + rh.solve_time_us, iterations=rv.iterations + rh.iterations,
            scheduled_speed=self.scheduled_speed, active_constraints=rv.active_constraints + rh.active_constraints,
            max_slack=max(float(v) for v in (rv.max_slack, rh.max_slack, 0.0) if not math.isnan(v)),
            fault_reason=f"QP not solved ({rv.status}/{rh.status}); applied the {fallback.replace('_', ' ')}"
            if fallback else "")
