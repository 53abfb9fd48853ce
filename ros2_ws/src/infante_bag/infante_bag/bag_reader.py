"""Read INFANTE bags back into plain arrays (pure Python, no rclpy).

Decoding uses ``mcap_ros2`` (the ros2msg schemas stored in the bag are enough: no ROS
installation is needed to read a bag). :func:`load_series` turns the stack's topics into
numpy arrays in the core's conventions (NED/FRD, depth positive down, time in seconds of
the header stamp), which is what metrics and plots consume.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from infante_core.errors import InfanteError
from infante_core.frames import enu_to_ned, euler_ned_from_enu_quaternion, flu_to_frd


@dataclass(frozen=True)
class BagMessage:
    """One decoded message: topic, type, log and publish time [ns], the message."""

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    message: object


#: libyaml's safe loader when PyYAML has it (a bag's metadata.yaml took 70 ms through the pure-Python one).
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

#: The 8 bytes an MCAP file starts and ends with.
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagReadError(InfanteError, ValueError):
    """A bag that cannot be read as asked; the message says what is wrong and what to do."""


_WARNED: set[str] = set()


def _warn(message: str) -> None:
    """A warning on stderr, once per process (a command reads a bag's metadata more than once)."""
    import sys

    if message not in _WARNED:
        _WARNED.add(message)
        print(f"warning: {message}", file=sys.stderr)


def mcap_path(bag: str | Path, warn=_warn) -> Path:
    """The ``.mcap`` file of a bag directory (from its metadata.yaml), or the file itself.

    An unreadable or malformed metadata.yaml is reported through ``warn`` and the directory's
    ``.mcap`` file is used instead.
    """
    bag = Path(bag)
    if bag.is_file():
        return bag
    if not bag.exists():
        raise BagReadError(f"'{bag}' does not exist")
    if not bag.is_dir():
        raise BagReadError(f"'{bag}' is neither a file nor a directory")
    meta = bag / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.load(meta.read_text(encoding="utf-8"), Loader=_YAML_LOADER)["rosbag2_bagfile_information"]
            files = info["relative_file_paths"]
            if not isinstance(files, list) or not files or not all(isinstance(f, str) and f for f in files):
                warn(f"{meta}: relative_file_paths must be a list of file names, got {files!r:.60}; "
                     "using the directory's .mcap file")
            else:
                candidate = bag / files[0]
                if candidate.is_file():
                    return candidate
                warn(f"{meta} names {files[0]!r}, which is not there; using the directory's .mcap file")
        except (UnicodeDecodeError, yaml.YAMLError, KeyError, IndexError, TypeError, OSError) as exc:
            warn(f"{meta} cannot be read ({type(exc).__name__}); using the directory's .mcap file")
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagReadError(f"'{bag}' is neither an .mcap file nor a bag directory with one")
    return files[0]


def check_mcap(path: Path) -> None:
    """Raise BagReadError, saying what is wrong, unless ``path`` is a finished MCAP file."""
    size = path.stat().st_size
    if size == 0:
        raise BagReadError(f"'{path}' is empty")
    with open(path, "rb") as stream:
        head = stream.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BagReadError(f"'{path}' is not an MCAP file (it does not start with the MCAP magic)")
        stream.seek(max(size - len(MCAP_MAGIC), 0))
        tail = stream.read(len(MCAP_MAGIC))
    if size < 2 * len(MCAP_MAGIC) or tail != MCAP_MAGIC:
        raise BagReadError(f"'{path}' is unfinished (no footer: the writer was killed or the file truncated); "
                           f"run: inspect_bag.py recover {path}")


def damaged(path: Path, exc: BaseException) -> BagReadError:
    """The one line for an MCAP file that breaks while it is read: what broke, and what to run."""
    return BagReadError(f"'{path}' is damaged ({type(exc).__name__}: {exc}); run: inspect_bag.py recover {path}")


def _mcap_errors() -> tuple[type[BaseException], ...]:
    import struct

    from mcap.exceptions import McapError

    return (McapError, struct.error, EOFError, ValueError, KeyError, IndexError, UnicodeDecodeError)


def read_messages(bag: str | Path, topics: list[str] | None = None) -> Iterator[BagMessage]:
    """Every message of the bag, decoded, in log-time order (BagReadError on a damaged file)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = mcap_path(bag)
    check_mcap(path)
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics,
                                                                                  log_time_order=True):
                yield BagMessage(channel.topic, schema.name, message.log_time, message.publish_time, decoded)
        except BagReadError:
            raise
        except _mcap_errors() as exc:
            raise damaged(path, exc) from exc


def summary(bag: str | Path) -> dict:
    """Topics, types, counts, rates and duration, from the file's own summary."""
    from mcap.reader import make_reader

    path = mcap_path(bag)
    check_mcap(path)
    with open(path, "rb") as stream:
        try:
            info = make_reader(stream).get_summary()
        except _mcap_errors() as exc:
            raise damaged(path, exc) from exc
        if info is None or info.statistics is None:
            raise BagReadError(f"'{path}' has no summary (an unfinished file?); run: inspect_bag.py recover {path}")
        stats = info.statistics
        duration = (stats.message_end_time - stats.message_start_time) * 1e-9 if stats.message_count else 0.0
        topics = []
        for cid, channel in sorted(info.channels.items()):
            count = stats.channel_message_counts.get(cid, 0)
            topics.append({"topic": channel.topic, "type": info.schemas[channel.schema_id].name, "count": count,
                           "rate_hz": count / duration if duration > 0 else 0.0})
        return {"duration_s": duration, "message_count": stats.message_count, "topics": topics,
                "start_ns": stats.message_start_time, "end_ns": stats.message_end_time}


def stamp_latencies(bag: str | Path) -> dict[str, dict]:
    """Per stamped topic: log time minus header stamp [s] (median, min, max, count), from the raw bytes.

    0 everywhere in a lockstep bag (logged at the stamps); in a paced bag, how late each topic was
    received. Topics without a leading stamp (and not a stamped sequence such as /tf) are left out.
    """
    import numpy as np
    from mcap.reader import make_reader

    from infante_bag.bag_writer import stamp_from_cdr, stamp_offset

    path = mcap_path(bag)
    check_mcap(path)
    lags: dict[str, list[float]] = {}
    offsets: dict[int, int | None] = {}
    with open(path, "rb") as stream:
        try:
            for schema, channel, message in make_reader(stream).iter_messages():
                if channel.id not in offsets:
                    offsets[channel.id] = stamp_offset(schema.name, schema.data.decode("utf-8", "replace")) \
                        if schema is not None else None
                offset = offsets[channel.id]
                stamp = stamp_from_cdr(message.data, offset) if offset is not None else None
                if stamp is not None:
                    lags.setdefault(channel.topic, []).append((message.log_time - stamp) * 1e-9)
        except _mcap_errors() as exc:
            raise damaged(path, exc) from exc
    return {topic: {"median_s": float(np.median(v)), "min_s": float(np.min(v)), "max_s": float(np.max(v)),
                    "count": len(v)} for topic, v in lags.items()}


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _odometry_row(m) -> tuple[float, ...]:
    """One decoded nav_msgs/Odometry (ENU/FLU) as a NED/FRD row (t, x, y, z, phi, ..., r)."""
    o, p, t = m.pose.pose.orientation, m.pose.pose.position, m.twist.twist
    try:
        phi, theta, psi = euler_ned_from_enu_quaternion(o.x, o.y, o.z, o.w)
    except ValueError:  # a zero or non-finite quaternion: no attitude in this sample
        phi = theta = psi = math.nan
    return (_stamp(m), *enu_to_ned((p.x, p.y, p.z)), phi, theta, psi,
            *flu_to_frd((t.linear.x, t.linear.y, t.linear.z)), *flu_to_frd((t.angular.x, t.angular.y, t.angular.z)))


@dataclass
class Series:
    """The stack's signals as arrays; each dict maps a signal name to an array of shape (n,).

    ``odometry``: t, x, y, z (NED [m]), phi, theta, psi [rad], u, v, w [m/s], p, q, r [rad/s].
    ``setpoint``: t, depth_m, pitch_rad, heading_rad, surge_speed_mps, cross_track_error_m, along_track_m,
    los_target_north_m, los_target_east_m, path_leg, yaw_rate_ff_rad_s, and the path follower's
    target_s_m, target_speed_mps, along_track_error_m, target_cross_track_m (NaN with a LOS law, and
    in bags written before they existed).
    ``command`` / ``actuators``: t, bow, stern, rudder [rad], thrust [N] (commanded / actual).
    ``status``: t, solve_time_us, iterations, max_slack, rejected_inputs, late_steps, input_age_s [s],
    mode (strings). Bags written before ``late_steps`` and ``input_age_s`` existed read 0 there.
    ``ground_truth``: a run flown on the estimate (``/infante/ground_truth/odometry``), the columns of
    ``odometry``; there ``odometry`` is the estimate and ``estimate_covariance`` its covariances, NED/FRD:
    ``t``, ``pose`` (n, 4, 4) over north, east, down, heading [m, rad] and ``twist`` (n, 3, 3) over u, v, w
    (nav_msgs/Odometry carries no cross terms between the two).
    """

    odometry: dict[str, np.ndarray] = field(default_factory=dict)
    setpoint: dict[str, np.ndarray] = field(default_factory=dict)
    command: dict[str, np.ndarray] = field(default_factory=dict)
    actuators: dict[str, np.ndarray] = field(default_factory=dict)
    status: dict[str, np.ndarray] = field(default_factory=dict)
    ground_truth: dict[str, np.ndarray] = field(default_factory=dict)
    estimate_covariance: dict[str, np.ndarray] = field(default_factory=dict)
    path_xy_ned: np.ndarray | None = None
    counts: dict[str, int] = field(default_factory=dict)


#: The topics :func:`load_series` decodes; every other topic is only counted (from the file's statistics).
#: The topics load_series reads (a recorder that keeps them for a report keeps these).
SERIES_TOPICS = ["/infante/odometry", "/infante/setpoint", "/infante/actuator_command", "/infante/actuator_state",
                 "/infante/controller_status", "/infante/path", "/infante/ground_truth/odometry"]
GROUND_TRUTH_TOPIC = "/infante/ground_truth/odometry"
#: The pose covariance's rows/columns (ENU: x, y, z, rotation about z) and the twist's (linear x, y, z) read.
_POSE_INDEX, _TWIST_INDEX = (0, 1, 2, 5), (0, 1, 2)
#: ENU/FLU -> NED/FRD on those: north = y, east = x, down = -z, heading = pi/2 - yaw; u = x, v = -y, w = -z.
_POSE_TO_NED = np.array([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, -1, 0], [0, 0, 0, -1]], dtype=float)
_TWIST_TO_FRD = np.diag([1.0, -1.0, -1.0])


