"""rosbag2-compatible MCAP bags, written without rosbag2 (pure Python, no rclpy).

A bag is a directory ``<bag>/`` holding ``<bag>_0.mcap`` and ``metadata.yaml`` (version 9),
laid out as rosbag2_storage_mcap (Jazzy) writes it:

- MCAP header profile ``ros2``; one schema per type (encoding ``ros2msg``; the type's
  ``.msg`` text followed by every dependency, each after a line of 80 ``=`` and
  ``MSG: pkg/Type``); channels with ``cdr`` encoding and metadata ``offered_qos_profiles``
  (YAML) and ``topic_type_hash`` (RIHS01); chunked with message indexes and statistics.
- ``metadata.yaml`` consistent with the file (the same QoS, counts and times), also stored
  in the file as the ``rosbag2`` metadata record, as rosbag2 does: once at open (empty) and
  once at close.
- chunks of 768 KiB compressed with zstd by default (``compression``; rosbag2's MCAP plugin
  does it through its storage preset, and metadata.yaml's ``compression_format`` stays empty,
  as it names rosbag2's own file or message compression, not MCAP's chunk compression).

The writer uses the ``mcap`` package (maintained by Foxglove; it does chunking, indexes
and summary correctly) and adds only the ROS 2 conventions. Crash safety: the open chunk
is flushed to the file every ``flush_period_s`` of wall time, so a killed process loses at
most that much; :func:`recover` salvages every complete record of an unfinished file.
"""

from __future__ import annotations

import json
import os
import re
import struct
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import mcap.writer
import yaml
from infante_core.errors import InfanteError
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

LIBRARY = "infante_bag 0.1 (mcap python)"
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
              "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80
#: Chunk size [B]: rosbag2's default for MCAP (768 KiB).
CHUNK_SIZE_BYTES = 768 * 1024
#: zstd level of the chunks by default. mcap's Writer (1.6) calls ``zstandard.compress(data)``
#: with no level option; :class:`_LevelledZstd` gives each BagWriter its own. Measured on the
#: 600 s demo bag (MPC, every topic, 768 KiB chunks; ``bench.py recorder`` repeats it): level 1
#: 27.6 KB/s at 0.18 ms of CPU per second of mission, 3 27.1 at 0.28 ms, 6 25.7 at 1.25 ms,
#: 19 24.7 at 20 ms. Level 3 is the knee: 19 saves 9 % of the disk for 70 times the CPU. A
#: third of every level's figure is MCAP's message index (16 bytes per message, uncompressed
#: by the format; Foxglove's indexed reader needs it), so no level reaches much below 24 KB/s.
ZSTD_LEVEL = 3
ZSTD_LEVELS = range(1, 23)


class _LevelledZstd:
    """``zstandard`` as ``mcap.writer`` uses it (``compress(data)``), at the level of the writer writing."""

    def __init__(self, module):
        self._module = module
        self._compressors: dict[int, object] = {}
        self.level = ZSTD_LEVEL

    def compress(self, data: bytes) -> bytes:
        compressor = self._compressors.get(self.level)
        if compressor is None:
            compressor = self._compressors[self.level] = self._module.ZstdCompressor(level=self.level)
        return compressor.compress(data)

    def __getattr__(self, name: str):
        return getattr(self._module, name)


if getattr(mcap.writer, "zstandard", None) is not None and not isinstance(mcap.writer.zstandard, _LevelledZstd):
    mcap.writer.zstandard = _LevelledZstd(mcap.writer.zstandard)


def _use_zstd_level(level: int) -> None:
    """The level for the chunks mcap's writer compresses next (each BagWriter sets its own first)."""
    if isinstance(getattr(mcap.writer, "zstandard", None), _LevelledZstd):
        mcap.writer.zstandard.level = level
_INFINITE = {"sec": 9223372036, "nsec": 854775807}

#: A Message record's head as MCAP writes it: opcode, record length (the 22 bytes of fields and the
#: data), channel id, sequence, log time, publish time (mcap.records.Message.write, in one pack).
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS_BYTES = 22


