"""The protobuf wire format, as much of it as FRI needs, written from the encoding rules (proto2).

A field is a key varint (field_number << 3 | wire_type) and a value: wire type 0 varint, 1 fixed 64-bit
(a little-endian double here), 2 length-delimited (an embedded message, a string or a packed repeated field),
5 fixed 32-bit. Groups (wire types 3, 4) are not used by FRI and are refused. Every reader takes
(buf, start, end) and raises FriDecodeError, never IndexError or struct.error, on malformed input.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from itertools import chain
from operator import itemgetter
from typing import Any

import numpy as np

from controller.backends.fri.errors import FriDecodeError

VARINT, FIXED64, LEN, FIXED32 = 0, 1, 2, 5
UINT32_MAX = 0xFFFF_FFFF
_U64 = 1 << 64

Field = tuple[int, int, int, int]  # (field number, wire type, a, b): varint: (value, 0); others: [a, b) of the value


def read_varint(buf: bytes, pos: int, end: int) -> tuple[int, int]:
    """(value, position after it) of the varint at pos; at most 10 bytes and below 2**64."""
    b = buf[pos] if pos < end else -1
    if 0 <= b < 0x80:
        return b, pos + 1
    result, shift = 0, 0
    while True:
        if pos >= end:
            raise FriDecodeError("truncated varint")
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            if result >= _U64:
                raise FriDecodeError("varint beyond 64 bits")
            return result, pos
        shift += 7
        if shift >= 70:
            raise FriDecodeError("varint longer than 10 bytes")


def scan(buf: bytes, start: int, end: int, where: str) -> list[Field]:
    """Every field of the message in buf[start:end], in wire order."""
    fields: list[Field] = []
    append = fields.append
    pos = start
    while pos < end:
        key = buf[pos]  # one byte for field numbers below 16 (all of FRI's)
        if key < 0x80:
            pos += 1
        else:
            key, pos = read_varint(buf, pos, end)
        number, wire = key >> 3, key & 7
        if number == 0 or number > 0x1FFF_FFFF:
            raise FriDecodeError(f"{where}: invalid field number {number}")
        if wire == VARINT or wire == LEN:
            value = buf[pos] if pos < end else 0x80
            if value < 0x80:
                pos += 1
            else:
                value, pos = read_varint(buf, pos, end)
            if wire == VARINT:
                append((number, VARINT, value, 0))
                continue
            a, pos = pos, pos + value
        elif wire == FIXED64:
            a, pos = pos, pos + 8
        elif wire == FIXED32:
            a, pos = pos, pos + 4
        else:
            raise FriDecodeError(f"{where}: field {number} has wire type {wire} (groups are not FRI)")
        if pos > end:
            raise FriDecodeError(f"{where}: field {number} runs past the end ({pos - end} bytes missing)")
        append((number, wire, a, pos))
    return fields


class Fields:
    """One message's fields in one pass: the last value of each varint field, the [a, b) ranges of each LEN
    field (all of them, in order: repeated fields, or a singular message sent twice), the position of the
    last fixed64 of each field, and every varint of the field number `repeated` (an unpacked repeated enum)."""

    __slots__ = ("fixed64", "lens", "repeated", "varints", "where")

    def __init__(self, buf: bytes, start: int, end: int, where: str, repeated: int = 0) -> None:
        self.where = where
        varints: dict[int, int] = {}
        lens: dict[int, list[tuple[int, int]]] = {}
        fixed64: dict[int, int] = {}
        rep: list[int] = []
        pos = start
        while pos < end:
            key = buf[pos]  # one byte for field numbers below 16 (all of FRI's)
            if key < 0x80:
                pos += 1
            else:
                key, pos = read_varint(buf, pos, end)
            number, wire = key >> 3, key & 7
            if number == 0 or number > 0x1FFF_FFFF:
                raise FriDecodeError(f"{where}: invalid field number {number}")
            if wire == VARINT or wire == LEN:
                value = buf[pos] if pos < end else 0x80
                if value < 0x80:
                    pos += 1
                else:
                    value, pos = read_varint(buf, pos, end)
                if wire == VARINT:
                    varints[number] = value
                    if number == repeated:
                        rep.append(value)
                    continue
                a, pos = pos, pos + value
                if pos <= end:
                    if number in lens:
                        lens[number].append((a, pos))
                    else:
                        lens[number] = [(a, pos)]
            elif wire == FIXED64:
                fixed64[number] = pos
                pos += 8
            elif wire == FIXED32:
                pos += 4
            else:
                raise FriDecodeError(f"{where}: field {number} has wire type {wire} (groups are not FRI)")
            if pos > end:
                raise FriDecodeError(f"{where}: field {number} runs past the end ({pos - end} bytes missing)")
        self.varints, self.lens, self.fixed64, self.repeated = varints, lens, fixed64, rep

    def required(self, number: int, name: str) -> int:
        """The varint of a required field; FriDecodeError if absent."""
        try:
            return self.varints[number]
        except KeyError:
            raise FriDecodeError(f"{self.where}: required field {name} ({number}) missing") from None

    def only_varint(self, numbers: tuple[int, ...]) -> None:
        """FriDecodeError if one of `numbers` arrived with another wire type than varint."""
        for n in numbers:
            if n in self.lens or n in self.fixed64:
                raise FriDecodeError(f"{self.where}: field {n} is not a varint")


def read_three_varints(buf: bytes, start: int, end: int) -> tuple[int, int, int] | None:
    """Fields 1, 2, 3 as varints, in this order and nothing else, in buf[start:end] (a MessageHeader as
    usually written): their values, or None if laid out otherwise."""
    if start >= end or buf[start] != 0x08:
        return None
    a, pos = read_varint(buf, start + 1, end)
    if pos >= end or buf[pos] != 0x10:
        return None
    b, pos = read_varint(buf, pos + 1, end)
    if pos >= end or buf[pos] != 0x18:
        return None
    c, pos = read_varint(buf, pos + 1, end)
    return (a, b, c) if pos == end else None


def as_uint32(value: int, where: str) -> int:
    """A uint32 field's value; FriDecodeError beyond 2**32 - 1."""
    if value > UINT32_MAX:
        raise FriDecodeError(f"{where} = {value} beyond uint32")
    return value