def load_series(bag: str | Path, raw: dict | None = None, vehicle: str = "") -> Series:
    """The stack's topics of a bag as arrays in the core's conventions (NED/FRD, stamps in s).

    Only :data:`SERIES_TOPICS` are read, as columns straight from their CDR bytes
    (:mod:`infante_bag.cdr_columns`: an order of magnitude faster than decoding each message);
    ``counts`` has every topic, from the file's summary. The values are those the message-by-message
    decoder gives (:func:`load_series_decoded`, kept as the reference; tested equal).

    ``raw``: the same topics' messages as the recorder kept them in memory while it wrote the bag
    (topic -> :class:`infante_bag.cdr_columns.RawTopic`, see ``RecorderNode.keep``): the columns
    come from them instead of from reading the file again (tested equal).

    ``vehicle``: one vehicle of a fleet's bag (``/infante_1``): its ``/infante_1/...`` topics.
    """
    from infante_bag.cdr_columns import CdrLayoutError, columns_from_raw, read_topic_columns
    from infante_ros.topics import resolve

    own = {resolve(topic, vehicle): topic for topic in _COLUMN_FIELDS}  # this vehicle's name -> the default

    path = mcap_path(bag)
    check_mcap(path)
    series = Series()
    series.counts = {t["topic"]: t["count"] for t in summary(bag)["topics"] if t["count"]}
    wanted = {name: [f for f, _ in _COLUMN_FIELDS[topic]] for name, topic in own.items()}
    try:
        columns = read_topic_columns(path, wanted) if raw is None else columns_from_raw(raw, wanted)
        columns = {own[name]: got for name, got in columns.items()}
    except CdrLayoutError as exc:
        raise BagReadError(f"'{path}': {exc}") from exc
    except _mcap_errors() + (_rosbags_error(),) as exc:
        raise damaged(path, exc) from exc
    tables: dict[str, dict] = {key: {} for key in (*_SERIES_NAMES, "ground_truth")}
    for topic, got in columns.items():
        f = got.fields
        if topic == "/infante/path" or got.msgtype not in _TYPE_TABLE:
            continue
        t = f["header.stamp.sec"] + f["header.stamp.nanosec"] * 1e-9
        kind = "ground_truth" if topic == GROUND_TRUTH_TOPIC else _TYPE_TABLE[got.msgtype]
        if kind == "odometry" and np.nan_to_num(f.get("pose.covariance.35", np.zeros(1))).any():
            series.estimate_covariance = _covariances(t, f)
        if kind in ("odometry", "ground_truth"):
            attitude = attitudes(f["pose.pose.orientation.x"], f["pose.pose.orientation.y"],
                                 f["pose.pose.orientation.z"], f["pose.pose.orientation.w"])
            cols = (t, f["pose.pose.position.y"], f["pose.pose.position.x"], -f["pose.pose.position.z"],
                    attitude[:, 0], attitude[:, 1], attitude[:, 2],
                    f["twist.twist.linear.x"], -f["twist.twist.linear.y"], -f["twist.twist.linear.z"],
                    f["twist.twist.angular.x"], -f["twist.twist.angular.y"], -f["twist.twist.angular.z"])
            _append(tables[kind], "odometry", cols, got.log_time_ns)
        elif kind == "setpoint":
            _append(tables["setpoint"], "setpoint", (t, *(f[n] for n in _SETPOINT_FIELDS)), got.log_time_ns)
        elif kind == "actuator":
            actual = f["source"] == "sim_actual"
            cols = (t, f["bow_plane_rad"], f["stern_plane_rad"], f["rudder_rad"], f["thrust_n"], f["source"])
            for key, rows in (("actuators", actual), ("command", ~actual)):
                if rows.any():
                    _append(tables[key], key, tuple(c[rows] for c in cols), got.log_time_ns[rows])
        elif kind == "status":
            late = f["late_steps"]
            age = f["input_age_s"]
            cols = (t, f["solve_time_us"], f["iterations"], f["max_slack"], f["rejected_inputs"],
                    np.where(np.isnan(late), 0.0, late), np.where(np.isnan(age), 0.0, age), f["mode"])
            _append(tables["status"], "status", cols, got.log_time_ns)
    for key, names in (*_SERIES_NAMES.items(), ("ground_truth", _SERIES_NAMES["odometry"])):
        table = tables[key]
        if key == "ground_truth" and not table:
            continue
        if table:  # rows of two topics (the state and a foreign command) in log-time order, as recorded
            order = np.argsort(table.pop("_log_time_ns"), kind="stable")
            table = {n: v[order] for n, v in table.items()}
        setattr(series, key, {n: table.get(n, np.array([], dtype=object if n in ("mode", "source") else float))
                              for n in names})
    if "/infante/path" in columns:
        series.path_xy_ned = _path_xy(bag, resolve("/infante/path", vehicle))
    return series


