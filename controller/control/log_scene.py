"""The session log's 3D scene, in Foxglove's well-known schemas (the `foxglove-schemas-protobuf` package's own
protobuf definitions; the channel schemas are their FileDescriptorSets, `mcap-protobuf-support`'s).

Topics (frame ids: "base" is the robot base frame and the root of every chain):
- /tf (foxglove.FrameTransforms, SCENE_HZ; a frame due while the log writer is behind is dropped): the whole
  tree in every message: base -> base_link -> link_1 ... link_7 -> flange -> brace and flange -> arm (the thesis EE
  frame at the elbow, carried by the brace), base -> shoulder (the patient's shoulder frame), base -> arm_reference
  (the guiding reference of the arm frame).
- /arm/actual, /arm/reference (foxglove.PoseInFrame, in "base", every tick): the arm frame's pose and its reference.
- /scene/arm (foxglove.SceneUpdate, SCENE_HZ): the upper arm, shoulder to elbow (white when safe, orange in a
  zone), and the reference elbow (a small sphere).
- /scene/strain_sphere (foxglove.SceneUpdate, at the start and when the nearest map or the zones change, at most
  SPHERE_MAX_HZ; the latest is always drawn within 0.5 s): the
  elbow positions of every (PE, SE) pose of the nearest AR map on the sphere of the upper-arm length around the
  shoulder, a mesh coloured by strain over its threshold (blue-green-yellow below, orange-red above), greyed inside
  the unsafe zones, with each zone's outline drawn on it.
- /scene/robot (foxglove.SceneUpdate, once at the start, frame-locked to the link frames): the robot drawn as a
  cylinder per link (the URDF has no meshes; it is attached as "iiwa7_brace.urdf" too).

Each message is complete on its own (Foxglove shows the last message of a topic after a seek). Coordinates are
rounded to power-of-two steps (POSITION_STEP_M 7.6 um, QUATERNION_STEP, the sphere's points to 1 mm, colours to
1/256), far below what the robot repeats or a screen shows, and exact in binary: most bits of each protobuf double
are zero, and zstd compresses them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.message import Message

from controller.shoulder import ShoulderFrame

SPHERE_MAX_HZ = 2.0  # the strain sphere is drawn again at most this often (an arm sweeping AR passes 4 maps a second)
SCENE_HZ = 30.0  # the 3D scene's rate, as the live 3D view redraws (the control loop's own topics keep every tick)
ROOT_FRAME = "base"
URDF_ATTACHMENT = "iiwa7_brace.urdf"
# topic -> message class of the scene's channels
SCENE_CHANNELS: dict[str, type[Message]] = {
    "/tf": FrameTransforms,
    "/arm/actual": PoseInFrame,
    "/arm/reference": PoseInFrame,
    "/scene/arm": SceneUpdate,
    "/scene/strain_sphere": SceneUpdate,
    "/scene/robot": SceneUpdate,
}
# strain over threshold -> colour: below 1 from blue through green to yellow, above it orange to red (at 1.5)
_BELOW = np.array([[27, 58, 92], [44, 165, 141], [233, 227, 140]], dtype=float) / 255.0
_ABOVE = np.array([[242, 140, 40], [178, 24, 43]], dtype=float) / 255.0
_ZONE_GREY = np.array([0.78, 0.78, 0.78])
_ARM_SAFE, _ARM_UNSAFE = (0.94, 0.94, 0.94, 1.0), (1.0, 0.44, 0.26, 1.0)
_ROBOT_GREY = (0.59, 0.63, 0.69, 1.0)
_LINK_RADIUS_M = 0.06


POSITION_STEP_M = 2.0**-17  # 7.6 um: positions are kept to this step (the robot repeats to 100 um)
QUATERNION_STEP = 2.0**-20  # 1e-6 on each component: orientations to about 2e-6 rad
SPHERE_STEP_M = 2.0**-10  # 1 mm: the strain sphere's points (a drawing of the map, 4 degrees = 2 cm apart)


def _f32(values: Any, step: float = POSITION_STEP_M) -> list[float]:
    """Values rounded to a power-of-two step: exact in binary, so most of each double's bits are zero and compress.
    A pose's few numbers in plain Python (a tenth of numpy's cost on 3 values; both round half to even)."""
    if isinstance(values, np.ndarray) and values.ndim == 1 and values.size <= 4:
        values = values.tolist()
    if isinstance(values, list | tuple) and len(values) <= 4:
        return [round(float(v) / step) * step for v in values]
    return (np.round(np.asarray(values, dtype=float) / step) * step).ravel().tolist()


def _q(values: Any) -> list[float]:
    return _f32(values, QUATERNION_STEP)


def _mix(stops: np.ndarray, t: np.ndarray) -> np.ndarray:
    x = np.clip(t, 0.0, 1.0) * (len(stops) - 1)
    i = np.minimum(np.floor(x).astype(int), len(stops) - 2)
    return stops[i] + (stops[i + 1] - stops[i]) * (x - i)[:, None]


def strain_ratio_colours(ratio: np.ndarray) -> np.ndarray:
    """(n, 3) RGB in [0, 1] of strain over its threshold (n,): the patient view's scale."""
    ratio = np.asarray(ratio, dtype=float)
    below, above = _mix(_BELOW, ratio), _mix(_ABOVE, (ratio - 1.0) / 0.5)
    return np.where((ratio <= 1.0)[:, None], below, above)


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return np.asarray(pin.Quaternion(np.asarray(R, dtype=float).reshape(3, 3)).coeffs())


