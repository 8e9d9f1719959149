"""Message-to-input conversion shared by the posture node and the bag re-run."""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import Imu, JointState

from myrmex_control.posture_io import (
    body_pose,
    imu_attitude,
    input_from_msg,
    merge_joint_states,
    stamp_ns,
    stamp_s,
    swing_mask,
)
from myrmex_kinematics import JOINT_NAMES


def _joint_state(names, positions, sec=3, nanosec=250_000_000) -> JointState:
    msg = JointState(name=list(names), position=[float(p) for p in positions])
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


def test_stamps_in_seconds_and_nanoseconds() -> None:
    msg = _joint_state([], [])
    assert stamp_s(msg.header) == 3.25
    assert stamp_ns(msg.header) == 3_250_000_000


def test_partial_joint_states_accumulate_until_every_joint_is_known() -> None:
    positions = np.full(18, math.nan)
    assert merge_joint_states(_joint_state(JOINT_NAMES[:9], range(9)), positions) is None
    sample = merge_joint_states(_joint_state([*JOINT_NAMES[9:], 'unknown'], [*range(9, 18), 99]),
                                positions)
    assert sample is not None and sample.stamp == 3.25
    assert np.array_equal(sample.q, np.arange(18.0).reshape(6, 3))


def test_degenerate_orientations_give_no_input() -> None:
    imu = Imu()
    imu.orientation.w = 0.0
    assert imu_attitude(imu) is None
    assert body_pose(PoseStamped()) is not None  # identity: w defaults to 1
    pose = PoseStamped()
    pose.pose.orientation.w = 0.0
    assert input_from_msg('body_pose', pose, np.zeros(18)) is None


def test_swing_mask_marks_legs_with_any_joint_listed() -> None:
    assert swing_mask(['leg1_femur', 'leg3_tibia', 'leg5_thigh', 'nonsense']).tolist() == [
        True, False, True, False, True, False]
    assert not swing_mask([]).any()
