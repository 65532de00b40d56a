"""Each scenario on the demo patient meets a zone and is guided out, never deeper than a bound (issue 15).

The bound on the depth past the safe reference (the angle between the upper arm's actual direction and the
field's safe reference, guidance_metrics.depth_deg), derived for the demo patient (upper arm L = 0.30 m) and the
thesis's high stiffness (800 N/m at the elbow, 30 Nm/rad):

- static: a patient pushing with the effort E into a zone is held where the guiding moment balances it. Turning
  the upper arm by theta moves the elbow by L theta, so the shoulder sees K = k_pos L^2 + k_rot = 800 * 0.09 + 30
  = 102 Nm/rad; at the simulated patient's largest effort (EFFORT_MAX_NM, 15 Nm) theta = 15 / 102 rad = 8.4 deg.
  The wrench saturation (60 N, 10 Nm: 60 * 0.3 + 10 = 28 Nm at the shoulder) is above 15 Nm, so it holds.
- dynamic: entering at the patient's pace (up to about 40 deg/s at the peak of a move), the guidance needs
  about 0.1 s to act fully (the offset's 50 ms time constant and half of the 0.1 s stiffness ramp): 4 deg more.

DEPTH_BOUND_DEG = 12.5 deg. With the default push (6 Nm) the measured depths are about 6 deg or less.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from controller.backends import EFFORT_MAX_NM, Intention, MujocoBackend, Persistence
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.guidance_metrics import depth_deg
from controller.control.log_reader import read_log, summarize
from controller.control.session import run_session

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
PROFILE = json.loads((DEMO / "patient.json").read_text())
K_SHOULDER_NM_RAD = 800.0 * PROFILE["upper_arm_length_m"] ** 2 + 30.0  # 102 Nm/rad
DEPTH_BOUND_DEG = math.degrees(EFFORT_MAX_NM / K_SHOULDER_NM_RAD) + 40.0 * 0.1  # 12.4 deg
PLACEMENT_FIELDS = ("R_base_shoulder", "p_base_shoulder_m", "upper_arm_length_m", "body_mass_kg")
MODES: dict[str, dict[str, Any]] = {
    "exp1": {"mode": "fixed_ar", "mode_ar_deg": -90.0},
    "exp2": {"mode": "fixed_position", "mode_pe_deg": 60.0, "mode_se_deg": 40.0},
}
# seconds each scenario runs here: past its first guided exit on the demo maps (scripts/scenarios.py measures)
DURATION_S = {
    "flexion": 12.0,
    "scaption": 15.0,
    "abduction": 18.0,
    "rotation_low": 14.0,
    "rotation_90": 6.0,
    "reach": 18.0,
    "exp1": 14.0,
    "exp2": 9.0,  # exit just before 8 s with the null-space law off, just after with it on (guided 5.22 s, not 5.16)
    "exp3": 10.0,
}


def config(tmp_path: Path, scenario: str, duration_s: float) -> SessionConfig:
    return SessionConfig(
        patient=PatientPlacement(name="demo", **{k: PROFILE[k] for k in PLACEMENT_FIELDS}),
        maps_path=DEMO / "strainmaps.npz",
        threshold=PROFILE["threshold_percent"],
        scenario=scenario,  # type: ignore[arg-type]
        duration_s=duration_s,
        rate_hz=200.0,
        realtime=False,
        log_path=tmp_path / f"{scenario}.mcap",
        hold_s=0.2,
        **MODES.get(scenario, {}),
    )


@pytest.fixture(scope="module", params=sorted(DURATION_S))
def session(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    name = request.param
    cfg = config(tmp_path_factory.mktemp(name), name, DURATION_S[name])
    outcome = run_session(cfg)
    return outcome, read_log(cfg.log_path)


def test_each_scenario_meets_a_zone_and_is_guided_out(session: tuple[Any, Any]) -> None:
    outcome, log = session
    assert outcome.reason == "duration" and not outcome.safe_state
    g = summarize(log)["guidance"]
    assert g["entries"] >= 1 and g["exits"] >= 1, g
    assert g["first_exit_s"] > g["first_entry_s"]
    assert g["deepest_deg"] <= DEPTH_BOUND_DEG, g


def test_the_summary_matches_the_log(session: tuple[Any, Any]) -> None:
    _, log = session
    s = summarize(log)
    g = s["guidance"]
    unsafe = [m["unsafe"] for _, m in log.messages["/safety"]]
    entries = sum(1 for a, b in zip([False, *unsafe], unsafe, strict=False) if b and not a)
    exits = sum(1 for a, b in itertools.pairwise(unsafe) if a and not b)
    assert (g["entries"], g["exits"]) == (entries, exits)
    assert g["time_guided_s"] == pytest.approx(sum(unsafe) / 200.0, abs=1e-3)
    assert g["time_guided_s"] == pytest.approx(s["time_unsafe_s"])
    actual = log.field("/shoulder/angles", "actual")
    raw = log.field("/shoulder/angles", "reference_raw")
    worst = max(  # one tick at a time, by the definition: the angle between the two directions of the upper arm
        math.degrees(math.acos(min(1.0, float(np.dot(_direction(a), _direction(r))))))
        for a, r, u in zip(actual, raw, unsafe, strict=True)
        if u
    )
    assert g["deepest_deg"] == pytest.approx(worst, abs=1e-6)
    tau = log.field("/shoulder/torques", "tau")
    assert g["peak_torque_nm"] == pytest.approx(max(float(np.linalg.norm(x)) for x in tau))
    steps = [float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(tau)]
    assert g["max_torque_step_nm"] == pytest.approx(max(steps))
    t = log.times_s("/safety")
    first = unsafe.index(True)
    assert g["first_entry_s"] == pytest.approx(t[first])


def _direction(alpha_deg: np.ndarray) -> np.ndarray:
    pe, se = np.radians(alpha_deg[1]), np.radians(alpha_deg[2])
    return np.array([math.sin(se) * math.cos(pe), math.sin(se) * math.sin(pe), -math.cos(se)])


def test_depth_is_zero_on_the_reference_itself() -> None:
    a = np.array([[0.0, 40.0, 30.0], [10.0, 90.0, 0.0]])
    deep, deep_map = depth_deg(a, a)
    np.testing.assert_allclose(deep, 0.0, atol=1e-6)
    np.testing.assert_allclose(deep_map, 0.0)


@pytest.mark.parametrize("scenario", ["reach", "flexion"])
def test_pushing_at_the_largest_effort_the_guidance_holds_within_the_bound(scenario: str, tmp_path: Path) -> None:
    """The patient pulls and pushes with EFFORT_MAX_NM and does not give up for 10 s: held within the bound."""
    cfg = config(tmp_path, scenario, DURATION_S[scenario] + 4.0)
    backend = MujocoBackend.from_profile(
        PROFILE,
        scenario,
        cfg.rate_hz,
        intention=Intention(tau_max=EFFORT_MAX_NM),
        persistence=Persistence(push_nm=EFFORT_MAX_NM, persist_s=10.0),
    )
    outcome = run_session(cfg, backend=backend)
    s = summarize(read_log(cfg.log_path))
    if outcome.safe_state:  # allowed, if the session says why
        assert s["safe_state_entries"] and s["safe_state_entries"][0]
        return
    g = s["guidance"]
    assert g["entries"] >= 1 and g["deepest_deg"] <= DEPTH_BOUND_DEG, g
