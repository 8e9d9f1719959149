"""The few ``myrmex_kinematics`` calls the posture controller makes, in one place.

Frames: REP-103 base_link, metres, radians; leg arrays (6, 3).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from myrmex_kinematics.reference import fk_reference, ik_reference, jacobian_reference

__all__ = ['fk', 'ik', 'stance_joint_rates']

FloatArray = NDArray[np.float64]


def fk(model: Any, q: FloatArray) -> FloatArray:
    """Foot positions (6, 3) m in base_link of joint angles (6, 3) rad."""
    return fk_reference(model, q)


def ik(model: Any, p_base_foot: FloatArray) -> Any:
    """Leg IK of foot positions (6, 3) m; an ``IKResult`` (``q``, ``success``, ``reason``)."""
    return ik_reference(model, p_base_foot)


def stance_joint_rates(model: Any, q: FloatArray, stance: NDArray[np.bool_], v_base: FloatArray,
                       w_base: FloatArray, form: str) -> FloatArray:
    """Joint rates (6, 3) rad/s that move the body by (v_base m/s, w_base rad/s) in base_link.

    Stance feet are fixed in the world: ``exact`` uses p_dot_i = -v - w x p_i (foot position),
    ``paper`` eqs. (15)-(22) with the hip position P_bi in place of p_i. Swing rows are zero;
    a singular leg Jacobian gives NaN rows.
    """
    J = jacobian_reference(model, q)
    p = fk_reference(model, q) if form == 'exact' else np.asarray(model.p_base_hip)
    pdot = -np.asarray(v_base)[None, :] - np.cross(np.asarray(w_base)[None, :], p)
    out = np.zeros((6, 3))
    for i in np.nonzero(stance)[0]:
        try:
            out[i] = np.linalg.solve(J[i], pdot[i])
        except np.linalg.LinAlgError:
            out[i] = np.nan
    return out
