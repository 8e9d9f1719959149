"""The few ``myrmex_kinematics`` calls the posture controller makes, in one place.

Frames: REP-103 base_link, metres, radians; leg arrays (6, 3).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

import myrmex_kinematics as mk

__all__ = ['fk', 'foot_forces', 'ik', 'rotation_from_rotvec', 'skew', 'stance_joint_rates',
           'stance_step', 'twist_flow']

FloatArray = NDArray[np.float64]


def fk(model: Any, q: FloatArray) -> FloatArray:
    """Foot positions (..., 6, 3) m in base_link of joint angles (..., 6, 3) rad."""
    return mk.fk(model, q)


def foot_forces(model: Any, q: FloatArray, effort: FloatArray) -> FloatArray:
    """Ground reaction on each foot (6, 3) N in base_link from the joint efforts (N m)."""
    return mk.foot_forces(model, q, effort)


def ik(model: Any, p_base_foot: FloatArray) -> Any:
    """Leg IK of foot positions (6, 3) m; an ``IKResult`` (``q``, ``success``, ``reason``)."""
    return mk.ik(model, p_base_foot)


def rotation_from_rotvec(w: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) of the rotation vector ``w`` (3,) rad."""
    return mk.rotation_from_rotvec(w)


def skew(v: FloatArray) -> FloatArray:
    """Cross-product matrix (3, 3) of a vector (3,): ``skew(a) @ b == a x b``."""
    return mk.skew(v)


def stance_joint_rates(model: Any, q: FloatArray, stance: NDArray[np.bool_], v_base: FloatArray,
                       w_base: FloatArray, form: str) -> FloatArray:
    """Joint rates (6, 3) rad/s that move the body by (v_base m/s, w_base rad/s) in base_link.

    Stance feet are fixed in the world: ``exact`` rotates about each foot, ``paper`` about
    each hip (eq. (15) as printed). Swing rows are zero.
    """
    return mk.stance_joint_rates(model, q, stance, v_base, w_base,
                                 'paper' if form == 'paper' else 'exact')


def stance_step(model: Any, q: FloatArray, stance: NDArray[np.bool_], v_base: FloatArray,
                w_base: FloatArray, dt: float, form: str) -> FloatArray:
    """Joint angles (6, 3) rad after moving the body at (v_base, w_base) for dt s (RK4)."""
    return mk.stance_step(model, q, stance, v_base, w_base, dt,
                          'paper' if form == 'paper' else 'exact')


def twist_flow(v: FloatArray, w: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
    """``(R, c)``: a point at ``p`` is at ``R p + c`` after ``t`` s of ``pdot = v + w x p``."""
    return mk.twist_flow(v, w, t)
