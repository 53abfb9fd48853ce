"""Messages of a fixed byte layout, serialized once and then only patched: bytes for ``publish``.

Why: the simulator publishes five messages per 0.01 s step. rclpy's typed ``publish`` converts
the Python message to C and serializes it every time (27 us for an Odometry here, most of it
the two 36-element covariances that never change); ``publish(bytes)`` hands pre-serialized CDR
straight to the middleware (4 us). The bytes must say exactly what rclpy's would, so nothing is
written by hand: the template is rclpy's own serialization of a message with every
constant part set (frame ids, covariances, the source string), and the fields that change are
found in it by serializing again with a unique sentinel in each (a field's CDR is its value's
bytes at its aligned offset, little endian). A message whose variable fields are numbers only
keeps one layout, which is what makes this exact; strings that change are not supported. (The
alignment padding is whatever rclpy's serializer left there, as in every typed publish: readers
skip it.)

:class:`CdrTemplate` is tested against ``rclpy.serialization``: the message it encodes
deserializes to the typed one, field for field, and every byte of every field is the same
(tests/test_cdr_templates.py).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

from rclpy.serialization import deserialize_message, serialize_message

#: Field kinds this supports: the ROS type name -> struct format character.
_FORMATS = {"double": "d", "float": "f", "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q"}


def _owner_and_name(msg, path: str):
    *parents, name = path.split(".")
    owner = msg
    for part in parents:
        owner = owner[int(part)] if part.isdigit() else getattr(owner, part)
    return owner, name


def _field_format(owner, name: str, path: str, msgtype: str) -> str:
    kind = owner.get_fields_and_field_types().get(name)
    if kind not in _FORMATS:
        raise ValueError(f"field '{path}' of {msgtype} is {kind!r}; a template patches only {sorted(_FORMATS)}")
    return _FORMATS[kind]


def _sentinel(fmt: str, index: int):
    if fmt in "df":
        return (1.0 + index / 1024.0) * (2.0 ** -100 if fmt == "d" else 2.0 ** -60)
    return 0x5A5A0000 + index if fmt in "iIqQ" else index


class CdrTemplate:
    """One message type's CDR with ``fields`` (dotted paths, numbers) patched per call of :meth:`encode`.

    ``template``: a message with every other field as it will always be (it is copied by
    serialization: changing it afterwards changes nothing). ``encode(*values)`` takes the values
    in the order of ``fields`` and returns the message's bytes (one ``struct.pack``: :func:`_packer`).
    """

    def __init__(self, template, fields: Sequence[str]):
        self.msgtype = type(template)
        self.fields = tuple(fields)
        probe = _copy(template)
        formats = []
        for index, path in enumerate(self.fields):
            owner, name = _owner_and_name(probe, path)
            fmt = _field_format(owner, name, path, self.msgtype.__name__)
            formats.append(fmt)
            setattr(owner, name, _sentinel(fmt, index))
        marked = serialize_message(probe)
        offsets = []
        for index, (path, fmt) in enumerate(zip(self.fields, formats)):
            pattern = struct.pack("<" + fmt, _sentinel(fmt, index))
            at = marked.find(pattern)
            if at < 0 or marked.find(pattern, at + 1) >= 0:
                raise ValueError(f"field '{path}' of {self.msgtype.__name__}: its place in the CDR is not unique")
            offsets.append(at)
        base = serialize_message(template)
        self.size = len(marked)
        if len(base) != self.size:
            raise ValueError(f"{self.msgtype.__name__}: the template's layout changes with its values")
        self.offsets = tuple(offsets)
        self.encode = _packer(self.msgtype.__name__, base, offsets, formats)


def _packer(name: str, base: bytes, offsets: Sequence[int], formats: Sequence[str]) -> Callable[..., bytes]:
    """``encode(*values)``: one ``struct.pack`` of the whole message, the template's bytes between the fields.

    The format runs through the message in byte order: each stretch of constant bytes is an
    ``Ns`` item (given the template's bytes), each field its own item, little endian with no
    padding of struct's own; so one C call builds the message. The function is generated once
    (as ``collections.namedtuple`` generates its methods): its source holds only indices.
    """
    order = sorted(range(len(offsets)), key=offsets.__getitem__)
    fmt, args, constants, position = ["<"], [], {}, 0
    for i in order:
        gap = offsets[i] - position
        if gap:
            fmt.append(f"{gap}s")
            constants[f"c{len(constants)}"] = base[position:offsets[i]]
            args.append(f"c{len(constants) - 1}")
        fmt.append(formats[i])
        args.append(f"values[{i}]")
        position = offsets[i] + struct.calcsize("<" + formats[i])
    if position < len(base):
        fmt.append(f"{len(base) - position}s")
        constants[f"c{len(constants)}"] = base[position:]
        args.append(f"c{len(constants) - 1}")
    packer = struct.Struct("".join(fmt))
    if packer.size != len(base):
        raise ValueError(f"{name}: the fields overlap in the CDR")
    count = len(offsets)
    source = (f"def encode(*values):\n"
              f"    if len(values) != {count}:\n"
              f"        raise ValueError(f\"{{name}}: {{len(values)}} values for {count} fields\")\n"
              f"    return pack({', '.join(args)})\n")
    namespace = {"pack": packer.pack, "name": name, **constants}
    exec(source, namespace)  # noqa: S102 - generated above from integers and names of this module
    encode = namespace["encode"]
    encode.__doc__ = ("The message's CDR with ``values`` (in the order of the template's fields) in place; "
                      "struct.error when a value does not fit its field (a float for an int32, 2**40 for one).")
    return encode


def raw_sender(publisher) -> Callable[[bytes], None]:
    """``publisher``'s publish of serialized bytes, without ``Publisher.publish``'s per-call checks.

    ``Publisher.publish(data)`` enters the handle's context and tests the argument's type each
    time, then calls the handle's ``publish_raw``; at 500 messages per sim second that is a tenth
    of the simulator's own time. This is the same call, for a publisher that lives as long as its
    node (the executor never destroys it while a callback runs).
    """
    return publisher.handle.publish_raw


def _copy(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def stamp_parts(seconds: float) -> tuple[int, int]:
    """Sim time [s] -> (sec, nanosec) of a ``builtin_interfaces/Time``, rounded to the nanosecond (as time_to_ros)."""
    return divmod(round(seconds * 1e9), 1_000_000_000)
