r"""The paper's equations as printed, in the paper's frame {B}, for checking the library.

Nothing here is needed to use the library; tests compose these and compare them with
:mod:`myrmex_kinematics.leg`. Arrays keep the library's column order [thigh, femur, tibia]
= [q_3i, q_2i, q_1i] of the paper.

Three angle conventions meet here:

* ``q`` -- the library's (femur/tibia positive = foot down, every leg);
* ``q_dh`` -- the standard DH chain of Table 4: ``q_dh = dh_sign * q`` on femur and tibia;
* ``q_43`` -- the angles for which eqs. (41)-(43) and (44)-(53) hold: ``q_43 = -q_dh``.
  Eq. (43) has the opposite femur/tibia sign to Table 4 composed as DH (an erratum),
  while the orientation (31)-(40) agrees with the DH chain (it is written in ``q_dh``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .reference import legs_array

if TYPE_CHECKING:
    from .model import HexapodModel

__all__ = [
    'det_60',
    'dh_chain',
    'dh_transform',
    'fk_41_43',
    'jacobian_44_53',
    'q_43_from_q',
    'q_dh_from_q',
    'rotation_31_40',
]

FloatArray = NDArray[np.float64]


def q_dh_from_q(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Library angles (..., 6, 3) -> DH angles of Table 4 (..., 6, 3)."""
    qa = legs_array(q, 'q').copy()
    qa[..., 1:] *= np.asarray(model.dh_sign)[:, None]
    return qa


def q_43_from_q(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Library angles -> the angles of eqs. (41)-(53) (femur and tibia of q_dh negated)."""
    qd = q_dh_from_q(model, q)
    qd[..., 1:] *= -1.0
    return qd


def dh_transform(a: float, alpha: float, d: float, theta: float) -> FloatArray:
    """Standard DH link transform (4, 4): Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def dh_chain(model: HexapodModel, leg: int, q_dh: ArrayLike) -> list[FloatArray]:
    """Table 4 composed as standard DH for one leg: [T_B_hip, T_B_femur, T_B_knee, T_B_foot].

    Args:
        model: the robot.
        leg: 0..5.
        q_dh: (3,) rad, [q_3i, q_2i, q_1i] in the DH convention.

    Returns:
        Four (4, 4) transforms in the paper's {B}.
    """
    q3, q2, q1 = (float(v) for v in np.asarray(q_dh, dtype=np.float64))
    rows = [
        (float(model.a4[leg]), 0.0, model.hip_height, float(model.theta[leg])),  # body
        (model.coxa_length, float(model.gamma3[leg]), model.coxa_drop, q3),      # thigh
        (model.femur_length, 0.0, 0.0, q2),                                      # femur
        (model.tibia_length, 0.0, 0.0, q1),                                      # tibia
    ]
    out = []
    t = np.eye(4)
    for a, alpha, d, theta in rows:
        t = t @ dh_transform(a, alpha, d, theta)
        out.append(t)
    return out


def fk_41_43(model: HexapodModel, q_43: ArrayLike) -> FloatArray:
    """Eqs. (41)-(43): P_foot (..., 6, 3) in the paper's {B}, m."""
    qa = legs_array(q_43, 'q_43')
    th, sg = np.asarray(model.theta), np.sin(np.asarray(model.gamma3))
    q3, q2, q1 = qa[..., 0], qa[..., 1], qa[..., 2]
    a1, a2, a3 = model.tibia_length, model.femur_length, model.coxa_length
    reach = a3 + a2 * np.cos(q2) + a1 * np.cos(q1 + q2)
    px = model.a4 * np.cos(th) + np.cos(q3 + th) * reach
    py = model.a4 * np.sin(th) + np.sin(q3 + th) * reach
    pz = (model.hip_height + model.coxa_drop - a2 * sg * np.sin(q2)
          - a1 * sg * np.sin(q1 + q2))
    return np.stack([px, py, pz], axis=-1)


def jacobian_44_53(model: HexapodModel, q_43: ArrayLike) -> FloatArray:
    """Eqs. (44)-(53): J_leg (..., 6, 3, 3) in {B}, columns [q_3i, q_2i, q_1i]."""
    qa = legs_array(q_43, 'q_43')
    th, sg = np.asarray(model.theta), np.sin(np.asarray(model.gamma3))
    q3, q2, q1 = qa[..., 0], qa[..., 1], qa[..., 2]
    a1, a2, a3 = model.tibia_length, model.femur_length, model.coxa_length
    s3, c3 = np.sin(q3 + th), np.cos(q3 + th)
    reach = a3 + a2 * np.cos(q2) + a1 * np.cos(q1 + q2)
    lift = a2 * np.sin(q2) + a1 * np.sin(q1 + q2)
    j = np.zeros((*qa.shape, 3))
    j[..., 0, 0] = -s3 * reach                                       # (45)
    j[..., 0, 1] = -c3 * lift                                        # (46)
    j[..., 0, 2] = -a1 * c3 * np.sin(q1 + q2)                        # (47)
    j[..., 1, 0] = c3 * reach                                        # (48)
    j[..., 1, 1] = -s3 * lift                                        # (49)
    j[..., 1, 2] = -a1 * s3 * np.sin(q1 + q2)                        # (50)
    j[..., 2, 1] = -a2 * sg * np.cos(q2) - a1 * sg * np.cos(q1 + q2)  # (52)
    j[..., 2, 2] = -a1 * sg * np.cos(q1 + q2)                        # (53)
    return j


def rotation_31_40(model: HexapodModel, q_dh: ArrayLike) -> FloatArray:
    """Eqs. (31)-(40): R_i (..., 6, 3, 3) of the foot in {B}, written in DH angles."""
    qa = legs_array(q_dh, 'q_dh')
    th, sg = np.asarray(model.theta), np.sin(np.asarray(model.gamma3))
    q3, q2, q1 = qa[..., 0], qa[..., 1], qa[..., 2]
    c12, s12 = np.cos(q1 + q2), np.sin(q1 + q2)
    c3, s3 = np.cos(q3 + th), np.sin(q3 + th)
    r = np.zeros((*qa.shape, 3))
    r[..., 0, 0] = c12 * c3          # (32)
    r[..., 0, 1] = -s12 * c3         # (33)
    r[..., 0, 2] = sg * s3           # (34)
    r[..., 1, 0] = c12 * s3          # (35)
    r[..., 1, 1] = -s12 * s3         # (36)
    r[..., 1, 2] = -sg * c3          # (37)
    r[..., 2, 0] = sg * s12          # (38)
    r[..., 2, 1] = sg * c12          # (39)
    return r                         # r_33 = 0 (40)


def det_60(model: HexapodModel, q_43: ArrayLike) -> FloatArray:
    """Eq. (60): the paper's closed-form det J_leg (..., 6), m^3."""
    qa = legs_array(q_43, 'q_43')
    q2, q1 = qa[..., 1], qa[..., 2]
    a1, a2, a3 = model.tibia_length, model.femur_length, model.coxa_length
    c1, s1, c2, s2 = np.cos(q1), np.sin(q1), np.cos(q2), np.sin(q2)
    return a1 * a2 * (s1 * (a3 + c2 * (a1 * c1 + a2)) + s2 * (a1 * c1 ** 2 - a1))
