"""RobotModel: kinematics and dynamics of the LBR iiwa 7 R800 plus brace, on Pinocchio.

Built from the generated URDF (controller.robot.urdf), so it shares its description with MuJoCo.
q (7,) rad, dq (7,) rad/s, torques in Nm. The controlled frame is the thesis's arm frame {arm}
(controller.robot.brace): arm_pose gives it in {base}, arm_jacobian maps dq to its twist [v; w] (6,)
in {base} (Pinocchio's LOCAL_WORLD_ALIGNED: v of the arm origin, both expressed in {base}).

Per-call cost matters (1 kHz loop): the forward kinematics and Jacobians of the last q are cached, so
arm_pose + arm_jacobian + gravity at one q run the kinematics once. Inputs are validated (RobotError).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from controller.errors import KinematicsError, RobotError
from controller.robot.brace import DEFAULT_BRACE, BraceMount
from controller.robot.description import DQ_MAX, N_JOINTS, Q_LOWER, Q_UPPER, TAU_MAX
from controller.robot.ik import SEEDS, IkOptions, solve_ik
from controller.robot.urdf import urdf_xml
from controller.rotations import check_rotation
from controller.validate import finite_vector

ARM_FRAME = "arm"
FLANGE_FRAME = "flange"
_LOWER = np.tril_indices(N_JOINTS, -1)  # below the diagonal


class RobotModel:
    """The robot with `brace` on its flange (default DEFAULT_BRACE). Gravity is -9.81 m/s^2 along base z."""

    def __init__(self, brace: BraceMount = DEFAULT_BRACE) -> None:
        self._brace = brace.validated()
        self._model = pin.buildModelFromXML(urdf_xml(self._brace))
        if self._model.nq != N_JOINTS:
            raise RobotError(f"expected {N_JOINTS} joints, the URDF gave {self._model.nq}")
        self._data = self._model.createData()  # kinematics, cached per q
        self._dyn = self._model.createData()  # dynamics
        self._ik_data = self._model.createData()
        self._arm_id = self._model.getFrameId(ARM_FRAME)
        self._flange_id = self._model.getFrameId(FLANGE_FRAME)
        self._key: bytes | None = None

    @property
    def brace(self) -> BraceMount:
        """The brace mount (T_flange_arm, brace inertia), read-only arrays."""
        return self._brace

    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying Pinocchio model (do not modify)."""
        return self._model

    q_lower = property(lambda self: Q_LOWER, doc="(7,) lower position limits, rad, read-only")
    q_upper = property(lambda self: Q_UPPER, doc="(7,) upper position limits, rad, read-only")
    dq_max = property(lambda self: DQ_MAX, doc="(7,) velocity limits, rad/s, read-only")
    tau_max = property(lambda self: TAU_MAX, doc="(7,) torque limits, Nm, read-only")

    def _kinematics(self, q: object) -> None:
        """Forward kinematics and joint Jacobians at q, unless q is the last q."""
        q_arr = finite_vector(q, N_JOINTS, "q", RobotError)
        key = q_arr.tobytes()
        if key != self._key:
            pin.computeJointJacobians(self._model, self._data, q_arr)  # also the joint placements
            pin.updateFramePlacement(self._model, self._data, self._arm_id)
            pin.updateFramePlacement(self._model, self._data, self._flange_id)
            self._key = key

    def arm_pose(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        """(R_base_arm (3, 3), p_base_arm (3,) m) of the arm frame at q (7,) rad."""
        self._kinematics(q)
        oMf = self._data.oMf[self._arm_id]
        return oMf.rotation.copy(), oMf.translation.copy()

    def link_points(self, q: object) -> np.ndarray:
        """(9, 3) m in the base frame: the base, the 7 joint origins and the flange, for drawing the arm."""
        self._kinematics(q)
        joints = [self._data.oMi[i].translation for i in range(1, self._model.njoints)]
        return np.array([np.zeros(3), *joints, self._data.oMf[self._flange_id].translation])

    def flange_pose(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        """(R_base_flange (3, 3), p_base_flange (3,) m) at q (7,) rad."""
        self._kinematics(q)
        oMf = self._data.oMf[self._flange_id]
        return oMf.rotation.copy(), oMf.translation.copy()

    def arm_jacobian(self, q: object) -> np.ndarray:
        """(6, 7) Jacobian: [v_arm (m/s); w (rad/s)] in {base} = J dq (LOCAL_WORLD_ALIGNED)."""
        self._kinematics(q)
        return pin.getFrameJacobian(self._model, self._data, self._arm_id, pin.LOCAL_WORLD_ALIGNED)

    def gravity(self, q: object) -> np.ndarray:
        """(7,) joint torques (Nm) that hold the robot and brace still against gravity at q."""
        return pin.computeGeneralizedGravity(self._model, self._dyn, finite_vector(q, N_JOINTS, "q", RobotError)).copy()

    def mass(self, q: object) -> np.ndarray:
        """(7, 7) joint-space mass matrix M(q), kg m^2 (symmetric)."""
        M = pin.crba(self._model, self._dyn, finite_vector(q, N_JOINTS, "q", RobotError))
        return np.triu(M) + np.triu(M, 1).T

    def mass_inverse(self, q: object) -> np.ndarray:
        """(7, 7) M(q)^-1, 1 / (kg m^2) (symmetric), by Pinocchio's ABA-based algorithm (about 3 us, a tenth
        of crba + inversion): the null-space projector (controller.control.null_space) needs it every tick."""
        Minv = pin.computeMinverse(self._model, self._dyn, finite_vector(q, N_JOINTS, "q", RobotError)).copy()
        Minv[_LOWER] = Minv.T[_LOWER]  # Pinocchio fills the upper triangle; np.triu twice cost 6x more (8.7 us)
        return Minv

    def coriolis(self, q: object, dq: object) -> np.ndarray:
        """(7, 7) Coriolis and centrifugal matrix C(q, dq): C dq in Nm, with M_dot - 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(
            self._model,
            self._dyn,
            finite_vector(q, N_JOINTS, "q", RobotError),
            finite_vector(dq, N_JOINTS, "dq", RobotError),
        ).copy()

    def nonlinear(self, q: object, dq: object) -> np.ndarray:
        """(7,) C(q, dq) dq + g(q), Nm."""
        return pin.nonLinearEffects(
            self._model,
            self._dyn,
            finite_vector(q, N_JOINTS, "q", RobotError),
            finite_vector(dq, N_JOINTS, "dq", RobotError),
        ).copy()

    def ik(
        self, R_base_arm: object, p_base_arm: object, q0: object | None = None, options: IkOptions | None = None
    ) -> np.ndarray:
        """q (7,) rad placing the arm frame at (R_base_arm (3, 3), p_base_arm (3,) m), within the limits.

        Damped least squares from q0 (if given), then from fixed seeds (ik.SEEDS). RobotError when the
        pose is unreachable, with the best residual reached.
        """
        try:
            R = check_rotation(R_base_arm, "R_base_arm")
        except KinematicsError as exc:
            raise RobotError(str(exc)) from exc
        p = np.asarray(p_base_arm, dtype=float)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise RobotError(f"p_base_arm must be 3 finite numbers in m, got {p_base_arm!r}")
        seeds = [np.asarray(s, dtype=float) for s in SEEDS]
        if q0 is not None:
            seeds.insert(0, finite_vector(q0, N_JOINTS, "q0", RobotError))
        return solve_ik(self._model, self._ik_data, self._arm_id, R, p, seeds, options)
