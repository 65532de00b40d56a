"""Wrap check: does a muscle path pass through a sphere or ellipsoid it should wrap over?

OpenSim's wrapping can fail silently: the path then takes a straight segment through the wrap surface
(for the humeral head, through bone), and its length, so the tendon strain, is wrong. For every
grouped muscle and every WrapSphere / WrapEllipsoid of its path with quadrant "all" (cylinders and
one-sided wraps may legitimately be crossed on their inactive side), each path segment whose two ends
lie outside the surface is tested: its depth is 1 - (the segment's smallest distance from the centre in
the surface's unit-sphere coordinates, i.e. scaled by the radii). A depth above `tolerance` (a fraction
of the radii, default 0.1: ~2.5 mm on the humeral head) marks the pose as badly wrapped.
Segments with an end inside or on the surface (|q| < 1 + ON_SURFACE) are skipped: an attachment may
lie within a wrap surface, and the two tangent points of an active wrap lie on it (the path between them
is an arc on the surface, not their chord).

Speed: read(state) copies what a pose needs out of OpenSim into plain floats and depths_of(readings) does
the geometry for many poses in one numpy pass (numpy on a handful of 3-vectors per pose cost more than
OpenSim's own path computation). What read() asks OpenSim for is cut to what changes: a path of exactly two
plain PathPoints (every cuff muscle of the Thoracoscapular model) is read as the wrap points between them
(the two fixed points, always first and last in the current path, follow from their frames), and a frame
that none of `moving_coordinates` moves (no joint of its chain to ground has one) is read once and again
only after invalidate() (the evaluator calls it when it assembles the model or makes a new state).
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any, NamedTuple

import numpy as np
import opensim as osim
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

DEFAULT_TOLERANCE = 0.1
ON_SURFACE = 1e-4  # relative to the radii

_vec3 = osim.simbody._simbody.Vec3__to_numpy  # the SWIG function Vec3.to_numpy wraps, without the wrapper


class _Surface(NamedTuple):
    muscle: str
    path: Any  # osim.GeometryPath
    frame: Any  # osim.PhysicalFrame the surface is fixed to
    frame_key: int  # index of that frame among the surfaces' frames
    R_frame_wrap: NDArray[np.float64]  # (3, 3)
    p_frame_wrap: NDArray[np.float64]  # (3,) m
    radii: NDArray[np.float64]  # (3,) m


class Reading(NamedTuple):
    """One pose's inputs to the check: every frame's pose in ground (n_frames x 7 floats: quaternion w, x,
    y, z and origin in m), the points read (each (3,) m in ground: the wrap points of two-point paths, every
    point of the others) and each checked path's point count in its current path (n_paths,)."""

    frames: list[float]
    points: list[NDArray[np.float64]]
    counts: list[int]


def _vec(v: Any) -> NDArray[np.float64]:
    return np.array([v.get(0), v.get(1), v.get(2)])