def as_int32(value: int) -> int:
    """An int32 (or enum) field's value: negative numbers arrive as 64-bit two's complement varints."""
    return value - _U64 if value >= 1 << 63 else value


def join_ranges(buf: bytes, ranges: Sequence[tuple[int, int]]) -> tuple[bytes, int, int]:
    """A singular message field seen more than once is merged (proto2): its encodings concatenated."""
    if len(ranges) == 1:
        return buf, ranges[0][0], ranges[0][1]
    joined = b"".join(buf[a:b] for a, b in ranges)
    return joined, 0, len(joined)


_UNPACKED7 = struct.Struct("<" + "Bd" * 7)  # key 0x09 (field 1, fixed64) before each of 7 doubles
_NINES = (9,) * 7
_PACKED7 = struct.Struct("<BB7d")  # key 0x0A (field 1, LEN), length 56, 7 doubles


def read_doubles(buf: bytes, start: int, end: int, where: str) -> list[float]:
    """The doubles of field 1 (JointValues.value, CartesianVector.element) in buf[start:end], packed, unpacked
    or both (proto2 parsers accept either); other fields are skipped."""
    n = end - start
    if n == 63 and buf[start] == 0x09:
        v = _UNPACKED7.unpack_from(buf, start)
        if v[0::2] == (9,) * 7:
            return list(v[1::2])
    elif n == 58 and buf[start] == 0x0A and buf[start + 1] == 56:
        return list(_PACKED7.unpack_from(buf, start)[2:])
    out: list[float] = []
    for number, wire, a, b in scan(buf, start, end, where):
        if number != 1:
            continue
        if wire == FIXED64:
            out.append(struct.unpack_from("<d", buf, a)[0])
        elif wire == LEN:
            if (b - a) % 8:
                raise FriDecodeError(f"{where}: packed doubles of {b - a} bytes (not a multiple of 8)")
            out.extend(struct.unpack_from(f"<{(b - a) // 8}d", buf, a))
        else:
            raise FriDecodeError(f"{where}: value field with wire type {wire}, expected a double")
    return out


