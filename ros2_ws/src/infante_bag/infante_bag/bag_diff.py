"""Compare two bags topic by topic: message counts, and whether the payloads are identical.

Payloads are compared in each topic's log-time order. Fields that hold wall-clock time differ
between any two runs and are left out of the comparison (:data:`WALL_CLOCK_FIELDS`); every
other topic is compared on its CDR payload, field by field: byte for byte where the bytes are
equal, else every field's bytes (and every string's and sequence's length), not the alignment
padding between them, which a serializer may leave as it found it in memory (rclpy's does;
``bytes_identical`` says whether the padding was the same too). Log times are not compared (the
payloads carry their own header stamps). Pure Python, no rclpy.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path

from infante_core.errors import InfanteError

from infante_bag.bag_reader import _mcap_errors, check_mcap, damaged, mcap_path

#: Message type -> fields holding wall-clock time, which no two runs share.
WALL_CLOCK_FIELDS: dict[str, tuple[str, ...]] = {"infante_msgs/msg/ControllerStatus": ("solve_time_us",)}


@dataclasses.dataclass(frozen=True)
class TopicDiff:
    """One topic's comparison.

    Attributes
    ----------
    topic, msgtype : str
        The topic and its type (``pkg/msg/Type``; the type of bag A where they differ).
    count_a, count_b : int
        Messages on the topic in each bag (0 where a bag lacks the topic).
    identical : bool
        Same type, same count, and every payload equal (wall-clock fields left out).
    first_difference : int or None
        Index (in log-time order) of the first differing message, or None.
    ignored_fields : tuple of str
        The wall-clock fields left out for this type.
    largest_differences : dict
        Where the payloads differ (same type, same count): each numeric field that differs and
        the largest ``|A - B|`` over the messages, in the field's unit, largest first ({} otherwise;
        fixed-size arrays such as covariances are compared whole, not field by field).
    """

    topic: str
    msgtype: str
    count_a: int
    count_b: int
    identical: bool
    first_difference: int | None
    ignored_fields: tuple[str, ...]
    largest_differences: dict[str, float] = dataclasses.field(default_factory=dict)
    bytes_identical: bool = True


class BagDiffError(InfanteError, ValueError):
    """A bag that cannot be compared (missing, not MCAP, unfinished); the message names it."""


def _payloads(bag: Path) -> tuple[dict[str, str], dict[str, list[bytes]]]:
    """Per topic: its type and its payloads in log-time order (raw CDR)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    types: dict[str, str] = {}
    data: dict[str, list[bytes]] = {}
    path = mcap_path(bag)
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                types.setdefault(channel.topic, schema.name if schema is not None else "")
                data.setdefault(channel.topic, []).append(message.data)
    except OSError as exc:
        raise BagDiffError(f"cannot read bag '{bag}': {exc.strerror or exc}") from exc
    except (McapError, *_mcap_errors(), TypeError) as exc:  # the wording `info` gives
        raise damaged(path, exc) from exc
    return types, data


def _normalized(msgtype: str, payloads: list[bytes], schema_text: bytes) -> Iterator[object]:
    """Payloads decoded with their wall-clock fields zeroed (for the types that have them)."""
    from mcap_ros2._dynamic import generate_dynamic

    decode = generate_dynamic(msgtype, schema_text.decode())[msgtype]
    for payload in payloads:
        message = decode(payload)
        for name in WALL_CLOCK_FIELDS[msgtype]:
            setattr(message, name, 0)
        yield repr(message)


def _schemas(bag: Path) -> dict[str, bytes]:
    from mcap.reader import make_reader

    with open(mcap_path(bag), "rb") as stream:
        summary = make_reader(stream).get_summary()
    return {s.name: s.data for s in summary.schemas.values()} if summary is not None else {}


