r"""Frames and attitude: the paper's body frame {B} versus REP-103 ``base_link``.

The paper (Bachega et al. 2023, Fig. 2, Table 5) puts x *lateral* (legs 1-3 on +x) and
y *longitudinal* (legs 1 and 4 on +y, the front). Its z is up, so legs 1-3 are on the
robot's right. REP-103 ``base_link`` has x forward, y left, z up. Seen from above::

        paper {B}                          REP-103 base_link
                 y_B (forward)                       x (forward)
          4      ^      1                     4      ^      1
           \     |     /                       \     |     /
      5 ----+----o----+---- 2  -> x_B     5 ----+----o----+---- 2
           /  (z_B up) \                 y <---/ (z up)    \
          6             3                     6             3

    p_base = C_BASE_PAPER @ p_paper,   C_BASE_PAPER = [[0, 1, 0],
                                                      [-1, 0, 0],
                                                      [0, 0, 1]]

i.e. base_link is {B} turned -90 deg about z: x_base = y_B, y_base = -x_B, z_base = z_B.
Both frames share the origin (the body centre, 45 mm below the hip plane, d_4i of Table 4).
The same matrix maps the paper's world {G} to the REP-103 ``world`` frame.

Attitude. REP-103 uses roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll)
(:func:`rotation_from_rpy`). The paper uses R_b = Rz(phi) Ry(beta) Rx(alpha) *in its own
axes* (eqs. (9)-(12)); alpha turns about x_B (lateral, pointing right) and is the paper's
pitch (positive = nose up, the opposite of REP-103 pitch), beta turns about y_B
(forward) and is the paper's roll (positive = right side down, as REP-103 roll), phi is yaw.
Written in REP-103 axes the paper's rotation is Rz(phi) Rx(beta) Ry(-alpha), a Z-X-Y
sequence, so (alpha, beta, phi) equal (-pitch, roll, yaw) only to first order; convert
through the rotation matrix (:func:`paper_angles_from_rotation`,
:func:`rotation_from_paper_angles`).

Euler-rate map. Eq. (56) maps (alpha', beta', phi') to the angular velocity of {B} in {G}.
Its determinant is cos(beta); at cos(beta) = 0 the rates are undefined and
:func:`paper_euler_rates` reports it instead of dividing by zero. (The paper writes the
condition as "cos beta = pi/2, ..." -- it means beta = pi/2 + n pi.)
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ShapeError

__all__ = [
    'C_BASE_PAPER',
    'EulerRates',
    'base_from_paper',
    'omega_from_paper_euler_rates',
    'paper_angles_from_rotation',
    'paper_euler_rate_matrix',
    'paper_euler_rates',
    'paper_from_base',
    'paper_rotation',
    'rot_x',
    'rot_y',
    'rot_z',
    'rotation_from_paper_angles',
    'rotation_from_rotvec',
    'rotation_from_rpy',
    'rotvec_from_rotation',
    'rpy_from_rotation',
    'skew',
    'twist_flow',
]

FloatArray = NDArray[np.float64]

#: p_base = C_BASE_PAPER @ p_paper (the paper's {B} axes written in base_link).
C_BASE_PAPER: FloatArray = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
C_BASE_PAPER.setflags(write=False)


def _vec3(v: ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape[-1:] != (3,):
        msg = f'{name}: expected shape (..., 3), got {arr.shape}'
        raise ShapeError(msg)
    return arr


def base_from_paper(v_paper: ArrayLike) -> FloatArray:
    """Vectors (..., 3) in the paper's {B} (or {G}) axes -> REP-103 base_link (or world)."""
    v = _vec3(v_paper, 'v_paper')
    return np.stack([v[..., 1], -v[..., 0], v[..., 2]], axis=-1)


def paper_from_base(v_base: ArrayLike) -> FloatArray:
    """Vectors (..., 3) in REP-103 base_link (or world) -> the paper's {B} (or {G}) axes."""
    v = _vec3(v_base, 'v_base')
    return np.stack([-v[..., 1], v[..., 0], v[..., 2]], axis=-1)


