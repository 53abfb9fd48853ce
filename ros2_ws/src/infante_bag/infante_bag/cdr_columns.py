"""Columns of a bag's topics straight from the CDR bytes, many messages at a time (numpy, no rclpy).

Why: a report needs a handful of numbers from each of ~140 000 messages of a 600 s bag;
decoding every message into Python objects (mcap_ros2's decoder, ~40 us a message here) was
most of a report's time. Messages of one topic almost always have one byte layout: the same
frame ids, the same string lengths. So the layout is worked out once, from the first
message, by walking the ros2msg definition that the bag itself stores (no ROS installation,
no generated code), and every message with that layout is read at once as a numpy array of
rows: a field is a column at a fixed byte offset. A message whose variable-length parts
(strings, sequences) differ gets a layout of its own, found the same way; nothing is
guessed. The raw messages come from rosbags' MCAP reader (a well-kept pure-Python reader,
about 6 us a message here, and one of the four independent readers the tests hold our bags to).

CDR as ROS 2 writes it (XCDR1, plain): a 4-byte encapsulation header (byte 1: 1 = little
endian), then the fields in order, each primitive aligned to its size (at most 8) counted from
the end of the header; a string is a uint32 length (with its NUL) and the bytes; a sequence a
uint32 count and its elements; a fixed array its elements; a nested message its fields.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from infante_core.errors import InfanteError

#: Primitive ros2msg types: (struct format character, size in bytes).
PRIMITIVES = {"bool": ("?", 1), "byte": ("B", 1), "char": ("B", 1), "int8": ("b", 1), "uint8": ("B", 1),
              "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
              "int64": ("q", 8), "uint64": ("Q", 8), "float32": ("f", 4), "float64": ("d", 8)}
PRIMITIVES_BY_FORMAT = {fmt: size for fmt, size in PRIMITIVES.values()}
_NUMPY = {"?": "?", "B": "u1", "b": "i1", "h": "i2", "H": "u2", "i": "i4", "I": "u4", "q": "i8", "Q": "u8",
          "f": "f4", "d": "f8"}


class CdrLayoutError(InfanteError, ValueError):
    """A message definition or a message's bytes that this reader cannot follow; says which."""


@dataclass(frozen=True)
class FieldDef:
    """One field of a message definition: its type (normalized), name, and array kind."""

    type: str
    name: str
    array: str = ""  # "" | "fixed" | "sequence"
    length: int = 0  # elements of a fixed array


def _normal_type(token: str, package: str) -> str:
    base = token.split("<=")[0]
    if base in PRIMITIVES or base in ("string", "wstring"):
        return base
    if base == "Header":
        return "std_msgs/msg/Header"
    parts = base.split("/")
    if len(parts) == 1:
        return f"{package}/msg/{base}"
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return base


def parse_definitions(msgtype: str, schema_text: str) -> dict[str, list[FieldDef]]:
    """Every message type of a ros2msg schema (the type and its dependencies), field by field."""
    defs: dict[str, list[FieldDef]] = {}
    current = msgtype
    for section in _sections(schema_text):
        lines = section.splitlines()
        if lines and lines[0].startswith("MSG: "):
            current = _normal_type(lines[0][5:].strip(), "")
            lines = lines[1:]
        package = current.split("/")[0]
        fields = []
        for raw in lines:
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = line.split()
            if len(tokens) < 2:
                raise CdrLayoutError(f"{current}: cannot read the definition line {raw.strip()!r}")
            if "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
                continue  # a constant
            type_token, name = tokens[0], tokens[1]
            array, length = "", 0
            if type_token.endswith("]"):
                type_token, bracket = type_token[:-1].split("[", 1)
                if bracket == "" or bracket.startswith("<="):
                    array = "sequence"
                else:
                    array, length = "fixed", int(bracket)
            fields.append(FieldDef(_normal_type(type_token, package), name, array, length))
        defs[current] = fields
    return defs


def _sections(text: str) -> list[str]:
    sections, lines = [], []
    for line in text.splitlines():
        if line.startswith("====") and set(line.strip()) == {"="}:
            sections.append("\n".join(lines))
            lines = []
        else:
            lines.append(line)
    sections.append("\n".join(lines))
    return sections


@dataclass
class Layout:
    """Where each leaf of one message sits: name -> (format, offset[, string length]); and what pins it.

    ``checks`` are (offset, value) pairs, the uint32 lengths of its strings and sequences and
    the header's 4 bytes: a message has this layout when its size and all of them match.
    """

    size: int
    endian: str
    leaves: dict[str, tuple] = field(default_factory=dict)
    checks: list[tuple[int, int]] = field(default_factory=list)


