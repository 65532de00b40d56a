"""Small parts of the control process: the strain probe against StrainMapSet, exercise modes, telemetry that
never blocks, commands in, the deadline monitor, and messages that match their schemas."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.control.channel import new_key
from controller.control.commands import COMMANDS, Command, operator_command, threshold_command, zones_command
from controller.control.messages import CHANNELS
from controller.control.modes import ExerciseMode, ModeError
from controller.control.safe_state import DeadlineMonitor
from controller.control.strain_probe import StrainProbe
from controller.control.telemetry import CommandReceiver, TelemetryPublisher, send_command
from controller.errors import ControllerError
from controller.maps import StrainMapSet

DEMO = StrainMapSet.load(Path(__file__).resolve().parents[1] / "profiles" / "demo" / "strainmaps.npz")
PROBE = StrainProbe(DEMO)
KEY = new_key()  # the session key of these tests' commands and telemetry


@settings(max_examples=200, deadline=None)
@given(st.floats(-100, 100), st.floats(-30, 170), st.floats(-10, 150))
def test_strain_probe_matches_the_map_interpolation(ar: float, pe: float, se: float) -> None:
    assert np.allclose(PROBE.at((ar, pe, se)), DEMO.strain_at([ar, pe, se]), atol=1e-9)


def test_modes_hold_their_angles() -> None:
    alpha = np.array([10.0, 50.0, 60.0])
    assert np.array_equal(ExerciseMode("free").safety_input(alpha), alpha)
    assert np.array_equal(ExerciseMode("fixed_ar", ar_deg=-90.0).safety_input(alpha), [-90.0, 50.0, 60.0])
    held = ExerciseMode("fixed_position", pe_deg=60.0, se_deg=40.0).safety_input(alpha)
    assert np.array_equal(held, [10.0, 60.0, 40.0])
    with pytest.raises(ModeError, match="needs a finite ar_deg"):
        ExerciseMode("fixed_ar").checked()
    with pytest.raises(ModeError, match="available"):
        ExerciseMode("spin").checked()


def test_telemetry_without_a_listener_never_blocks_and_is_decimated() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    pub = TelemetryPublisher(("127.0.0.1", port), rate_hz=50.0, key=KEY)  # nobody listens on port
    t0 = time.perf_counter()
    for k in range(5000):
        t = k * 0.002
        if pub.due(t):
            pub.publish(t, {"t": t, "payload": "x" * 2000})
    assert time.perf_counter() - t0 < 2.0
    assert pub.sent + pub.dropped == 500  # 10 s at 50 Hz
    pub.close()


def test_commands_arrive_and_garbage_is_rejected() -> None:
    rx = CommandReceiver(("127.0.0.1", 0), key=KEY)
    assert rx.port is not None
    send_command(rx.port, {"command": "pause"}, KEY)
    send_command(rx.port, {"command": "threshold", "threshold": 2.8}, KEY)
    send_command(rx.port, {"command": "explode"}, KEY)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b"\xff not json", ("127.0.0.1", rx.port))
    time.sleep(0.05)
    got = rx.poll()
    assert [c["command"] for c in got] == ["pause", "threshold"]
    assert rx.rejected == 2
    assert rx.poll() == []
    rx.close()


def test_command_builders_make_what_the_receiver_takes() -> None:
    """The supervisor's commands come from controller.control.commands; the receiver takes exactly those names."""
    rx = CommandReceiver(("127.0.0.1", 0), key=KEY)
    assert rx.port is not None
    sent = [operator_command(c) for c in (Command.PAUSE, Command.RESUME, Command.STOP)]
    sent += [threshold_command({"supraspinatus": 2.0}), zones_command({"format": "cuffguard-zones"})]
    for message in sent:
        send_command(rx.port, message, KEY)
    time.sleep(0.05)
    assert rx.poll() == sent and rx.rejected == 0
    assert [m["command"] for m in sent] == list(COMMANDS)
    rx.close()
    with pytest.raises(ValueError, match="not an operator command"):
        operator_command(Command.THRESHOLD)


def test_deadline_monitor_budget() -> None:
    m = DeadlineMonitor(dt=0.002, max_consecutive=5, max_fraction=0.01)
    assert all(m.record(0.0) is None for _ in range(1000))
    reasons = [m.record(0.002) for _ in range(6)]
    assert reasons[-1] is not None and "consecutive" in reasons[-1]
    m2 = DeadlineMonitor(dt=0.002, max_consecutive=100, max_fraction=0.01)
    out = [m2.record(0.002 if k % 50 == 0 else 0.0) for k in range(2000)]
    assert any(r is not None and "of the last" in r for r in out)


def test_every_channel_has_a_json_schema() -> None:
    for topic, model in CHANNELS.items():
        schema = model.model_json_schema()
        assert schema["type"] == "object" and schema["properties"], topic


def test_commands_through_an_inherited_socket_wait_until_the_receiver_exists() -> None:
    launcher = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    launcher.bind(("127.0.0.1", 0))
    port = launcher.getsockname()[1]
    send_command(port, {"command": "stop"}, KEY)  # before the control process has a receiver: queued, not lost
    receiver = CommandReceiver(None, fd=launcher.detach(), key=KEY)
    try:
        assert receiver.port == port
        time.sleep(0.05)
        assert receiver.poll() == [{"command": "stop"}]
    finally:
        receiver.close()
    with pytest.raises(ControllerError, match="not an open socket"):
        CommandReceiver(None, fd=987, key=KEY)
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as tcp, pytest.raises(ControllerError, match="not a UDP"):
        CommandReceiver(None, fd=tcp.fileno(), key=KEY)


def test_placement_takes_exactly_its_fields() -> None:
    """PatientPlacement forbids unknown fields (a field the controller should use is never dropped silently);
    from_profile picks its own fields out of a profile file, which has the clinic's fields too."""
    import json

    from pydantic import ValidationError

    from controller.control.config import PatientPlacement

    profile = json.loads((Path(__file__).resolve().parents[1] / "profiles" / "demo" / "patient.json").read_text())
    placement = PatientPlacement.from_profile(profile, name="demo")
    assert placement.name == "demo" and placement.upper_arm_length_m == profile["upper_arm_length_m"]
    with pytest.raises(ValidationError, match="affected_side"):
        PatientPlacement(**{**placement.model_dump(), "affected_side": "right"})
