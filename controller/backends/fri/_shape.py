"""The layout of a monitoring message, learnt once and reused: a robot sends the same fields in the same order
every cycle, and only the values change.

learn(buf) marks, in a message the general decoder has accepted, the bytes that may change from one cycle to
the next: the doubles of the joint vectors (and ipoData.trackingPerformance) and the varints of the sequence
counters and the timestamp. Every other byte (keys, lengths, enums, send period, ...) is the layout's
skeleton. Shape.read(buf) then accepts a datagram of the same length whose skeleton bytes are all equal (one
masked integer comparison) and whose varints end where they ended: it has the same fields, enums and lengths
as the learnt one, which the general decoder accepted, so only the changing values need reading and checking
(finite doubles, uint32 counters, nanoseconds below 1e9). Anything else returns None and goes to the general
decoder. A message with IO values, transformations, a checksum, unknown or repeated fields is never learnt.
"""

from __future__ import annotations

import math
import struct
from operator import itemgetter
from typing import NamedTuple

import numpy as np

from controller.backends.fri import _wire as w
from controller.backends.fri.errors import FriDecodeError

# roles of the joint vectors: (top-level field, monitorData or ipoData field)
VECTOR_ROLES = ((3, 1), (3, 2), (3, 3), (3, 4), (3, 5), (5, 1))  # measured q, measured tau, commanded q, ...
_VARINTS = ("sequence", "reflected", "sec", "nanosec")


class Values(NamedTuple):
    """What changes between cycles: counters, timestamp parts (None if not sent), vectors by role (7,) each."""

    sequence: int
    reflected: int
    sec: int | None
    nanosec: int | None
    vectors: dict[tuple[int, int], np.ndarray]


def _fields(buf: bytes, start: int, end: int) -> list[tuple[int, int, int, int]]:
    """(number, wire type, value start, value end) of every field; varints too (their bytes)."""
    out = []
    pos = start
    while pos < end:
        key, pos = w.read_varint(buf, pos, end)
        number, wire = key >> 3, key & 7
        if wire == w.VARINT:
            _, b = w.read_varint(buf, pos, end)
            out.append((number, wire, pos, b))
        elif wire == w.LEN:
            length, a = w.read_varint(buf, pos, end)
            b = a + length
            out.append((number, wire, a, b))
        elif wire == w.FIXED64:
            a, b = pos, pos + 8
            out.append((number, wire, a, b))
        else:
            raise FriDecodeError("not learnt")  # fixed32 or groups: nothing FRI sends
        pos = b
    return out


class Shape:
    """A learnt layout (see the module docstring); built by learn()."""

    def __init__(
        self,
        buf: bytes,
        variable: bytearray,
        doubles: list[tuple[int, tuple[int, int] | None]],
        varints: dict[str, tuple[int, int]],
    ) -> None:
        self.size = len(buf)
        mask = bytes(0 if v else 0xFF for v in variable)
        self._mask = int.from_bytes(mask, "little")
        self._skeleton = int.from_bytes(buf, "little") & self._mask
        doubles.sort()
        fmt, pos = "<", 0
        for offset, _ in doubles:
            fmt += f"{offset - pos}xd" if offset > pos else "d"
            pos = offset + 8
        self._struct = struct.Struct(fmt)
        self._roles = [role for role in VECTOR_ROLES if any(r == role for _, r in doubles)]
        picks = [i for role in self._roles for i, (_, r) in enumerate(doubles) if r == role]
        self._vector_values = itemgetter(*picks)
        self._varints = [varints.get(name) for name in _VARINTS]  # (start, end) of each, None if not sent

    def read(self, buf: bytes) -> Values | None:
        """The changing values of `buf` if it has this layout, else None. FriDecodeError if a value is invalid."""
        if len(buf) != self.size or int.from_bytes(buf, "little") & self._mask != self._skeleton:
            return None
        ints: list[int | None] = []
        for spec in self._varints:
            if spec is None:
                ints.append(None)
                continue
            start, end = spec
            value, stop = w.read_varint(buf, start, len(buf))
            if stop != end:
                return None  # a varint of another length: not this layout
            ints.append(value)
        seq, reflected, sec, nanosec = ints
        if seq is None or reflected is None:  # learn() requires both
            return None
        for name, counter in (("sequenceCounter", seq), ("reflectedSequenceCounter", reflected), ("sec", sec)):
            if counter is not None:
                w.as_uint32(counter, name)
        if nanosec is not None and nanosec >= 1_000_000_000:
            raise FriDecodeError(f"monitorData.timestamp.nanosec = {nanosec}, expected below 1e9")
        t = self._struct.unpack_from(buf)
        if not math.isfinite(sum(t)) and not all(map(math.isfinite, t)):  # the sum alone can overflow
            raise FriDecodeError("a joint value is not finite")
        arr = np.array(self._vector_values(t)).reshape(len(self._roles), 7)
        arr.flags.writeable = False
        return Values(seq, reflected, sec, nanosec, {role: arr[i] for i, role in enumerate(self._roles)})


