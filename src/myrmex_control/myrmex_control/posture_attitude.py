"""Attitude pieces of the posture controller: angles, frames and the attitude loop's bound.

Attitude is roll (about x) and pitch (about y) of ``base_link`` relative to gravity, the ZYX
Euler angles of ``R_world_base`` (yaw ignored). Attitude law (Fig. 8 of the paper): a
proportional correction of the attitude error per period,
``rate = K * (ref - measured) / T_gain`` with ``T_gain`` = ``gain_reference_period``
(0.075 s, the paper's T_s), so the default K_pitch = 0.25, K_roll = 0.5 remove 25 % and 50 %
of the error per 75 ms exactly as in the paper, and keep the same continuous-time bandwidth
(3.3 and 6.7 rad/s per rad) at any control period. The body attitude integrates the
commanded rate, so with a loop delay of ``d`` periods of length ``T_s`` the discrete loop
``e[k+1] = e[k] - K (T_s / T_gain) e[k-d]`` is stable iff
``K T_s / T_gain < 2 sin(pi / (2 (2 d + 1)))`` (1.0 for d = 1, 0.62 for d = 2);
:func:`loop_stable` computes it and the tests check it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from myrmex_control import _kin
from myrmex_kinematics.quaternion import quat_from_euler, quat_to_euler

__all__ = [
    'body_to_euler_rates',
    'euler_rates_to_body',
    'ground_motion',
    'loop_stable',
    'quat_to_roll_pitch',
    'rot_level',
    'roll_pitch_to_quat',
]

FloatArray = NDArray[np.float64]


def quat_to_roll_pitch(x: float, y: float, z: float, w: float) -> tuple[float, float]:
    """Roll and pitch (rad) of the ZYX Euler angles of the rotation quaternion (x, y, z, w)."""
    if x * x + y * y + z * z + w * w == 0.0:
        msg = 'quaternion has zero norm'
        raise ValueError(msg)
    roll, pitch, _ = quat_to_euler((x, y, z, w))
    return roll, pitch


def roll_pitch_to_quat(roll: float, pitch: float, yaw: float = 0.0) -> tuple[float, ...]:
    """Quaternion (x, y, z, w) of R_z(yaw) R_y(pitch) R_x(roll)."""
    return tuple(float(v) for v in quat_from_euler(roll, pitch, yaw))


def rot_level(roll: float, pitch: float) -> FloatArray:
    """R_y(pitch) R_x(roll): base_link vectors into the gravity-aligned (yaw-free) frame."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def ground_motion(v: FloatArray, w: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """``(Rt, c)``: a point fixed on the ground at ``p`` (base_link, m) is at ``Rt p + c``
    after the body moves with the constant twist ``v`` (m/s), ``w`` (rad/s) for ``dt`` s,
    the exact solution of ``pdot = -v - w x p``."""
    return _kin.twist_flow(-v, -w, dt)


def euler_rates_to_body(roll: float, pitch: float, droll: float, dpitch: float,
                        dyaw: float = 0.0) -> FloatArray:
    """Body angular velocity (3,) rad/s in base_link from ZYX Euler rates (rad/s)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([droll - dyaw * sp, dpitch * cr + dyaw * sr * cp,
                     -dpitch * sr + dyaw * cr * cp])


def body_to_euler_rates(roll: float, pitch: float, w: FloatArray) -> tuple[float, float]:
    """Roll and pitch rates (rad/s) of the ZYX Euler angles for the body angular velocity
    ``w`` (3,) rad/s in base_link: the inverse of :func:`euler_rates_to_body` (any yaw rate)."""
    cr, sr = math.cos(roll), math.sin(roll)
    tp = math.tan(pitch)
    wx, wy, wz = (float(v) for v in np.asarray(w, dtype=float).reshape(3))
    return wx + (sr * wy + cr * wz) * tp, cr * wy - sr * wz


def loop_stable(gain: float, period: float, gain_reference_period: float,
                delay_ticks: int) -> bool:
    """Whether the attitude loop ``e[k+1] = e[k] - g e[k-d]`` is asymptotically stable.

    ``g = gain * period / gain_reference_period``; ``d = delay_ticks`` >= 0. Decided from the
    roots of the characteristic polynomial ``z^(d+1) - z^d + g``.
    """
    g = gain * period / gain_reference_period
    d = int(delay_ticks)
    coeffs = np.zeros(d + 2)
    coeffs[0] = 1.0
    coeffs[1] = -1.0
    coeffs[-1] += g
    return bool(np.all(np.abs(np.roots(coeffs)) < 1.0 - 1e-12))
