"""Plain vectorised-numpy leg kinematics: the reference (oracle) implementation.

Same equations and conventions as :mod:`myrmex_kinematics.leg` (read its docstring for the
drawing); every array function takes any leading batch shape ``(...)``. The public API
(:func:`myrmex_kinematics.fk`, ...) runs compiled kernels and is tested against this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ShapeError

if TYPE_CHECKING:
    from .model import HexapodModel

__all__ = [
    'IK_REASONS',
    'IKResult',
    'fk_reference',
    'foot_rotation_reference',
    'ik_reference',
    'jacobian_determinant_reference',
    'jacobian_reference',
    'legs_array',
]

FloatArray = NDArray[np.float64]

#: Reason strings of :class:`IKResult`, indexed by the kernels' integer codes.
IK_REASONS: tuple[str, str, str, str] = ('', 'unreachable', 'joint_limit', 'singular')
#: Below this horizontal hip-to-foot distance (m) the thigh angle is undefined.
SINGULAR_RHO = 1e-9


@dataclass(frozen=True, eq=False)
class IKResult:
    """Result of a leg inverse kinematics call.

    Attributes:
        q: (..., 6, 3) rad joint angles, never NaN. For a failed leg: 'unreachable' gives the
            angles that point the leg at the target (fully stretched, or fully folded when the
            target is too close), clipped to the joint limits; 'joint_limit' gives the
            solution clipped to the limits; 'singular' (target on the thigh axis) keeps the
            thigh at 0 and solves the rest.
        code: (..., 6) int8 index into :data:`IK_REASONS` (0 = success).
        success: (..., 6) bool, True when the foot reaches the target within the limits.
        reason: (..., 6) str, '' on success, else 'unreachable', 'joint_limit' or 'singular'.
    """

    q: FloatArray
    code: NDArray[np.int8]

    @property
    def success(self) -> NDArray[np.bool_]:
        """(..., 6) bool: the leg reaches its target within the joint limits."""
        return np.asarray(self.code == 0)

    @property
    def reason(self) -> NDArray[np.str_]:
        """(..., 6) str: '' on success, else 'unreachable', 'joint_limit' or 'singular'."""
        return np.array(IK_REASONS)[self.code]


def legs_array(x: ArrayLike, name: str) -> FloatArray:
    """``x`` as float64 of shape (..., 6, 3); raises :class:`ShapeError` naming ``name``."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-2:] != (6, 3):
        msg = f'{name}: expected shape (..., 6, 3), got {arr.shape}'
        raise ShapeError(msg)
    return arr


