"""The 3D strain-sphere view (viser): the active session's shoulder, arm, robot and strain sphere, live.

A viser server of its own (Settings.viewer_port; its web client is served by the viser package, no internet
needed) shows the session whose telemetry came last, in the robot base frame (m):
- /strain_sphere: the elbow positions of every (PE, SE) pose of the current AR map, on the sphere of the
  upper-arm length around the shoulder, coloured by strain (max over tendons; the patient view's colours:
  blue to pale yellow up to the threshold, orange to red above it) and greyed inside the unsafe zones;
- /arm: upper arm and forearm from the shoulder angles (red while unsafe), /reference: the guiding
  reference's elbow (while unsafe); /robot: the iiwa's joint origins from the joint angles (Pinocchio);
- /shoulder: the shoulder centre.
It is fed by the session supervisor's telemetry relay (a listener: the newest message is kept, nothing
queues) and redrawn at most REDRAW_HZ times a second on a thread of its own. The maps and zones come from
app.store.session_view, the same as the patient view's, again when the telemetry's zones_version changes.
The scene is built once per session (_Scene: viser's handles); each message then only assigns the handles'
properties (points, colours, position, visibility), which viser sends as small updates and skips when
unchanged; the sphere's colours are sent again only when the map or the zones change. A session that sends
nothing for IDLE_S (it ended) leaves the view: its nodes are removed and no session is shown until the next
one's telemetry, so the next session's viewers are let in and never see the last patient's scene.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from app.models.session_view import SessionView
from app.sessions.supervisor import SessionSupervisor
from app.store.session_view import session_view
from app.store.tables import SessionRecord
from controller.control.config import SessionConfig
from controller.robot.model import RobotModel
from controller.shoulder import ShoulderFrame

REDRAW_HZ = 30.0
IDLE_S = 3.0  # s without the shown session's telemetry: it has ended (or is gone), the view lets it go
FOREARM_M = 0.25  # drawn forearm length (the brace holds the forearm at 90 degrees to the upper arm)
# The patient view's colour stops (web/patient.js): below the threshold, then above it.
BELOW = np.array([[27, 58, 92], [44, 165, 141], [233, 227, 140]], dtype=float)
ABOVE = np.array([[242, 140, 40], [178, 24, 43]], dtype=float)
ZONE_GREY = np.array([200.0, 200.0, 200.0])


def _mix(stops: np.ndarray, t: np.ndarray) -> np.ndarray:
    x = np.clip(t, 0.0, 1.0) * (len(stops) - 1)
    i = np.minimum(np.floor(x).astype(int), len(stops) - 2)
    f = (x - i)[:, None]
    return stops[i] + (stops[i + 1] - stops[i]) * f


def strain_colours(strain: np.ndarray, threshold: float, top: float) -> np.ndarray:
    """(n, 3) uint8 colours of strains (percent): the patient view's scale."""
    strain = np.asarray(strain, dtype=float)
    below = _mix(BELOW, strain / threshold)
    above = _mix(ABOVE, (strain - threshold) / max(top - threshold, 1e-6))
    out = np.where((strain <= threshold)[:, None], below, above)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def inside_zones(points_deg: np.ndarray, zones: list[dict[str, Any]]) -> np.ndarray:
    """(n,) bool: which [PE, SE] points (degrees) lie inside any of the ellipses (d^T A d < 1)."""
    inside = np.zeros(len(points_deg), dtype=bool)
    for zone in zones:
        d = points_deg - np.asarray(zone["center"], dtype=float)
        inside |= np.einsum("ni,ij,nj->n", d, np.asarray(zone["A"], dtype=float), d) < 1.0
    return inside


