"""Parameter table of the ``posture_controller`` node and its mapping to :class:`PostureConfig`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from myrmex_control.posture_types import CONTROL_MODES, WBK_FORMS, PostureConfig
from myrmex_ros_util.params import ParamSpec, ParamTable

__all__ = ['TABLE', 'config_from_params']


def _check_gain_stability(values: Mapping[str, Any]) -> list[str]:
    # One period of loop delay (sensing + actuation) is assumed: stable iff K T_s / T_gain < 1.
    errors = []
    for name in ('k_pitch', 'k_roll', 'adaptive_k_pitch', 'adaptive_k_roll', 'k_height'):
        g = float(values[name]) * float(values['period']) / float(values['gain_reference_period'])
        if g >= 1.0:
            errors.append(f'{name}: {values[name]} x period / gain_reference_period = {g:.3g} '
                          '>= 1 makes the loop unstable with one period of delay')
    return errors


TABLE = ParamTable([
    ParamSpec('period', 0.075, 'control period T_s (s)', (0.001, 0.5), read_only=True),
    ParamSpec('tick_source', 'timer', 'what starts a tick: a timer of period T_s on the node '
              'clock, or every imu/data sample', choices=('timer', 'imu'), read_only=True),
    ParamSpec('k_pitch', 0.25, 'pitch gain: fraction of the pitch error removed per '
              'gain_reference_period', (0.0, 1.5)),
    ParamSpec('k_roll', 0.5, 'roll gain: fraction of the roll error removed per '
              'gain_reference_period', (0.0, 1.5)),
    ParamSpec('adaptive_k_pitch', 0.75, 'pitch gain in control_mode adaptive (k_pitch is the '
              "paper's law)", (0.0, 1.5)),
    ParamSpec('adaptive_k_roll', 0.9, 'roll gain in control_mode adaptive (k_roll is the '
              "paper's law)", (0.0, 1.5)),
    ParamSpec('k_height', 0.25, 'height gain, same convention as the attitude gains', (0.0, 1.0)),
    ParamSpec('gain_reference_period', 0.075, "period the gains refer to (s); the paper's T_s",
              (0.001, 1.0)),
    ParamSpec('default_height', 0.1, 'body height reference until body_pose arrives (m), '
              'height of base_link above the stance feet along gravity', (0.03, 0.25)),
    ParamSpec('max_body_rate', 0.6, 'limit of the roll and pitch correction rates (rad/s)',
              (0.0, 5.0)),
    ParamSpec('max_body_speed', 0.15, 'limit of the body translation rate (m/s)', (0.0, 1.0)),
    ParamSpec('wbk_form', 'exact', "whole-body kinematics for the stance legs: the paper's "
              'rate law (22), the exact rate law (foot positions), or position level',
              choices=WBK_FORMS),
    ParamSpec('attitude_control', True, 'correct roll and pitch towards body_pose (false: '
              'the "without posture control" runs)'),
    ParamSpec('height_control', True, 'correct the body height towards body_pose'),
    ParamSpec('imu_timeout', 0.1, 'imu/data older than this holds the command (s); 0: never',
              (0.0, 10.0)),
    ParamSpec('joint_states_timeout', 0.1, 'joint_states older than this holds the command '
              '(s); 0: never', (0.0, 10.0)),
    ParamSpec('gait_timeout', 0.5, 'gait inputs older than this: zero twist, swing legs hold '
              '(s); 0: never', (0.0, 10.0)),
    ParamSpec('body_pose_timeout', 0.0, 'body_pose older than this falls back to the default '
              'reference (s); 0: never', (0.0, 1000.0)),
    ParamSpec('wait_for_inputs', 0.0, 'wall seconds a timer tick may wait for the inputs of '
              'its own time (see wait_max_age and wait_gait_max_age) before it runs with what it '
              'has (for lockstep simulation); 0: never wait', (0.0, 5.0)),
    ParamSpec('wait_max_age', 0.01, 'with wait_for_inputs > 0, a timer tick waits while its '
              'newest imu/data or joint_states is this old or older: their sample period (s)',
              (0.001, 1.0)),
    ParamSpec('wait_gait_max_age', 0.02, 'with wait_for_inputs > 0, a timer tick also waits '
              'while its newest gait/swing_targets or gait/body_twist is this old or older '
              '(the planner period), once the planner has been heard (s); 0: do not wait for '
              'the planner', (0.0, 1.0)),
    ParamSpec('future_tolerance', 0.2, 'an input stamped further than this ahead of the node '
              'clock is refused, and a stored one the clock has fallen behind is not used (s)',
              (0.0, 10.0)),
    ParamSpec('max_input_age', 1.0, 'an input stamped older than this (node clock) is refused '
              'at the door (s); 0: no bound', (0.0, 3600.0)),
    ParamSpec('quat_tolerance', 0.01, 'a body_pose or imu/data quaternion whose norm is further '
              'than this from 1 is refused; within it, it is normalised', (0.0, 0.5)),
    ParamSpec('pose_min_height', 0.03, 'body_pose heights below this are clamped to it (m): the '
              'lowest body the nominal stance reaches within the joint limits', (0.0, 0.25)),
    ParamSpec('pose_max_height', 0.20, 'body_pose heights above this are clamped to it (m): the '
              'highest body the nominal stance reaches within the joint limits', (0.03, 0.3)),
    ParamSpec('pose_max_tilt', 0.35, 'body_pose roll and pitch references are clamped to +-this '
              '(rad); the nominal stance reaches 28 deg of roll', (0.0, 1.0)),
    ParamSpec('max_backoff', 4, 'halvings of an infeasible stance step before holding',
              (0, 10)),
    ParamSpec('swing_correction', True, 'move the swing targets through the attitude and '
              'height corrections made since lift-off, so that a swing lands where the planner '
              'aimed it relative to the ground'),
    ParamSpec('control_mode', 'paper', "paper: the paper's method (attitude and height laws, "
              'height over the mean of the stance feet); adaptive: also load sharing between '
              'the stance feet (admittance through the position servos, forces from the joint '
              'efforts) and the height over the plane of the stance feet with clearances',
              choices=CONTROL_MODES),
    ParamSpec('load_gain', 0.005, 'adaptive: admittance of a stance foot along gravity, m/s '
              'per N of (desired share - measured normal force)', (0.0, 0.05)),
    ParamSpec('load_deadband', 3.0, 'adaptive: force error below which a stance foot is not '
              'moved (N)', (0.0, 20.0)),
    ParamSpec('max_load_rate', 0.03, "adaptive: limit of a stance foot's admittance speed "
              '(m/s)', (0.0, 0.5)),
    ParamSpec('max_load_offset', 0.03, "adaptive: limit of a stance foot's admittance "
              'displacement since its touchdown (m)', (0.0, 0.1)),
    ParamSpec('foot_clearance', 0.0, 'adaptive: least height of base_link over the highest '
              'stance foot along gravity (m); raises the height reference; 0: off', (0.0, 0.25)),
    ParamSpec('hip_clearance', 0.0, "adaptive: least height of every coxa's lowest point "
              'over the plane of the stance feet (m); raises the height reference; 0: off',
              (0.0, 0.25)),
    ParamSpec('max_height', 0.14, 'adaptive: the clearances raise the height reference up to '
              'this (m)', (0.03, 0.25)),
    ParamSpec('max_raise_rate', 0.02, "adaptive: the clearances' raise of the height "
              'reference changes at most this fast (m/s)', (0.0, 0.5)),
    ParamSpec('gyro_damping', 0.0, 'adaptive: fraction of the measured roll and pitch rates '
              '(imu/data angular_velocity) taken off the commanded correction rates, a D term; '
              '0: off', (0.0, 2.0)),
], cross_checks=[_check_gain_stability])


def config_from_params(values: Mapping[str, Any]) -> PostureConfig:
    """The core settings for a validated set of parameter values."""
    return PostureConfig(
        period=float(values['period']),
        k_pitch=float(values['k_pitch']),
        k_roll=float(values['k_roll']),
        adaptive_k_pitch=float(values['adaptive_k_pitch']),
        adaptive_k_roll=float(values['adaptive_k_roll']),
        gain_reference_period=float(values['gain_reference_period']),
        k_height=float(values['k_height']),
        default_height=float(values['default_height']),
        max_body_rate=float(values['max_body_rate']),
        max_body_speed=float(values['max_body_speed']),
        wbk_form=str(values['wbk_form']),
        attitude_control=bool(values['attitude_control']),
        height_control=bool(values['height_control']),
        imu_timeout=float(values['imu_timeout']),
        joint_states_timeout=float(values['joint_states_timeout']),
        gait_timeout=float(values['gait_timeout']),
        body_pose_timeout=float(values['body_pose_timeout']),
        max_backoff=int(values['max_backoff']),
        swing_correction=bool(values['swing_correction']),
        control_mode=str(values['control_mode']),
        load_gain=float(values['load_gain']),
        load_deadband=float(values['load_deadband']),
        max_load_rate=float(values['max_load_rate']),
        max_load_offset=float(values['max_load_offset']),
        foot_clearance=float(values['foot_clearance']),
        hip_clearance=float(values['hip_clearance']),
        max_height=float(values['max_height']),
        max_raise_rate=float(values['max_raise_rate']),
        gyro_damping=float(values['gyro_damping']),
    )