_SETPOINT_FIELDS = ("depth_m", "pitch_rad", "heading_rad", "surge_speed_mps", "cross_track_error_m", "along_track_m",
                    "los_target_north_m", "los_target_east_m", "path_leg", "yaw_rate_ff_rad_s", "target_s_m",
                    "target_speed_mps", "along_track_error_m", "target_cross_track_m")
_STAMP = [("header.stamp.sec", float), ("header.stamp.nanosec", float)]
_COLUMN_FIELDS = {
    "/infante/odometry": _STAMP + [(f"pose.pose.position.{a}", float) for a in "xyz"]
    + [(f"pose.pose.orientation.{a}", float) for a in "xyzw"] + [(f"twist.twist.linear.{a}", float) for a in "xyz"]
    + [(f"twist.twist.angular.{a}", float) for a in "xyz"],
    "/infante/setpoint": _STAMP + [(n, float) for n in _SETPOINT_FIELDS],
    "/infante/actuator_command": _STAMP + [(n, float) for n in ("bow_plane_rad", "stern_plane_rad", "rudder_rad",
                                                                 "thrust_n")] + [("source", str)],
    "/infante/controller_status": _STAMP + [(n, float) for n in ("solve_time_us", "iterations", "max_slack",
                                                                  "rejected_inputs", "late_steps", "input_age_s")]
    + [("mode", str)],
    "/infante/path": _STAMP,
}
_COLUMN_FIELDS[GROUND_TRUTH_TOPIC] = list(_COLUMN_FIELDS["/infante/odometry"])
_COLUMN_FIELDS["/infante/odometry"] += ([(f"pose.covariance.{6 * i + j}", float) for i in _POSE_INDEX
                                         for j in _POSE_INDEX]
                                        + [(f"twist.covariance.{6 * i + j}", float) for i in _TWIST_INDEX
                                           for j in _TWIST_INDEX])
