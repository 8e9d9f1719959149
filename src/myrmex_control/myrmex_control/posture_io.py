"""Posture-controller inputs from ROS messages, shared by the node and the bag re-run.

The node's callbacks and ``posture_rerun`` turn the same messages into the same core
inputs through these functions, so a re-run reproduces a live tick exactly. The messages
are taken by duck typing (any object with the fields of the standard message), so this
module imports no ROS package.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .posture_attitude import quat_to_roll_pitch
from .posture_types import (
    JOINT_NAMES,
    BodyPoseRef,
    BodyTwist,
    ImuAttitude,
    JointSample,
    SwingTargets,
)

__all__ = [
    'JOINT_INDEX',
    'body_pose',
    'body_twist',
    'imu_attitude',
    'input_from_msg',
    'merge_joint_states',
    'put_joint_efforts',
    'put_joint_positions',
    'stamp_ns',
    'stamp_s',
    'swing_mask',
    'swing_targets',
]

#: Position of each joint name in the (18,) joint vector.
JOINT_INDEX = {name: k for k, name in enumerate(JOINT_NAMES)}


def stamp_s(header: Any) -> float:
    """A std_msgs/Header's stamp in seconds."""
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def stamp_ns(header: Any) -> int:
    """A std_msgs/Header's stamp in nanoseconds."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def imu_attitude(msg: Any) -> ImuAttitude | None:
    """Roll and pitch (rad) of a sensor_msgs/Imu orientation and its angular velocity (rad/s;
    None if not finite or absent); ``None`` for a zero quaternion."""
    q = msg.orientation
    try:
        roll, pitch = quat_to_roll_pitch(q.x, q.y, q.z, q.w)
    except ValueError:
        return None
    w = getattr(msg, 'angular_velocity', None)
    rate = None if w is None else np.array([w.x, w.y, w.z], dtype=float)
    if rate is not None and not np.all(np.isfinite(rate)):
        rate = None
    return ImuAttitude(stamp_s(msg.header), roll, pitch, rate)


def put_joint_positions(msg: Any, positions: NDArray[np.float64]) -> None:
    """Write a sensor_msgs/JointState's positions into ``positions`` (18,) rad, in
    :data:`JOINT_NAMES` order, in place; joints it does not name are left, unknown names
    ignored."""
    for name, pos in zip(msg.name, msg.position, strict=False):
        k = JOINT_INDEX.get(name)
        if k is not None:
            positions[k] = pos


def put_joint_efforts(msg: Any, efforts: NDArray[np.float64]) -> None:
    """Write a sensor_msgs/JointState's efforts into ``efforts`` (18,) N m in
    :data:`JOINT_NAMES` order, in place; a joint named without an effort (the message's
    ``effort`` shorter than its ``name``) is set to NaN, joints it does not name are left."""
    for k_msg, name in enumerate(msg.name):
        k = JOINT_INDEX.get(name)
        if k is not None:
            efforts[k] = msg.effort[k_msg] if k_msg < len(msg.effort) else math.nan


def merge_joint_states(msg: Any, positions: NDArray[np.float64],
                       efforts: NDArray[np.float64] | None = None) -> JointSample | None:
    """Merge a sensor_msgs/JointState into ``positions`` (18,) rad, in place.

    A message may carry some joints only (the servo bus publishes those that answered);
    the sample exists once every joint has a finite value. Unknown names are ignored. With
    an ``efforts`` (18,) buffer the efforts are merged the same way and the sample carries
    them once every joint has a finite one.
    """
    put_joint_positions(msg, positions)
    if efforts is not None:
        put_joint_efforts(msg, efforts)
    if not np.all(np.isfinite(positions)):
        return None
    effort = (efforts.reshape(6, 3).copy()
              if efforts is not None and np.all(np.isfinite(efforts)) else None)
    return JointSample(stamp_s(msg.header), positions.reshape(6, 3).copy(), effort)


def swing_targets(msg: Any) -> SwingTargets:
    """The swing targets (rad, by joint name) of a sensor_msgs/JointState."""
    return SwingTargets(stamp_s(msg.header),
                        dict(zip(msg.name, (float(p) for p in msg.position), strict=False)))


def body_twist(msg: Any) -> BodyTwist:
    """The body twist (m/s, rad/s, base_link) of a geometry_msgs/TwistStamped."""
    lin, ang = msg.twist.linear, msg.twist.angular
    return BodyTwist(stamp_s(msg.header), np.array([lin.x, lin.y, lin.z]),
                     np.array([ang.x, ang.y, ang.z]))


def body_pose(msg: Any) -> BodyPoseRef | None:
    """Height (m) and roll, pitch (rad) of a geometry_msgs/PoseStamped; ``None`` if degenerate."""
    o = msg.pose.orientation
    try:
        roll, pitch = quat_to_roll_pitch(o.x, o.y, o.z, o.w)
    except ValueError:
        return None
    return BodyPoseRef(stamp_s(msg.header), float(msg.pose.position.z), roll, pitch)


def input_from_msg(key: str, msg: Any, positions: NDArray[np.float64],
                   efforts: NDArray[np.float64] | None = None) -> Any:
    """The core input for input ``key`` (one of ``posture.INPUT_KEYS``) from its message;
    ``positions`` and ``efforts`` are the joint-state buffers of :func:`merge_joint_states`."""
    if key == 'imu':
        return imu_attitude(msg)
    if key == 'joint_states':
        return merge_joint_states(msg, positions, efforts)
    if key == 'swing_targets':
        return swing_targets(msg)
    if key == 'body_twist':
        return body_twist(msg)
    return body_pose(msg)


def swing_mask(names: Any) -> NDArray[np.bool_]:
    """(6,) legs in swing: those with at least one joint among ``names``."""
    mask = np.zeros(6, dtype=bool)
    for name in names:
        k = JOINT_INDEX.get(name)
        if k is not None:
            mask[k // 3] = True
    return mask
