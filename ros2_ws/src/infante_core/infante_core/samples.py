"""Typed samples that the core and the nodes exchange (pure: no rclpy, no messages).

Frames: world NED (x north, y east, z down), body FRD; every angle in radians, every length in
metres, every time in seconds of sim time. :mod:`infante_ros.conversions` turns each sample into
its ROS message and back (``*_to_ros`` / ``*_from_ros``).
"""

from __future__ import annotations

import dataclasses

#: The fields of :class:`OdometrySample`, in order.
ODOMETRY_FIELDS = ("time", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@dataclasses.dataclass(frozen=True, slots=True)
class OdometrySample:
    """The navigation solution at one instant, NED/FRD.

    Attributes
    ----------
    time : float
        Sim time [s].
    x, y, z : float
        Position of the CG in NED [m] (z is depth, positive down).
    phi, theta, psi : float
        ZYX Euler angles NED -> FRD [rad].
    u, v, w : float
        Body-frame (FRD) linear velocity over ground [m/s].
    p, q, r : float
        Body-frame (FRD) angular velocity [rad/s].
    water_speed_mps : float or None
        Forward speed through the water (body x, from the speed log / DVL water track) [m/s];
        None when no such reading goes with the sample. The controllers schedule on it: the
        dynamic pressure that sets the fins' authority is the water's, not the ground's.

    Examples
    --------
    >>> s = OdometrySample(1.5, 0.0, 0.0, 10.0, 0.0, 0.02, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    >>> s.z, s.u
    (10.0, 2.0)
    >>> s.with_depth(10.5).z
    10.5
    >>> s.scheduling_speed_mps, s.with_water_speed(1.7).scheduling_speed_mps
    (2.0, 1.7)
    """

    time: float
    x: float
    y: float
    z: float
    phi: float
    theta: float
    psi: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float
    water_speed_mps: float | None = None

    @property
    def scheduling_speed_mps(self) -> float:
        """The speed the controllers schedule on: through the water when known, else over ground [m/s]."""
        return self.water_speed_mps if self.water_speed_mps is not None else self.u

    # (built field by field: dataclasses.replace reads every field through getattr and checks the
    # names, 6 us a call, twice per control instant; tests/test_samples.py holds them to it)
    def with_water_speed(self, speed_mps: float) -> OdometrySample:
        """The same sample with the speed log's forward speed through the water [m/s]."""
        return OdometrySample(self.time, self.x, self.y, self.z, self.phi, self.theta, self.psi, self.u, self.v,
                              self.w, self.p, self.q, self.r, speed_mps)

    def with_depth(self, depth_m: float) -> OdometrySample:
        """The same sample with ``z`` replaced by a depth reading [m] (the depth sensor's)."""
        return OdometrySample(self.time, self.x, self.y, depth_m, self.phi, self.theta, self.psi, self.u, self.v,
                              self.w, self.p, self.q, self.r, self.water_speed_mps)


@dataclasses.dataclass(frozen=True, slots=True)
class WaterVelocitySample:
    """The vehicle's velocity through the water (speed log / DVL water track), body FRD.

    Attributes
    ----------
    time : float
        Sim time [s].
    u, v, w : float
        Body-frame (FRD) velocity relative to the water [m/s].
    """

    time: float
    u: float
    v: float
    w: float


@dataclasses.dataclass(frozen=True, slots=True)
class DepthSample:
    """One depth-sensor reading.

    Attributes
    ----------
    time : float
        Sim time [s].
    depth_m : float
        Depth of the CG [m], positive down.
    variance_m2 : float
        Variance of the reading [m^2] (0 when the sensor is noise-free).
    """

    time: float
    depth_m: float
    variance_m2: float = 0.0


@dataclasses.dataclass(frozen=True, slots=True)
class ActuatorSample:
    """Fin deflections and thrust: a command, or the actuators' actual positions.

    Attributes
    ----------
    time : float
        Sim time [s] the command is for (or the positions were read at).
    bow, stern, rudder : float
        Bow plane, stern plane and rudder deflections [rad]; a positive plane gives upward
        lift, a positive rudder turns the nose to port.
    thrust : float
        Propeller thrust along body x [N].
    source : str
        Who produced it ("mpc", "gs", "safe", "sim", ...).
    """

    time: float
    bow: float
    stern: float
    rudder: float
    thrust: float
    source: str = ""

    @property
    def values(self) -> tuple[float, float, float, float]:
        """``(bow, stern, rudder, thrust)`` [rad, rad, rad, N]."""
        return (self.bow, self.stern, self.rudder, self.thrust)
