"""The 3D view's geometry and colours (app/viewer3d.py), without a browser: zone membership agrees with
controller.ellipse, the strain sphere lies on the upper-arm sphere at the poses' elbows, and the colours are
the patient view's scale."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.viewer3d import BELOW, inside_zones, strain_colours, strain_sphere
from controller.shoulder import ShoulderFrame
from controller.zones import Ellipse


@settings(max_examples=60)
@given(
    st.floats(-20, 160), st.floats(0, 140), st.floats(1, 60), st.floats(1, 60), st.floats(-3.2, 3.2),
    st.lists(st.tuples(st.floats(-40, 180), st.floats(-20, 160)), min_size=1, max_size=30),
)  # fmt: skip
def test_zone_membership_agrees_with_the_ellipse(
    pe: float, se: float, a: float, b: float, angle: float, points: list[tuple[float, float]]
) -> None:
    ellipse = Ellipse.from_axes([pe, se], a, b, angle)
    pts = np.array(points)
    got = inside_zones(pts, [ellipse.to_dict()])
    for p, inside in zip(pts, got, strict=True):
        d = p - ellipse.center
        if abs(float(d @ ellipse.A @ d) - 1.0) > 1e-9:  # not on the boundary itself
            assert inside == ellipse.contains(p)
    assert not inside_zones(pts, []).any()


def test_colours_follow_the_threshold() -> None:
    c = strain_colours(np.array([0.0, 2.4, 2.41, 6.0]), threshold=2.4, top=6.0)
    assert c.dtype == np.uint8 and c.shape == (4, 3)
    assert c[0].tolist() == BELOW[0].tolist() and c[1].tolist() == BELOW[-1].tolist()
    assert c[2][0] > 200 and c[2][2] < 60  # just above: orange
    assert c[3].tolist() == [178, 24, 43]  # the top: deep red


def test_the_strain_sphere_is_the_elbow_at_each_pose() -> None:
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    frame = ShoulderFrame(R, np.array([0.1, 0.8, 0.6]), 0.3)
    grid, sphere = strain_sphere(frame, [-20.0, 40.0, 100.0], [0.0, 60.0, 140.0])
    assert grid.shape == (9, 2) and sphere.shape == (9, 3)
    assert grid[1].tolist() == [-20.0, 60.0]  # [pe][se] order, as strain_max[ar] flattens
    assert np.allclose(np.linalg.norm(sphere - frame.p_base_shoulder, axis=1), 0.3)
    for (pe, se), p in zip(grid, sphere, strict=True):
        for ar in (-60.0, 0.0, 45.0):  # axial rotation turns the arm about itself: the elbow stays
            assert np.allclose(frame.ee_pose([ar, pe, se])[1], p, atol=1e-12)