_COLUMN_FIELDS["/infante/actuator_state"] = _COLUMN_FIELDS["/infante/actuator_command"]
_TYPE_TABLE = {"nav_msgs/msg/Odometry": "odometry", "infante_msgs/msg/GuidanceSetpoint": "setpoint",
               "infante_msgs/msg/ActuatorCommand": "actuator", "infante_msgs/msg/ControllerStatus": "status"}
def _covariances(t: np.ndarray, f: dict) -> dict[str, np.ndarray]:
    """The estimate's pose (N, E, D, heading) and twist (u, v, w) covariances, NED/FRD, from the ENU columns."""
    pose = np.stack([np.stack([f[f"pose.covariance.{6 * i + j}"] for j in _POSE_INDEX], -1) for i in _POSE_INDEX], -2)
    twist = np.stack([np.stack([f[f"twist.covariance.{6 * i + j}"] for j in _TWIST_INDEX], -1)
                      for i in _TWIST_INDEX], -2)
    return {"t": t, "pose": _POSE_TO_NED @ pose @ _POSE_TO_NED.T, "twist": _TWIST_TO_FRD @ twist @ _TWIST_TO_FRD.T}


_SERIES_NAMES = {"odometry": ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"),
                 "setpoint": ("t", "depth_m", "pitch_rad", "heading_rad", "surge_speed_mps", "cross_track_error_m",
                              "along_track_m", "los_target_north_m", "los_target_east_m", "path_leg",
                              "yaw_rate_ff_rad_s", "target_s_m", "target_speed_mps", "along_track_error_m",
                              "target_cross_track_m"),
                 "command": ("t", "bow", "stern", "rudder", "thrust", "source"),
                 "actuators": ("t", "bow", "stern", "rudder", "thrust", "source"),
                 "status": ("t", "solve_time_us", "iterations", "max_slack", "rejected_inputs", "late_steps",
                            "input_age_s", "mode")}


