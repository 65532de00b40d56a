"""The patient's arm (controller.arm): de Leva anthropometry and the wrench that carries the arm's weight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.arm import GRAVITY, arm_gravity_wrench, arm_segments
from controller.errors import ArmModelError
from controller.shoulder import ShoulderFrame

angles = st.tuples(st.floats(-90, 90), st.floats(-20, 160), st.floats(0, 144)).map(np.array)


def test_segment_masses_are_de_levas_fractions_of_body_mass() -> None:
    seg = arm_segments(80.0, 0.30)
    assert seg.upper_arm_mass_kg == pytest.approx(0.0271 * 80.0)
    assert seg.forearm_mass_kg == pytest.approx((0.0162 + 0.0061) * 80.0)  # forearm + hand
    assert seg.mass_kg == pytest.approx(0.0494 * 80.0)
    assert seg.upper_arm_com_m == pytest.approx(0.5772 * 0.30)
    assert seg.forearm_length_m / seg.upper_arm_length_m == pytest.approx(268.9 / 281.7)
    # the joint COM lies between the forearm's (45.74 % from the elbow) and the hand's (past the wrist)
    assert 0.4574 * seg.forearm_length_m < seg.forearm_com_m < seg.forearm_length_m
    female = arm_segments(80.0, 0.30, "female")
    assert female.upper_arm_mass_kg == pytest.approx(0.0255 * 80.0)
    # radii of gyration: the long axis has the smallest moment (z for the upper arm, x for the forearm)
    assert seg.inertia_upper[2] < seg.inertia_upper[0] < seg.inertia_upper[1]
    assert seg.inertia_forearm[0] < min(seg.inertia_forearm[1:])


@pytest.mark.parametrize(
    ("args", "match"),
    [((80.0, 0.3, "other"), "sex must be one of"), ((5.0, 0.3), "body_mass_kg"), ((80.0, 300.0), "upper_arm_length_m")],
)
def test_bad_anthropometric_inputs_are_refused(args: tuple, match: str) -> None:
    with pytest.raises(ArmModelError, match=match):
        arm_segments(*args)


@settings(max_examples=40)
@given(angles)
def test_gravity_wrench_cancels_the_arms_gravity_torques(alpha_deg: np.ndarray) -> None:
    # virtual work: the shoulder torques of F_g equal dV/dalpha, V the arm's potential energy
    seg = arm_segments(75.0, 0.3)
    frame = ShoulderFrame(np.eye(3), np.array([0.0, 0.9, 0.8]), seg.upper_arm_length_m)

    def potential(a_deg: np.ndarray) -> float:
        R, p = frame.ee_pose(a_deg)
        z_upper = p[2] + (seg.upper_arm_length_m - seg.upper_arm_com_m) * R[2, 2]
        z_fore = p[2] + seg.forearm_com_m * R[2, 0]
        return GRAVITY * (seg.upper_arm_mass_kg * z_upper + seg.forearm_mass_kg * z_fore)

    h = 1e-4  # deg
    dV = np.array(
        [(potential(alpha_deg + h * e) - potential(alpha_deg - h * e)) / math.radians(2 * h) for e in np.eye(3)]
    )
    F, M = arm_gravity_wrench(*frame.ee_pose(alpha_deg), seg)
    np.testing.assert_allclose(F, [0.0, 0.0, GRAVITY * seg.mass_kg])
    np.testing.assert_allclose(frame.shoulder_torques(alpha_deg, F, M), dV, atol=1e-5)
