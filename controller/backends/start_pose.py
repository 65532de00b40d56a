"""The robot's joint angles at a session's start pose, and the check that the robot can reach it.

The MuJoCo stand-in places the robot at the inverse kinematics (controller.robot.ik) of the brace pose that the
scenario's start angles give (ShoulderFrame.ee_pose). The server runs the same computation when a session is
created (check_start_reachable), so a patient placement or arm length that puts the start pose out of the
robot's reach is refused then, with the reason, instead of a session that starts and fails at once.
Angles alpha = [AR, PE, SE] in degrees; positions in m in the robot base frame.
"""

from __future__ import annotations

import threading
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from controller.backends.scenarios import get_scenario
from controller.errors import KinematicsError, RobotError
from controller.robot.model import RobotModel
from controller.shoulder import ShoulderFrame


class StartPoseUnreachable(RobotError):
    """The robot cannot reach the brace pose of a session's start angles (the message says where and why)."""


def start_joint_positions(shoulder: ShoulderFrame, robot: RobotModel, alpha_deg: ArrayLike) -> np.ndarray:
    """q (7,) rad with the brace at the pose of shoulder angles alpha_deg; StartPoseUnreachable if none."""
    alpha = np.asarray(alpha_deg, dtype=float)
    R_base_arm, p_base_arm = shoulder.ee_pose(alpha)
    try:
        return robot.ik(R_base_arm, p_base_arm)
    except RobotError as exc:
        p_base_shoulder = shoulder.p_base_shoulder
        raise StartPoseUnreachable(
            f"the start pose [AR, PE, SE] = {np.round(alpha, 1).tolist()} deg is out of the robot's reach: the brace"
            f" would be at {np.round(p_base_arm, 3).tolist()} m in the robot base frame"
            f" ({float(np.linalg.norm(p_base_arm)):.2f} m from its base), the shoulder at"
            f" {np.round(p_base_shoulder, 3).tolist()} m; check the patient's shoulder position and arm length"
            f" ({exc})"
        ) from exc


_robot_lock = threading.Lock()  # a RobotModel keeps its kinematics per q: one caller at a time


@lru_cache(maxsize=1)
def _robot() -> RobotModel:
    return RobotModel()


def check_start_reachable(
    R_base_shoulder: ArrayLike, p_base_shoulder_m: ArrayLike, upper_arm_length_m: float, scenario: str, seed: int
) -> np.ndarray:
    """The start joint angles (7,) rad of a MuJoCo session of this patient placement and scenario, as the backend
    computes them; StartPoseUnreachable (a RobotError) if the robot cannot reach them, RobotError for a bad
    placement, BackendError for an unknown scenario."""
    try:
        shoulder = ShoulderFrame(np.asarray(R_base_shoulder), np.asarray(p_base_shoulder_m), upper_arm_length_m)
    except KinematicsError as exc:
        raise RobotError(f"bad shoulder placement: {exc}") from exc
    start_deg = get_scenario(scenario, seed).start_deg
    with _robot_lock:
        return start_joint_positions(shoulder, _robot(), start_deg)
