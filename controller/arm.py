"""The patient's arm as the control law needs it: its segments by anthropometry and the wrench that carries its
weight (the thesis's F_g). No simulation here: the control law imports this on a real robot as in the stand-in.

Anthropometry: de Leva P. (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
J. Biomech. 29(9):1223-1230, Table 4 (males; the females' values are stored too). Segment masses are
fractions of body mass; COMs are fractions of the segment length from the proximal joint centre (shoulder,
elbow, wrist); radii of gyration (sagittal, transverse, longitudinal) are fractions of the segment length.
The forearm and hand lengths follow from the upper arm by the ratios of de Leva's mean segment lengths
(male: upper arm 281.7 mm, forearm 268.9 mm, hand to the 3rd metacarpale 86.2 mm). The hand is rigid with
the forearm in the brace: one "forearm" body carries both.

Axes: in the arm frame (controller.robot.brace) the upper arm lies along -z from the shoulder to the
elbow, the forearm along +x from the elbow; the elbow flexion axis (the sagittal one) is y.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controller.body_size import BODY_MASS_KG, UPPER_ARM_LENGTH_M, within
from controller.errors import ArmModelError

GRAVITY = 9.81  # m/s^2, along -z of the robot base

# de Leva (1996) Table 4: (mass fraction, COM fraction from proximal, r_sag, r_trans, r_long)
_DE_LEVA = {
    "male": {
        "upper_arm": (0.0271, 0.5772, 0.285, 0.269, 0.158),
        "forearm": (0.0162, 0.4574, 0.276, 0.265, 0.121),
        "hand": (0.0061, 0.7900, 0.628, 0.513, 0.401),
    },
    "female": {
        "upper_arm": (0.0255, 0.5754, 0.278, 0.260, 0.148),
        "forearm": (0.0138, 0.4559, 0.261, 0.257, 0.094),
        "hand": (0.0056, 0.7474, 0.531, 0.454, 0.335),
    },
}
# de Leva (1996) mean segment lengths, mm: (upper arm, forearm, hand to MET3)
_LENGTHS_MM = {"male": (281.7, 268.9, 86.2), "female": (275.1, 264.3, 78.0)}


class ArmSegments(NamedTuple):
    """The arm's two rigid bodies, in the arm frame's axes.

    upper_arm_length_m, forearm_length_m (elbow to wrist); upper_arm_mass_kg with its COM
    upper_arm_com_m below the shoulder along the upper arm and inertia_upper (3,) about its COM (x, y, z);
    forearm_mass_kg (forearm + hand) with its COM forearm_com_m from the elbow along x and inertia_forearm
    (3,) about its COM (x, y, z), kg m^2.
    """

    upper_arm_length_m: float
    forearm_length_m: float
    upper_arm_mass_kg: float
    upper_arm_com_m: float
    inertia_upper: np.ndarray
    forearm_mass_kg: float
    forearm_com_m: float
    inertia_forearm: np.ndarray

    @property
    def mass_kg(self) -> float:
        """Whole arm (upper arm + forearm + hand), kg."""
        return self.upper_arm_mass_kg + self.forearm_mass_kg


def arm_segments(body_mass_kg: float, upper_arm_length_m: float, sex: str = "male") -> ArmSegments:
    """ArmSegments by de Leva (1996) for a body mass (kg) and an upper-arm length (m) within controller.body_size."""
    if sex not in _DE_LEVA:
        raise ArmModelError(f"sex must be one of {sorted(_DE_LEVA)}, got {sex!r}")
    m_body, length = float(body_mass_kg), float(upper_arm_length_m)
    if not within(m_body, BODY_MASS_KG):
        raise ArmModelError(f"body_mass_kg must be in {list(BODY_MASS_KG)} kg, got {body_mass_kg!r}")
    if not within(length, UPPER_ARM_LENGTH_M):
        raise ArmModelError(f"upper_arm_length_m must be in {list(UPPER_ARM_LENGTH_M)} m, got {upper_arm_length_m!r}")
    table, (l_up, l_fo, l_ha) = _DE_LEVA[sex], _LENGTHS_MM[sex]
    l_fore, l_hand = length * l_fo / l_up, length * l_ha / l_up

    def segment(key: str, seg_len: float) -> tuple[float, float, float, float, float]:
        frac, com, r_sag, r_tr, r_long = table[key]
        m = frac * m_body
        return m, com * seg_len, m * (r_sag * seg_len) ** 2, m * (r_tr * seg_len) ** 2, m * (r_long * seg_len) ** 2

    m_u, c_u, i_sag_u, i_tr_u, i_long_u = segment("upper_arm", length)
    m_f, c_f, i_sag_f, i_tr_f, i_long_f = segment("forearm", l_fore)
    m_h, c_h, i_sag_h, i_tr_h, i_long_h = segment("hand", l_hand)
    x_h = l_fore + c_h  # hand COM from the elbow, m
    m_fh = m_f + m_h
    c_fh = (m_f * c_f + m_h * x_h) / m_fh
    d_f, d_h = c_f - c_fh, x_h - c_fh  # parallel-axis offsets along x, m
    inertia_forearm = np.array(  # forearm + hand about their joint COM: x longitudinal, y sagittal, z transverse
        [
            i_long_f + i_long_h,
            i_sag_f + m_f * d_f**2 + i_sag_h + m_h * d_h**2,
            i_tr_f + m_f * d_f**2 + i_tr_h + m_h * d_h**2,
        ]
    )
    inertia_upper = np.array([i_tr_u, i_sag_u, i_long_u])  # z longitudinal, y sagittal (flexion axis)
    return ArmSegments(length, l_fore, m_u, c_u, inertia_upper, m_fh, c_fh, inertia_forearm)


def arm_gravity_wrench(
    R_base_arm: np.ndarray, p_base_arm: np.ndarray, segments: ArmSegments
) -> tuple[np.ndarray, np.ndarray]:
    """(F_base (3,) N, M_base (3,) Nm): the wrench, at the arm-frame origin (elbow) in {base}, that carries
    the whole arm's weight (the thesis's F_g): +m g up and the moment of the weights about the elbow,
    reversed. Applied by the robot on the arm, it leaves zero gravity torque at the shoulder.
    """
    R = np.asarray(R_base_arm, dtype=float)
    # COMs relative to the elbow, in {base}: upper arm on +z (toward the shoulder), forearm on +x
    r_upper = (segments.upper_arm_length_m - segments.upper_arm_com_m) * R[:, 2]  # (3,)
    r_fore = segments.forearm_com_m * R[:, 0]  # (3,)
    m_u, m_f = segments.upper_arm_mass_kg, segments.forearm_mass_kg
    F_base = np.array([0.0, 0.0, GRAVITY * (m_u + m_f)])  # (3,) N, minus the weights
    # minus the weights' moment about the elbow: r x (0, 0, -m g) = m g (-r_y, r_x, 0), summed and negated.
    # Written out because np.cross costs ~10 us per call for two 3-vectors (this runs every tick).
    s = m_u * r_upper + m_f * r_fore  # (3,) kg m, mass-weighted moment arm
    M_base = np.array([GRAVITY * s[1], -GRAVITY * s[0], 0.0])
    return F_base, M_base
