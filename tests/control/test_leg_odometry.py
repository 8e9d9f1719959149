"""Leg odometry core: planted feet fixed in the world give back the body's path exactly;
slipping feet are left out; the stated covariance grows with the distance walked."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np

from myrmex_control.leg_odometry import LegOdometry, OdometryConfig, yaw_of
import myrmex_kinematics as mk

MODEL = mk.load_model()
ZERO = np.zeros(3)


def body_pose(t: float, speed: float, turn: float,
              yaw0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A body walking with a small roll/pitch sway while turning at ``turn`` rad/s: position
    (world), attitude, and the angular velocity in the body frame (from the Euler rates)."""
    roll, droll = 0.03 * math.sin(2 * t), 0.06 * math.cos(2 * t)
    pitch, dpitch = 0.02 * math.cos(2 * t), -0.04 * math.sin(2 * t)
    yaw = yaw0 + turn * t
    p = np.array([speed * t * math.cos(yaw0), speed * t * math.sin(yaw0),
                  0.1 + 0.005 * math.sin(3 * t)])
    sr, cr, sp, cp = math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch)
    omega = np.array([droll - sp * turn, cr * dpitch + sr * cp * turn,
                      -sr * dpitch + cr * cp * turn])
    return p, mk.rotation_from_rpy(roll, pitch, yaw), omega


