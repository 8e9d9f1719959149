r"""Per-leg kinematics: FK (41)-(43), Jacobian (44)-(53), IK, foot orientation (31)-(40).

All functions take a :class:`~myrmex_kinematics.model.HexapodModel` and (..., 6, 3) arrays
(any leading batch shape, leg order 1..6, columns [thigh, femur, tibia]) and work in
REP-103 ``base_link`` metres and radians.

One leg, seen from above (left) and in its vertical plane (right)::

      base_link y                         hip plane (z = +45 mm)
         ^    psi = hip_yaw + q_thigh      o hip (thigh joint, vertical axis)
         |   /                             |  coxa_drop d3 = -60 mm
         |  / r (horizontal reach)         o------o femur joint ---- coxa a3 = 24.9 mm
         | /                                       \  q_femur > 0: femur turns down
         o hip --> x                                \ femur a2 = 101 mm
                                                     o knee
      q_thigh > 0: counter-clockwise                  \  q_tibia > 0: tibia turns down
      seen from above (on every leg)                   \ tibia a1 = 151 mm
                                                        * foot

    r = a3 + a2 cos(q_femur) + a1 cos(q_femur + q_tibia)
    p_base_foot = p_base_hip + (r cos psi, r sin psi,
                               d3 - a2 sin(q_femur) - a1 sin(q_femur + q_tibia))

Zero pose: every leg fully stretched, level, pointing along ``hip_yaw`` (the paper's
theta_i turned into base_link). Positive femur and tibia angles move the foot *down* on
every leg. This is the sign of the paper's eq. (43) for legs 1-3. The DH chain of Table 4
(standard DH, gamma_3i = +-90 deg) has the opposite femur/tibia sign on legs 1-3 and the
same sign on legs 4-6: q_DH = dh_sign * q with dh_sign = -sin(gamma_3i) (see
:mod:`myrmex_kinematics.paper`, which composes that chain and is tested against this module).
The foot orientation (31)-(40) agrees with the DH chain.

Jacobian determinant (compare eq. (60)):
det J = a1 a2 sin(q_tibia) (a3 + a2 cos q_femur + a1 cos(q_femur + q_tibia)) = a1 a2 s_1 r.
The leg is singular when the tibia is straight or folded (sin q_tibia = 0) *or* when the
foot is on the thigh axis (r = 0); the paper's remark after (60) names only the first.

IK branches: ``thigh=+1`` points the leg at the foot, ``thigh=-1`` turns it round (r < 0,
foot behind the thigh axis); ``knee=+1`` gives q_tibia >= 0 (knee above the foot-femur
line, the normal stance), ``knee=-1`` the mirrored knee.
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ShapeError
from .reference import (
    IKResult,
    fk_reference,
    foot_rotation_reference,
    ik_reference,
    jacobian_determinant_reference,
    jacobian_reference,
    legs_array,
)

if TYPE_CHECKING:
    from .model import HexapodModel

__all__ = [
    'BRANCHES',
    'IKResult',
    'fast_path_available',
    'fk',
    'foot_forces',
    'foot_rotation',
    'ik',
    'ik_all_branches',
    'ik_nearest',
    'jacobian',
    'jacobian_determinant',
]

FloatArray = NDArray[np.float64]

#: (thigh, knee) of the four IK branches, in the order of :func:`ik_all_branches`.
BRANCHES: tuple[tuple[int, int], ...] = ((1, 1), (1, -1), (-1, 1), (-1, -1))

_kernels: ModuleType | None = None
_kernels_tried = False


def _fast() -> ModuleType | None:
    """The compiled kernels, or None (numba missing or MYRMEX_KINEMATICS_NO_JIT=1)."""
    global _kernels, _kernels_tried  # noqa: PLW0603 - one lazy import per process
    if not _kernels_tried:
        _kernels_tried = True
        if os.environ.get('MYRMEX_KINEMATICS_NO_JIT', '') not in ('', '0'):
            return None
        try:
            from . import _fast as kernels
        except ImportError:
            return None
        _kernels = kernels
    return _kernels


def fast_path_available() -> bool:
    """True when the compiled kernels are in use (numba importable and not disabled)."""
    return _fast() is not None


def _flat(arr: FloatArray) -> tuple[FloatArray, tuple[int, ...]]:
    # C-contiguous and writeable, so that the kernels see one array type (one compilation).
    lead = arr.shape[:-2]
    return np.require(arr.reshape(-1, 6, 3), np.float64, ['C', 'W']), lead


def fk(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Forward kinematics: p_base_foot (..., 6, 3) m of joint angles q (..., 6, 3) rad."""
    qa = legs_array(q, 'q')
    kern = _fast()
    if kern is None:
        return fk_reference(model, qa)
    flat, lead = _flat(qa)
    out = np.empty_like(flat)
    kern.fk_batch(flat, model.p_base_hip, model.hip_yaw, model.coxa_length, model.coxa_drop,
                  model.femur_length, model.tibia_length, out)
    return out.reshape(*lead, 6, 3)


