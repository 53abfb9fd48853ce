"""The recorder node: every topic of the stack (or a given list) to a rosbag2 MCAP bag.

It subscribes up front to the stack's topics (:mod:`infante_ros.topics`), with their
types and QoS known, so that nothing is lost to discovery; with ``discover_others`` it also
records any other topic that appears (QoS adapted to its publishers, as rosbag2 does).
Messages are taken serialized (``raw=True``) and written as they are: no decode, no copy.
Those logged at their stamps are written in batches (:data:`PENDING_MESSAGES`; one writer call
each), which the flush timer and close write too.

log_time is the receive time on the node's clock (sim time under ``use_sim_time``), as
rosbag2 records; publish_time is the message's own stamp. A topic's channel is written when its
first message arrives, with the QoS its publishers offer (``get_publishers_info_by_topic``, as
rosbag2 records them); a topic that never had a message gets the stack's own QoS at close.
SIGINT and SIGTERM finish the bag once the messages already delivered are taken
(``spin_node(drain=...)``: until none has come for 0.5 s); a kill -9 loses at most
``flush_period_s`` of wall time (see ``infante_bag.bag_writer``).
With ``log_time: stamp`` a header stamp outside the run's sim time window (before 0, or more
than ``STAMP_LEAD_NS`` ahead of the latest sim time seen) is not taken as log time: the message
is logged at its receive time and counted (``implausible_stamps``), so no one message can
stretch the bag's duration.
"""

from __future__ import annotations

import functools
import importlib
import struct
import sys
from pathlib import Path

from infante_core.errors import InputError
from infante_core.stamps import RefusalLog
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from infante_bag.bag_writer import CHUNK_SIZE_BYTES, ZSTD_LEVEL, BagError, BagWriter, qos_profile, stamp_from_cdr
from infante_bag.cdr_columns import RawTopic
from infante_ros import topics as stack_topics
from infante_ros.parameters import flag, float_range, guard_parameters, int_range, string_list, text
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.topics import TopicSpec
from infante_ros.vehicle import vehicle_of, vehicles_specs

EXCLUDED = ("/rosout", "/parameter_events")
_LITTLE_TIME = struct.Struct("<iI")  # builtin_interfaces/Time
RECORD_DEPTH = 2000
#: How far [ns] a header stamp may lead the latest sim time seen before it is not taken as log time.
STAMP_LEAD_NS = 10_000_000_000
#: The most a recorder keeps in memory for a report (keep()) [B]: a 600 s mission's series are ~50 MB.
KEEP_MAX_BYTES = 512 << 20
#: Messages logged at their stamp are written in batches of this many (one writer call; the flush
#: timer and close write what is pending): 64 are 0.13 s of the stack's sim time, and no more is at
#: risk in a kill -9 than the open chunk, which is written at the same flushes.
PENDING_MESSAGES = 64