class _PackedMessageIndex(MessageIndex):
    """mcap's MessageIndex record, its (log time, offset) entries written in one pack (the same bytes)."""

    def write(self, stream) -> None:
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(self.records) * 16)
        flat = [value for entry in self.records for value in entry]
        stream.write(struct.pack(f"<{len(flat)}Q", *flat))
        stream.finish_record()


class BagError(InfanteError, RuntimeError):
    """A bag cannot be written or read as asked; the message says which and why."""


# ---------------------------------------------------------------------- message definitions
def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) / "share" for p in prefixes]


class MessageDefinitions:
    """Finds ``.msg`` texts and type hashes in the ament share directories.

    Parameters
    ----------
    share_dirs : list of Path, optional
        Where ``<pkg>/msg/<Type>.msg`` live; defaults to ``$AMENT_PREFIX_PATH/*/share``.
    """

    def __init__(self, share_dirs: Iterable[Path] | None = None):
        self.share_dirs = list(share_dirs) if share_dirs is not None else _share_dirs()
        self._cache: dict[str, str] = {}

    def _file(self, msgtype: str, suffix: str) -> Path:
        pkg, kind, name = _split_type(msgtype)
        for share in self.share_dirs:
            candidate = share / pkg / kind / f"{name}{suffix}"
            if candidate.is_file():
                return candidate
        raise BagError(f"no definition of '{msgtype}' ({pkg}/{kind}/{name}{suffix}) in {self.share_dirs}")

    def text(self, msgtype: str) -> str:
        """The ``.msg`` text of ``msgtype`` (``pkg/msg/Type``), from the interface's share directory."""
        if msgtype not in self._cache:
            self._cache[msgtype] = self._file(msgtype, ".msg").read_text(encoding="utf-8")
        return self._cache[msgtype]

    def schema(self, msgtype: str) -> str:
        """The ``ros2msg`` schema text rosbag2 (Jazzy) stores for ``msgtype``, byte for byte.

        As ``rosbag2_cpp::LocalMessageDefinitionSource::get_full_text`` builds it: the type's
        ``.msg`` file as it is, then depth first each dependency not yet written, in the sorted
        order of the names *as the fields write them* (``std_msgs/Header``; an unqualified
        ``Point`` is ``geometry_msgs/Point``), each after a newline, a line of 80 ``=`` and
        ``MSG: <name>``.
        """
        seen: set[str] = set()

        def full_text(name: str) -> str:
            text = self.text(name)
            out = text
            for dep in msg_dependencies(text, _split_type(name)[0]):
                if dep not in seen:
                    seen.add(dep)
                    out += f"\n{SEPARATOR}\nMSG: {dep}\n" + full_text(dep)
            return out

        return full_text(msgtype)

    def type_hash(self, msgtype: str) -> str:
        """The RIHS01 hash from ``<pkg>/msg/<Type>.json``; empty if the file has none."""
        try:
            document = json.loads(self._file(msgtype, ".json").read_text(encoding="utf-8"))
        except BagError:
            return ""
        for entry in document.get("type_hashes", []):
            if entry.get("type_name") == msgtype:
                return entry.get("hash_string", "")
        return ""



def _split_type(msgtype: str) -> tuple[str, str, str]:
    parts = msgtype.split("/")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    raise BagError(f"message type must look like 'pkg/msg/Type', got {msgtype!r}")


def _schema_starts_with_stamp(text: str) -> bool:
    """True when the first field is a std_msgs/Header or a builtin_interfaces/Time."""
    for line in text.splitlines():
        tokens = line.split("#", 1)[0].split()
        if len(tokens) >= 2 and "=" not in tokens[1]:
            return tokens[0] in ("std_msgs/Header", "builtin_interfaces/Time")
    return False


#: rosbag2's pattern for a field's type at the start of a line (``foo_msgs/Bar`` in ``foo_msgs/Bar[] bar``).
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
#: The primitive types rosbag2 skips (its list: no ``wstring``).
_ROSBAG2_PRIMITIVES = PRIMITIVES - {"wstring"}