def _pose(p: Any, q_xyzw: Any) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = _f32(p)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = _q(q_xyzw)
    return pose


def _transform(t_ns: int, parent: str, child: str, p: Any, q_xyzw: Any) -> FrameTransform:
    tf = FrameTransform(parent_frame_id=parent, child_frame_id=child)
    tf.timestamp.FromNanoseconds(t_ns)
    tf.translation.x, tf.translation.y, tf.translation.z = _f32(p)
    tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = _q(q_xyzw)
    return tf


def _colour(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


class SceneBuilder:
    """Builds the scene's messages in the log writer process (picklable: the robot model is made there).

    shoulder: the session's shoulder frame. ar_deg, pe_deg, se_deg: the maps' grid; strain: (n_ar, n_pe, n_se,
    n_tendons) percent; tendons: their names; zones: the zone set's JSON dict (controller.zones.ZoneSet.to_dict,
    with the threshold it was computed for: percent, overall or per tendon name).
    """

    def __init__(
        self,
        shoulder: ShoulderFrame,
        ar_deg: np.ndarray,
        pe_deg: np.ndarray,
        se_deg: np.ndarray,
        strain: np.ndarray,
        tendons: tuple[str, ...],
        zones: Mapping[str, Any],
    ) -> None:
        self.shoulder = shoulder
        self.ar_deg = np.asarray(ar_deg, dtype=float)
        self._strain = np.asarray(strain, dtype=np.float32)
        self._tendons = tuple(tendons)
        pe, se = np.meshgrid(pe_deg, se_deg, indexing="ij")
        self._grid = np.column_stack([pe.ravel(), se.ravel()])  # (n, 2) deg, [pe][se] order
        self._sphere = np.array([shoulder.ee_pose([0.0, a, b])[1] for a, b in self._grid])  # (n, 3) m in base
        n_pe, n_se = len(pe_deg), len(se_deg)
        cells = (np.arange(n_pe - 1)[:, None] * n_se + np.arange(n_se - 1)[None, :]).ravel()
        self._indices = np.column_stack([cells, cells + n_se, cells + 1, cells + 1, cells + n_se, cells + n_se + 1])
        self._zones_version = 1
        self.set_zones(zones, 1)
        self._drawn: tuple[int, int] | None = None
        self._robot: Any = None
        self._data: Any = None  # the robot's Pinocchio data (made in the writer process)
        self._period_ns = round(1e9 / SCENE_HZ)
        self._next_ns: int | None = None
        self._robot_drawn = False
        self.frames_dropped = 0  # SCENE_HZ frames not drawn: the log writer was behind (messages' draw)
        self._sphere_next_ns = 0  # the sphere is drawn again from then on

    def set_zones(self, zones: Mapping[str, Any], version: int) -> None:
        """A zone set (its JSON dict) in force from now, with its version: the sphere is drawn again, coloured by
        strain over the zones' threshold (a tendon without a threshold of its own takes the overall one)."""
        threshold = zones.get("threshold", 1.0)
        overall = threshold.get("overall", np.inf) if isinstance(threshold, Mapping) else threshold
        limits = np.array(
            [threshold.get(t, overall) if isinstance(threshold, Mapping) else threshold for t in self._tendons],
            dtype=float,
        )
        self._ratio = np.max(self._strain / limits, axis=-1).reshape(len(self.ar_deg), -1)
        self._zones = [list(z) for z in zones.get("zones", [])]
        self._zones_version = version

    def prepare(self) -> None:
        """Build what the first drawing needs (the robot model, its Pinocchio data), so that it is not built on a
        tick: the log writer calls this at its start, before the loop's first tick."""
        model = self._robot_model().pinocchio_model
        if self._data is None:
            self._data = model.createData()

    def _robot_model(self) -> Any:
        if self._robot is None:
            from controller.robot.model import RobotModel

            self._robot = RobotModel()
        return self._robot

    def messages(self, t_ns: int, packed: list, draw: bool = True) -> Iterator[tuple[str, Message]]:
        """The scene's messages due at log time t_ns (ns) for a tick packed by records.pack_tick.

        draw False (the log writer is behind the loop): only the tick's arm poses; a SCENE_HZ frame due now
        (/tf, /scene/arm) is dropped and counted in `frames_dropped`; the robot and a strain sphere due wait for
        the next frame drawn."""
        q, R_act, p_act, R_ref, p_ref, unsafe, maps = (packed[i] for i in (0, 7, 8, 9, 10, 16, 18))
        q_act, q_ref = _quat_xyzw(R_act), _quat_xyzw(R_ref)
        for topic, p, quat in (("/arm/actual", p_act, q_act), ("/arm/reference", p_ref, q_ref)):  # every tick
            pose = PoseInFrame(frame_id=ROOT_FRAME, pose=_pose(p, quat))
            pose.timestamp.FromNanoseconds(t_ns)
            yield topic, pose
        if self._next_ns is not None and t_ns < self._next_ns:
            return
        self._next_ns = t_ns + self._period_ns
        if not draw:
            self.frames_dropped += 1
            return
        yield "/tf", self._frames(t_ns, q, p_ref, q_ref)
        yield "/scene/arm", self._arm(t_ns, p_act, p_ref, bool(unsafe))
        if not self._robot_drawn:
            self._robot_drawn = True
            yield "/scene/robot", self._robot_scene(t_ns)
        nearest = max(maps, key=lambda m: m[2])[0]  # [index, ar, weight, pe, se, unsafe]: the heavier map
        if self._drawn != (nearest, self._zones_version) and t_ns >= self._sphere_next_ns:
            self._drawn = (nearest, self._zones_version)
            self._sphere_next_ns = t_ns + round(1e9 / SPHERE_MAX_HZ)
            yield "/scene/strain_sphere", self._strain_sphere(t_ns, int(nearest))

    def _frames(self, t_ns: int, q: list[float], p_ref: list[float], q_ref: np.ndarray) -> FrameTransforms:
        import pinocchio as pin

        robot = self._robot_model()
        model = robot.pinocchio_model
        if self._data is None:
            self._data = model.createData()
        data = self._data
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        out = FrameTransforms()
        identity = (0.0, 0.0, 0.0, 1.0)
        out.transforms.append(_transform(t_ns, ROOT_FRAME, "base_link", (0, 0, 0), identity))
        for i in range(1, model.njoints):  # joint i moves link_i, its parent is link_{i-1}
            M = data.liMi[i]
            parent = "base_link" if model.parents[i] == 0 else f"link_{model.parents[i]}"
            out.transforms.append(_transform(t_ns, parent, f"link_{i}", M.translation, _quat_xyzw(M.rotation)))
        placements = {name: model.frames[model.getFrameId(name)].placement for name in ("flange", "brace", "arm")}
        last = f"link_{model.njoints - 1}"
        flange = placements["flange"]
        out.transforms.append(_transform(t_ns, last, "flange", flange.translation, _quat_xyzw(flange.rotation)))
        for child in ("brace", "arm"):
            M = flange.inverse() * placements[child]
            out.transforms.append(_transform(t_ns, "flange", child, M.translation, _quat_xyzw(M.rotation)))
        s = self.shoulder
        out.transforms.append(
            _transform(t_ns, ROOT_FRAME, "shoulder", s.p_base_shoulder, _quat_xyzw(s.R_base_shoulder))
        )
        out.transforms.append(_transform(t_ns, ROOT_FRAME, "arm_reference", p_ref, q_ref))
        return out

    def _arm(self, t_ns: int, p_act: list[float], p_ref: list[float], unsafe: bool) -> SceneUpdate:
        from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive

        entity = SceneEntity(frame_id=ROOT_FRAME, id="arm")
        entity.timestamp.FromNanoseconds(t_ns)
        line = entity.lines.add(
            type=LinePrimitive.LINE_STRIP, thickness=0.03, color=_colour(_ARM_UNSAFE if unsafe else _ARM_SAFE)
        )
        line.pose.orientation.w = 1.0
        for p in (self.shoulder.p_base_shoulder, p_act):
            x, y, z = _f32(p)
            line.points.append(Point3(x=x, y=y, z=z))
        ref = SpherePrimitive(pose=_pose(p_ref, (0, 0, 0, 1)), color=_colour(_ARM_UNSAFE))
        ref.size.x = ref.size.y = ref.size.z = 0.05
        entity.spheres.append(ref)
        shoulder = SpherePrimitive(pose=_pose(self.shoulder.p_base_shoulder, (0, 0, 0, 1)), color=_colour(_ARM_SAFE))
        shoulder.size.x = shoulder.size.y = shoulder.size.z = 0.06
        entity.spheres.append(shoulder)
        return SceneUpdate(entities=[entity])

    def _robot_scene(self, t_ns: int) -> SceneUpdate:
        from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive

        model = self._robot_model().pinocchio_model
        update = SceneUpdate()
        for i in range(1, model.njoints):  # the segment from link i's origin to the next joint (along its z)
            children = [j for j in range(1, model.njoints) if model.parents[j] == i]
            offset = (
                model.jointPlacements[children[0]].translation
                if children
                else model.frames[model.getFrameId("flange")].placement.translation
            )
            length = float(np.linalg.norm(offset))
            entity = SceneEntity(frame_id=f"link_{i}", id=f"robot/link_{i}", frame_locked=True)
            entity.timestamp.FromNanoseconds(t_ns)
            cyl = CylinderPrimitive(pose=_pose(np.asarray(offset) / 2.0, (0, 0, 0, 1)), color=_colour(_ROBOT_GREY))
            cyl.size.x = cyl.size.y = 2 * _LINK_RADIUS_M
            cyl.size.z = max(length, 0.01)
            cyl.bottom_scale = cyl.top_scale = 1.0
            entity.cylinders.append(cyl)
            update.entities.append(entity)
        return update

    def _strain_sphere(self, t_ns: int, index: int) -> SceneUpdate:
        entity = SceneEntity(frame_id=ROOT_FRAME, id="strain_sphere")
        entity.timestamp.FromNanoseconds(t_ns)
        entity.metadata.add(key="ar_deg", value=f"{self.ar_deg[index]:g}")
        entity.metadata.add(key="zones_version", value=str(self._zones_version))
        rgb = strain_ratio_colours(self._ratio[index])
        zones = self._zones[index] if index < len(self._zones) else []
        inside = np.zeros(len(self._grid), dtype=bool)
        for zone in zones:
            d = self._grid - np.asarray(zone["center"], dtype=float)
            inside |= np.einsum("ni,ij,nj->n", d, np.asarray(zone["A"], dtype=float), d) < 1.0
        rgb[inside] = 0.35 * rgb[inside] + 0.65 * _ZONE_GREY
        rgb = np.minimum(np.round(rgb * 256.0), 255.0) / 256.0  # 8 bits a channel, exact in binary (compresses)
        mesh = entity.triangles.add()
        mesh.pose.orientation.w = 1.0
        for x, y, z in np.reshape(_f32(self._sphere, SPHERE_STEP_M), (-1, 3)).tolist():
            mesh.points.append(Point3(x=x, y=y, z=z))
        for r, g, b in rgb.tolist():
            mesh.colors.append(Color(r=r, g=g, b=b, a=1.0))
        mesh.indices.extend(self._indices.ravel().tolist())
        for zone in zones:  # the outline: center + L u, u on the unit circle, with A = (L L^T)^-1
            L = np.linalg.cholesky(np.linalg.inv(np.asarray(zone["A"], dtype=float)))
            t = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
            boundary = np.asarray(zone["center"], dtype=float) + (L @ np.vstack([np.cos(t), np.sin(t)])).T
            line = entity.lines.add(type=LinePrimitive.LINE_LOOP, thickness=0.006, color=_colour((0.1, 0.1, 0.1, 1)))
            line.pose.orientation.w = 1.0
            for pe, se in boundary:
                x, y, z = _f32(self.shoulder.ee_pose([0.0, pe, se])[1] if np.isfinite(pe + se) else (0, 0, 0))
                line.points.append(Point3(x=x, y=y, z=z))
        return SceneUpdate(entities=[entity])


def scene_for_session(shoulder: ShoulderFrame, maps: Any, zones: Any) -> SceneBuilder:
    """The scene of a session on `maps` (a StrainMapSet) with `zones` (a ZoneSet) in force at its start."""
    return SceneBuilder(shoulder, maps.ar, maps.pe, maps.se, maps.strain, tuple(maps.tendons), zones.to_dict())


def scene_attachments() -> dict[str, tuple[str, bytes]]:
    """The robot model the scene's frames are named after: the URDF (links base_link ... link_7, flange, brace,
    arm), attached to the log."""
    from controller.robot.urdf import urdf_xml

    return {URDF_ATTACHMENT: ("application/xml", urdf_xml().encode())}