def _layout(packed: bool) -> tuple[struct.Struct, itemgetter[Any], tuple[int, ...], itemgetter[Any]]:
    """JointValues fields 1..5 in order (monitorData as a robot sends it): the struct, the indices of its key
    and length bytes, their expected values, the indices of the 35 doubles."""
    block = "BBBB7d" if packed else "BB" + "Bd" * 7
    st = struct.Struct("<" + block * 5)
    keys: list[int] = []
    expected: list[int] = []
    values: list[int] = []
    i = 0
    for n in range(1, 6):
        head = (n << 3 | LEN, 58, 0x0A, 56) if packed else (n << 3 | LEN, 63)
        for b in head:
            keys.append(i)
            expected.append(b)
            i += 1
        for _ in range(7):
            if not packed:
                keys.append(i)
                expected.append(0x09)
                i += 1
            values.append(i)
            i += 1
    return st, itemgetter(*keys), tuple(expected), itemgetter(*values)


_LAYOUTS = tuple(_layout(p) for p in (False, True))


def read_five_vectors(buf: bytes, start: int, end: int) -> tuple[np.ndarray, int] | None:
    """The usual start of monitorData, checked byte for byte: fields 1..5, each 7 doubles, all unpacked or all
    packed, in one struct read. (values (5, 7) read-only, finite; position after them), or None if the bytes are
    laid out otherwise (the caller then parses the general way). FriDecodeError if a value is not finite."""
    for st, keys, expected, values in _LAYOUTS:
        if end - start >= st.size:
            t = st.unpack_from(buf, start)
            if keys(t) == expected:
                arr = np.array(values(t)).reshape(5, 7)
                if not np.isfinite(arr).all():
                    raise FriDecodeError("monitorData: a joint value is not finite")
                arr.flags.writeable = False
                return arr, start + st.size
    return None


def read_vector(buf: bytes, start: int, end: int, count: int, where: str) -> np.ndarray:
    """Exactly `count` finite doubles (read_doubles) as a read-only float64 array (count,)."""
    values = read_doubles(buf, start, end, where)
    if len(values) != count:
        raise FriDecodeError(f"{where}: {len(values)} values, expected exactly {count}")
    if not all(map(math.isfinite, values)):
        raise FriDecodeError(f"{where}: a value is not finite ({values})")
    arr = np.array(values)
    arr.flags.writeable = False
    return arr


def write_varint(value: int) -> bytes:
    """The varint encoding of 0 <= value < 2**64."""
    if value < 0x80:
        return bytes((value,))
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def write_len(number: int, payload: bytes) -> bytes:
    """A length-delimited field (number < 16: one key byte)."""
    return bytes((number << 3 | LEN,)) + write_varint(len(payload)) + payload


def write_varint_field(number: int, value: int) -> bytes:
    """A varint field (number < 16); negative int32 values as 64-bit two's complement."""
    return bytes((number << 3,)) + write_varint(value % _U64)


def write_doubles(values: Sequence[float], packed: bool) -> bytes:
    """Field 1 of JointValues / CartesianVector: one key per value (unpacked, as KUKA's client writes joint
    values) or one packed field."""
    n = len(values)
    if packed:
        return bytes((0x0A,)) + write_varint(8 * n) + struct.pack(f"<{n}d", *values)
    if n == 7:
        return _UNPACKED7.pack(*chain.from_iterable(zip(_NINES, values, strict=True)))
    return b"".join(b"\x09" + struct.pack("<d", v) for v in values)
