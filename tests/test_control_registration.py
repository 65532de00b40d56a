"""Shoulder registration in the stand-in: a transparent session in which the simulated patient's arm is swept
(the `registration` scenario), the true shoulder known from the scene's placement, and the profile's typed
shoulder 5.4 cm off it. The fit must find the true one (<= 1 cm), and the transparent mode must not guide."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from controller.backends import MujocoBackend
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.log_reader import read_log, summarize
from controller.control.registration_summary import registration_summary
from controller.control.session import run_session

DEMO = Path(__file__).resolve().parents[1] / "profiles" / "demo"
PROFILE = json.loads((DEMO / "patient.json").read_text())
TRUE_SHOULDER_M = np.array(PROFILE["p_base_shoulder_m"])  # where the scene puts the patient's shoulder
TYPED_OFFSET_M = np.array([0.03, -0.04, 0.02])  # what the clinician typed is this far off (5.4 cm)
REGISTRATION_ERROR_M = 0.01  # the bound


def run_transparent(tmp_path: Path, scenario: str, duration_s: float) -> tuple[Any, dict[str, Any], Any]:
    typed = {**PROFILE, "p_base_shoulder_m": (TRUE_SHOULDER_M + TYPED_OFFSET_M).tolist()}
    config = SessionConfig(
        patient=PatientPlacement.from_profile(typed, name="demo"),
        maps_path=DEMO / "strainmaps.npz",
        threshold=PROFILE["threshold_percent"],
        mode="transparent",
        scenario=scenario,  # type: ignore[arg-type]
        duration_s=duration_s,
        rate_hz=200.0,
        realtime=False,
        log_path=tmp_path / f"{scenario}.mcap",
        hold_s=0.2,
    )
    backend = MujocoBackend(  # the scene at the true placement: the controller only knows the typed one
        PROFILE["R_base_shoulder"], PROFILE["p_base_shoulder_m"], PROFILE["upper_arm_length_m"],
        PROFILE["body_mass_kg"], scenario, 200.0,
    )  # fmt: skip
    outcome = run_session(config, backend=backend)
    data = read_log(config.log_path)
    return outcome, summarize(data), data


@pytest.fixture(scope="module")
def registration(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, dict[str, Any], Any]:
    return run_transparent(tmp_path_factory.mktemp("registration"), "registration", 20.0)


def test_the_fit_finds_the_true_shoulder_not_the_typed_one(registration: tuple[Any, dict[str, Any], Any]) -> None:
    outcome, summary, _ = registration
    assert outcome.reason == "duration" and not outcome.safe_state
    reg = summary["registration"]
    assert reg["error"] is None, reg["error"]
    fit = reg["fit"]
    error_m = float(np.linalg.norm(np.array(fit["centre_m"]) - TRUE_SHOULDER_M))
    assert error_m <= REGISTRATION_ERROR_M, f"{1000 * error_m:.2f} mm"
    assert abs(fit["radius_m"] - PROFILE["upper_arm_length_m"]) <= REGISTRATION_ERROR_M
    assert fit["verdict"] == "good" and fit["rms_m"] < 0.005
    # the summary says how far the profile's shoulder was off
    assert reg["shoulder_shift_m"] == pytest.approx(np.linalg.norm(TYPED_OFFSET_M), abs=REGISTRATION_ERROR_M)
    assert reg["profile_shoulder_m"] == pytest.approx((TRUE_SHOULDER_M + TYPED_OFFSET_M).tolist())


def test_the_transparent_mode_never_guides(registration: tuple[Any, dict[str, Any], Any]) -> None:
    """The sweep enters unsafe zones; the robot still applies no impedance wrench (only the arm's weight)."""
    _, summary, data = registration
    assert summary["fraction_unsafe"] > 0.05  # it did pass through zones
    force = data.field("/wrench", "force")
    torque = data.field("/wrench", "torque")
    assert len(force) > 1000 and not force.any() and not torque.any()
    angles = data.messages["/shoulder/angles"]
    assert all(m["actual"] == m["reference"] for _, m in angles)


def test_a_session_with_too_little_motion_says_so(tmp_path: Path) -> None:
    _, summary, _ = run_transparent(tmp_path, "passive", 2.0)
    reg = summary["registration"]
    assert reg["fit"] is None and "too little motion" in reg["error"] and reg["measured"]["path_m"] < 0.05


def test_a_guided_session_has_no_registration(tmp_path: Path) -> None:
    config = SessionConfig(
        patient=PatientPlacement.from_profile(PROFILE, name="demo"), maps_path=DEMO / "strainmaps.npz",
        scenario="passive", duration_s=0.5, rate_hz=200.0, realtime=False, log_path=tmp_path / "s.mcap", hold_s=0.1,
    )  # fmt: skip
    run_session(config)
    assert "registration" not in summarize(read_log(config.log_path))


def test_the_summary_without_a_profile_has_no_shift() -> None:
    rng = np.random.default_rng(0)
    d = rng.normal(size=(500, 3))
    d[:, 2] = -np.abs(d[:, 2]) - 1.0  # a cap below the shoulder
    points = TRUE_SHOULDER_M + 0.3 * d / np.linalg.norm(d, axis=1)[:, None]
    reg = registration_summary(points)
    assert reg["fit"] is not None and reg["shoulder_shift_m"] is None and reg["upper_arm_length_change_m"] is None