def rot_x(a: float) -> FloatArray:
    """Elementary rotation (3, 3) about x by ``a`` rad (eq. (12))."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> FloatArray:
    """Elementary rotation (3, 3) about y by ``a`` rad (eq. (11))."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> FloatArray:
    """Elementary rotation (3, 3) about z by ``a`` rad (eq. (10))."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(v: ArrayLike) -> FloatArray:
    """Cross-product matrix (..., 3, 3) of vectors (..., 3): skew(a) @ b == a x b."""
    a = _vec3(v, 'v')
    out = np.zeros((*a.shape[:-1], 3, 3))
    out[..., 0, 1] = -a[..., 2]
    out[..., 0, 2] = a[..., 1]
    out[..., 1, 0] = a[..., 2]
    out[..., 1, 2] = -a[..., 0]
    out[..., 2, 0] = -a[..., 1]
    out[..., 2, 1] = a[..., 0]
    return out


def rotation_from_rotvec(w: ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of the rotation vector ``w`` (3,) rad: ``exp(skew(w))``
    (Rodrigues)."""
    w_ = _vec3(w, 'w')
    th = float(np.linalg.norm(w_))
    if th < 1e-12:
        return np.eye(3)
    K = skew(w_ / th)
    R: FloatArray = np.eye(3) + math.sin(th) * K + (1.0 - math.cos(th)) * (K @ K)
    return R


def rotvec_from_rotation(R: ArrayLike) -> FloatArray:
    """Rotation vector (3,) rad of a rotation matrix ``R`` (3, 3), angle in ``[0, pi)``: the
    inverse of :func:`rotation_from_rotvec`."""
    R_ = np.asarray(R, dtype=np.float64)
    if R_.shape != (3, 3):
        msg = f'R: expected shape (3, 3), got {R_.shape}'
        raise ShapeError(msg)
    w = 0.5 * np.array([R_[2, 1] - R_[1, 2], R_[0, 2] - R_[2, 0], R_[1, 0] - R_[0, 1]])
    s = float(np.linalg.norm(w))
    if s < 1e-12:
        return w
    angle = math.atan2(s, 0.5 * (float(np.trace(R_)) - 1.0))
    out: FloatArray = w * (angle / s)
    return out


def twist_flow(v: ArrayLike, w: ArrayLike, t: float) -> tuple[FloatArray, FloatArray]:
    """``(R, c)``: the point at ``p`` moves to ``R @ p + c`` in ``t`` s under ``pdot = v + w x p``.

    The exact flow of the constant twist ``v`` (3,) m/s, ``w`` (3,) rad/s for ``t`` s (the
    SE(3) exponential): ``R = exp(t skew(w))`` (3, 3) and ``c = J v`` (3,) with
    ``J = int_0^t exp(s skew(w)) ds``. A point fixed on the ground, seen from a body that
    moves with ``(v, w)``, moves under ``(-v, -w)``.
    """
    v_ = _vec3(v, 'v')
    w_ = _vec3(w, 'w')
    if v_.shape != (3,) or w_.shape != (3,):
        raise ShapeError(f'twist_flow takes one twist, got v {v_.shape} and w {w_.shape}')
    n2 = float(w_ @ w_)
    th = math.sqrt(n2) * t
    W = skew(w_)
    WW = W @ W
    if abs(th) < 1e-4:
        t2, t3 = t * t, t * t * t
        R = np.eye(3) + (t - t3 * n2 / 6.0) * W + (0.5 * t2 - t2 * t2 * n2 / 24.0) * WW
        J = (t * np.eye(3) + (0.5 * t2 - t2 * t2 * n2 / 24.0) * W
             + (t3 / 6.0 - t3 * t2 * n2 / 120.0) * WW)
    else:
        n = math.sqrt(n2)
        one_minus_cos = 2.0 * math.sin(0.5 * th) ** 2
        R = rotation_from_rotvec(w_ * t)
        J = t * np.eye(3) + one_minus_cos / n2 * W + (th - math.sin(th)) / (n2 * n) * WW
    return R, J @ v_


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> FloatArray:
    """REP-103 rotation R_world_base (3, 3) = Rz(yaw) Ry(pitch) Rx(roll); angles in rad."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def rpy_from_rotation(R: ArrayLike) -> tuple[float, float, float]:
    """Inverse of :func:`rotation_from_rpy`: (roll, pitch, yaw) in rad, pitch in [-pi/2, pi/2].

    At pitch = +-pi/2 (gimbal lock) roll is set to 0 and yaw carries the whole rotation
    about z.
    """
    m = np.asarray(R, dtype=np.float64)
    if m.shape != (3, 3):
        msg = f'R: expected shape (3, 3), got {m.shape}'
        raise ShapeError(msg)
    sp = -float(m[2, 0])
    pitch = math.asin(max(-1.0, min(1.0, sp)))
    if abs(sp) > 1.0 - 1e-12:
        return 0.0, pitch, math.atan2(-float(m[0, 1]), float(m[1, 1]))
    roll = math.atan2(float(m[2, 1]), float(m[2, 2]))
    yaw = math.atan2(float(m[1, 0]), float(m[0, 0]))
    return roll, pitch, yaw


def paper_rotation(alpha: float, beta: float, phi: float) -> FloatArray:
    """The paper's R_b (3, 3) = Rz(phi) Ry(beta) Rx(alpha) in the paper's axes (eq. (9)).

    This is eq. (55) with its two errata fixed: entry (2,3) is
    c_alpha s_beta s_phi - s_alpha c_phi and entry (3,3) is c_alpha c_beta.
    """
    return rot_z(phi) @ rot_y(beta) @ rot_x(alpha)


def rotation_from_paper_angles(alpha: float, beta: float, phi: float) -> FloatArray:
    """REP-103 R_world_base (3, 3) of the paper's attitude angles (alpha, beta, phi) in rad."""
    return C_BASE_PAPER @ paper_rotation(alpha, beta, phi) @ C_BASE_PAPER.T