def msg_dependencies(text: str, package: str) -> list[str]:
    r"""The types a ``.msg`` text depends on, as rosbag2 finds them: sorted names as written.

    >>> msg_dependencies("std_msgs/Header header\nPoint point  # here\nfloat64 x\n", "geometry_msgs")
    ['geometry_msgs/Point', 'std_msgs/Header']
    """
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _ROSBAG2_PRIMITIVES:
            continue
        found.add(name if "/" in name else f"{package}/{name}")
    return sorted(found)


# ---------------------------------------------------------------------- QoS
def qos_profile(reliability: str = "reliable", durability: str = "volatile", history: str = "keep_last",
                depth: int = 10, liveliness: str = "automatic", deadline_ns: int = 0, lifespan_ns: int = 0,
                liveliness_lease_ns: int = 0) -> dict:
    """One offered QoS profile in rosbag2's v9 form (enum names in lower case; a zero duration: infinite)."""
    common = ("system_default", "best_available", "unknown")
    for name, value, allowed in (("reliability", reliability, ("reliable", "best_effort", *common)),
                                 ("durability", durability, ("volatile", "transient_local", *common)),
                                 ("history", history, ("keep_last", "keep_all", "system_default", "unknown")),
                                 ("liveliness", liveliness, ("automatic", "manual_by_topic", *common))):
        if value not in allowed:
            raise BagError(f"QoS {name} must be one of {allowed}, got {value!r}")

    def duration(ns: int) -> dict:
        return dict(_INFINITE) if ns <= 0 else {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}

    return {"history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
            "deadline": duration(deadline_ns), "lifespan": duration(lifespan_ns), "liveliness": liveliness,
            "liveliness_lease_duration": duration(liveliness_lease_ns), "avoid_ros_namespace_conventions": False}


def _qos_yaml(profiles: list[dict]) -> str:
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip()


#: Types whose stamp is not their first field but the first element's of a leading sequence: the
#: CDR offset of that stamp (4-byte encapsulation, 4-byte sequence length).
SEQUENCE_STAMP_OFFSETS = {"tf2_msgs/msg/TFMessage": 8}


def stamp_offset(msgtype: str, schema_text: str) -> int | None:
    """Where a message's stamp is in its CDR bytes (see :func:`stamp_from_cdr`), or None if it has none."""
    if msgtype in SEQUENCE_STAMP_OFFSETS:
        return SEQUENCE_STAMP_OFFSETS[msgtype]
    return 4 if _schema_starts_with_stamp(schema_text) else None


def stamp_from_cdr(data: bytes, offset: int = 4) -> int | None:
    """Nanoseconds of the builtin_interfaces/Time at ``offset`` in CDR bytes.

    Default 4: a leading stamp, after the 4-byte header; 8: the first element's of a leading
    sequence (None when the sequence is empty).
    """
    if len(data) < offset + 8:
        return None
    little = data[1] in (1, 3)
    if offset == 8 and (_LITTLE_COUNT if little else _BIG_COUNT).unpack_from(data, 4)[0] == 0:
        return None
    sec, nanosec = (_LITTLE_TIME if little else _BIG_TIME).unpack_from(data, offset)
    return sec * 1_000_000_000 + nanosec


# builtin_interfaces/Time (int32 sec, uint32 nanosec) and a sequence's uint32 length, in either byte order
_LITTLE_TIME, _BIG_TIME = struct.Struct("<iI"), struct.Struct(">iI")
_LITTLE_COUNT, _BIG_COUNT = struct.Struct("<I"), struct.Struct(">I")


# ---------------------------------------------------------------------- writer
@dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    qos: list[dict]
    type_hash: str
    stamp_offset: int | None  # where the stamp is in the CDR bytes; None: the type has none
    count: int = 0

    @property
    def stamped(self) -> bool:
        return self.stamp_offset is not None