def message_layout(data: bytes, msgtype: str, defs: dict[str, list[FieldDef]]) -> Layout:
    """Walk one message's bytes along its definition: the offset of every leaf field."""
    if len(data) < 4:
        raise CdrLayoutError(f"{msgtype}: a message of {len(data)} bytes has no CDR header")
    if data[1] not in (0, 1):
        raise CdrLayoutError(f"{msgtype}: CDR encapsulation {data[:2].hex()} is not plain CDR")
    endian = "<" if data[1] == 1 else ">"
    layout = Layout(len(data), endian)
    layout.checks.append((0, struct.unpack_from("<I", data, 0)[0]))  # the header: same encapsulation
    end = _walk(data, msgtype, defs, 4, "", layout)
    if end > len(data):
        raise CdrLayoutError(f"{msgtype}: the definition runs past the message's {len(data)} bytes")
    return layout


def _align(pos: int, size: int) -> int:
    a = min(size, 8)
    rel = pos - 4
    return pos + (-rel) % a


def _uint32(data: bytes, pos: int, endian: str, msgtype: str) -> int:
    if pos + 4 > len(data):
        raise CdrLayoutError(f"{msgtype}: a length at byte {pos} is past the message's {len(data)} bytes")
    return struct.unpack_from(endian + "I", data, pos)[0]


def _walk(data: bytes, msgtype: str, defs: dict, pos: int, prefix: str, layout: Layout) -> int:
    if msgtype not in defs:
        raise CdrLayoutError(f"the bag's schema has no definition of {msgtype}")
    for f in defs[msgtype]:
        name = prefix + f.name
        if f.array == "sequence":
            pos = _align(pos, 4)
            count = _uint32(data, pos, layout.endian, msgtype)
            layout.checks.append((pos, count))
            pos += 4
            pos = _elements(data, f.type, defs, pos, name, count, layout)
        elif f.array == "fixed":
            pos = _elements(data, f.type, defs, pos, name, f.length, layout)
        else:
            pos = _one(data, f.type, defs, pos, name, layout)
    return pos


def _elements(data, type_name, defs, pos, name, count, layout) -> int:
    if type_name in PRIMITIVES and count:
        fmt, size = PRIMITIVES[type_name]
        pos = _align(pos, size)
        layout.leaves[name] = (fmt, pos, count)
        return pos + size * count
    for i in range(count):
        pos = _one(data, type_name, defs, pos, f"{name}.{i}", layout)
    return pos


def _one(data, type_name, defs, pos, name, layout) -> int:
    if type_name in PRIMITIVES:
        fmt, size = PRIMITIVES[type_name]
        pos = _align(pos, size)
        layout.leaves[name] = (fmt, pos)
        return pos + size
    if type_name == "string":
        pos = _align(pos, 4)
        length = _uint32(data, pos, layout.endian, type_name)
        layout.checks.append((pos, length))
        layout.leaves[name] = ("string", pos + 4, length)
        return pos + 4 + length
    if type_name == "wstring":
        raise CdrLayoutError(f"{name}: wstring fields are not supported")
    return _walk(data, type_name, defs, pos, name + ".", layout)


@dataclass
class TopicColumns:
    """One topic's messages as columns, in log-time order: ``log_time_ns`` and the fields asked for."""

    topic: str
    msgtype: str
    log_time_ns: np.ndarray
    fields: dict[str, np.ndarray]
    layouts: int  # how many byte layouts its messages had (1 for a steady publisher)


def _column(rows: np.ndarray, leaf: tuple, endian: str) -> np.ndarray:
    fmt, offset = leaf[0], leaf[1]
    if fmt == "string":
        length = leaf[2]
        if length <= 1:
            return np.full(rows.shape[0], "", dtype=object)
        chunk = np.ascontiguousarray(rows[:, offset:offset + length - 1])
        return np.array([b.decode("utf-8", "replace") for b in chunk.view(f"S{length - 1}").ravel()], dtype=object)
    dtype = np.dtype(_NUMPY[fmt]).newbyteorder(endian)
    if rows.flags.c_contiguous:  # a strided view of the field in every row: no copy of the rows
        return np.ndarray((rows.shape[0],), dtype, buffer=rows, offset=offset, strides=(rows.strides[0],))
    return np.ascontiguousarray(rows[:, offset:offset + dtype.itemsize]).view(dtype).ravel()


def _array_element(layout: Layout, name: str) -> tuple | None:
    """The leaf of element K of a fixed primitive array asked for as ``name.K`` (None if there is none)."""
    base, _, index = name.rpartition(".")
    leaf = layout.leaves.get(base)
    if not index.isdigit() or leaf is None or leaf[0] == "string" or len(leaf) != 3 or int(index) >= leaf[2]:
        return None
    fmt, offset, _count = leaf
    return fmt, offset + int(index) * PRIMITIVES_BY_FORMAT[fmt]


