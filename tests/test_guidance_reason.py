"""Why the arm is guided, as the live telemetry tells the clinician: a strain zone and its tendon, or the range
of motion's limit and its angle (controller.control.guidance_reason), on the demo maps and in a session."""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from test_control_session import KEY, config

from controller.control.channel import Opener
from controller.control.guidance_reason import guidance_reason, range_limits, tendon_over, tendon_thresholds
from controller.control.session import run_session
from controller.control.telemetry import open_telemetry
from controller.maps import StrainMapSet
from controller.safety import RangeOfMotion, SafetyField
from controller.zones import compute_zones, unsafe_mask

DEMO_MAPS = Path(__file__).resolve().parents[1] / "profiles" / "demo" / "strainmaps.npz"
ROM = RangeOfMotion(ar=(-60.0, 60.0), pe=(-20.0, 160.0), se=(0.0, 144.0))
angle = st.floats(-200.0, 200.0, allow_nan=False)


@given(angle, angle, angle)
def test_range_limits_are_named_exactly_when_an_angle_is_outside(ar: float, pe: float, se: float) -> None:
    limits = range_limits([ar, pe, se], ROM)
    for name, value, (low, high) in zip(("AR", "PE", "SE"), (ar, pe, se), ROM, strict=True):
        named = [x for x in limits if x["angle"] == name]
        if low <= value <= high:
            assert not named
        else:
            assert named == [{"angle": name, "side": "low" if value < low else "high",
                              "limit_deg": low if value < low else high}]  # fmt: skip


def test_the_tendon_named_is_the_one_most_over_its_own_threshold() -> None:
    tendons = ("supraspinatus", "infraspinatus", "subscapularis", "teres_minor")
    strain = np.array([2.0, 2.9, 1.0, 0.5])
    assert tendon_over(strain, tendons, 2.4)[0] == "infraspinatus"
    # per tendon: infraspinatus allowed 4 %, supraspinatus 1.5 %: supraspinatus is the one over
    assert tendon_over(strain, tendons, {"supraspinatus": 1.5, "infraspinatus": 4.0}) == ("supraspinatus", 2.0, 1.5)
    # a per-tendon threshold counts only the tendons it names
    assert tendon_over(strain, tendons, {"teres_minor": 0.4})[0] == "teres_minor"


def test_a_pose_in_a_zone_names_the_zone_and_its_tendon_and_one_beyond_the_range_its_angle() -> None:
    maps = StrainMapSet.load(DEMO_MAPS)
    zones = compute_zones(maps, 2.4)
    field = SafetyField(zones, ROM, hysteresis=False)
    mask = unsafe_mask(maps, 2.4)
    # an unsafe grid point on a map within the range, inside the range in PE and SE too
    ar_ok = (maps.ar > -50) & (maps.ar < 50)
    i, j, k = next(
        (i, j, k) for i, j, k in np.argwhere(mask) if ar_ok[i] and 0 < maps.pe[j] < 150 and 10 < maps.se[k] < 130
    )
    alpha = [float(maps.ar[i]), float(maps.pe[j]), float(maps.se[k])]
    reference = field.reference(alpha)
    strain = maps.strain[i, j, k]
    reason = guidance_reason(reference, alpha, ROM, strain, maps.tendons, 2.4)
    assert reason is not None and reason["zone"] and reason["range"] == []
    assert reason["tendon"] == maps.tendons[int(np.argmax(strain))]
    assert reason["tendon_strain_percent"] > 2.4 and reason["tendon_threshold_percent"] == 2.4
    # AR beyond the range (-70 with -60..60): the range limit named, low side
    beyond = [-70.0, 40.0, 20.0]
    reason = guidance_reason(field.reference(beyond), beyond, ROM, maps.strain_at(beyond), maps.tendons, 2.4)
    assert reason is not None and reason["range"] == [{"angle": "AR", "side": "low", "limit_deg": -60.0}]
    # a safe pose has no reason
    safe = [0.0, 40.0, 20.0]
    assert not field.reference(safe).unsafe
    assert guidance_reason(field.reference(safe), safe, ROM, maps.strain_at(safe), maps.tendons, 2.4) is None


def _telemetry(tmp_path: Path, **overrides: Any) -> list[dict[str, Any]]:
    tmp_path.mkdir(parents=True, exist_ok=True)
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.setblocking(False)
    received: list[dict[str, Any]] = []
    opener = Opener(KEY, "telemetry")

    def on_tick(_t: float, _result: Any) -> None:
        while True:
            try:
                message = open_telemetry(opener, listener.recv(65536))
            except BlockingIOError:
                return
            assert message is not None
            received.append(message)

    cfg = config(tmp_path, telemetry_port=listener.getsockname()[1], **overrides)
    try:
        run_session(cfg, on_tick=on_tick, key=KEY)
    finally:
        listener.close()
    return received


def test_the_live_telemetry_says_why_the_arm_is_guided(tmp_path: Path) -> None:
    # exp3 on the demo maps at 2.4 %: one zone entry near 1.8 s (docs/control.md)
    received = _telemetry(tmp_path / "zone", scenario="exp3", duration_s=4.0)
    received = [m for m in received if "unsafe" in m]  # the ticks of the loop (not the hold at the end)
    guided = [m for m in received if m["unsafe"]]
    assert guided, "exp3 on the demo maps meets a zone"
    assert all(m["reason"] is not None for m in guided)
    assert all(m["reason"] is None for m in received if not m["unsafe"])
    zone = [m["reason"] for m in guided if m["reason"]["zone"]]
    assert zone and all(r["tendon"] in ("supraspinatus", "infraspinatus", "subscapularis", "teres_minor") for r in zone)
    # the same plan in a range of motion that ends at PE 80: exp3 reaches past it, and the limit is named
    received = _telemetry(tmp_path / "range", scenario="exp3", duration_s=4.0, rom_pe_deg=(-20.0, 80.0))
    limits = [x for m in received if m.get("reason") for x in m["reason"]["range"]]
    assert {"angle": "PE", "side": "high", "limit_deg": 80.0} in limits


def test_each_tendons_threshold_is_the_overall_one_or_its_own_and_none_where_it_does_not_count() -> None:
    tendons = ("supraspinatus", "infraspinatus", "subscapularis", "teres_minor")
    assert tendon_thresholds(2.4, tendons) == [2.4, 2.4, 2.4, 2.4]
    assert tendon_thresholds({"infraspinatus": 3.0, "supraspinatus": 1.5}, tendons) == [1.5, 3.0, None, None]


def test_the_live_telemetry_carries_each_tendons_strain_and_threshold_and_the_guidance_torque(tmp_path: Path) -> None:
    received = [m for m in _telemetry(tmp_path, scenario="exp3", duration_s=2.5) if "unsafe" in m]
    assert len(received) > 50
    for m in received:
        assert len(m["strain_tendons"]) == 4 and max(m["strain_tendons"]) == m["strain"]
        assert m["threshold_tendons"] == [2.4] * 4  # the session's threshold, as the control process applies it
        assert len(m["tau_shoulder"]) == 3
    # guided into the safe pose near 1.8 s: the guidance torque rises well above its level while safe
    safe = max(float(np.linalg.norm(m["tau_shoulder"])) for m in received if not m["unsafe"] and m["t"] < 1.5)
    guided = max(float(np.linalg.norm(m["tau_shoulder"])) for m in received if m["unsafe"])
    assert guided > 3 * safe + 0.5, (safe, guided)