@dataclass
class BagWriter:
    """Write one rosbag2 bag directory.

    Parameters
    ----------
    path : Path
        The bag directory; must not exist (a bag is never overwritten).
    flush_period_s : float
        Wall time [s] after which the open chunk is written to the file.
    chunk_size : int
        Bytes after which a chunk is closed regardless of time.
    compression : str
        ``"zstd"`` (the default: a 600 s mission is about a fifth of its uncompressed size),
        ``"lz4"`` or ``"none"`` (rosbag2's own default), per chunk; every MCAP reader decodes them.
    zstd_level : int
        1-22 (default :data:`ZSTD_LEVEL`, 3): higher is smaller and slower (see there).
    definitions : MessageDefinitions, optional
    """

    path: Path
    flush_period_s: float = 0.5
    chunk_size: int = CHUNK_SIZE_BYTES
    compression: str = "zstd"
    zstd_level: int = ZSTD_LEVEL
    definitions: MessageDefinitions | None = None
    wall_clock: Callable[[], float] = time.monotonic
    topics: dict[str, _Topic] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if self.path.exists():
            raise BagError(f"bag '{self.path}' already exists; a bag is never overwritten")
        if self.compression not in ("none", "zstd", "lz4"):
            raise BagError(f"compression must be 'none', 'zstd' or 'lz4', got {self.compression!r}")
        if isinstance(self.zstd_level, bool) or self.zstd_level not in ZSTD_LEVELS:
            raise BagError(f"zstd_level must be an integer within 1..22, got {self.zstd_level!r}")
        self.definitions = self.definitions or MessageDefinitions()
        self.path.mkdir(parents=True)
        self.file_name = f"{self.path.name}_0.mcap"
        self._stream = open(self.path / self.file_name, "wb")  # noqa: SIM115 - closed in close()
        compression = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD,
                       "lz4": CompressionType.LZ4}[self.compression]
        self._writer = Writer(self._stream, chunk_size=self.chunk_size, compression=compression)
        self._writer.start(profile="ros2", library=LIBRARY)
        # The writer's own statistics and open chunk, which _append_message fills as its add_message does
        # (mcap is pinned: tests/test_bags.py holds the two paths to the same bytes).
        self._statistics = self._writer._Writer__statistics
        self._chunk_builder = self._writer._Writer__chunk_builder
        self._finalize_chunk = self._writer._Writer__finalize_chunk
        self._schemas: dict[str, int] = {}
        self._schema_texts: dict[str, str] = {}
        self._last_flush = self.wall_clock()
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.closed = False
        self._write_metadata_record(self.metadata())  # at open, as rosbag2 does: a killed bag still carries one

    def add_topic(self, name: str, msgtype: str, offered_qos: list[dict] | None = None,
                  schema_text: str | None = None, type_hash: str | None = None) -> None:
        """Register a topic (idempotent for the same type; a second type on a name is an error).

        ``schema_text`` and ``type_hash`` default to what the share directories say.
        """
        if name in self.topics:
            if self.topics[name].msgtype != msgtype:
                raise BagError(f"topic '{name}' is already recorded as {self.topics[name].msgtype}, not {msgtype}")
            return
        if msgtype not in self._schemas:
            schema = schema_text if schema_text is not None else self.definitions.schema(msgtype)
            self._schemas[msgtype] = self._writer.register_schema(msgtype, "ros2msg", schema.encode())
            self._schema_texts[msgtype] = schema
        qos = offered_qos if offered_qos is not None else [qos_profile()]
        type_hash = type_hash if type_hash is not None else self.definitions.type_hash(msgtype)
        channel_id = self._writer.register_channel(
            name, "cdr", self._schemas[msgtype],
            {"offered_qos_profiles": _qos_yaml(qos), "topic_type_hash": type_hash})
        self.topics[name] = _Topic(name, msgtype, channel_id, qos, type_hash,
                                   stamp_offset(msgtype, self._schema_texts[msgtype]))

    def schema_text(self, msgtype: str) -> str:
        """The ros2msg schema this bag stores for ``msgtype`` (a type of one of its topics)."""
        return self._schema_texts[msgtype]

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one CDR-serialized message (with its 4-byte encapsulation header).

        ``publish_time_ns`` defaults to the message's own leading stamp, else ``log_time_ns``.
        """
        if self.closed:
            raise BagError(f"bag '{self.path}' is closed")
        entry = self.topics.get(topic)
        if entry is None:
            raise BagError(f"topic '{topic}' was not added to bag '{self.path}'")
        log_time_ns = max(0, int(log_time_ns))
        if publish_time_ns is None:
            publish_time_ns = stamp_from_cdr(data, entry.stamp_offset) if entry.stamped else None
            publish_time_ns = log_time_ns if publish_time_ns is None or publish_time_ns < 0 else publish_time_ns
        self._append_messages(((entry, data, log_time_ns, int(publish_time_ns)),))
        if self.wall_clock() - self._last_flush >= self.flush_period_s:
            self.flush()

    def write_stamped(self, entry: _Topic, data: bytes, stamp_ns: int) -> None:
        """:meth:`write` of a message logged and published at its own stamp ``stamp_ns`` >= 0 (the recorder's case).

        ``entry`` is this bag's own topic record (``topics[name]``); the stamp is taken as it is.
        """
        self.write_stamped_batch(((entry, data, stamp_ns),))

    def write_stamped_batch(self, rows: Iterable[tuple[_Topic, bytes, int]]) -> None:
        """:meth:`write_stamped` of many messages, in order: ``(entry, data, stamp_ns)`` rows (the recorder's)."""
        if self.closed:
            raise BagError(f"bag '{self.path}' is closed")
        self._append_messages((entry, data, stamp, stamp) for entry, data, stamp in rows)
        if self.wall_clock() - self._last_flush >= self.flush_period_s:
            self.flush()

    def _append_messages(self, rows: Iterable[tuple[_Topic, bytes, int, int]]) -> None:
        """What ``mcap.writer.Writer.add_message`` does for a chunked file, per ``(entry, data, log, publish)`` row.

        The same statistics, the same message index entries (log time, offset in the chunk), the
        same record bytes, and the chunk closed at the same size; about a third of the CPU (no
        Message dataclass, one struct pack instead of five, no seek back to write the length, one
        call for a batch). ``mcap``'s writer still does everything else: chunks, compression,
        indexes, summary. Also counts each topic's messages and the bag's first and last log time.
        """
        stats, chunk = self._statistics, self._chunk_builder
        counts, indices = stats.channel_message_counts, chunk.message_indices
        buffer = chunk.record_writer._buffer  # replaced by a new one each time the chunk ends
        pack, message_opcode, limit = _MESSAGE_HEAD.pack, Opcode.MESSAGE, self.chunk_size
        first, last = self.first_ns, self.last_ns
        for entry, data, log_time_ns, publish_time_ns in rows:
            if type(data) is not bytes:
                data = bytes(data)  # a bytearray or memoryview: its bytes, as add_message would store them
            channel_id = entry.channel_id
            if stats.message_count == 0:
                stats.message_start_time = log_time_ns
            elif log_time_ns < stats.message_start_time:
                stats.message_start_time = log_time_ns
            if log_time_ns > stats.message_end_time:
                stats.message_end_time = log_time_ns
            counts[channel_id] += 1
            stats.message_count += 1
            if chunk.num_messages == 0:
                chunk.message_start_time = log_time_ns
            elif log_time_ns < chunk.message_start_time:
                chunk.message_start_time = log_time_ns
            if log_time_ns > chunk.message_end_time:
                chunk.message_end_time = log_time_ns
            index = indices.get(channel_id)
            if not index:
                index = indices[channel_id] = _PackedMessageIndex(channel_id=channel_id, records=[])
            index.records.append((log_time_ns, buffer.tell()))
            chunk.num_messages += 1
            buffer.write(pack(message_opcode, _MESSAGE_FIELDS_BYTES + len(data), channel_id, 0, log_time_ns,
                              publish_time_ns))
            buffer.write(data)
            entry.count += 1
            if first is None:
                first = last = log_time_ns
            elif log_time_ns < first:
                first = log_time_ns
            elif log_time_ns > last:
                last = log_time_ns
            if buffer.tell() > limit:  # the writer's __maybe_finalize_chunk: count > chunk_size
                _use_zstd_level(self.zstd_level)
                self._finalize_chunk()
                indices, buffer = chunk.message_indices, chunk.record_writer._buffer
        self.first_ns, self.last_ns = first, last

    def flush(self) -> None:
        """Write the open chunk and flush the file (what a kill would otherwise lose)."""
        if not self.closed:
            _use_zstd_level(self.zstd_level)
            self._writer.flush()
            self._last_flush = self.wall_clock()

    @property
    def message_count(self) -> int:
        """Messages written so far, over all topics."""
        return sum(t.count for t in self.topics.values())

    def metadata(self) -> dict:
        """The bag's ``metadata.yaml`` document (rosbag2 version 9)."""
        start = self.first_ns or 0
        duration = (self.last_ns - self.first_ns) if self.first_ns is not None else 0
        return {"rosbag2_bagfile_information": {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": t.type_hash},
                 "message_count": t.count}
                for t in self.topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": self.message_count}],
            "custom_data": {"writer": LIBRARY},
            "ros_distro": "jazzy",
        }}

    def _write_metadata_record(self, info: dict) -> None:
        """The ``rosbag2`` metadata record (the bag's metadata as YAML), as Jazzy writes it at open and close."""
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
            info["rosbag2_bagfile_information"], default_flow_style=False, sort_keys=False)})

    def close(self) -> Path:
        """Finish the file (summary, indexes, statistics) and write ``metadata.yaml``. Idempotent."""
        if self.closed:
            return self.path
        info = self.metadata()
        text = yaml.safe_dump(info, default_flow_style=False, sort_keys=False)
        self._write_metadata_record(info)
        _use_zstd_level(self.zstd_level)
        self._writer.finish()
        self._stream.close()
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(self.path / "metadata.yaml")
        self.closed = True
        return self.path

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------- recovery
def recover(mcap_file: Path, out_bag: Path, definitions: MessageDefinitions | None = None,
            zstd_level: int = ZSTD_LEVEL) -> dict:
    """Salvage every complete record of an unfinished (or damaged) MCAP file into a new bag.

    Reads records in file order up to the first damaged one (a killed writer leaves a file
    without summary or footer). Returns ``{"messages": N, "topics": {...}, "error": str}``.
    The original file is left untouched; ``out_bag`` must not exist.
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    mcap_file = Path(mcap_file)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    error = ""
    with open(mcap_file, "rb") as stream:
        reader = StreamReader(stream, skip_magic=False)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except Exception as exc:  # a truncated file ends in a partial record
            error = f"{type(exc).__name__}: {exc}"
    definitions = definitions or MessageDefinitions()
    writer = BagWriter(Path(out_bag), definitions=definitions, flush_period_s=1e9, zstd_level=zstd_level)
    counts: dict[str, int] = {}
    try:
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            if schema is None:
                continue
            qos_text = channel.metadata.get("offered_qos_profiles", "")
            qos = yaml.safe_load(qos_text) if qos_text else None
            writer.add_topic(channel.topic, schema.name, qos if isinstance(qos, list) else None,
                             schema_text=schema.data.decode(), type_hash=channel.metadata.get("topic_type_hash", ""))
        for message in sorted(messages, key=lambda m: m.log_time):
            channel = channels.get(message.channel_id)
            if channel is None or channel.topic not in writer.topics:
                continue
            writer.write(channel.topic, message.data, message.log_time, message.publish_time)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    finally:
        writer.close()
    return {"messages": sum(counts.values()), "topics": counts, "error": error, "bag": str(out_bag)}
