"""FRI messages: round trips, packed and unpacked equivalence, every validation firing, no exception other
than FriDecodeError on any input, and agreement with an independent codec (the protobuf package)."""

from __future__ import annotations

import dataclasses
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.backends.fri import _wire as w
from controller.backends.fri import protocol as _protocol
from controller.backends.fri.errors import FriDecodeError, FriIdentifierError
from controller.backends.fri.protocol import (
    COMMAND_MESSAGE_ID,
    MONITOR_MESSAGE_ID,
    ClientCommandMode,
    CommandMessage,
    ConnectionQuality,
    ControlMode,
    DriveState,
    MonitoringMessage,
    OperationMode,
    SafetyState,
    SessionState,
    decode_command,
    decode_monitoring,
    encode_command,
    encode_monitoring,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
joints = st.lists(finite, min_size=7, max_size=7).map(np.array)
u32 = st.integers(0, 2**32 - 1)


def optional(s: st.SearchStrategy[object]) -> st.SearchStrategy[object]:
    return st.none() | s


monitoring = st.builds(
    MonitoringMessage,
    sequence_counter=u32,
    reflected_sequence_counter=u32,
    session_state=st.sampled_from(SessionState),
    quality=st.sampled_from(ConnectionQuality),
    measured_q_rad=joints,
    measured_torque_nm=joints,
    external_torque_nm=joints,
    send_period_ms=optional(u32),
    receive_multiplier=optional(u32),
    safety_state=optional(st.sampled_from(SafetyState)),
    operation_mode=optional(st.sampled_from(OperationMode)),
    drive_states=st.just(()) | st.lists(st.sampled_from(DriveState), min_size=7, max_size=7).map(tuple),
    control_mode=optional(st.sampled_from(ControlMode)),
    client_command_mode=optional(st.sampled_from(ClientCommandMode)),
    commanded_q_rad=optional(joints),
    commanded_torque_nm=optional(joints),
    ipo_q_rad=optional(joints),
    timestamp_s=optional(st.integers(0, 2**32 - 1).map(lambda s: s + 0.25)),
)
commands = st.builds(
    CommandMessage,
    sequence_counter=u32,
    reflected_sequence_counter=u32,
    joint_position_rad=joints,
    joint_torque_nm=optional(joints),
    wrench=optional(st.lists(finite, min_size=6, max_size=6).map(np.array)),
)


def same(a: object, b: object) -> bool:
    """Dataclass equality with arrays compared by value."""
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if x is None or y is None or not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


def sample_monitoring(**changes: object) -> MonitoringMessage:
    q = np.linspace(-1.0, 1.0, 7)
    base = MonitoringMessage(
        sequence_counter=300,
        reflected_sequence_counter=299,
        session_state=SessionState.COMMANDING_ACTIVE,
        quality=ConnectionQuality.EXCELLENT,
        measured_q_rad=q,
        measured_torque_nm=2 * q,
        external_torque_nm=0.1 * q,
        send_period_ms=1,
        receive_multiplier=1,
        safety_state=SafetyState.NORMAL,
        operation_mode=OperationMode.T1,
        drive_states=(DriveState.ACTIVE,) * 7,
        control_mode=ControlMode.JOINT_IMPEDANCE,
        client_command_mode=ClientCommandMode.TORQUE,
        commanded_q_rad=q,
        commanded_torque_nm=q,
        ipo_q_rad=q + 0.01,
        timestamp_s=1234.5,
    )
    return dataclasses.replace(base, **changes)


def split_fields(buf: bytes) -> list[bytes]:
    """The encoded fields (key and value) of one message, in wire order."""
    out, pos = [], 0
    for _, wire, _, b in w.scan(buf, 0, len(buf), "test"):
        if wire == w.VARINT:
            _, pos2 = w.read_varint(buf, pos, len(buf))
            _, b = w.read_varint(buf, pos2, len(buf))
        out.append(buf[pos:b])
        pos = b
    return out


def field(number: int, payload: bytes) -> bytes:
    return w.write_len(number, payload)


# --- round trips -----------------------------------------------------------------------------------------


@settings(max_examples=300)
@given(monitoring, st.booleans())
def test_monitoring_round_trip(msg: MonitoringMessage, packed: bool) -> None:
    data = encode_monitoring(msg, packed=packed)
    assert len(data) <= 1500
    assert same(decode_monitoring(data), msg)


@settings(max_examples=300)
@given(commands, st.booleans())
def test_command_round_trip(msg: CommandMessage, packed: bool) -> None:
    assert same(decode_command(encode_command(msg, packed=packed)), msg)


@given(monitoring)
def test_packed_and_unpacked_decode_the_same(msg: MonitoringMessage) -> None:
    unpacked, packed = encode_monitoring(msg), encode_monitoring(msg, packed=True)
    assert packed != unpacked and len(packed) < len(unpacked)
    assert same(decode_monitoring(packed), decode_monitoring(unpacked))


def test_joint_values_are_written_unpacked_and_the_wrench_packed_as_kukas_client_does() -> None:
    q = np.arange(7.0)
    data = encode_command(
        CommandMessage(sequence_counter=1, reflected_sequence_counter=2, joint_position_rad=q, wrench=np.ones(6))
    )
    assert w.write_len(1, b"".join(b"\x09" + struct.pack("<d", v) for v in q)) in data
    assert w.write_len(2, b"\x0a\x30" + struct.pack("<6d", *np.ones(6))) in data


@given(monitoring, st.randoms())
def test_monitor_data_fields_in_any_order_decode_the_same(msg: MonitoringMessage, rnd: object) -> None:
    """The decoder's fast path (the usual field order) and its general path agree."""
    top = split_fields(encode_monitoring(msg))
    monitor = top[2]
    _, pos = w.read_varint(monitor, 1, len(monitor))
    parts = split_fields(monitor[pos:])
    rnd.shuffle(parts)  # type: ignore[attr-defined]
    top[2] = field(3, b"".join(parts))
    assert same(decode_monitoring(b"".join(top)), msg)


def test_mixed_packed_and_unpacked_values_and_a_message_sent_twice_are_merged() -> None:
    msg = sample_monitoring()
    top = split_fields(encode_monitoring(msg))
    q = [0.5] * 7
    first = b"\x0a" + w.write_varint(24) + struct.pack("<3d", *q[:3])  # 3 packed
    rest = b"".join(b"\x09" + struct.pack("<d", v) for v in q[3:])  # 4 unpacked
    extra = field(3, field(1, first + rest))
    # monitorData sent twice: the first copy lacks measuredJointPosition, the second has only it (proto2 merge)
    monitor = top[2]
    _, pos = w.read_varint(monitor, 1, len(monitor))
    without_q = b"".join(p for p in split_fields(monitor[pos:]) if p[0] != 0x0A)
    data = b"".join([top[0], top[1], field(3, without_q), extra, *top[3:]])
    out = decode_monitoring(data)
    assert np.array_equal(out.measured_q_rad, q)
    assert np.array_equal(out.measured_torque_nm, msg.measured_torque_nm)


def test_unknown_fields_are_skipped() -> None:
    data = encode_monitoring(sample_monitoring())
    junk = w.write_varint_field(9, 123) + field(10, b"abc") + b"\x5d" + b"\x00" * 4 + b"\x61" + b"\x00" * 8
    assert same(decode_monitoring(data + junk), sample_monitoring())


def test_decoded_arrays_are_read_only() -> None:
    out = decode_monitoring(encode_monitoring(sample_monitoring()))
    with pytest.raises(ValueError):
        out.measured_q_rad[0] = 1.0


# --- validation ------------------------------------------------------------------------------------------


def monitoring_with(number: int, sub_number: int, payload: bytes | None) -> bytes:
    """A valid monitoring message with one sub-field of top-level field `number` replaced (None: removed)."""
    top = split_fields(encode_monitoring(sample_monitoring()))
    for i, part in enumerate(top):
        if part[0] >> 3 == number:
            _, pos = w.read_varint(part, 1, len(part))
            subs = [p for p in split_fields(part[pos:]) if p[0] >> 3 != sub_number]
            if payload is not None:
                subs.append(payload)
            top[i] = field(number, b"".join(subs))
    return b"".join(top)


def joint_payload(n: int, value: float = 0.1) -> bytes:
    return w.write_doubles([value] * n, packed=False)


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (monitoring_with(3, 1, field(1, joint_payload(6))), "6 values, expected exactly 7"),
        (monitoring_with(3, 1, field(1, joint_payload(8))), "8 values, expected exactly 7"),
        (monitoring_with(3, 2, field(2, joint_payload(7, float("nan")))), "not finite"),
        (monitoring_with(3, 5, field(5, joint_payload(7, float("inf")))), "not finite"),
        (monitoring_with(3, 1, None), "measuredJointPosition missing"),
        (monitoring_with(1, 2, None), "required field sequenceCounter (2) missing"),
        (monitoring_with(1, 3, None), "required field reflectedSequenceCounter (3) missing"),
        (monitoring_with(4, 1, None), "required field sessionState (1) missing"),
        (monitoring_with(4, 2, None), "required field quality (2) missing"),
        (monitoring_with(4, 1, w.write_varint_field(1, 9)), "9 is not a SessionState"),
        (monitoring_with(2, 2, w.write_varint_field(2, 7)), "7 is not a SafetyState"),
        (monitoring_with(2, 1, w.write_varint_field(1, 6)), "numberOfJoints = 6"),
        (monitoring_with(1, 2, w.write_varint_field(2, 2**32)), "beyond uint32"),
        (monitoring_with(3, 15, field(15, w.write_varint_field(1, 5))), "required field nanosec (2) missing"),
        (monitoring_with(3, 15, field(15, w.write_varint_field(1, 5) + w.write_varint_field(2, 10**9))), "1e9"),
        (monitoring_with(3, 1, field(1, b"\x0a\x07" + b"\x00" * 7)), "not a multiple of 8"),
        (encode_monitoring(sample_monitoring()) + field(10, b"x" * 1100), "more than the 1500"),
        (b"\x0b\x0c", "wire type 3"),
        (b"\x0a\x05\x08", "runs past the end"),
        (b"\x08" + b"\xff" * 11, "varint"),
        (b"", "header (1) missing"),
    ],
)
def test_invalid_monitoring_messages_are_refused_with_the_reason(data: bytes, reason: str) -> None:
    with pytest.raises(FriDecodeError, match=reason.replace("(", r"\(").replace(")", r"\)")):
        decode_monitoring(data)