def feet_in_body(p: np.ndarray, R: np.ndarray, feet_world: np.ndarray) -> np.ndarray:
    return (R.T @ (feet_world - p).T).T


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 0.2), st.floats(-0.3, 0.3), st.floats(-math.pi, math.pi))
def test_planted_feet_give_the_path_back(speed: float, turn: float, yaw0: float) -> None:
    """A tripod gait whose planted feet never move in the world (two samples of double
    support at each switch), the heading integrated from the gyro: the odometry equals the
    true displacement (in the start heading's frame) to rounding, the heading to the
    trapezoid rule's error."""
    odo = LegOdometry()
    dt = 0.01
    feet_world = np.zeros((6, 3))
    p0, R0, _ = body_pose(0.0, speed, turn, yaw0)
    feet_world[:] = (R0 @ MODEL.p_base_foot_stand.T).T + p0
    tripods = (np.array([1, 0, 1, 0, 1, 0], bool), np.array([0, 1, 0, 1, 0, 1], bool))
    for k in range(301):
        t = k * dt
        p, R, omega = body_pose(t, speed, turn, yaw0)
        stance = tripods[(k // 50) % 2]
        planted = stance.copy()
        if k > 0 and k % 50 == 0:  # the swing tripod lands below its hips
            feet_world[stance] = ((R @ MODEL.p_base_foot_stand.T).T + p)[stance]
        if k > 1 and k % 50 <= 1:  # both tripods down until the landed one counts
            planted[:] = True
        step = odo.update(t, feet_in_body(p, R, feet_world), R, omega, planted)
    truth = mk.frames.rot_z(-yaw_of(R0)) @ (p - p0)
    assert abs(yaw_of(step.rotation) - turn * 3.0) < 1e-6
    assert np.allclose(step.position, truth, atol=1e-6)
    assert step.used.sum() >= 3


def test_a_slipping_foot_is_left_out() -> None:
    """Four planted feet, one sliding 5 mm per sample backwards: the step is that of the
    other three and the slipping foot is reported."""
    odo = LegOdometry(OdometryConfig(slip_speed=0.2))
    planted = np.array([1, 1, 1, 1, 0, 0], bool)
    feet_world = MODEL.p_base_foot_stand + np.array([0.0, 0.0, 0.1])
    R = np.eye(3)
    for k in range(11):
        p = np.array([0.001 * k, 0.0, 0.1])
        world = feet_world.copy()
        world[2, 0] -= 0.005 * k
        step = odo.update(0.01 * k, feet_in_body(p, R, world), R, ZERO, planted)
    assert np.allclose(step.position, [0.01, 0.0, 0.0], atol=1e-12)
    assert step.slipped.tolist() == [False, False, True, False, False, False]
    assert step.used.tolist() == [True, True, False, True, False, False]


def test_no_planted_foot_holds_the_pose_and_a_gap_restarts_the_feet() -> None:
    odo = LegOdometry(OdometryConfig(max_dt=0.5))
    R = np.eye(3)
    feet = MODEL.p_base_foot_stand
    odo.update(0.0, feet, R, ZERO, np.ones(6, bool))
    step = odo.update(0.01, feet - [0.01, 0, 0], R, ZERO, np.zeros(6, bool))
    assert np.allclose(step.position, 0.0) and not step.used.any()
    step = odo.update(2.0, feet - [0.05, 0, 0], R, ZERO, np.ones(6, bool))
    assert np.allclose(step.position, 0.0)  # 2 s gap: no step across it
    step = odo.update(2.01, feet - [0.06, 0, 0], R, ZERO, np.ones(6, bool))
    assert np.allclose(step.position, [0.01, 0, 0])


def test_stated_position_variance_grows_with_the_distance() -> None:
    config = OdometryConfig(drift_per_metre=0.03, position_stddev=0.001)
    odo = LegOdometry(config)
    R = np.eye(3)
    feet = MODEL.p_base_foot_stand
    for k in range(101):
        step = odo.update(0.01 * k, feet - [0.005 * k, 0, 0], R, ZERO, np.ones(6, bool))
    assert step.distance == np.float64(0.5) or abs(step.distance - 0.5) < 1e-12
    assert abs(step.position_variance(config) - (0.001 ** 2 + (0.03 * 0.5) ** 2)) < 1e-15


def test_heading_from_the_imu_yaw_is_relative_to_the_first() -> None:
    odo = LegOdometry(OdometryConfig(heading='imu'))
    feet = MODEL.p_base_foot_stand
    odo.update(0.0, feet, mk.rotation_from_rpy(0.0, 0.0, 1.0), ZERO, np.ones(6, bool))
    step = odo.update(0.01, feet, mk.rotation_from_rpy(0.1, 0.0, 1.2), ZERO, np.ones(6, bool))
    assert abs(yaw_of(step.rotation) - 0.2) < 1e-12


def test_a_gyro_bias_is_learnt_while_standing() -> None:
    """Standing on six still feet with a 0.01 rad/s yaw-rate bias: the bias is learnt, and
    the heading stays within the bias's first time constants' worth of drift."""
    odo = LegOdometry(OdometryConfig(bias_time=0.5))
    feet = MODEL.p_base_foot_stand
    for k in range(501):
        step = odo.update(0.01 * k, feet, np.eye(3), np.array([0.0, 0.0, 0.01]),
                          np.ones(6, bool))
    assert abs(odo.yaw_rate_bias - 0.01) < 1e-6
    assert abs(yaw_of(step.rotation)) < 0.01 * 0.5 * 1.1


def test_one_counting_foot_alone_holds_the_position() -> None:
    """With ``min_feet`` 2 a step needs two counting feet: one alone (as often a shank on a
    terrain edge as a foot) holds the position; once a second one counts it moves again."""
    odo = LegOdometry(OdometryConfig(min_feet=2, touchdown_samples=3))
    R = np.eye(3)
    one = np.array([1, 0, 0, 0, 0, 0], bool)
    two = np.array([1, 0, 1, 0, 0, 0], bool)
    positions = []
    for k in range(5):
        feet = MODEL.p_base_foot_stand - [0.001 * k, 0, 0]
        step = odo.update(0.01 * k, feet, R, ZERO, one if k == 0 else two)
        positions.append(step.position[0])
    # Leg 3 lands at sample 1 and counts from sample 3 on: steps 0-1 and 1-2 are held.
    assert np.allclose(positions, [0.0, 0.0, 0.0, 0.001, 0.002])


def test_a_landed_foot_counts_from_its_third_planted_sample() -> None:
    """A foot that lands counts once it has been planted for ``touchdown_samples`` samples
    in a row: its settling motion before does not reach the position."""
    odo = LegOdometry(OdometryConfig(touchdown_samples=3, slip_speed=10.0))
    R = np.eye(3)
    stance = np.array([1, 0, 1, 0, 1, 0], bool)
    odo.update(0.0, MODEL.p_base_foot_stand, R, ZERO, stance)
    used = []
    for k in range(1, 6):
        feet = MODEL.p_base_foot_stand.copy()
        feet[1, 0] -= 0.01 * k  # leg 2 lands at sample 1 and slides 1 cm per sample
        used.append(bool(odo.update(0.01 * k, feet, R, ZERO, np.ones(6, bool)).used[1]))
    assert used == [False, False, True, True, True]


def test_feet_are_weighted_by_their_normal_force() -> None:
    """Two feet whose steps differ by less than the slip gate: the step is their mean
    weighted by the normal forces."""
    odo = LegOdometry(OdometryConfig(slip_speed=1.0))
    R = np.eye(3)
    planted = np.array([1, 0, 0, 1, 0, 0], bool)
    force = np.array([30.0, 0.0, 0.0, 10.0, 0.0, 0.0])
    odo.update(0.0, MODEL.p_base_foot_stand, R, ZERO, planted, force)
    feet = MODEL.p_base_foot_stand.copy()
    feet[0, 0] -= 0.004
    feet[3, 0] -= 0.002
    step = odo.update(0.01, feet, R, ZERO, planted, force)
    assert abs(step.position[0] - (30 * 0.004 + 10 * 0.002) / 40) < 1e-12


def test_the_yaw_bias_is_learnt_against_the_feet_while_the_body_turns_over_them() -> None:
    """Standing on six feet while the body yaws to and fro over them (as the posture
    controller moves it on uneven ground), with a 0.01 rad/s gyro bias: the bias is learnt
    from the gyro less the yaw rate of the feet's rigid motion, not the gyro's whole rate."""
    odo = LegOdometry(OdometryConfig(bias_time=0.5))
    feet_world = MODEL.p_base_foot_stand + np.array([0.0, 0.0, 0.1])
    for k in range(501):
        t = 0.01 * k
        yaw, rate = 0.05 * math.sin(2 * t), 0.1 * math.cos(2 * t)
        R = mk.rotation_from_rpy(0.0, 0.0, yaw)
        feet = feet_in_body(np.array([0.0, 0.0, 0.1]), R, feet_world)
        step = odo.update(t, feet, R, np.array([0.0, 0.0, rate + 0.01]), np.ones(6, bool))
    assert abs(odo.yaw_rate_bias - 0.01) < 1e-3
    # The heading is off by about the bias's first time constant's worth (5 mrad).
    assert abs(yaw_of(step.rotation) - 0.05 * math.sin(2 * 5.0)) < 0.01 * 0.5 * 1.25
