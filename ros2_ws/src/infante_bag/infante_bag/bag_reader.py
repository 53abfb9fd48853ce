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

from infante_ros.frames import enu_to_ned, euler_ned_from_enu_quaternion, flu_to_frd


@dataclass(frozen=True)
class BagMessage:
    """One decoded message: topic, type, log and publish time [ns], the message."""

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    message: object


#: The 8 bytes an MCAP file starts and ends with.
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagReadError(ValueError):
    """A bag that cannot be read as asked; the message says what is wrong and what to do."""


def _warn(message: str) -> None:
    import sys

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
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            candidate = bag / info["relative_file_paths"][0]
            if candidate.is_file():
                return candidate
            warn(f"{meta} names {candidate.name}, which is not there; using the directory's .mcap file")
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
            raise BagReadError(f"'{path}' is damaged ({type(exc).__name__}: {exc}); "
                               f"run: inspect_bag.py recover {path}") from exc


def summary(bag: str | Path) -> dict:
    """Topics, types, counts, rates and duration, from the file's own summary."""
    from mcap.reader import make_reader

    path = mcap_path(bag)
    check_mcap(path)
    with open(path, "rb") as stream:
        try:
            info = make_reader(stream).get_summary()
        except _mcap_errors() as exc:
            raise BagReadError(f"'{path}' is damaged ({type(exc).__name__}: {exc}); "
                               f"run: inspect_bag.py recover {path}") from exc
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
            raise BagReadError(f"'{path}' is damaged ({type(exc).__name__}: {exc}); "
                               f"run: inspect_bag.py recover {path}") from exc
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
    los_target_north_m, los_target_east_m, path_leg, yaw_rate_ff_rad_s.
    ``command`` / ``actuators``: t, bow, stern, rudder [rad], thrust [N] (commanded / actual).
    ``status``: t, solve_time_us, iterations, max_slack, rejected_inputs, late_steps, input_age_s [s],
    mode (strings). Bags written before ``late_steps`` and ``input_age_s`` existed read 0 there.
    """

    odometry: dict[str, np.ndarray] = field(default_factory=dict)
    setpoint: dict[str, np.ndarray] = field(default_factory=dict)
    command: dict[str, np.ndarray] = field(default_factory=dict)
    actuators: dict[str, np.ndarray] = field(default_factory=dict)
    status: dict[str, np.ndarray] = field(default_factory=dict)
    path_xy_ned: np.ndarray | None = None
    counts: dict[str, int] = field(default_factory=dict)


#: The topics :func:`load_series` decodes; every other topic is only counted (from the file's statistics).
SERIES_TOPICS = ["/infante/odometry", "/infante/setpoint", "/infante/actuator_command", "/infante/actuator_state",
                 "/infante/controller_status", "/infante/path"]


def load_series(bag: str | Path) -> Series:
    """The stack's topics of a bag as arrays in the core's conventions (NED/FRD, stamps in s).

    Only :data:`SERIES_TOPICS` are decoded (the CDR decoder is most of a report's time; /tf, /clock,
    the depth sensor and the viewers' topics are as many messages again); ``counts`` has every
    topic, from the file's summary.
    """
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
                                     m.los_target_east_m, m.path_leg, m.yaw_rate_ff_rad_s))
        elif item.msgtype == "infante_msgs/msg/ActuatorCommand":
            key = "actuators" if m.source == "sim_actual" else "command"
            rows[key].append((_stamp(m), m.bow_plane_rad, m.stern_plane_rad, m.rudder_rad, m.thrust_n, m.source))
        elif item.msgtype == "infante_msgs/msg/ControllerStatus":
            rows["status"].append((_stamp(m), m.solve_time_us, m.iterations, m.max_slack, m.rejected_inputs,
                                   getattr(m, "late_steps", 0), getattr(m, "input_age_s", 0.0), m.mode))
        elif item.topic == "/infante/path":  # (the MPC's predicted path is a nav_msgs/Path too)
            series.path_xy_ned = np.array([enu_to_ned((ps.pose.position.x, ps.pose.position.y, ps.pose.position.z))[:2]
                                           for ps in m.poses])
    names = {"odometry": ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"),
             "setpoint": ("t", "depth_m", "pitch_rad", "heading_rad", "surge_speed_mps", "cross_track_error_m",
                          "along_track_m", "los_target_north_m", "los_target_east_m", "path_leg", "yaw_rate_ff_rad_s"),
             "command": ("t", "bow", "stern", "rudder", "thrust", "source"),
             "actuators": ("t", "bow", "stern", "rudder", "thrust", "source"),
             "status": ("t", "solve_time_us", "iterations", "max_slack", "rejected_inputs", "late_steps",
                        "input_age_s", "mode")}
    for key, cols in names.items():
        data = rows[key]
        table = {}
        for i, col in enumerate(cols):
            values = [r[i] for r in data]
            table[col] = np.array(values, dtype=object if col in ("mode", "source") else float)
        setattr(series, key, table)
    return series
