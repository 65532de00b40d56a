"""The MuJoCo scene of the stand-in: robot + brace (controller.robot.mjcf), the patient's arm, the coupling.

Patient's arm: a body at the shoulder centre with orientation R_base_shoulder Rz(-pi/2) carrying three
hinges in the order PE (about z), SE (about -x), AR (about z), so that qpos = [PE, SE, AR] in rad and the
body's frame is B.1's R_base_ee = R_base_shoulder Rz(-pi/2) Rz(PE) Rx(-SE) Rz(AR). The upper arm hangs
along -z of that body; a jointless child at [0, 0, -L] (the elbow, frame = the thesis's arm frame) carries
forearm + hand along +x. Shoulder hinges: viscous damping ARM_DAMPING (passive tissue), a small
armature ARM_ARMATURE (keeps the mass matrix regular at SE = 0, where PE and AR share an axis), no limits.

Robot: torque-controlled motors; MuJoCo's gravcomp compensates the robot and the brace through the
actuators (actuatorgravcomp), so the datasheet torque limits bound command + compensation together,
as on the real robot.

Coupling: a weld equality between the brace's "arm" site and the arm's "elbow" site (both the arm
frame, so they coincide when the forearm sits in the brace), soft by solref = (COUPLING_TIMECONST_S,
COUPLING_DAMPRATIO): a critically damped spring of 1 / (d^2 tau^2) = ~1.2e4 (N/m)/kg of effective mass,
e.g. ~3e4 N/m and ~470 N s/m for the ~2.5 kg the elbow carries, with solimp (0.9, 0.95, 0.001).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controller.arm import GRAVITY, ArmSegments
from controller.robot.brace import BraceMount
from controller.robot.description import JOINTS
from controller.robot.mjcf import quat_wxyz, robot_actuator_xml, robot_body_xml
from controller.rotations import rot_z

MAX_PHYSICS_STEP_S = 0.001  # s: physics substep at most this (stable with the coupling's 10 ms)
COUPLING_TIMECONST_S = 0.01  # s
COUPLING_DAMPRATIO = 1.0
COUPLING_SOLIMP = (0.9, 0.95, 0.001)
ARM_DAMPING = 0.3  # Nm s/rad on each shoulder hinge
ARM_ARMATURE = 0.002  # kg m^2 on each shoulder hinge: regularises the SE = 0 pole (PE and AR axes align)
ARM_JOINTS = ("PE", "SE", "AR")  # qpos order of the arm


class SceneSpec(NamedTuple):
    """What the scene is built from: the shoulder pose (R_base_shoulder (3, 3), p_base_shoulder (3,) m),
    the arm segments, the brace, and the physics substep (s)."""

    R_base_shoulder: np.ndarray
    p_base_shoulder: np.ndarray
    segments: ArmSegments
    brace: BraceMount
    timestep_s: float


def physics_substeps(dt_s: float) -> int:
    """Substeps per control period dt_s so that each is at most MAX_PHYSICS_STEP_S."""
    return max(1, math.ceil(dt_s / MAX_PHYSICS_STEP_S - 1e-9))


def _v(xs: object) -> str:
    return " ".join(f"{float(x):.12g}" for x in np.asarray(xs, dtype=float).ravel())


def _arm_xml(spec: SceneSpec) -> str:
    seg = spec.segments
    quat = quat_wxyz(np.asarray(spec.R_base_shoulder) @ rot_z(-math.pi / 2))
    visual = 'contype="0" conaffinity="0" group="2"'
    upper_half = seg.upper_arm_length_m / 2
    fore_half = seg.forearm_length_m / 2
    joints = "".join(
        f'<joint name="{n}" type="hinge" axis="{a}" damping="{ARM_DAMPING}" armature="{ARM_ARMATURE}" limited="false"/>'
        for n, a in zip(ARM_JOINTS, ("0 0 1", "-1 0 0", "0 0 1"), strict=True)
    )
    return (
        f'<body name="patient_arm" pos="{_v(spec.p_base_shoulder)}" quat="{_v(quat)}">{joints}'
        f'<inertial pos="0 0 {-seg.upper_arm_com_m:.12g}" mass="{seg.upper_arm_mass_kg:.12g}" '
        f'diaginertia="{_v(seg.inertia_upper)}"/>'
        f'<geom type="capsule" size="0.045 {upper_half:.12g}" pos="0 0 {-upper_half:.12g}" rgba="0.9 0.75 0.6 1" '
        f"{visual}/>"
        f'<site name="shoulder" pos="0 0 0"/>'
        f'<body name="forearm" pos="0 0 {-seg.upper_arm_length_m:.12g}">'
        f'<inertial pos="{seg.forearm_com_m:.12g} 0 0" mass="{seg.forearm_mass_kg:.12g}" '
        f'diaginertia="{_v(seg.inertia_forearm)}"/>'
        f'<geom type="capsule" size="0.035 {fore_half:.12g}" pos="{fore_half:.12g} 0 0" quat="0.7071068 0 0.7071068 0" '
        f'rgba="0.9 0.75 0.6 1" {visual}/>'
        '<site name="elbow" pos="0 0 0"/></body></body>'
    )


def _gravcomp(xml: str) -> str:
    """The robot bodies with gravcomp="1", their joints with actuator-side gravity compensation."""
    xml = xml.replace("<body ", '<body gravcomp="1" ')
    return xml.replace('type="hinge" ', 'type="hinge" actuatorgravcomp="true" ')


def scene_xml(spec: SceneSpec) -> str:
    """The complete MJCF text of the scene."""
    robot = _gravcomp(robot_body_xml(spec.brace))
    for j in JOINTS:  # every joint's total actuator torque (command + gravcomp) within the datasheet limit
        limit = f'actuatorfrcrange="{-j.effort} {j.effort}" '
        robot = robot.replace(f'<joint name="{j.name}" ', f'<joint name="{j.name}" {limit}')
    solimp = " ".join(str(x) for x in COUPLING_SOLIMP)
    return (
        '<mujoco model="cuffguard_stand_in"><compiler angle="radian" autolimits="true"/>'
        f'<option timestep="{spec.timestep_s:.12g}" gravity="0 0 {-GRAVITY}" integrator="implicitfast"/>'
        f"<worldbody>{robot}{_arm_xml(spec)}</worldbody>"
        f"<actuator>{robot_actuator_xml()}</actuator>"
        f'<equality><weld name="brace_coupling" site1="arm" site2="elbow" '
        f'solref="{COUPLING_TIMECONST_S} {COUPLING_DAMPRATIO}" solimp="{solimp}"/></equality></mujoco>'
    )
