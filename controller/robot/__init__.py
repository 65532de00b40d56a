"""The robot: one description of the KUKA LBR iiwa 7 R800 (description), the brace on its flange
(brace), the URDF and MJCF built from it (urdf, mjcf), and RobotModel on Pinocchio (model, ik).

    description  joints, limits, link inertia, with sources (KUKA specification, Exp[licit])
    brace        BraceMount: T_flange_arm and the brace inertia; DEFAULT_BRACE
    urdf         urdf_xml(): the generated URDF (shipped as iiwa7_brace.urdf)
    mjcf         robot_body_xml(), robot_actuator_xml(), robot_mjcf(): the same robot for MuJoCo
    model        RobotModel: arm_pose, arm_jacobian, gravity, mass, mass_inverse, coriolis, nonlinear, ik
    ik           solve_ik (damped least squares), IkOptions
"""

from controller.robot.brace import DEFAULT_BRACE, BraceMount
from controller.robot.description import DQ_MAX, N_JOINTS, Q_LOWER, Q_UPPER, TAU_MAX
from controller.robot.ik import IkOptions
from controller.robot.model import RobotModel

__all__ = [
    "DEFAULT_BRACE",
    "DQ_MAX",
    "N_JOINTS",
    "Q_LOWER",
    "Q_UPPER",
    "TAU_MAX",
    "BraceMount",
    "IkOptions",
    "RobotModel",
]
