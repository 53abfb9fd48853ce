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
from collections.abc import Sequence

from rclpy.serialization import serialize_message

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
    in the order of ``fields`` and returns the message's bytes.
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
        self.size = len(marked)
        if len(serialize_message(template)) != self.size:
            raise ValueError(f"{self.msgtype.__name__}: the template's layout changes with its values")
        self._base = bytearray(serialize_message(template))
        # consecutive fields that sit back to back are packed by one struct: one pack_into per run
        order = sorted(range(len(self.fields)), key=offsets.__getitem__)
        runs: list[list[int]] = []
        for i in order:
            if runs and offsets[runs[-1][-1]] + struct.calcsize(formats[runs[-1][-1]]) == offsets[i]:
                runs[-1].append(i)
            else:
                runs.append([i])
        self.offsets = tuple(offsets)
        self._runs = tuple((struct.Struct("<" + "".join(formats[i] for i in run)), offsets[run[0]], tuple(run))
                           for run in runs)
        # the common case of fields given in their byte order: slices of the arguments, no reordering
        self._in_order = order == list(range(len(self.fields)))
        self._slices = []
        start = 0
        for packer, offset, run in self._runs:
            self._slices.append((packer.pack_into, offset, start, start + len(run)))
            start += len(run)

    def encode(self, *values) -> bytes:
        """The message's CDR with ``values`` (in the order of ``fields``) in place.

        Raises struct.error when a value does not fit its field (a float for an int32, 2**40 for one).
        """
        if len(values) != len(self.fields):
            raise ValueError(f"{self.msgtype.__name__}: {len(values)} values for {len(self.fields)} fields")
        buffer = self._base
        if self._in_order:
            for pack_into, offset, start, stop in self._slices:
                pack_into(buffer, offset, *values[start:stop])
        else:
            for packer, offset, run in self._runs:
                packer.pack_into(buffer, offset, *(values[i] for i in run))
        return bytes(buffer)


def _copy(msg):
    from rclpy.serialization import deserialize_message

    return deserialize_message(serialize_message(msg), type(msg))


def stamp_parts(seconds: float) -> tuple[int, int]:
    """Sim time [s] -> (sec, nanosec) of a ``builtin_interfaces/Time``, rounded to the nanosecond (as time_to_ros)."""
    return divmod(round(seconds * 1e9), 1_000_000_000)
