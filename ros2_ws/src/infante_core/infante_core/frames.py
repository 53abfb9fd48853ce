"""The one place where the core's NED/FRD meets ROS's ENU/FLU (REP 103/105). No rclpy.

Core: world NED (x north, y east, z down), body FRD, ZYX Euler angles (phi, theta, psi)
from NED to FRD. ROS: world ENU ("map"/"odom": x east, y north, z up), body FLU
("base_link"). The two world frames differ by swapping x and y and negating z; the two
body frames by negating y and z. With ZYX Euler angles this gives
``roll_enu = phi``, ``pitch_enu = -theta``, ``yaw_enu = pi/2 - psi``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from infante_core.errors import InputError

#: ROS world frame (REP 105, ENU) of odometry, paths and setpoints.
WORLD_FRAME = "odom"
#: ROS body frame (REP 103, FLU) of the vehicle.
BODY_FRAME = "base_link"
#: The marine frames of the REP-156 draft, published on /tf_static: the body FRD and the world NED.
BODY_FRD_FRAME = "base_link_frd"
WORLD_NED_FRAME = "odom_ned"
#: Rotations (x, y, z, w) of those frames in their parents: FRD is FLU turned by pi about x; NED is
#: ENU with x and y swapped and z flipped (pi about the axis (1, 1, 0) / sqrt 2).
FLU_TO_FRD_QUATERNION = (1.0, 0.0, 0.0, 0.0)
ENU_TO_NED_QUATERNION = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)



def wrap_angle(angle: float) -> float:
    """Wrap an angle to (-pi, pi] [rad] (Fossen's ``ssa``).

    Examples
    --------
    >>> wrap_angle(3 * math.pi / 2) == -math.pi / 2, wrap_angle(-math.pi) == math.pi
    (True, True)
    """
    wrapped = math.fmod(angle + math.pi, 2.0 * math.pi)
    if wrapped <= 0.0:
        wrapped += 2.0 * math.pi
    return wrapped - math.pi


def ned_to_enu(vector_ned: Sequence[float]) -> tuple[float, float, float]:
    """A world vector (position [m] or velocity [m/s]) from NED to ENU.

    Examples
    --------
    A point 3 m deep, 1 m north and 2 m east:

    >>> ned_to_enu((1.0, 2.0, 3.0))
    (2.0, 1.0, -3.0)
    """
    n, e, d = vector_ned
    return (e, n, -d)


def enu_to_ned(vector_enu: Sequence[float]) -> tuple[float, float, float]:
    """A world vector from ENU to NED (the same swap: the map is its own inverse)."""
    e, n, u = vector_enu
    return (n, e, -u)


def frd_to_flu(vector_frd: Sequence[float]) -> tuple[float, float, float]:
    """A body vector (linear [m/s] or angular [rad/s] velocity) from FRD to FLU."""
    x, y, z = vector_frd
    return (x, -y, -z)


flu_to_frd = frd_to_flu  # negating y and z is its own inverse


def euler_ned_to_enu(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """ZYX Euler angles NED->FRD [rad] to ZYX Euler angles ENU->FLU [rad] (roll, pitch, yaw)."""
    return (phi, -theta, wrap_angle(math.pi / 2.0 - psi))


def euler_enu_to_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """Inverse of :func:`euler_ned_to_enu`."""
    return (roll, -pitch, wrap_angle(math.pi / 2.0 - yaw))


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of the ZYX rotation R = Rz(yaw) Ry(pitch) Rx(roll) [rad].

    Examples
    --------
    >>> [round(c, 12) for c in quaternion_from_euler(0.0, 0.0, math.pi / 2)]
    [0.0, 0.0, 0.707106781187, 0.707106781187]
    """
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def euler_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) [rad] of a quaternion (normalized here).

    Raises ValueError for a zero or non-finite quaternion.
    """
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or norm < 1e-9:
        raise InputError(f"orientation quaternion must be finite and non-zero, got {(x, y, z, w)}")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def ned_to_body(euler: Sequence[float], vector_ned: Sequence[float]) -> tuple[float, float, float]:
    """A world NED vector expressed in the body frame FRD: ``R(phi, theta, psi)^T v`` (Fossen's J1^T).

    Parameters
    ----------
    euler : sequence of 3 floats
        ZYX Euler angles (phi, theta, psi) NED -> FRD [rad].
    vector_ned : sequence of 3 floats
        The vector in NED (a current [m/s], a force [N], ...).

    Examples
    --------
    >>> [round(c, 12) for c in ned_to_body((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0))]
    [0.0, -1.0, 0.0]
    """
    phi, theta, psi = euler
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    n, e, d = vector_ned
    return (cpsi * cth * n + spsi * cth * e - sth * d,
            (cpsi * sth * sphi - spsi * cphi) * n + (spsi * sth * sphi + cpsi * cphi) * e + cth * sphi * d,
            (cpsi * sth * cphi + spsi * sphi) * n + (spsi * sth * cphi - cpsi * sphi) * e + cth * cphi * d)


def body_to_ned(euler: Sequence[float], vector_body: Sequence[float]) -> tuple[float, float, float]:
    """A body FRD vector expressed in NED: ``R(phi, theta, psi) v`` (the inverse of :func:`ned_to_body`).

    >>> [round(c, 12) for c in body_to_ned((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0))]
    [0.0, 1.0, 0.0]
    """
    phi, theta, psi = euler
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    x, y, z = vector_body
    return (cpsi * cth * x + (cpsi * sth * sphi - spsi * cphi) * y + (cpsi * sth * cphi + spsi * sphi) * z,
            spsi * cth * x + (spsi * sth * sphi + cpsi * cphi) * y + (spsi * sth * cphi - cpsi * sphi) * z,
            -sth * x + cth * sphi * y + cth * cphi * z)


def euler_ned_from_enu_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """ZYX Euler angles NED -> FRD [rad] of an ENU -> FLU orientation quaternion (a ROS pose).

    Examples
    --------
    >>> q = quaternion_from_euler(*euler_ned_to_enu(0.0, 0.1, 0.5))
    >>> [round(a, 12) for a in euler_ned_from_enu_quaternion(*q)]
    [0.0, 0.1, 0.5]
    """
    return euler_enu_to_ned(*euler_from_quaternion(x, y, z, w))


#: Mean Earth radius for the flat-Earth conversion between NED offsets and latitude/longitude [m].
EARTH_RADIUS_M = 6_371_000.0


def geodetic_from_ned(north_m: float, east_m: float, datum_latitude_deg: float,
                      datum_longitude_deg: float) -> tuple[float, float]:
    """Latitude and longitude [deg] of a NED offset [m] from a datum (flat Earth: fine over kilometres).

    >>> lat, lon = geodetic_from_ned(1000.0, 0.0, 38.7, -9.4)
    >>> round((lat - 38.7) * 111195.0, 1), lon
    (1000.0, -9.4)
    """
    lat0 = math.radians(datum_latitude_deg)
    return (datum_latitude_deg + math.degrees(north_m / EARTH_RADIUS_M),
            datum_longitude_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(lat0))))


def ned_from_geodetic(latitude_deg: float, longitude_deg: float, datum_latitude_deg: float,
                      datum_longitude_deg: float) -> tuple[float, float]:
    """The NED offset [m] (north, east) of a latitude and longitude [deg] from a datum: the inverse of the above."""
    lat0 = math.radians(datum_latitude_deg)
    return (math.radians(latitude_deg - datum_latitude_deg) * EARTH_RADIUS_M,
            math.radians(longitude_deg - datum_longitude_deg) * EARTH_RADIUS_M * math.cos(lat0))
