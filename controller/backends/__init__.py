"""Backends: the robot the control process talks to, real or simulated (one Protocol, base.Backend).

base            RobotState, Backend (read_state, send_command, step, close, dt), SimulationTruth (truth())
patient         de Leva (1996) arm segments, the arm's gravity wrench F_g, the patient's Intention
scenarios       exp1, exp2, exp3, explore, passive: start pose and target(t)
scene           the MuJoCo scene: robot + brace, the patient's arm, the weld coupling
mujoco_backend  MujocoBackend: the stand-in (truth() for logs and tests)
"""

from controller.backends.base import Backend, RobotState, SimulationTruth
from controller.backends.mujoco_backend import MujocoBackend
from controller.backends.patient import ArmSegments, Intention, arm_gravity_wrench, arm_segments
from controller.backends.scenarios import SCENARIOS, Scenario, ScenarioName, get_scenario

__all__ = [
    "SCENARIOS",
    "ArmSegments",
    "Backend",
    "Intention",
    "MujocoBackend",
    "RobotState",
    "Scenario",
    "ScenarioName",
    "SimulationTruth",
    "arm_gravity_wrench",
    "arm_segments",
    "get_scenario",
]