def _append(table: dict, key: str, cols: tuple, log_time_ns: np.ndarray) -> None:
    for name, values in zip(_SERIES_NAMES[key] + ("_log_time_ns",), cols + (log_time_ns,)):
        values = np.asarray(values, dtype=object if name in ("mode", "source") else
                            np.int64 if name == "_log_time_ns" else float)
        table[name] = np.concatenate([table[name], values]) if name in table else values


def attitudes(x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(n, 3) NED Euler angles [rad] of n ENU quaternions: :func:`_attitude` of each, the same operations on arrays.

    The same IEEE operations in the same order, so the same values to the last bits: numpy's
    arcsin and arctan2 are the C library's on most CPUs (the same bits) and SIMD versions on one
    with AVX-512 (within 2 ulp of pi here; tests/test_bags.py bounds it at 8). NaN for a zero or
    non-finite quaternion.
    """
    x, y, z, w = (np.asarray(v, dtype=float) for v in (x, y, z, w))
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        bad = ~np.isfinite(norm) | (norm < 1e-9)
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
        roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = np.arcsin(np.maximum(-1.0, np.minimum(1.0, 2 * (w * y - z * x))))
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        heading = np.fmod(math.pi / 2.0 - yaw + math.pi, 2.0 * math.pi)  # wrap_angle, as frames does it
        heading = np.where(heading <= 0.0, heading + 2.0 * math.pi, heading) - math.pi
    out = np.stack([roll, -pitch, heading], axis=1) if len(x) else np.zeros((0, 3))
    out[bad] = math.nan
    return out


def _attitude(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    try:
        return euler_ned_from_enu_quaternion(x, y, z, w)
    except ValueError:  # a zero or non-finite quaternion: no attitude in this sample
        return (math.nan, math.nan, math.nan)


def _rosbags_error() -> type[BaseException]:
    from rosbags.rosbag2.storage_mcap import ReaderError

    return ReaderError


def _path_xy(bag: str | Path, topic: str = "/infante/path") -> np.ndarray | None:
    """The last recorded path's poses (``topic``), NED x, y [m] (one message: decoded whole)."""
    xy = None
    for item in read_messages(bag, topics=[topic]):
        xy = np.array([enu_to_ned((ps.pose.position.x, ps.pose.position.y, ps.pose.position.z))[:2]
                       for ps in item.message.poses])
    return xy


def load_series_decoded(bag: str | Path) -> Series:
    """:func:`load_series` through mcap_ros2's decoder, message by message (the reference; slow)."""
    rows: dict[str, list] = {"odometry": [], "setpoint": [], "command": [], "actuators": [], "status": []}
    series = Series()
    series.counts = {t["topic"]: t["count"] for t in summary(bag)["topics"] if t["count"]}
    for item in read_messages(bag, topics=SERIES_TOPICS):
        m = item.message
        if item.msgtype == "nav_msgs/msg/Odometry":
            rows["odometry"].append(_odometry_row(m))
        elif item.msgtype == "infante_msgs/msg/GuidanceSetpoint":
            rows["setpoint"].append((_stamp(m), m.depth_m, m.pitch_rad, m.heading_rad, m.surge_speed_mps,
                                     m.cross_track_error_m, m.along_track_m, m.los_target_north_m,
                                     m.los_target_east_m, m.path_leg, m.yaw_rate_ff_rad_s,
                                     *(getattr(m, n, math.nan) for n in _SETPOINT_FIELDS[-4:])))
        elif item.msgtype == "infante_msgs/msg/ActuatorCommand":
            key = "actuators" if m.source == "sim_actual" else "command"
            rows[key].append((_stamp(m), m.bow_plane_rad, m.stern_plane_rad, m.rudder_rad, m.thrust_n, m.source))
        elif item.msgtype == "infante_msgs/msg/ControllerStatus":
            rows["status"].append((_stamp(m), m.solve_time_us, m.iterations, m.max_slack, m.rejected_inputs,
                                   getattr(m, "late_steps", 0), getattr(m, "input_age_s", 0.0), m.mode))
        elif item.topic == "/infante/path":  # (the MPC's predicted path is a nav_msgs/Path too)
            series.path_xy_ned = np.array([enu_to_ned((ps.pose.position.x, ps.pose.position.y, ps.pose.position.z))[:2]
                                           for ps in m.poses])
    names = _SERIES_NAMES
    for key, cols in names.items():
        data = rows[key]
        table = {}
        for i, col in enumerate(cols):
            values = [r[i] for r in data]
            table[col] = np.array(values, dtype=object if col in ("mode", "source") else float)
        setattr(series, key, table)
    return series