def columns_of(raws: list[bytes], msgtype: str, defs: dict, wanted: list[str]) -> tuple[dict[str, np.ndarray], int]:
    """The ``wanted`` leaf fields of CDR messages ``raws`` (dotted names), in their order; and the layouts found.

    A field a message does not have (a sequence shorter than the index asked for) reads NaN, or
    "" for a string. An element of a fixed array of primitives is asked for as ``name.K``
    (``pose.covariance.7``).
    """
    n = len(raws)
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
    out: dict[str, np.ndarray] = {}
    layouts = 0
    for size in np.unique(lengths):
        index = np.flatnonzero(lengths == size)
        rows = np.frombuffer(b"".join([raws[i] for i in index]), dtype=np.uint8).reshape(len(index), int(size))
        while len(index):
            layout = message_layout(rows[0].tobytes(), msgtype, defs)
            layouts += 1
            match = np.ones(len(index), dtype=bool)
            for offset, value in layout.checks:
                field_bytes = np.ascontiguousarray(rows[:, offset:offset + 4])
                match &= field_bytes.view("<u4" if offset == 0 else layout.endian + "u4").ravel() == value
            every = bool(match.all())
            matching_rows = rows if every else rows[match]  # one copy per layout, not one per field
            matching_index = index if every else index[match]
            for name in wanted:
                leaf = layout.leaves.get(name) or _array_element(layout, name)
                if name not in out:
                    is_string = leaf is not None and leaf[0] == "string"
                    out[name] = np.full(n, "" if is_string else np.nan, dtype=object if is_string else float)
                if leaf is not None:
                    out[name][matching_index] = _column(matching_rows, leaf, layout.endian)
            index, rows = index[~match], rows[~match]
    for name in wanted:
        out.setdefault(name, np.full(n, np.nan))
    return out, layouts


def read_topic_columns(path: Path, wanted: dict[str, list[str]]) -> dict[str, TopicColumns]:
    """Columns of the topics in ``wanted`` (topic -> dotted leaf names) of one finished MCAP file.

    Raises CdrLayoutError on a message its definition does not fit, and rosbags' ReaderError
    (or a struct/zstd error) on a damaged file: the caller says what to do.
    """
    from rosbags.rosbag2.storage_mcap import McapReader

    reader = McapReader(path)
    reader.open()
    try:
        connections = [c for c in reader.connections if c.topic in wanted]
        raws: dict[int, list[bytes]] = {c.id: [] for c in connections}
        times: dict[int, list[int]] = {c.id: [] for c in connections}
        for connection, log_time, data in reader.messages(connections):
            raws[connection.id].append(data)
            times[connection.id].append(log_time)
        out: dict[str, TopicColumns] = {}
        for c in connections:
            if not raws[c.id]:
                continue
            text = _schema_text(reader, c)
            defs = parse_definitions(c.msgtype, text)
            fields, layouts = columns_of(raws[c.id], c.msgtype, defs, wanted[c.topic])
            previous = out.get(c.topic)
            column = TopicColumns(c.topic, c.msgtype, np.array(times[c.id], dtype=np.int64), fields, layouts)
            out[c.topic] = column if previous is None else _merged(previous, column)
        return out
    finally:
        reader.close()


@dataclass
class RawTopic:
    """One topic's messages as a recorder took them: its type, its ros2msg schema, log times [ns] and CDR bytes."""

    msgtype: str
    schema_text: str
    log_time_ns: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


def columns_from_raw(raw: dict[str, RawTopic], wanted: dict[str, list[str]]) -> dict[str, TopicColumns]:
    """:func:`read_topic_columns` of messages already in memory (what the recorder wrote to the bag).

    Each topic's messages are taken in log-time order (stable: as a reader of the bag gives them).
    """
    out: dict[str, TopicColumns] = {}
    for topic, fields in wanted.items():
        got = raw.get(topic)
        if got is None or not got.data:
            continue
        order = np.argsort(np.array(got.log_time_ns, dtype=np.int64), kind="stable")
        raws = [got.data[i] for i in order]
        columns, layouts = columns_of(raws, got.msgtype, parse_definitions(got.msgtype, got.schema_text), fields)
        out[topic] = TopicColumns(topic, got.msgtype, np.array(got.log_time_ns, dtype=np.int64)[order], columns,
                                  layouts)
    return out


def _schema_text(reader, connection) -> str:
    definition = getattr(connection, "msgdef", None)
    text = getattr(definition, "data", None)
    if isinstance(text, str) and text:
        return text
    for schema in reader.schemas.values():
        if getattr(schema, "name", None) == connection.msgtype:
            data = schema.data
            return data.decode("utf-8", "replace") if isinstance(data, bytes) else str(data)
    raise CdrLayoutError(f"{connection.topic}: the bag stores no ros2msg definition of {connection.msgtype}")


def _merged(a: TopicColumns, b: TopicColumns) -> TopicColumns:
    """Two channels of one topic (a second recording of it) as one, in log-time order."""
    order = np.argsort(np.concatenate([a.log_time_ns, b.log_time_ns]), kind="stable")
    fields = {k: np.concatenate([a.fields[k], b.fields[k]])[order] for k in a.fields}
    return TopicColumns(a.topic, a.msgtype, np.concatenate([a.log_time_ns, b.log_time_ns])[order], fields,
                        a.layouts + b.layouts)
