"""Parameter table of the ``imu_fusion`` node and its mapping to :class:`FusionConfig`."""

from __future__ import annotations

from collections.abc import Mapping
import math
from typing import Any

from myrmex_control.fusion import FusionConfig
from myrmex_ros_util.params import ParamSpec, ParamTable

__all__ = ['TABLE', 'config_from_params']


def _check_gate(values: Mapping[str, Any]) -> list[str]:
    if float(values['accel_gate_high']) <= float(values['accel_gate_low']):
        return [f'accel_gate_high: {values["accel_gate_high"]} must be greater than '
                f'accel_gate_low ({values["accel_gate_low"]})']
    return []


TABLE = ParamTable([
    ParamSpec('kp', 1.0, 'proportional gain (rad/s per rad of attitude error); the '
              'accelerometer/gyro crossover is about 1/kp s', (0.0, 20.0)),
    ParamSpec('ki', 0.3, 'integral gain of the gyro-bias estimate (rad/s^2 per rad); '
              '0 disables bias estimation', (0.0, 5.0)),
    ParamSpec('ki_mag', 0.02, 'integral gain of the heading (magnetometer) error, i.e. of '
              'the bias about the vertical; small, so that a lagging or disturbed field '
              'cannot bias the tilt', (0.0, 5.0)),
    ParamSpec('use_mag', True, 'correct the heading with imu/mag (false: 6-DoF, heading drifts)'),
    ParamSpec('declination', 0.0, 'magnetic declination (rad, east positive), so that the '
              "world y axis is true north (ENU); the sim's default field has -0.375",
              (-math.pi, math.pi)),
    ParamSpec('mag_gain', 1.0, 'weight of the heading (magnetometer) error relative to the '
              'tilt error', (0.0, 10.0)),
    ParamSpec('accel_tau', 0.05, 'time constant of the low-pass of the specific force in the '
              'world frame before it corrects the tilt (s); averages out leg vibration and '
              'foot impacts; 0 disables it', (0.0, 1.0)),
    ParamSpec('accel_gate_low', 0.1, 'relative deviation | |a| - g | / g of the low-passed '
              'specific force up to which the accelerometer has full weight', (0.0, 2.0)),
    ParamSpec('accel_gate_high', 0.3, 'relative deviation from which the accelerometer is '
              'ignored (weight falls linearly in between)', (0.0, 5.0)),
    ParamSpec('bias_limit', 0.2, 'bound of each gyro-bias component (rad/s)', (0.001, 2.0)),
    ParamSpec('max_dt', 0.1, 'longest gap between imu/data_raw stamps that is integrated (s); '
              'a longer gap re-initialises the attitude from accel + mag', (0.005, 10.0)),
    ParamSpec('max_rate', math.radians(2000.0), 'largest angular rate accepted on any axis '
              '(rad/s): the gyro range (ITG-3200: 2000 deg/s); a larger sample is refused',
              (0.1, 100.0)),
    ParamSpec('future_tolerance', 0.2, 'imu/data_raw stamped further than this ahead of the '
              'node clock is refused (s)', (0.0, 10.0)),
    ParamSpec('max_age', 0.0, 'imu/data_raw stamped older than this (node clock) is refused '
              '(s); 0: no bound, the default: samples must follow the last accepted one anyway, '
              'a recording replayed on the wall clock is integrated, and whether the estimate '
              'is current is judged by its consumer (posture_controller imu_timeout)',
              (0.0, 3600.0)),
    ParamSpec('mag_timeout', 0.1, 'imu/mag samples further than this from the imu/data_raw '
              'stamp are not used (s)', (0.0, 10.0)),
    ParamSpec('input_timeout', 0.5, 'no imu/data_raw for this long (node clock) is reported '
              'stale in /diagnostics (s)', (0.01, 60.0)),
    ParamSpec('orientation_stddev', 0.01, 'standard deviation of roll and pitch reported in '
              'orientation_covariance (rad)', (0.0, math.pi)),
    ParamSpec('yaw_stddev', 0.05, 'standard deviation of yaw reported while the magnetometer '
              'is used (rad)', (0.0, math.pi)),
    ParamSpec('yaw_stddev_without_mag', 1.0, 'standard deviation of yaw reported while it is '
              'not (rad)', (0.0, 10.0)),
    ParamSpec('diagnostics_period', 1.0, 'period of the /diagnostics status (s)', (0.05, 60.0),
              read_only=True),
], cross_checks=[_check_gate])


def config_from_params(values: Mapping[str, Any]) -> FusionConfig:
    """The filter settings for a validated set of parameter values."""
    return FusionConfig(
        kp=float(values['kp']),
        ki=float(values['ki']),
        ki_mag=float(values['ki_mag']),
        mag_gain=float(values['mag_gain']),
        accel_gate_low=float(values['accel_gate_low']),
        accel_gate_high=float(values['accel_gate_high']),
        accel_tau=float(values['accel_tau']),
        bias_limit=float(values['bias_limit']),
        max_dt=float(values['max_dt']),
        max_rate=float(values['max_rate']),
        declination=float(values['declination']),
    )
