"""Backends: the robot the control process talks to, real or simulated (one Protocol, base.Backend).

base            RobotState, Backend (read_state, send_command, step, close, dt), SimulationTruth (truth()),
                RobotLink (answer_late_s(), link_status(): a backend paced by a robot over a link)
patient         the simulated patient's Intention (the arm's segments and weight: controller.arm)
exercises       the plans of moves (flexion, scaption, abduction, rotation_low, rotation_90, reach, exp1-3)
patient_drive   PatientDrive: the patient working through a plan, pushing when held, giving up (Persistence)
scenarios       every scenario by name (SCENARIOS): start pose, planned target(t), its moves
scene           the MuJoCo scene: robot + brace, the patient's arm, the weld coupling
mujoco_backend  MujocoBackend: the stand-in (truth() for logs and tests)
"""

from controller.backends.base import Backend, RobotLink, RobotState, SimulationTruth
from controller.backends.exercises import Move
from controller.backends.mujoco_backend import MujocoBackend
from controller.backends.patient import Intention
from controller.backends.patient_drive import EFFORT_MAX_NM, PatientDrive, Persistence
from controller.backends.scenarios import SCENARIOS, Scenario, ScenarioName, get_scenario

__all__ = [
    "EFFORT_MAX_NM",
    "SCENARIOS",
    "Backend",
    "Intention",
    "Move",
    "MujocoBackend",
    "PatientDrive",
    "Persistence",
    "RobotLink",
    "RobotState",
    "Scenario",
    "ScenarioName",
    "SimulationTruth",
    "get_scenario",
]
