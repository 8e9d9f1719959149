r"""Whole-body kinematics of the stance legs (Section II-B, eqs. (15)-(22), (57)-(58)).

A stance foot is fixed in the world. With the body moving at linear velocity v and angular
velocity w (both of base_link relative to the world, expressed in base_link), a foot at
p_i (base_link) moves in base_link at

    exact:  p_i' = -(v + w x p_i)                      (erratum of (15)-(22))
    paper:  p_i' = -(v + w x p_hip_i)                  (eq. (15): rotation about the hip)

and the stance joints must turn at q_i' = J_i^-1 p_i' (eq. (22) per leg; J_b of (54) is
block-diagonal, so the 18x18 solve is six 3x3 solves). :func:`stance_joint_rates` does
that for any stance subset. :func:`paper_joint_rates` is eq. (58) as printed (errata of
(55) fixed): body velocity in the world, Euler-angle rates through (56) and
lambda_i = R_b P_bi, with the world-frame body velocity set equal to minus the foot
velocity *in body coordinates* (eq. (20)) -- it mixes frames, which only matters once the
body is tilted. :func:`body_pose_ik` is the position-level form: feet fixed in the world,
a body pose in, joint angles out through the leg IK; it is exact by construction.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ShapeError
from .frames import rotation_from_paper_angles, skew
from .leg import _fast, fast_path_available, fk, ik, jacobian
from .reference import IKResult, fk_reference, jacobian_reference, legs_array

if TYPE_CHECKING:
    from .model import HexapodModel

__all__ = [
    'warm_up',
    'body_pose_ik',
    'paper_joint_rates',
    'stance_joint_rates',
    'stance_joint_rates_reference',
    'stance_step',
]

FloatArray = NDArray[np.float64]
Form = Literal['exact', 'paper']


def _writeable_c(x: ArrayLike) -> FloatArray:
    """float64, C-contiguous, writeable (one kernel specialisation); copies only if needed."""
    if (isinstance(x, np.ndarray) and x.dtype == np.float64 and x.flags.c_contiguous
            and x.flags.writeable):
        return x
    return np.array(x, dtype=np.float64, order='C')


def _mask(stance_mask: ArrayLike) -> NDArray[np.bool_]:
    m = np.asarray(stance_mask, dtype=bool)
    if m.shape != (6,):
        msg = f'stance_mask: expected shape (6,), got {m.shape}'
        raise ShapeError(msg)
    return m


def _vec(v: ArrayLike, name: str) -> FloatArray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,):
        msg = f'{name}: expected shape (3,), got {a.shape}'
        raise ShapeError(msg)
    return a


def _check_form(form: str) -> bool:
    if form not in ('exact', 'paper'):
        msg = f"form: expected 'exact' or 'paper', got {form!r}"
        raise ValueError(msg)
    return form == 'exact'


def stance_joint_rates(
        model: HexapodModel, q: ArrayLike, stance_mask: ArrayLike, v_base: ArrayLike,
        w_base: ArrayLike, form: Form = 'exact') -> FloatArray:
    """Joint rates (6, 3) rad/s of the stance legs that move the body by (v_base, w_base).

    Args:
        model: the robot.
        q: (6, 3) rad, current joint angles.
        stance_mask: (6,) bool, True for legs on the ground (any subset; 3 to 6 legs make
            the body pose determined). Swing-leg rows of the result are zero.
        v_base: (3,) m/s, velocity of base_link relative to the stance feet (the world),
            expressed in base_link.
        w_base: (3,) rad/s, angular velocity of base_link relative to the world, in
            base_link.
        form: 'exact' (rotation about each foot) or 'paper' (rotation about each hip, as
            eq. (15) prints it).

    A leg with |det J| < 1e-12 m^3 is solved by damped least squares (lambda = 1 mm).
    """
    qa = _writeable_c(q)
    if qa.shape != (6, 3):
        msg = f'q: expected shape (6, 3), got {qa.shape}'
        raise ShapeError(msg)
    mask = _mask(stance_mask)
    v = _vec(v_base, 'v_base')
    w = _vec(w_base, 'w_base')
    exact = _check_form(form)
    kern = _fast()
    if kern is None:
        return stance_joint_rates_reference(model, qa, mask, v, w, form)
    out = np.empty((6, 3))
    kern.wholebody_rates(qa, mask, v, w, exact, model.p_base_hip, model.hip_yaw,
                         model.coxa_length, model.coxa_drop, model.femur_length,
                         model.tibia_length, out)
    return out


def stance_step(
        model: HexapodModel, q: ArrayLike, stance_mask: ArrayLike, v_base: ArrayLike,
        w_base: ArrayLike, dt: float, form: Form = 'exact') -> FloatArray:
    """Joint angles (6, 3) rad after moving the body at (v_base, w_base) for ``dt`` seconds.

    Integrates :func:`stance_joint_rates` with one classical Runge-Kutta (RK4) step, so
    that a controller holding a body twist over a control period does not pay the
    first-order drift of ``q + dt * qdot`` (0.3-0.5 mm per 10 deg at 1 deg per step; see
    the README's foot-drift table). Swing legs (mask False) keep their angles. Arguments
    as :func:`stance_joint_rates`; ``dt`` in s.
    """
    q0 = np.array(q, dtype=np.float64)
    if q0.shape != (6, 3):
        msg = f'q: expected shape (6, 3), got {q0.shape}'
        raise ShapeError(msg)
    mask = _mask(stance_mask)
    v = _vec(v_base, 'v_base')
    w = _vec(w_base, 'w_base')
    k1 = stance_joint_rates(model, q0, mask, v, w, form)
    k2 = stance_joint_rates(model, q0 + 0.5 * dt * k1, mask, v, w, form)
    k3 = stance_joint_rates(model, q0 + 0.5 * dt * k2, mask, v, w, form)
    k4 = stance_joint_rates(model, q0 + dt * k3, mask, v, w, form)
    return q0 + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def stance_joint_rates_reference(
        model: HexapodModel, q: ArrayLike, stance_mask: ArrayLike, v_base: ArrayLike,
        w_base: ArrayLike, form: Form = 'exact') -> FloatArray:
    """Straightforward vectorised-numpy :func:`stance_joint_rates` (oracle and baseline)."""
    qa = legs_array(q, 'q')
    mask = _mask(stance_mask)
    v = _vec(v_base, 'v_base')
    w = _vec(w_base, 'w_base')
    p = fk_reference(model, qa) if _check_form(form) else np.asarray(model.p_base_hip)
    jac = jacobian_reference(model, qa)
    p_dot = -(v + np.cross(w, p))
    qdot = np.linalg.solve(jac, p_dot[..., None])[..., 0]
    return np.where(mask[:, None], qdot, 0.0)


def paper_joint_rates(
        model: HexapodModel, q: ArrayLike, stance_mask: ArrayLike, v_world: ArrayLike,
        paper_angles: ArrayLike, paper_angle_rates: ArrayLike, *,
        omega_as_printed: bool = False) -> FloatArray:
    """Eq. (58) as printed: q_a' = -J_b^-1 J_x1 J_x2 q_b' for the stance legs, (6, 3) rad/s.

    Args:
        model: the robot.
        q: (6, 3) rad.
        stance_mask: (6,) bool; swing rows are zero.
        v_world: (3,) m/s, body velocity (x_b', y_b', z_b') in the world, REP-103 axes.
        paper_angles: the paper's (alpha, beta, phi) of the body, rad.
        paper_angle_rates: (alpha', beta', phi'), rad/s.
        omega_as_printed: use Omega_leg of eq. (17) as printed. (17) is [lambda]x, so
            Omega_leg omega = lambda x omega, the opposite of the omega x lambda of eq. (15);
            by default the sign of (15) is used (erratum of (16)-(17)).

    Internally the paper's quantities are used in REP-103 axes (a fixed rotation of the
    paper's axes, which leaves (58) unchanged): omega_b = (56) q_b2', lambda_i = R_b P_bi.
    """
    from .frames import omega_from_paper_euler_rates

    qa = legs_array(q, 'q')
    mask = _mask(stance_mask)
    v = _vec(v_world, 'v_world')
    angles = _vec(paper_angles, 'paper_angles')
    omega = omega_from_paper_euler_rates(angles, _vec(paper_angle_rates, 'paper_angle_rates'))
    r_b = rotation_from_paper_angles(float(angles[0]), float(angles[1]), float(angles[2]))
    lam = np.asarray(model.p_base_hip) @ r_b.T
    omega_term = np.einsum('lij,j->li', skew(lam), omega)  # Omega_leg omega = lambda x omega
    v_p = v + (omega_term if omega_as_printed else -omega_term)  # eq. (15)/(16)
    jac = jacobian_reference(model, qa)
    qdot = np.linalg.solve(jac, -v_p[..., None])[..., 0]  # eqs. (20)-(22)
    return np.where(mask[:, None], qdot, 0.0)


def body_pose_ik(
        model: HexapodModel, p_world_foot: ArrayLike, R_world_base: ArrayLike,
        p_world_base: ArrayLike, stance_mask: ArrayLike,
        q_swing: ArrayLike | None = None) -> IKResult:
    """Position-level whole-body IK: joint angles that put base_link at a pose.

    Args:
        model: the robot.
        p_world_foot: (6, 3) m, foot positions in the world (stance feet stay there).
        R_world_base: (3, 3) body attitude.
        p_world_base: (3,) m, body position.
        stance_mask: (6,) bool.
        q_swing: (6, 3) rad or None. Swing legs (mask False) take their rows from q_swing
            and report success; with None they are solved for p_world_foot too.

    Returns:
        :class:`IKResult` with q (6, 3), success (6,), reason (6,).
    """
    feet = legs_array(p_world_foot, 'p_world_foot')
    rot = np.asarray(R_world_base, dtype=np.float64)
    if rot.shape != (3, 3):
        msg = f'R_world_base: expected shape (3, 3), got {rot.shape}'
        raise ShapeError(msg)
    pos = _vec(p_world_base, 'p_world_base')
    mask = _mask(stance_mask)
    p_base_foot = (feet - pos) @ rot
    res = ik(model, p_base_foot)
    if q_swing is None:
        return res
    qs = legs_array(q_swing, 'q_swing')
    q = np.where(mask[:, None], res.q, qs)
    return IKResult(q=q, code=np.where(mask, res.code, 0).astype(np.int8))


def warm_up(model: HexapodModel) -> bool:
    """Load (or compile) every kernel now, so the first control tick does not pay for it.

    Takes about 0.4 s with a warm cache (numba import), several seconds on the first run
    after a source change. Returns :func:`fast_path_available`.
    """
    q = np.array(model.q_stand)
    p = fk(model, q)
    jacobian(model, q)
    ik(model, p)
    stance_joint_rates(model, q, np.ones(6, dtype=bool), np.zeros(3), np.zeros(3))
    return fast_path_available()