def diff_bags(bag_a: str | Path, bag_b: str | Path) -> list[TopicDiff]:
    """Compare every topic of two bags (directories or ``.mcap`` files).

    Parameters
    ----------
    bag_a, bag_b : str or Path
        The two bags.

    Returns
    -------
    list of TopicDiff
        One per topic found in either bag, sorted by topic name.
    """
    for bag in (bag_a, bag_b):  # a missing, foreign or unfinished file: the one line `info` gives (BagReadError)
        check_mcap(mcap_path(bag))
    types_a, data_a = _payloads(Path(bag_a))
    types_b, data_b = _payloads(Path(bag_b))
    schemas = {**_schemas(Path(bag_b)), **_schemas(Path(bag_a))}
    out = []
    for topic in sorted(set(types_a) | set(types_b)):
        msgtype = types_a.get(topic) or types_b.get(topic, "")
        a, b = data_a.get(topic, []), data_b.get(topic, [])
        ignored = WALL_CLOCK_FIELDS.get(msgtype, ())
        first = None
        if types_a.get(topic) != types_b.get(topic):
            first = 0
        else:
            if ignored:
                pairs = zip(_normalized(msgtype, a, schemas[msgtype]), _normalized(msgtype, b, schemas[msgtype]))
            else:
                pairs = zip(a, b)
            same_fields = _FieldComparison(msgtype, schemas.get(msgtype, b""))
            for index, (x, y) in enumerate(pairs):
                if x != y and (ignored or not same_fields(x, y)):
                    first = index
                    break
            if first is None and len(a) != len(b):
                first = min(len(a), len(b))
        sizes = {}
        if first is not None and len(a) == len(b) and a and types_a.get(topic) == types_b.get(topic):
            sizes = field_differences(msgtype, schemas.get(msgtype, b""), a, b, ignored)
        out.append(TopicDiff(topic, msgtype, len(a), len(b), first is None, first, ignored, sizes,
                             bytes_identical=first is None and (bool(ignored) or a == b)))
    return out


class _FieldComparison:
    """``(x, y) -> bool``: whether two CDR payloads of one type hold the same fields, padding aside.

    The layout (every leaf's offset and size, the length of every string and sequence) comes from
    the bag's own definition (:mod:`infante_bag.cdr_columns`), found once per payload size and
    checked against each pair's length words. A payload the definition does not fit is unequal.
    """

    def __init__(self, msgtype: str, schema_text: bytes):
        from infante_bag.cdr_columns import parse_definitions

        self.msgtype = msgtype
        try:
            self.defs = parse_definitions(msgtype, schema_text.decode("utf-8", "replace"))
        except ValueError:
            self.defs = None
        self._spans: dict[int, tuple] = {}

    def _layout(self, x: bytes):
        from infante_bag.cdr_columns import PRIMITIVES_BY_FORMAT, CdrLayoutError, message_layout

        try:
            layout = message_layout(x, self.msgtype, self.defs)
        except CdrLayoutError:
            return None
        spans = [(offset, 4) for offset, _ in layout.checks]  # the header and every length word
        for leaf in layout.leaves.values():
            fmt, offset = leaf[0], leaf[1]
            if fmt == "string":
                spans.append((offset, leaf[2]))
            else:
                spans.append((offset, PRIMITIVES_BY_FORMAT[fmt] * (leaf[2] if len(leaf) == 3 else 1)))
        return layout.checks, tuple(spans)

    def __call__(self, x: bytes, y: bytes) -> bool:
        if len(x) != len(y) or self.defs is None:
            return False
        cached = self._spans.get(len(x))
        if cached is None or not all(x[o:o + 4] == y[o:o + 4] == v.to_bytes(4, "little" if x[1] else "big")
                                     for o, v in cached[0][1:]):
            cached = self._layout(x)
            if cached is None:
                return False
            self._spans[len(x)] = cached
        return all(x[o:o + n] == y[o:o + n] for o, n in cached[1])


def field_differences(msgtype: str, schema_text: bytes, a: list[bytes], b: list[bytes],
                      ignored: tuple[str, ...] = ()) -> dict[str, float]:
    """The largest ``|A - B|`` of each numeric field that differs between two equally long payload lists."""
    import numpy as np

    from infante_bag.cdr_columns import CdrLayoutError, columns_of, message_layout, parse_definitions

    try:
        defs = parse_definitions(msgtype, schema_text.decode("utf-8", "replace"))
        leaves = message_layout(a[0], msgtype, defs).leaves
    except CdrLayoutError:
        return {}
    names = [n for n, leaf in leaves.items() if leaf[0] != "string" and len(leaf) == 2 and n not in ignored]
    if not names:
        return {}
    col_a, _ = columns_of(a, msgtype, defs, names)
    col_b, _ = columns_of(b, msgtype, defs, names)
    sizes = {}
    for name in names:
        x, y = col_a[name].astype(float), col_b[name].astype(float)
        both_nan = np.isnan(x) & np.isnan(y)
        delta = np.where(both_nan, 0.0, np.abs(x - y))
        largest = float(np.nanmax(np.where(np.isnan(delta), np.inf, delta))) if len(delta) else 0.0
        if largest > 0:
            sizes[name] = largest
    return dict(sorted(sizes.items(), key=lambda item: -item[1]))