def learn(buf: bytes) -> Shape | None:
    """The layout of `buf`, a monitoring message the general decoder accepted; None if not learnable."""
    try:
        return _learn(buf)
    except (FriDecodeError, KeyError, IndexError, ValueError):
        return None


def _joint_doubles(buf: bytes, a: int, b: int) -> list[int]:
    out = []
    for number, wire, va, vb in _fields(buf, a, b):
        if number != 1:
            raise FriDecodeError("not learnt")
        if wire == w.FIXED64:
            out.append(va)
        elif wire == w.LEN:
            out.extend(range(va, vb, 8))
        else:
            raise FriDecodeError("not learnt")
    return out


def _learn(buf: bytes) -> Shape | None:
    variable = bytearray(len(buf))
    doubles: list[tuple[int, tuple[int, int] | None]] = []
    varints: dict[str, tuple[int, int]] = {}

    def mark(a: int, b: int) -> None:
        variable[a:b] = b"\x01" * (b - a)

    def once(fields: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
        numbers = [f[0] for f in fields]
        if len(set(numbers)) != len(numbers):
            raise FriDecodeError("not learnt")  # repeated or merged fields
        return fields

    def vector(top: int, number: int, a: int, b: int) -> None:
        for offset in _joint_doubles(buf, a, b):
            doubles.append((offset, (top, number)))
            mark(offset, offset + 8)

    for number, wire, a, b in once(_fields(buf, 0, len(buf))):
        if wire != w.LEN:
            raise FriDecodeError("not learnt")
        inner = _fields(buf, a, b)
        if number in (1, 3, 5):
            once(inner)
        if number == 1:
            for n, _, va, vb in inner:
                if n in (2, 3):
                    varints["sequence" if n == 2 else "reflected"] = (va, vb)
                    mark(va, vb)
        elif number in (2, 4):
            pass  # robotInfo, connectionInfo: enums and counts, all skeleton
        elif number == 3:
            for n, _, va, vb in inner:
                if 1 <= n <= 5:
                    vector(3, n, va, vb)
                elif n == 15:
                    for tn, _, ta, tb in once(_fields(buf, va, vb)):
                        if tn not in (1, 2):
                            raise FriDecodeError("not learnt")
                        varints["sec" if tn == 1 else "nanosec"] = (ta, tb)
                        mark(ta, tb)
                else:
                    raise FriDecodeError("not learnt")
        elif number == 5:
            for n, wire2, va, vb in inner:
                if n == 1:
                    vector(5, 1, va, vb)
                elif n == 12 and wire2 == w.FIXED64:
                    doubles.append((va, None))
                    mark(va, vb)
                elif n not in (10, 11):
                    raise FriDecodeError("not learnt")
        elif number == 15:
            if any(n != 1 for n, _, _, _ in inner):
                raise FriDecodeError("not learnt")  # a checksum changes with the content
        else:
            raise FriDecodeError("not learnt")
    if "sequence" not in varints or "reflected" not in varints or not doubles:
        return None
    return Shape(buf, variable, doubles, varints)