def jacobian(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """Leg Jacobians d p_base_foot / d q (..., 6, 3, 3), [..., leg, xyz, joint], m/rad."""
    qa = legs_array(q, 'q')
    kern = _fast()
    if kern is None:
        return jacobian_reference(model, qa)
    flat, lead = _flat(qa)
    out = np.empty((flat.shape[0], 6, 3, 3))
    kern.jacobian_batch(flat, model.hip_yaw, model.coxa_length, model.femur_length,
                        model.tibia_length, out)
    return out.reshape(*lead, 6, 3, 3)


def jacobian_determinant(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """det of each leg Jacobian (..., 6), m^3/rad^3 (closed form; see module docstring)."""
    return jacobian_determinant_reference(model, q)


def foot_forces(model: HexapodModel, q: ArrayLike, effort: ArrayLike) -> FloatArray:
    """Ground reaction on each foot (..., 6, 3) N in base_link, from the joint torques.

    Statics of each leg as a massless chain: the motors' torques ``effort`` (..., 6, 3) N m
    balance the foot force ``F`` through ``effort = -J(q)^T F``, so ``F = -J^-T effort``
    (:func:`jacobian`). The legs' own weight is not removed: a leg in the air reads a
    small force (about -0.8 N vertically on the simulated robot). Legs whose Jacobian is
    singular (``|det J| < 1e-9``) or whose inputs are not finite give NaN (unknown).
    """
    qa = legs_array(q, 'q')
    tau = legs_array(effort, 'effort')
    if tau.shape != qa.shape:
        msg = f'effort: expected shape {qa.shape} like q, got {tau.shape}'
        raise ShapeError(msg)
    ok = np.all(np.isfinite(qa), axis=-1) & np.all(np.isfinite(tau), axis=-1)
    J = jacobian(model, np.where(ok[..., None], qa, 0.0))
    ok &= np.abs(np.linalg.det(J)) >= 1e-9
    J_T = np.swapaxes(np.where(ok[..., None, None], J, np.eye(3)), -1, -2)
    F = -np.linalg.solve(J_T, np.where(ok[..., None], tau, 0.0)[..., None])[..., 0]
    return np.asarray(np.where(ok[..., None], F, np.nan))


def foot_rotation(model: HexapodModel, q: ArrayLike) -> FloatArray:
    """R_base_tip (..., 6, 3, 3): orientation of the DH frame at each foot (eqs. (31)-(40))."""
    return foot_rotation_reference(model, q)


def ik(model: HexapodModel, p_base_foot: ArrayLike, *, thigh: int = 1,
       knee: int = 1) -> IKResult:
    """Analytic inverse kinematics of one branch for every leg.

    Args:
        model: the robot.
        p_base_foot: (..., 6, 3) m, foot targets in base_link.
        thigh: +1 leg pointing at the foot (normal), -1 turned round.
        knee: +1 q_tibia >= 0 (normal stance), -1 mirrored knee.

    Returns:
        :class:`IKResult`: q (..., 6, 3) rad, success (..., 6), reason (..., 6). Never NaN;
        failed legs get clamped angles as documented on :class:`IKResult`.
    """
    p = legs_array(p_base_foot, 'p_base_foot')
    kern = _fast()
    if kern is None:
        return ik_reference(model, p, thigh=thigh, knee=knee)
    flat, lead = _flat(p)
    q = np.empty_like(flat)
    code = np.empty(flat.shape[:2], dtype=np.int8)
    kern.ik_batch(flat, model.p_base_hip, model.hip_yaw, model.coxa_length, model.coxa_drop,
                  model.femur_length, model.tibia_length, model.q_lower, model.q_upper,
                  int(thigh), int(knee), q, code)
    return IKResult(q.reshape(*lead, 6, 3), code.reshape(*lead, 6))


def ik_all_branches(model: HexapodModel, p_base_foot: ArrayLike) -> IKResult:
    """All four IK branches (:data:`BRANCHES` order): q (..., 6, 4, 3), code (..., 6, 4)."""
    p = legs_array(p_base_foot, 'p_base_foot')
    results = [ik(model, p, thigh=t, knee=k) for t, k in BRANCHES]
    return IKResult(q=np.stack([r.q for r in results], axis=-2),
                    code=np.stack([r.code for r in results], axis=-1))


def ik_nearest(model: HexapodModel, p_base_foot: ArrayLike, q_ref: ArrayLike) -> IKResult:
    """IK choosing, per leg, the successful branch closest to q_ref (..., 6, 3) rad.

    A leg with no successful branch gets the default branch (thigh=+1, knee=+1) result.
    """
    ref = legs_array(q_ref, 'q_ref')
    allb = ik_all_branches(model, p_base_foot)
    dist = np.linalg.norm(allb.q - ref[..., None, :], axis=-1)
    dist = np.where(allb.success, dist, np.inf)
    best = np.argmin(dist, axis=-1)
    best = np.where(np.any(allb.success, axis=-1), best, 0)
    idx = best[..., None, None]
    q = np.take_along_axis(allb.q, np.broadcast_to(idx, (*best.shape, 1, 3)), axis=-2)[..., 0, :]
    code = np.take_along_axis(allb.code, best[..., None], axis=-1)[..., 0]
    return IKResult(q=q, code=code)
