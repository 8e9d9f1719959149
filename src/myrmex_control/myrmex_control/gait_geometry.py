"""Geometry of the gait: planar rigid motion of ground points, the ground plane under the
feet, and a foot path or point in joint space for one leg (no ROS)."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .trajectory import JointSpline, SwingCurve

if TYPE_CHECKING:
    from myrmex_kinematics import HexapodModel

__all__ = ['JointSwing', 'foot_joint_target', 'ground_plane', 'planar_flow', 'solve_swing']

FloatArray = NDArray[np.float64]


@dataclass
class JointSwing:
    """A swing curve and its joint polynomial over ``tau`` in ``[0, 1]``."""

    spline: JointSpline
    curve: SwingCurve


def planar_flow(p_xy: FloatArray, v: FloatArray, wz: float, time: float) -> FloatArray:
    """Points ``(..., 2)`` moved by the planar rigid motion of twist ``(v, wz)`` for ``time``.

    This is ``exp(time * xi)`` acting on points fixed in the moving frame, expressed in the
    frame at time zero: with ``time = -T`` it gives where a ground-fixed point seen at
    ``p_xy`` is seen after the body moved for ``T``.
    """
    from myrmex_kinematics import twist_flow

    R, c = twist_flow((v[0], v[1], 0.0), (0.0, 0.0, wz), time)
    return np.asarray(p_xy @ R[:2, :2].T + c[:2])


def ground_plane(points: ArrayLike) -> tuple[float, float, float] | None:
    """Least-squares plane ``z = a + b x + c y`` through foot points ``(n, 3)`` m.

    Returns ``(a, b, c)`` (m, and slopes dz/dx, dz/dy), or ``None`` for fewer than three
    points or points whose horizontal positions are (nearly) collinear.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) < 3:
        return None
    A = np.column_stack([np.ones(len(p)), p[:, 0], p[:, 1]])
    sv = np.linalg.svd(A[:, 1:] - A[:, 1:].mean(axis=0), compute_uv=False)
    if sv[-1] < 1e-3 * max(float(sv[0]), 1e-12) or sv[-1] < 1e-4:
        return None
    coef = np.linalg.lstsq(A, p[:, 2], rcond=None)[0]
    return float(coef[0]), float(coef[1]), float(coef[2])



def solve_swing(model: HexapodModel, leg: int, curve: SwingCurve, knots: int) -> JointSwing | None:
    """The joint polynomial of ``leg`` along ``curve`` from ``knots`` IK solutions (positions,
    and rates and accelerations from the leg Jacobian), or ``None`` if a knot is out of
    reach or near a singularity."""
    from myrmex_kinematics import ik, jacobian

    n = knots
    tau = np.linspace(0.0, 1.0, n)
    p, dp, ddp = curve.evaluate(tau)
    targets = np.broadcast_to(model.p_base_foot_stand, (n, 6, 3)).copy()
    targets[:, leg] = p
    result = ik(model, targets)
    if not bool(np.all(result.success[:, leg])):
        return None
    q_all = np.asarray(result.q)
    J_all = np.asarray(jacobian(model, q_all))
    q = q_all[:, leg]
    J = J_all[:, leg]
    if np.min(np.abs(np.linalg.det(J))) < 1e-9:
        return None
    qd = np.linalg.solve(J, dp[..., None])[..., 0]
    # Jdot qd as the directional derivative of J along qd (central difference).
    eps = 1e-6
    q_plus = q_all.copy()
    q_minus = q_all.copy()
    q_plus[:, leg] += eps * qd
    q_minus[:, leg] -= eps * qd
    Jd = (np.asarray(jacobian(model, q_plus))[:, leg]
          - np.asarray(jacobian(model, q_minus))[:, leg]) / (2.0 * eps)
    qdd = np.linalg.solve(J, (ddp - np.einsum('nij,nj->ni', Jd, qd))[..., None])[..., 0]
    return JointSwing(spline=JointSpline(tau, q, qd, qdd), curve=curve)


def foot_joint_target(model: HexapodModel, leg: int, p: FloatArray,
                      pd: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """Joints ``(3,)`` rad and their rates ``(3,)`` rad/s that put ``leg``'s foot at ``p``
    moving at ``pd`` (m, m/s, base_link), or ``None`` if out of reach or singular."""
    from myrmex_kinematics import ik, jacobian

    targets = np.asarray(model.p_base_foot_stand, dtype=float).copy()
    targets[leg] = p
    result = ik(model, targets)
    if not bool(result.success[leg]):
        return None
    q_all = np.asarray(result.q)
    J = np.asarray(jacobian(model, q_all))[leg]
    with contextlib.suppress(np.linalg.LinAlgError):
        return q_all[leg], np.linalg.solve(J, pd)
    return None
