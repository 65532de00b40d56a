"""The 3D view's geometry and colours (app/viewer3d.py), without a browser: zone membership agrees with
controller.zones.Ellipse, the strain sphere lies on the upper-arm sphere at the poses' elbows, and the colours are
the patient view's scale."""

from __future__ import annotations

from pathlib import Path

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


def test_the_scene_is_built_once_and_updates_assign_the_handles() -> None:
    """viser's nodes are added once per session; each message assigns their properties (no node added again)."""
    import socket

    import viser

    from app.models.session_view import SessionView
    from app.models.threshold import ThresholdBase
    from app.viewer3d import StrainSphereViewer, _Session
    from controller.control.config import PatientPlacement, SessionConfig

    ar, pe, se = [-4.0, 0.0, 4.0], [20.0, 40.0, 60.0], [30.0, 50.0]
    view = SessionView(
        session_id=7, patient_id=1, status="running", tendons=["supraspinatus"], ar_deg=ar, pe_deg=pe, se_deg=se,
        threshold=ThresholdBase(overall_percent=2.0), zone_method="mvee",
        range_of_motion={"ar_deg": [-90, 90], "pe_deg": [-20, 160], "se_deg": [0, 144]},
        strain_max=[[[1.0, 3.0]] * len(pe)] * len(ar), strain_top=3.0,
        zones=[[{"center": [40.0, 40.0], "A": [[0.01, 0.0], [0.0, 0.01]]}]] * len(ar),
    )  # fmt: skip
    placement = PatientPlacement(
        name="t", R_base_shoulder=((1, 0, 0), (0, 1, 0), (0, 0, 1)), p_base_shoulder_m=(0.0, 0.9, 0.8),
        upper_arm_length_m=0.3, body_mass_kg=75.0,
    )  # fmt: skip
    config = SessionConfig(patient=placement, maps_path=Path("unused.npz"), log_path=Path("unused.mcap"))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    viewer = StrainSphereViewer("127.0.0.1", port, None, None)  # type: ignore[arg-type]
    viewer._server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        viewer._session, viewer._zones_version = _Session(7, view, config), 1
        viewer._scene = viewer._draw_static(viewer._session)
        added: list[str] = []
        scene = viewer._server.scene
        for name in ("add_point_cloud", "add_line_segments", "add_icosphere", "add_label"):
            original = getattr(scene, name)
            setattr(scene, name, lambda *a, _o=original, _n=name, **k: (added.append(_n), _o(*a, **k))[1])
        q = [0.0, 0.3, 0.0, -1.2, 0.0, 1.0, 0.0]
        for alpha, unsafe in (([0.0, 30.0, 40.0], False), ([0.0, 40.0, 40.0], True), ([4.0, 60.0, 50.0], False)):
            message = {"alpha": alpha, "alpha_ref": [0.0, 20.0, 40.0], "unsafe": unsafe, "q": q, "zones_version": 1}
            viewer._draw(7, message)
            nodes, session = viewer._scene, viewer._session
            assert np.allclose(nodes.arm.points[0, 1], session.elbow(*alpha))
            assert nodes.reference.visible is unsafe and nodes.sphere.visible and nodes.robot.visible
            assert tuple(nodes.arm.colors[0, 0]) == ((255, 112, 67) if unsafe else (240, 240, 240))
        assert added == [] and viewer.updates == 3
    finally:
        viewer._server.stop()