class WrapCheck:
    """Built once per model (after initSystem); depths(state) is every surface's depth at one pose."""

    def __init__(
        self,
        muscles: list[Any],
        tolerance: float = DEFAULT_TOLERANCE,
        moving_coordinates: Collection[str] | None = None,
    ) -> None:
        """moving_coordinates: the coordinates a grid changes (None: every frame is read at every pose)."""
        self.tolerance = tolerance
        self.surfaces: list[_Surface] = []
        self._frames: list[Any] = []
        keys: dict[str, int] = {}

        def frame_key(frame: Any) -> int:
            name = frame.getAbsolutePathString()
            if name not in keys:
                keys[name] = len(keys)
                self._frames.append(frame)
            return keys[name]

        # per checked path: the path, and for a two-point path its ends as (frame key, (3,) location in it, m)
        self._paths: list[tuple[Any, tuple[tuple[int, NDArray[np.float64]], ...] | None]] = []
        owner: list[int] = []  # per surface: index into _paths
        for m in muscles:
            path = osim.GeometryPath.safeDownCast(m.getPath())
            if path is None:
                continue
            wraps = path.getWrapSet()
            first = len(self.surfaces)
            for k in range(wraps.getSize()):
                wo = wraps.get(k).getWrapObject()
                kind = wo.getConcreteClassName()
                if wo.get_quadrant() != "all" or kind not in ("WrapSphere", "WrapEllipsoid"):
                    continue
                if kind == "WrapSphere":
                    radii = np.full(3, osim.WrapSphere.safeDownCast(wo).get_radius())
                else:
                    radii = _vec(osim.WrapEllipsoid.safeDownCast(wo).get_dimensions())
                R = Rotation.from_euler("XYZ", _vec(wo.get_xyz_body_rotation())).as_matrix()  # body-fixed x-y-z
                frame = wo.getFrame()
                key = frame_key(frame)
                self.surfaces.append(_Surface(m.getName(), path, frame, key, R, _vec(wo.get_translation()), radii))
                owner.append(len(self._paths))
            if len(self.surfaces) > first:
                pps = path.getPathPointSet()
                ends = [osim.PathPoint.safeDownCast(pps.get(i)) for i in range(pps.getSize())]
                two = len(ends) == 2 and all(e is not None and e.getConcreteClassName() == "PathPoint" for e in ends)
                fixed = tuple((frame_key(e.getParentFrame()), _vec(e.get_location())) for e in ends) if two else None
                self._paths.append((path, fixed))
        self._owner = np.array(owner, dtype=np.intp)  # (n_surfaces,)
        moves = [moving_coordinates is None or _moved_by(f, set(moving_coordinates)) for f in self._frames]
        self._moving = [k for k, m in enumerate(moves) if m]
        self._static = [k for k, m in enumerate(moves) if not m]
        self._static_cache: dict[int, tuple[float, ...]] | None = None

    def invalidate(self) -> None:
        """Read every frame again at the next pose (the coordinates that do not move them may have changed)."""
        self._static_cache = None

    def read(self, state: osim.State) -> Reading:
        """The frames' poses and the paths' current points at a realised Position stage (one pose)."""
        if self._static_cache is None:
            self._static_cache = {k: _frame_pose(self._frames[k], state) for k in self._static}
        poses = dict(self._static_cache)
        for k in self._moving:
            poses[k] = _frame_pose(self._frames[k], state)
        frames = [v for k in range(len(self._frames)) for v in poses[k]]
        points: list[NDArray[np.float64]] = []
        counts: list[int] = []
        for path, ends in self._paths:
            current = path.getCurrentPath(state)
            n = current.getSize()
            inner = range(1, n - 1) if ends is not None else range(n)  # [first, wrap points..., last]
            points += [_vec3(current.get(i).getLocationInGround(state), 3) for i in inner]
            counts.append(n)
        return Reading(frames, points, counts)

    def depths_of(self, readings: list[Reading]) -> NDArray[np.float64]:
        """(n_poses, n_surfaces) penetration depth (fraction of the radii, 0 if none) of each reading."""
        n_poses, n_surf = len(readings), len(self.surfaces)
        out = np.zeros((n_poses, n_surf))
        if not n_poses or not n_surf:
            return out
        frames = np.array([r.frames for r in readings]).reshape(n_poses, len(self._frames), 7)
        quat = frames[..., :4].reshape(-1, 4)  # w, x, y, z
        R_ground_frame = Rotation.from_quat(quat[:, [1, 2, 3, 0]]).as_matrix().reshape(n_poses, -1, 3, 3)
        p_ground_frame = frames[..., 4:]  # (n_poses, n_frames, 3)
        counts = np.array([r.counts for r in readings])  # (n_poses, n_paths)
        start = np.concatenate(([0], np.cumsum(counts.ravel())[:-1])).reshape(counts.shape)
        points = np.zeros((int(counts.sum()), 3))  # every path's current points, pose by pose, path by path
        two = np.array([ends is not None for _, ends in self._paths])  # (n_paths,)
        n_read = np.where(two, counts - 2, counts).ravel()  # points read per (pose, path)
        read = np.array([p for r in readings for p in r.points]).reshape(-1, 3)
        dest = np.repeat(start.ravel() + np.tile(two, n_poses), n_read) + _ranges(n_read)
        points[dest] = read
        for j, (_, ends) in enumerate(self._paths):
            if ends is None:
                continue
            for (key, local), at in zip(ends, (start[:, j], start[:, j] + counts[:, j] - 1), strict=True):
                points[at] = np.einsum("nij,j->ni", R_ground_frame[:, key], local) + p_ground_frame[:, key]
        for s_idx, s in enumerate(self.surfaces):
            c, st = counts[:, self._owner[s_idx]], start[:, self._owner[s_idx]]  # (n_poses,)
            n_seg = np.maximum(c - 1, 0)
            pose = np.repeat(np.arange(n_poses), n_seg)  # (n_seg_total,)
            first = np.repeat(st, n_seg) + _ranges(n_seg)
            R, p = R_ground_frame[pose, s.frame_key], p_ground_frame[pose, s.frame_key]  # (n_seg, 3, 3), (n_seg, 3)
            q0, q1 = (_unit(points[i], R, p, s) for i in (first, first + 1))
            outside = (np.linalg.norm(q0, axis=1) >= 1.0 + ON_SURFACE) & (
                np.linalg.norm(q1, axis=1) >= 1.0 + ON_SURFACE
            )
            q0, d, pose = q0[outside], (q1 - q0)[outside], pose[outside]
            t = np.clip(-np.einsum("ij,ij->i", q0, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-18), 0.0, 1.0)
            depth = 1.0 - np.linalg.norm(q0 + t[:, None] * d, axis=1)
            np.maximum.at(out[:, s_idx], pose, depth)
        return out

    def depths(self, state: osim.State) -> NDArray[np.float64]:
        """(n_surfaces,) penetration depth (fraction of the radii, 0 if none) at a realised Position stage."""
        self.invalidate()
        return self.depths_of([self.read(state)])[0]

    def bad_of(self, readings: list[Reading]) -> NDArray[np.bool_]:
        """(n_poses,) True where some path passes deeper than `tolerance` through one of its wrap surfaces."""
        if not self.surfaces:
            return np.zeros(len(readings), dtype=bool)
        return self.depths_of(readings).max(axis=1) > self.tolerance

    def bad(self, state: osim.State) -> bool:
        """True if some path passes deeper than `tolerance` through one of its wrap surfaces."""
        self.invalidate()
        return bool(self.bad_of([self.read(state)])[0])