def message_class(msgtype: str):
    """The Python class of ``pkg/msg/Type``."""
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class RecorderNode(Node):
    """Records the stack's topics (or a chosen list) to a rosbag2 MCAP bag, raw CDR."""

    def __init__(self, bag: str | None = None, topics: list[str] | None = None, **kwargs):
        super().__init__("infante_recorder", **kwargs)
        self.declare_parameter("bag", bag or "", text("output bag directory (must not exist)"))
        self.declare_parameter("topics", topics or [""], string_list(
            "topics to record; [''] = every topic of the stack"))
        self.declare_parameter("vehicles", [""], string_list(
            "a fleet's vehicles whose topics to record ([''] = this node's own: its namespace's)"))
        self.declare_parameter("discover_others", False, flag("also record any other topic that appears"))
        self.declare_parameter("flush_period_s", 0.5, float_range(
            "wall time between flushes to disk [s] (what a kill -9 can lose)", 0.01, 60.0))
        self.declare_parameter("compression", "zstd", text("MCAP chunk compression: 'zstd' (default), 'lz4' or 'none'"))
        self.declare_parameter("zstd_level", ZSTD_LEVEL, int_range(
            "zstd level of the chunks: 3 (default) costs 0.3 ms of CPU per second of mission, 19 is 9 % "
            "smaller for 70 times that", 1, 22))
        self.declare_parameter("log_time", "receive", text(
            "'receive' (sim time of reception, as rosbag2) or 'stamp' (the header stamp: lockstep runs, "
            "where reception is quantized by the executor)"))
        self.declare_parameter("chunk_size_bytes", CHUNK_SIZE_BYTES, int_range(
            "bytes after which a chunk is written regardless of the flush timer [B]", 4096, 1 << 30))
        self.log_time_from_stamp = {"receive": False, "stamp": True}.get(self.get_parameter("log_time").value)
        if self.log_time_from_stamp is None:
            raise InputError(f"parameter 'log_time' must be 'receive' or 'stamp', got "
                             f"{self.get_parameter('log_time').value!r}")
        bag_path = self.get_parameter("bag").value
        if not bag_path:
            raise InputError("parameter 'bag' must name the output bag directory, got ''")
        wanted = [t for t in self.get_parameter("topics").value if t]
        self.discover_others = self.get_parameter("discover_others").value
        try:
            self.writer = BagWriter(Path(bag_path), flush_period_s=self.get_parameter("flush_period_s").value,
                                    compression=self.get_parameter("compression").value,
                                    zstd_level=self.get_parameter("zstd_level").value,
                                    chunk_size=self.get_parameter("chunk_size_bytes").value)
        except (BagError, OSError) as exc:  # the bag exists, its parent is a file, a bad compression
            what = "compression" if "compression" in str(exc) else "bag"
            value = self.get_parameter(what).value
            raise InputError(f"parameter '{what}' = {value!r}: {getattr(exc, 'strerror', None) or exc}") from None
        self.received: dict[str, int] = {}
        self.failure = ""  # why recording stopped (a full disk), empty while it runs
        self.implausible_stamps: dict[str, int] = {}  # per topic: stamps outside the run's window, logged at receipt
        self._latest_clock_ns = 0
        self.kept: dict[str, RawTopic] | None = None  # see keep()
        self._pending: list[tuple] = []  # (topic entry, data, stamp [ns]) taken, not yet written: see PENDING_MESSAGES
        self._refusal_log = RefusalLog(self.get_logger().warning)
        self._recorded: dict[str, object] = {}
        self._specs: dict[str, TopicSpec] = {}
        specs = [stack_topics.BY_NAME[t] for t in wanted if t in stack_topics.BY_NAME] if wanted \
            else list(stack_topics.STACK_TOPICS)
        self._others = [t for t in wanted if t not in stack_topics.BY_NAME]
        # a recorder in a vehicle's namespace (/infante_1) records that vehicle's topics (/infante_1/...); a
        # fleet's recorder (parameter vehicles) every vehicle's, the shared ones (/clock, /tf) once
        specs = vehicles_specs(specs, list(self.get_parameter("vehicles").value), vehicle_of(self))
        for spec in specs:
            self._subscribe(spec)
        if self._others or self.discover_others:
            self.create_timer(0.5, self._discover)
        # wall time (a steady clock), not the node's sim clock: below real time a sim-time timer would
        # flush less often than flush_period_s of wall time, and a kill would lose more
        self.create_timer(self.writer.flush_period_s, self._flush, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording {len(self._recorded)} topics to {bag_path}")
        guard_parameters(self)

    def _subscribe(self, spec: TopicSpec) -> None:
        """Record one topic: a subscription as deep as RECORD_DEPTH; its channel comes with its first message."""
        self._specs[spec.name] = spec
        self.received[spec.name] = 0
        self._recorded[spec.name] = self.create_subscription(
            message_class(spec.msgtype), spec.name, functools.partial(self._on_message, spec.name),
            qos_from_spec(spec, depth=RECORD_DEPTH, any_writer=True), raw=True)

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._recorded or name in EXCLUDED or not types:
                continue
            if not self.discover_others and name not in self._others:
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            self._subscribe(TopicSpec(name, types[0], "reliable" if reliable else "best_effort",
                                      "transient_local" if latched else "volatile"))
            self.get_logger().info(f"recording discovered topic {name} ({types[0]})")

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.failure:
            return
        self.received[topic] += 1
        log_time = None
        entry = self.writer.topics.get(topic) or self._add_channel(topic)
        if self.log_time_from_stamp and entry.stamp_offset is not None:
            if entry.stamp_offset == 4 and data[1] == 1 and len(data) >= 12:  # a leading stamp, little endian
                sec, nanosec = _LITTLE_TIME.unpack_from(data, 4)
                log_time = sec * 1_000_000_000 + nanosec
            else:  # the header stamp (/clock: its time; /tf: the first), either byte order
                log_time = stamp_from_cdr(data, entry.stamp_offset)
            if log_time is not None:  # (None: an empty /tf, a truncated message: logged at its receive time)
                if 0 <= log_time <= self._latest_clock_ns + STAMP_LEAD_NS:  # the common case (as _plausible_log_time)
                    if topic == "/clock" and log_time > self._latest_clock_ns:
                        self._latest_clock_ns = log_time
                    # the stamp is the publish time too; written with the next batch
                    self._pending.append((entry, data, log_time))
                    if len(self._pending) >= PENDING_MESSAGES:
                        self._write_pending()
                    return
                log_time = self._plausible_log_time(topic, log_time)
        self._write_pending()  # what came before goes first
        try:
            if log_time is None:
                now = self.get_clock().now().nanoseconds
                self.writer.write(topic, data, now)
                if self.kept is not None:
                    self._keep_rows(((entry, data, max(0, now)),))
            else:
                self._pending.append((entry, data, log_time))
                self._write_pending()
        except (OSError, BagError) as exc:
            self._stop(exc)

    def keep(self, topics: list[str], max_bytes: int = KEEP_MAX_BYTES) -> None:
        """Also keep ``topics``' messages in memory as they are written (``kept``: topic -> RawTopic).

        For a report in the same process (``load_series(bag, raw=...)``) that need not read the bag
        again. Beyond ``max_bytes`` in all, nothing more is kept and ``kept`` is None (read the bag).
        """
        self.kept = {}
        self._keep_topics, self._kept_bytes, self._keep_max = set(topics), 0, max_bytes

    def _keep_rows(self, rows) -> None:
        """(entry, data, log time) rows as written: the kept topics' go to ``kept``."""
        kept, wanted = self.kept, self._keep_topics
        for entry, data, log_time in rows:
            if entry.name in wanted:
                got = kept.get(entry.name)
                if got is None:
                    got = kept[entry.name] = RawTopic(entry.msgtype, self.writer.schema_text(entry.msgtype))
                got.log_time_ns.append(log_time)
                got.data.append(data)
                self._kept_bytes += len(data)
        if self._kept_bytes > self._keep_max:
            self.kept = None  # too much for memory: the report reads the bag

    def _write_pending(self) -> None:
        """Write the messages taken since the last batch, in the order they came."""
        if not self._pending or self.failure:
            return
        pending, self._pending = self._pending, []
        if self.kept is not None:
            self._keep_rows(pending)
        try:
            self.writer.write_stamped_batch(pending)
        except (OSError, BagError) as exc:
            self._stop(exc)

    def _stop(self, exc: Exception) -> None:
        """A full disk: say it once, stop writing (the run stops on it)."""
        self.failure = f"{type(exc).__name__}: {exc}"
        self.get_logger().error(f"recording stopped: {self.failure}")

    def _plausible_log_time(self, topic: str, stamp_ns: int) -> int | None:
        """``stamp_ns`` when it lies in the run's sim time window, else None (receive time; counted).

        The window is [0, the latest sim time seen + STAMP_LEAD_NS]: a lockstep burst may deliver a
        message before its /clock (at most a burst of sim time, 2 s), never 2^31 s ahead, which
        would stretch the bag's duration to 68 years and make every rate 0 Hz.
        """
        if 0 <= stamp_ns <= self._latest_clock_ns + STAMP_LEAD_NS:  # the common case, without reading the clock
            if topic == "/clock" and stamp_ns > self._latest_clock_ns:
                self._latest_clock_ns = stamp_ns
            return stamp_ns
        now = max(self.get_clock().now().nanoseconds, self._latest_clock_ns)
        if topic == "/clock" and 0 <= stamp_ns <= now + STAMP_LEAD_NS:
            self._latest_clock_ns = max(self._latest_clock_ns, stamp_ns)
        if 0 <= stamp_ns <= now + STAMP_LEAD_NS:
            return stamp_ns
        self.implausible_stamps[topic] = self.implausible_stamps.get(topic, 0) + 1
        self._refusal_log(f"{topic}: header stamp {stamp_ns * 1e-9:.3f} s is outside the run's sim time window "
                          f"[0, {(now + STAMP_LEAD_NS) * 1e-9:.3f}] s; logged at its receive time "
                          f"(implausible stamps on {topic}: {self.implausible_stamps[topic]})")
        return None

    def offered_qos(self, topic: str) -> list[dict]:
        """The QoS profiles the topic's publishers offer now, rosbag2's form (the stack's own when none is seen)."""
        profiles = []
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:  # the context is shutting down (a bag closed at exit): the stack's own QoS
            infos = []
        for info in infos:
            q = info.qos_profile
            profiles.append(qos_profile(q.reliability.name.lower(), q.durability.name.lower(), q.history.name.lower(),
                                        q.depth, q.liveliness.name.lower(), q.deadline.nanoseconds,
                                        q.lifespan.nanoseconds, q.liveliness_lease_duration.nanoseconds))
        if not profiles:
            spec = self._specs[topic]
            profiles = [qos_profile(spec.reliability, spec.durability, "keep_last", spec.depth)]
        return profiles

    def _add_channel(self, topic: str):
        spec = self._specs[topic]
        self.writer.add_topic(topic, spec.msgtype, self.offered_qos(topic))
        return self.writer.topics[topic]

    def _flush(self) -> None:
        self._write_pending()
        if self.failure:
            return
        try:
            self.writer.flush()
        except (OSError, BagError) as exc:
            self._stop(exc)

    def close(self) -> Path:
        """Finish the bag (idempotent).

        After a write failure the bag cannot be finished where it is: raises OSError naming it and
        how to salvage it elsewhere.
        """
        self._write_pending()
        if not self.failure and not self.writer.closed:
            for topic in self._specs:  # topics that never had a message are in the bag too, as rosbag2 has them
                if topic not in self.writer.topics:
                    try:
                        self._add_channel(topic)
                    except (OSError, BagError) as exc:
                        self.failure = f"{type(exc).__name__}: {exc}"
                        break
        if self.failure:
            mcap = self.writer.path / self.writer.file_name
            try:
                self.writer.close()
            except (OSError, BagError):
                raise OSError(f"{self.failure}; the unfinished bag {mcap} keeps what was written: "
                              f"inspect_bag.py recover {mcap} --out <a disk with space>") from None
        return self.writer.close()


def _finish(node: RecorderNode) -> None:
    path = node.close()
    print(f"bag finished: {path} ({node.writer.message_count} messages)", flush=True)


def main(args=None) -> int:
    """Run the recorder until Ctrl-C or SIGTERM; the bag is finished either way."""
    return spin_node(RecorderNode, args, on_exit=_finish, drain=lambda node: sum(node.received.values()))


if __name__ == "__main__":
    sys.exit(main())
