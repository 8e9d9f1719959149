"""Unit quaternions in ROS order ``(x, y, z, w)`` and the rotations they stand for.

A quaternion ``q_world_body`` maps body vectors to world vectors: ``v_world = R(q) v_body``
(the convention of ``sensor_msgs/Imu.orientation``: the pose of ``imu_link`` in an ENU
world, REP-103/REP-145). Arrays are ``float64``; shapes are stated per function.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'angle_between',
    'quat_conjugate',
    'quat_from_euler',
    'quat_from_matrix',
    'quat_from_rotvec',
    'quat_multiply',
    'quat_to_euler',
    'quat_to_matrix',
    'quats_to_euler',
    'tilt_between',
]

FloatArray = NDArray[np.float64]


def quat_multiply(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product ``p * q`` of two ``(4,)`` quaternions ``(x, y, z, w)``."""
    px, py, pz, pw = np.asarray(p, dtype=float)
    qx, qy, qz, qw = np.asarray(q, dtype=float)
    return np.array([
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
        pw * qw - px * qx - py * qy - pz * qz,
    ])


def quat_conjugate(q: ArrayLike) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion) of a ``(4,)`` quaternion ``(x, y, z, w)``."""
    x, y, z, w = np.asarray(q, dtype=float)
    return np.array([-x, -y, -z, w])


def quat_to_matrix(q: ArrayLike) -> FloatArray:
    """``(..., 3, 3)`` rotation matrices of ``(..., 4)`` quaternions ``(x, y, z, w)``
    (each normalised first)."""
    a = np.asarray(q, dtype=float)
    x, y, z, w = np.moveaxis(a / np.linalg.norm(a, axis=-1, keepdims=True), -1, 0)
    R: FloatArray = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)
    return R


def quat_from_matrix(R: ArrayLike) -> FloatArray:
    """Unit ``(4,)`` quaternion ``(x, y, z, w)``, ``w >= 0``, of a ``(3, 3)`` rotation matrix."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    # Shepperd's method: take the square root of the largest of the four candidates.
    if trace > max(m[0, 0], m[1, 1], m[2, 2]):
        s = 2.0 * math.sqrt(1.0 + trace)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], 1e-300))
        q = np.array([0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s,
                      (m[2, 1] - m[1, 2]) / s])
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + m[1, 1] - m[0, 0] - m[2, 2], 1e-300))
        q = np.array([(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s,
                      (m[0, 2] - m[2, 0]) / s])
    else:
        s = 2.0 * math.sqrt(max(1.0 + m[2, 2] - m[0, 0] - m[1, 1], 1e-300))
        q = np.array([(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s,
                      (m[1, 0] - m[0, 1]) / s])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quat_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """Unit ``(4,)`` quaternion ``(x, y, z, w)`` of a ``(3,)`` rotation vector (axis*angle)."""
    v = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(v))
    half = 0.5 * angle
    # sin(half)/angle -> 1/2 as angle -> 0; the series keeps it exact at small angles.
    k = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    return np.array([v[0] * k, v[1] * k, v[2] * k, math.cos(half)])


def quat_from_euler(roll: float, pitch: float, yaw: float) -> FloatArray:
    """``(4,)`` quaternion of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (REP-103 fixed-axis RPY, rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])


def quats_to_euler(q: ArrayLike) -> FloatArray:
    """``(..., 3)`` roll, pitch, yaw in rad, ``R(q) = Rz(yaw) Ry(pitch) Rx(roll)``, of
    ``(..., 4)`` quaternions ``(x, y, z, w)``."""
    R = quat_to_matrix(q)
    out: FloatArray = np.stack([np.arctan2(R[..., 2, 1], R[..., 2, 2]),
                                np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0)),
                                np.arctan2(R[..., 1, 0], R[..., 0, 0])], axis=-1)
    return out


def quat_to_euler(q: ArrayLike) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` in rad with ``R(q) = Rz(yaw) Ry(pitch) Rx(roll)``, of one
    ``(4,)`` quaternion: :func:`quats_to_euler` in scalar floats (the controller's path)."""
    R = quat_to_matrix(q)
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def angle_between(p: ArrayLike, q: ArrayLike) -> float:
    """Angle (rad, in ``[0, pi]``) of the rotation taking ``(4,)`` quaternion ``p`` to ``q``."""
    a = np.asarray(p, dtype=float) / np.linalg.norm(p)
    b = np.asarray(q, dtype=float) / np.linalg.norm(q)
    rel = quat_multiply(quat_conjugate(a), b)
    # atan2 keeps full precision near zero, where acos(dot) loses half the digits.
    return 2.0 * math.atan2(float(np.linalg.norm(rel[:3])), abs(float(rel[3])))


def tilt_between(p: ArrayLike, q: ArrayLike) -> float:
    """Tilt error (rad): angle between the world vertical seen in the bodies of ``p`` and ``q``.

    This is the attitude error that heading cannot affect (roll and pitch together).
    """
    up_p = quat_to_matrix(p)[2]
    up_q = quat_to_matrix(q)[2]
    return math.atan2(float(np.linalg.norm(np.cross(up_p, up_q))), float(np.dot(up_p, up_q)))