def strain_sphere(shoulder: ShoulderFrame, pe_deg: list[float], se_deg: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """The grid's [PE, SE] poses (n_pe * n_se, 2) deg in [pe][se] order, and their elbows (n, 3) m in the base
    frame (ShoulderFrame at the upper-arm length). AR turns the arm about itself: one sphere serves every map."""
    pe, se = np.meshgrid(pe_deg, se_deg, indexing="ij")
    grid = np.column_stack([pe.ravel(), se.ravel()])
    return grid, np.array([shoulder.ee_pose([0.0, a, b])[1] for a, b in grid])


class _Session:
    """What the viewer knows of one session: its view, its shoulder frame, the sphere's points."""

    def __init__(self, session_id: int, view: SessionView, config: SessionConfig) -> None:
        self.session_id = session_id
        self.view = view
        p = config.patient
        self.shoulder = ShoulderFrame(np.array(p.R_base_shoulder), np.array(p.p_base_shoulder_m), p.upper_arm_length_m)
        self.grid_deg, self.sphere = strain_sphere(self.shoulder, view.pe_deg, view.se_deg)

    def elbow(self, ar: float, pe: float, se: float) -> np.ndarray:
        return self.shoulder.ee_pose([ar, pe, se])[1]

    def colours(self, map_index: int) -> np.ndarray:
        view = self.view
        strain = np.asarray(view.strain_max[map_index], dtype=float).ravel()
        colours = strain_colours(strain, view.threshold.overall_percent, view.strain_top).astype(float)
        inside = inside_zones(self.grid_deg, view.zones[map_index])
        colours[inside] = 0.35 * colours[inside] + 0.65 * ZONE_GREY
        return colours.astype(np.uint8)


ARM_SAFE, ARM_UNSAFE = (240, 240, 240), (255, 112, 67)
ROBOT_GREY = (150, 160, 175)


def _segment_colours(colour: tuple[int, int, int], n: int) -> np.ndarray:
    """(n, 2, 3) uint8: one colour for both ends of n line segments."""
    return np.broadcast_to(np.array(colour, dtype=np.uint8), (n, 2, 3)).copy()


class _Scene:
    """The session's scene nodes, added once (viser handles); updates assign their properties."""

    def __init__(self, scene: Any, s: _Session, n_robot_segments: int) -> None:
        shoulder = s.shoulder.p_base_shoulder
        self.shoulder = scene.add_icosphere("/shoulder", radius=0.03, color=(255, 255, 255), position=shoulder)
        self.label = scene.add_label("/label", f"session {s.session_id}", position=shoulder + np.array([0.0, 0.0, 0.4]))
        self.sphere = scene.add_point_cloud("/strain_sphere", s.sphere, np.zeros_like(s.sphere, dtype=np.uint8),
                                            point_size=0.012, point_shape="circle", visible=False)  # fmt: skip
        self.arm = scene.add_line_segments("/arm", np.tile(shoulder, (2, 2, 1)), ARM_SAFE, thickness=0.03,
                                           visible=False)  # fmt: skip
        self.reference = scene.add_icosphere("/reference", radius=0.025, color=ARM_UNSAFE, position=shoulder,
                                             visible=False)  # fmt: skip
        self.robot = scene.add_line_segments("/robot", np.zeros((n_robot_segments, 2, 3)), ROBOT_GREY,
                                             thickness=0.06, visible=False)  # fmt: skip
        self.arm_safe = _segment_colours(ARM_SAFE, 2)
        self.arm_unsafe = _segment_colours(ARM_UNSAFE, 2)

    def remove(self) -> None:
        """Take the session's nodes out of the scene (the floor stays)."""
        for node in (self.shoulder, self.label, self.sphere, self.arm, self.reference, self.robot):
            node.remove()


class StrainSphereViewer:
    """The viser view of the robot's active session (see the module docstring). start() / stop()."""

    def __init__(self, host: str, port: int, sessions: sessionmaker[Session], supervisor: SessionSupervisor) -> None:
        self._host, self._port = host, port
        self._db = sessions
        self._supervisor = supervisor
        self._lock = threading.Lock()
        self._latest: tuple[int, dict[str, Any]] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._server: Any = None
        self._robot = RobotModel()
        self._session: _Session | None = None
        self._scene: _Scene | None = None
        self._drawn: tuple[int, Any] | None = None  # (map index, zones version) of the sphere's colours
        self._zones_version: int | None = None
        self._last_message = 0.0  # time.monotonic() of the shown session's last telemetry
        self.updates = 0
        self.error = ""

    # lifecycle --------------------------------------------------------------------------------------------------
    def start(self) -> None:
        import viser  # its web client and asyncio server: loaded only when the view is on

        self._server = viser.ViserServer(host=self._host, port=self._port, label="cuffguard", verbose=False)
        # for the patient: dark (the white arm shows), no logo or share button, and viser's control panel (its
        # developer tools) docked right and minimized to a rail, for every client that connects (the legend is the
        # patient view's, beside the frame)
        gui = self._server.gui
        gui.configure_theme(control_width="small", dark_mode=True, show_logo=False, show_share_button=False)
        gui.main_panel.dock_right()
        gui.main_panel.minimize()
        scene = self._server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/floor", width=2.0, height=2.0, cell_size=0.1)
        self._supervisor.add_listener(self._on_message)
        self._thread = threading.Thread(target=self._run, name="cuffguard-viewer3d", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self._server is not None:
            self._server.stop()

    @property
    def port(self) -> int | None:
        return None if self._server is None else int(self._server.get_port())

    def status(self) -> dict[str, Any]:
        """For GET /api/viewer: the port, the session shown, how often the scene was redrawn, browser clients."""
        clients = 0 if self._server is None else len(self._server.get_clients())
        shown = None if self._session is None else self._session.session_id
        return {"port": self.port, "session_id": shown, "updates": self.updates, "clients": clients,
                "error": self.error}  # fmt: skip

    # feed -------------------------------------------------------------------------------------------------------
    def _on_message(self, session_id: int, text: str) -> None:  # the supervisor's relay thread: keep it short
        try:
            message = json.loads(text)
        except ValueError:
            return
        if isinstance(message, dict):
            with self._lock:
                self._latest = (session_id, message)

    def _run(self) -> None:
        period = 1.0 / REDRAW_HZ
        while not self._stop.wait(period):
            with self._lock:
                latest, self._latest = self._latest, None
            if latest is None:
                if self._session is not None and time.monotonic() - self._last_message > IDLE_S:
                    self._let_go()
                continue
            self._last_message = time.monotonic()
            try:
                self._draw(*latest)
                self.error = ""
            except Exception as exc:  # a bad message or a session whose maps are gone: say so, keep going
                self.error = f"{type(exc).__name__}: {exc}"

    def _let_go(self) -> None:
        """The shown session sent nothing for IDLE_S (it ended, or its process is gone): its scene leaves the view,
        and the view shows no session, so that the next session's viewers are let in (the API's proxy lets a
        viewer in only for the session shown, or when none is) and never see this one's patient."""
        if self._scene is not None:
            with self._server.atomic():
                self._scene.remove()
        self._session, self._scene, self._drawn, self._zones_version = None, None, None, None

    # drawing ----------------------------------------------------------------------------------------------------
    def _load(self, session_id: int) -> _Session:
        with self._db() as db:
            row = db.get(SessionRecord, session_id)
            if row is None:
                raise LookupError(f"no session {session_id}")
            return _Session(session_id, session_view(row), SessionConfig.model_validate(row.config))

    def _draw(self, session_id: int, m: dict[str, Any]) -> None:
        version = m.get("zones_version")
        if self._session is None or self._session.session_id != session_id or version != self._zones_version:
            self._session = self._load(session_id)  # a new session, or new zones after a threshold change
            self._zones_version, self._drawn = version, None
            self._scene = self._draw_static(self._session)
        s, nodes = self._session, self._scene
        assert nodes is not None
        with self._server.atomic():  # the message's updates reach the browsers together
            alpha = m.get("alpha")
            if alpha is not None and len(alpha) == 3:
                index = m.get("map_index")
                if not isinstance(index, int):
                    index = int(np.argmin(np.abs(np.asarray(s.view.ar_deg) - alpha[0])))
                if self._drawn != (index, version):  # the sphere's colours: only when the map or zones change
                    nodes.sphere.colors = s.colours(index)
                    nodes.sphere.visible = True
                    self._drawn = (index, version)
                unsafe = bool(m.get("unsafe", False))
                elbow = s.elbow(*alpha)
                R_base_arm, _ = s.shoulder.ee_pose(alpha)
                wrist = elbow + FOREARM_M * R_base_arm[:, 0]
                nodes.arm.points = np.array([[s.shoulder.p_base_shoulder, elbow], [elbow, wrist]])
                nodes.arm.colors = nodes.arm_unsafe if unsafe else nodes.arm_safe
                nodes.arm.visible = True
                ref = m.get("alpha_ref")
                nodes.reference.position = s.elbow(*ref) if unsafe and ref else elbow
                nodes.reference.visible = unsafe
            q = m.get("q")
            if q is not None and len(q) == 7:
                points = self._robot.link_points(q)
                nodes.robot.points = np.stack([points[:-1], points[1:]], axis=1)
                nodes.robot.visible = True
        self.updates += 1

    def _draw_static(self, s: _Session) -> _Scene:
        """The session's scene, built once (the nodes of a previous session are replaced: same names)."""
        # new browsers look at the patient's shoulder and the robot from the side, 2 m off
        shoulder = s.shoulder.p_base_shoulder
        middle = 0.5 * (shoulder + np.array([0.0, 0.0, 0.6]))
        across = np.cross(middle, [0.0, 0.0, 1.0])
        across = across / np.linalg.norm(across) if np.linalg.norm(across) > 1e-9 else np.array([1.0, 0.0, 0.0])
        self._server.initial_camera.look_at = middle
        self._server.initial_camera.position = middle + 1.8 * across + np.array([0.0, 0.0, 0.7])
        n_robot_segments = len(self._robot.link_points(np.zeros(7))) - 1
        return _Scene(self._server.scene, s, n_robot_segments)