def paper_angles_from_rotation(R_world_base: ArrayLike) -> tuple[float, float, float]:
    """The paper's (alpha, beta, phi) in rad of a REP-103 rotation R_world_base (3, 3).

    beta is in [-pi/2, pi/2]; at cos(beta) = 0 alpha is set to 0.
    """
    m = np.asarray(R_world_base, dtype=np.float64)
    if m.shape != (3, 3):
        msg = f'R_world_base: expected shape (3, 3), got {m.shape}'
        raise ShapeError(msg)
    rp = C_BASE_PAPER.T @ m @ C_BASE_PAPER
    sb = -float(rp[2, 0])
    beta = math.asin(max(-1.0, min(1.0, sb)))
    if abs(sb) > 1.0 - 1e-12:
        return 0.0, beta, math.atan2(-float(rp[0, 1]), float(rp[1, 1]))
    alpha = math.atan2(float(rp[2, 1]), float(rp[2, 2]))
    phi = math.atan2(float(rp[1, 0]), float(rp[0, 0]))
    return alpha, beta, phi


def paper_euler_rate_matrix(beta: float, phi: float) -> FloatArray:
    """Eq. (56): d omega / d(alpha', beta', phi') (3, 3), omega in the paper's {G} axes."""
    cb, sb = math.cos(beta), math.sin(beta)
    cf, sf = math.cos(phi), math.sin(phi)
    return np.array([[cb * cf, -sf, 0.0], [cb * sf, cf, 0.0], [-sb, 0.0, 1.0]])


def omega_from_paper_euler_rates(
        angles: ArrayLike, rates: ArrayLike) -> FloatArray:
    """Angular velocity (3,) rad/s of the body in REP-103 ``world`` axes.

    Args:
        angles: the paper's (alpha, beta, phi), rad.
        rates: (alpha', beta', phi'), rad/s.
    """
    a = _vec3(angles, 'angles')
    r = _vec3(rates, 'rates')
    w_paper = paper_euler_rate_matrix(float(a[1]), float(a[2])) @ r
    return C_BASE_PAPER @ w_paper


@dataclass(frozen=True)
class EulerRates:
    """Result of :func:`paper_euler_rates`.

    Attributes:
        rates: (alpha', beta', phi') in rad/s (zeros when singular).
        singular: True when |cos beta| is below the tolerance: the rates are undefined.
        cos_beta: cos(beta), the determinant of eq. (56).
    """

    rates: FloatArray
    singular: bool
    cos_beta: float


def paper_euler_rates(
        angles: ArrayLike, omega_world: ArrayLike, tol: float = 1e-9) -> EulerRates:
    """Invert eq. (56): Euler-angle rates of the paper's attitude from the angular velocity.

    Args:
        angles: the paper's (alpha, beta, phi), rad.
        omega_world: angular velocity of base_link in REP-103 ``world`` axes, rad/s (3,).
        tol: |cos beta| below which the map is reported singular.
    """
    a = _vec3(angles, 'angles')
    w = C_BASE_PAPER.T @ _vec3(omega_world, 'omega_world')
    beta, phi = float(a[1]), float(a[2])
    cb = math.cos(beta)
    if abs(cb) < tol:
        return EulerRates(np.zeros(3), True, cb)
    sb, cf, sf = math.sin(beta), math.cos(phi), math.sin(phi)
    alpha_dot = (cf * w[0] + sf * w[1]) / cb
    beta_dot = -sf * w[0] + cf * w[1]
    phi_dot = w[2] + sb * alpha_dot
    return EulerRates(np.array([alpha_dot, beta_dot, phi_dot]), False, cb)