def _unit(
    x_ground: NDArray[np.float64], R_ground_frame: NDArray[np.float64], p_ground_frame: NDArray[np.float64], s: _Surface
) -> NDArray[np.float64]:
    """(n, 3) points in ground (m) -> the surface's unit-sphere coordinates."""
    x_frame = np.einsum("ni,nij->nj", x_ground - p_ground_frame, R_ground_frame)  # R^T (x - p)
    # einsum, not @: a BLAS call here starts BLAS threads that spin against the other workers (2 cores)
    return np.einsum("ni,ij->nj", x_frame - s.p_frame_wrap, s.R_frame_wrap) / s.radii


def _ranges(n: NDArray[np.intp]) -> NDArray[np.intp]:
    """0..n[0]-1, 0..n[1]-1, ... concatenated."""
    return np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)


def _frame_pose(frame: Any, state: osim.State) -> tuple[float, ...]:
    """A frame's pose in ground: quaternion w, x, y, z and origin (m)."""
    X = frame.getTransformInGround(state)
    q, p = X.R().convertRotationToQuaternion(), X.p()
    return (q.get(0), q.get(1), q.get(2), q.get(3), p.get(0), p.get(1), p.get(2))


def _moved_by(frame: Any, coordinates: set[str]) -> bool:
    """Whether a joint on the chain from ground to the frame's body has one of the coordinates (or the
    chain cannot be followed)."""
    model = frame.getModel()
    joints = model.getJointSet()
    parent: dict[str, tuple[str, set[str]]] = {}
    for i in range(joints.getSize()):
        j = joints.get(i)
        names = {j.get_coordinates(k).getName() for k in range(j.numCoordinates())}
        parent[j.getChildFrame().findBaseFrame().getAbsolutePathString()] = (
            j.getParentFrame().findBaseFrame().getAbsolutePathString(),
            names,
        )
    ground = model.getGround().getAbsolutePathString()
    body, seen = frame.findBaseFrame().getAbsolutePathString(), set()
    while body != ground:
        if body not in parent or body in seen:
            return True
        seen.add(body)
        body, names = parent[body]
        if names & coordinates:
            return True
    return False