def test_a_wrong_identifier_is_its_own_error() -> None:
    with pytest.raises(FriIdentifierError) as info:
        decode_command(encode_monitoring(sample_monitoring()))
    assert info.value.identifier == MONITOR_MESSAGE_ID and info.value.expected == COMMAND_MESSAGE_ID
    cmd = CommandMessage(sequence_counter=0, reflected_sequence_counter=0, joint_position_rad=np.zeros(7))
    with pytest.raises(FriIdentifierError):
        decode_monitoring(encode_command(cmd))


def test_a_command_without_joint_position_is_refused() -> None:
    header = field(1, w.write_varint_field(1, COMMAND_MESSAGE_ID) + w.write_varint_field(2, 0) + b"\x18\x00")
    with pytest.raises(FriDecodeError, match="commandData"):
        decode_command(header)
    with pytest.raises(FriDecodeError, match="jointPosition missing"):
        decode_command(header + field(2, field(3, joint_payload(7))))
    with pytest.raises(FriDecodeError, match="5 values, expected exactly 6"):
        decode_command(header + field(2, field(1, joint_payload(7)) + field(2, w.write_doubles([1.0] * 5, True))))


@pytest.mark.parametrize(
    "change",
    [
        {"joint_torque_nm": np.full(7, np.nan)},
        {"joint_torque_nm": np.zeros(6)},
        {"joint_position_rad": np.array([0, 0, 0, 0, 0, 0, np.inf])},
        {"wrench": np.zeros(7)},
        {"sequence_counter": -1},
        {"reflected_sequence_counter": 2**32},
    ],
)
def test_the_encoder_refuses_invalid_commands(change: dict[str, object]) -> None:
    cmd = CommandMessage(sequence_counter=0, reflected_sequence_counter=0, joint_position_rad=np.zeros(7))
    with pytest.raises(ValueError):
        encode_command(dataclasses.replace(cmd, **change))  # type: ignore[arg-type]


