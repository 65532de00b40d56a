"""scripts/placement_study.py: the placement's parameters against the profile's fields, and the path follower."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from controller.robot import Q_LOWER, Q_UPPER, RobotModel
from controller.shoulder import ShoulderFrame

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("placement_study", REPO / "scripts" / "placement_study.py")
assert _spec is not None and _spec.loader is not None
study = importlib.util.module_from_spec(_spec)
sys.modules["placement_study"] = study
_spec.loader.exec_module(study)


def test_the_demo_profile_is_straight_in_front_0_9_m_away_and_0_8_m_below() -> None:
    profile = json.loads((REPO / "profiles" / "demo" / "patient.json").read_text())
    p = study.Placement.from_profile(profile["R_base_shoulder"], profile["p_base_shoulder_m"])
    assert p.azimuth_deg == pytest.approx(0.0, abs=1e-9) and p.yaw_deg == pytest.approx(0.0, abs=1e-9)
    assert p.distance_m == pytest.approx(0.9) and p.height_m == pytest.approx(0.8)


@pytest.mark.parametrize("placement", [(30.0, 0.85, 0.67, 0.0), (-20.0, 0.7, 0.5, 40.0), (100.0, 1.1, 1.0, -170.0)])
def test_profile_fields_and_placement_agree(placement: tuple[float, float, float, float]) -> None:
    p = study.Placement(*placement)
    R, p_base_shoulder = p.profile_fields()
    back = study.Placement.from_profile(R, p_base_shoulder)
    assert np.allclose(back, p, atol=1e-9)
    # the base seen from the shoulder, in the shoulder frame: distance horizontally, height below
    b = R.T @ (-p_base_shoulder)
    assert math.hypot(b[0], b[1]) == pytest.approx(p.distance_m) and -b[2] == pytest.approx(p.height_m)
    # beyond azimuth 90 the base is on the patient's lateral side (PE 0 points the arm there): -x of the shoulder frame
    if placement[0] > 90.0:
        assert b[0] < 0


def test_a_tilted_shoulder_frame_is_refused() -> None:
    c, s = math.cos(0.2), math.sin(0.2)
    with pytest.raises(ValueError, match="rotation about z"):
        study.Placement.from_profile([[1, 0, 0], [0, c, -s], [0, s, c]], [0, 0.9, 0.8])


def test_the_follower_tracks_a_reachable_path_and_keeps_the_joints_within_their_limits() -> None:
    robot, follower = RobotModel(), study.Follower(RobotModel(), null_space=True)
    R_base_shoulder, p_base_shoulder = study.Placement(0.0, 0.9, 0.8, 0.0).profile_fields()
    shoulder = ShoulderFrame(R_base_shoulder, p_base_shoulder, 0.3)
    alpha = np.array([[-20.0, 70.0 + 0.5 * k, 50.0] for k in range(21)])  # PE 70 -> 80 in 2 s
    f = follower.follow(shoulder, study.Path_("line", alpha, 0.1))
    assert f.n == f.reached == 21 and (f.min_margin_deg > 0).all()
    # far beyond reach (10 m): DLS holds the joints within their limits and reports the pose unreached
    q0 = robot.ik(*shoulder.ee_pose(alpha[0]))
    q, ok = follower._track(q0, np.eye(3), np.array([10.0, 0.0, 0.0]))
    assert not ok and (q >= Q_LOWER).all() and (q <= Q_UPPER).all()