def fk_reference(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Foot positions p_base_foot (..., 6, 3) m of joint angles q (..., 6, 3) rad."""
    qa = legs_array(q, 'q')
    psi = model.hip_yaw + qa[..., 0]
    q12 = qa[..., 1] + qa[..., 2]
    r = (model.coxa_length + model.femur_length * np.cos(qa[..., 1])
         + model.tibia_length * np.cos(q12))
    z = (model.coxa_drop - model.femur_length * np.sin(qa[..., 1])
         - model.tibia_length * np.sin(q12))
    return model.p_base_hip + np.stack([r * np.cos(psi), r * np.sin(psi), z], axis=-1)


def jacobian_reference(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Leg Jacobians d p_base_foot / d q, (..., 6, 3, 3): [..., leg, xyz, joint], m/rad."""
    qa = legs_array(q, 'q')
    psi = model.hip_yaw + qa[..., 0]
    cp, sp = np.cos(psi), np.sin(psi)
    q12 = qa[..., 1] + qa[..., 2]
    c12, s12 = np.cos(q12), np.sin(q12)
    a2, a1 = model.femur_length, model.tibia_length
    big_a = a2 * np.sin(qa[..., 1]) + a1 * s12
    big_b = a2 * np.cos(qa[..., 1]) + a1 * c12
    r = model.coxa_length + big_b
    jac = np.zeros((*qa.shape, 3))
    jac[..., 0, 0] = -r * sp
    jac[..., 1, 0] = r * cp
    jac[..., 0, 1] = -big_a * cp
    jac[..., 1, 1] = -big_a * sp
    jac[..., 2, 1] = -big_b
    jac[..., 0, 2] = -a1 * s12 * cp
    jac[..., 1, 2] = -a1 * s12 * sp
    jac[..., 2, 2] = -a1 * c12
    return jac


def jacobian_determinant_reference(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """det J per leg (..., 6), m^3/rad^3: a_1 a_2 sin(q_tibia) (a_3 + a_2 c_2 + a_1 c_12)."""
    qa = legs_array(q, 'q')
    r = (model.coxa_length + model.femur_length * np.cos(qa[..., 1])
         + model.tibia_length * np.cos(qa[..., 1] + qa[..., 2]))
    return model.tibia_length * model.femur_length * np.sin(qa[..., 2]) * r


def foot_rotation_reference(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Orientation R_base_tip (..., 6, 3, 3) of the DH frame at the foot (eqs. (31)-(40)).

    The tip frame's x axis points along the tibia, z along the femur and tibia joint axes
    of the DH chain (Table 4). R_base_tip = Rz(psi) Rx(gamma_3) Rz(dh_sign (q_femur + q_tibia)).
    """
    qa = legs_array(q, 'q')
    psi = model.hip_yaw + qa[..., 0]
    phi = model.dh_sign * (qa[..., 1] + qa[..., 2])
    cp, sp = np.cos(psi), np.sin(psi)
    cf, sf = np.cos(phi), np.sin(phi)
    sg = np.sin(model.gamma3) * np.ones_like(psi)
    cg = np.cos(model.gamma3) * np.ones_like(psi)
    # Rx(g) Rz(f) = [[cf, -sf, 0], [cg sf, cg cf, -sg], [sg sf, sg cf, cg]]
    m = np.empty((*qa.shape, 3))
    row0 = (cf, -sf, np.zeros_like(cf))
    row1 = (cg * sf, cg * cf, -sg)
    row2 = (sg * sf, sg * cf, cg)
    for k in range(3):
        m[..., 0, k] = cp * row0[k] - sp * row1[k]
        m[..., 1, k] = sp * row0[k] + cp * row1[k]
        m[..., 2, k] = row2[k]
    return m


def ik_reference(
        model: HexapodModel, p_base_foot: ArrayLike, *, thigh: int = 1,
        knee: int = 1) -> IKResult:
    """Analytic leg IK for one branch; see :func:`myrmex_kinematics.leg.ik`."""
    p = legs_array(p_base_foot, 'p_base_foot')
    d = p - model.p_base_hip
    rho = np.hypot(d[..., 0], d[..., 1])
    singular = rho < SINGULAR_RHO
    psi = np.where(singular, model.hip_yaw, np.arctan2(d[..., 1], d[..., 0]))
    if thigh < 0:
        psi = psi + np.pi
        rho = -rho
    q0 = np.remainder(psi - model.hip_yaw + np.pi, 2 * np.pi) - np.pi
    a2, a1 = model.femur_length, model.tibia_length
    u = rho - model.coxa_length
    w = model.coxa_drop - d[..., 2]
    c1 = (u * u + w * w - a2 * a2 - a1 * a1) / (2.0 * a1 * a2)
    unreachable = np.abs(c1) > 1.0 + 1e-12
    c1 = np.clip(c1, -1.0, 1.0)
    s1 = (1.0 if knee >= 0 else -1.0) * np.sqrt(1.0 - c1 * c1)
    q2 = np.arctan2(s1, c1)
    q1 = np.arctan2(w, u) - np.arctan2(a1 * s1, a2 + a1 * c1)
    q1 = np.remainder(q1 + np.pi, 2 * np.pi) - np.pi
    q = np.stack([q0, q1, q2], axis=-1)
    qc = np.clip(q, model.q_lower, model.q_upper)
    limited = np.any(np.abs(qc - q) > 1e-12, axis=-1)
    code = np.where(unreachable, 1, np.where(singular, 3, np.where(limited, 2, 0)))
    return IKResult(qc, code.astype(np.int8))