# --- no other exception, on any input --------------------------------------------------------------------


@settings(max_examples=300)
@given(monitoring, st.data())
def test_truncated_messages_give_fri_decode_errors(msg: MonitoringMessage, data: st.DataObject) -> None:
    full = encode_monitoring(msg)
    cut = data.draw(st.integers(0, len(full) - 1))
    boundaries = {0}
    for part in split_fields(full):
        boundaries.add(max(boundaries) + len(part))
    try:
        decode_monitoring(full[:cut])
    except FriDecodeError:
        return
    assert cut in boundaries, "a cut inside a field decoded"  # a cut between fields can leave a valid message


@settings(max_examples=500)
@given(st.binary(max_size=1600))
def test_garbage_gives_fri_decode_errors_only(data: bytes) -> None:
    for decode in (decode_monitoring, decode_command):
        try:
            decode(data)
        except FriDecodeError:
            pass


@settings(max_examples=500)
@given(monitoring, st.lists(st.tuples(st.integers(0, 2000), st.integers(0, 255)), min_size=1, max_size=4))
def test_corrupted_messages_give_fri_decode_errors_only(msg: MonitoringMessage, flips: list[tuple[int, int]]) -> None:
    data = bytearray(encode_monitoring(msg))
    for pos, value in flips:
        data[pos % len(data)] = value
    try:
        decode_monitoring(bytes(data))
    except FriDecodeError:
        pass


# --- an independent codec agrees -------------------------------------------------------------------------

try:
    from bench import fri_protobuf as pb
except ImportError:  # the protobuf package is a dev dependency
    pb = None
needs_protobuf = pytest.mark.skipif(pb is None, reason="the protobuf package (dev dependency) is not installed")


@needs_protobuf
@given(monitoring, st.booleans())
def test_the_protobuf_package_reads_what_we_write(msg: MonitoringMessage, packed: bool) -> None:
    assert same(pb.decode_monitoring(encode_monitoring(msg, packed=packed)), msg)


@needs_protobuf
@given(monitoring)
def test_we_read_what_the_protobuf_package_writes(msg: MonitoringMessage) -> None:
    ours = decode_monitoring(encode_monitoring(msg))
    parsed = pb.FRIMonitoringMessage.FromString(encode_monitoring(msg, packed=True))
    assert same(decode_monitoring(parsed.SerializeToString()), ours)


@needs_protobuf
@given(commands)
def test_command_encodings_are_byte_identical_to_the_protobuf_packages(msg: CommandMessage) -> None:
    if msg.wrench is None:  # protobuf writes every proto2 repeated double unpacked; we pack the wrench
        assert encode_command(msg) == pb.encode_command(msg)
    assert same(pb.decode_command(encode_command(msg)), msg)


# --- the learnt layout (_shape) gives what the general decoder gives --------------------------------------


def new_values(msg: MonitoringMessage, rng: np.random.Generator, counter: int) -> MonitoringMessage:
    """The same layout with new values: counters of the same varint length, new vectors and timestamp."""
    names = ["measured_q_rad", "measured_torque_nm", "external_torque_nm"]
    names += [n for n in ("commanded_q_rad", "commanded_torque_nm", "ipo_q_rad") if getattr(msg, n) is not None]
    vec = {name: rng.normal(size=7) for name in names}
    return dataclasses.replace(
        msg,
        sequence_counter=counter,
        reflected_sequence_counter=counter,
        **vec,  # type: ignore[arg-type]
    )


@settings(max_examples=200)
@given(monitoring, st.booleans(), st.integers(0, 2**32 - 1), st.data())
def test_a_message_with_a_known_layout_decodes_as_the_general_decoder_does(
    msg: MonitoringMessage, packed: bool, seed: int, data: st.DataObject
) -> None:
    rng = np.random.default_rng(seed)
    counter = data.draw(st.integers(0, 127))  # one-byte varints, as in the learnt message below
    first = dataclasses.replace(msg, sequence_counter=5, reflected_sequence_counter=6)
    decode_monitoring(encode_monitoring(first, packed=packed))  # learnt
    second = encode_monitoring(new_values(first, rng, counter), packed=packed)
    general = _protocol._decode_monitoring(second)
    assert same(decode_monitoring(second), general)
    assert same(general, new_values(first, np.random.default_rng(seed), counter))
    # and any corruption of it: the same message, or a FriDecodeError from both
    corrupted = bytearray(second)
    for _ in range(data.draw(st.integers(1, 3))):
        corrupted[data.draw(st.integers(0, len(corrupted) - 1))] = data.draw(st.integers(0, 255))
    try:
        expected = _protocol._decode_monitoring(bytes(corrupted))
    except FriDecodeError:
        with pytest.raises(FriDecodeError):
            decode_monitoring(bytes(corrupted))
    else:
        assert same(decode_monitoring(bytes(corrupted)), expected)


def test_the_learnt_layout_is_used(monkeypatch: pytest.MonkeyPatch) -> None:
    msg = sample_monitoring()
    decode_monitoring(encode_monitoring(msg))
    other = dataclasses.replace(msg, measured_q_rad=np.full(7, 0.5))

    def general(buf: bytes) -> MonitoringMessage:
        raise AssertionError("the general decoder was called")

    monkeypatch.setattr(_protocol, "_decode_monitoring", general)
    assert same(decode_monitoring(encode_monitoring(other)), other)
    bad = bytearray(encode_monitoring(msg))
    i = bytes(bad).index(struct.pack("<d", msg.measured_torque_nm[1]))
    bad[i : i + 8] = struct.pack("<d", float("inf"))
    with pytest.raises(FriDecodeError, match="not finite"):
        decode_monitoring(bytes(bad))
