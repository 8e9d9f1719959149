"""Parameter table of the ``sim`` node and its translation into a :class:`SimConfig`."""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
import math
from typing import Any

from myrmex_ros_util.params import ParamSpec, ParamTable
from myrmex_sim.imu import ImuNoise
from myrmex_sim.scenarios import SCENARIOS, ScenarioOptions
from myrmex_sim.sim import MAG_FIELD_WORLD, NS_PER_S, SimConfig

__all__ = ['SIM_PARAMS', 'config_from_params']

_IMU = ImuNoise()
_OPT = ScenarioOptions()
_RATE = (1.0, 100000.0)


def _check_rates(values: Mapping[str, Any]) -> list[str]:
    errors = []
    physics = values['physics_rate']
    if NS_PER_S % physics:
        errors.append(f'physics_rate: {physics} Hz must divide 1e9 (whole ns per step)')
        return errors
    for name in ('joint_state_rate', 'imu_rate', 'ground_truth_rate', 'contacts_rate',
                 'clock_rate'):
        if physics % values[name]:
            errors.append(f'{name}: {values[name]} Hz must divide physics_rate ({physics} Hz)')
    if values['lockstep']:
        steps = values['lockstep_period'] * physics
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            errors.append(f'lockstep_period: {values["lockstep_period"]} s must be a whole '
                          f'number of physics steps (1/{physics} s)')
    if len(values['mag_field']) != 3:
        errors.append('mag_field: expected 3 values (east, north, up), T')
    return errors


SIM_PARAMS = ParamTable([
    ParamSpec('physics_rate', 400, 'physics steps per simulated second, Hz', (240, 10000),
              read_only=True),
    ParamSpec('joint_state_rate', 100, 'joint_states publish rate, Hz (divides physics_rate)',
              _RATE, read_only=True),
    ParamSpec('imu_rate', 100, 'imu/data_raw and imu/mag publish rate, Hz', _RATE,
              read_only=True),
    ParamSpec('ground_truth_rate', 100, 'sim/ground_truth publish rate, Hz', _RATE,
              read_only=True),
    ParamSpec('contacts_rate', 100, 'sim/foot_contacts publish rate, Hz (each sample is the mean '
              'force over its period)', _RATE, read_only=True),
    ParamSpec('clock_rate', 100, '/clock publish rate, Hz (also at every lockstep stop)',
              _RATE, read_only=True),
    ParamSpec('scenario', 'flat', 'world to build', choices=SCENARIOS, read_only=True),
    ParamSpec('seed', 0, 'random seed: sensor noise, biases, random terrain', (0, 2**31 - 1),
              read_only=True),
    ParamSpec('gui', False, 'open the pybullet window (default headless, DIRECT)',
              read_only=True),
    ParamSpec('real_time', True, 'pace simulated time to the wall clock (false: free run, as '
              'fast as possible, for experiments and benchmarks)'),
    ParamSpec('real_time_factor', 1.0, 'target speed when real_time is true (1 = real time)',
              (0.01, 100.0)),
    ParamSpec('lockstep', False, 'stop at every lockstep_period until a joint command '
              'stamped at or after the stop arrives', read_only=True),
    ParamSpec('lockstep_period', 0.075, 'controller period P for lockstep, s '
              '(a whole number of physics steps)', (1e-4, 10.0), read_only=True),
    ParamSpec('lockstep_timeout', 1.0, 'wall-clock wait for a command at a lockstep stop '
              'before continuing (counted and reported), s', (1e-3, 600.0)),
    ParamSpec('noise', True, 'sensor noise, bias and quantisation (false: ideal sensors)',
              read_only=True),
    ParamSpec('bus_emulation', False, 'emulate the HMI servo bus: one 4.01 ms frame per '
              'servo, 72 ms per pass, for commands and read-back', read_only=True),
    ParamSpec('bus_baud', 19200, 'servo bus speed for bus_emulation, baud', (1200, 4000000),
              read_only=True),
    ParamSpec('servo_voltage', '7.4', 'HSR-5990TG supply: selects datasheet speed and torque',
              choices=('6.0', '7.4'), read_only=True),
    ParamSpec('servo_gain', 100.0, 'servo loop: motor speed demand per rad of position '
              'error, 1/s', (1.0, 400.0), read_only=True),
    ParamSpec('solver_iterations', 10, 'pybullet constraint-solver iterations per step',
              (1, 500), read_only=True),
    ParamSpec('accel_bias_std', _IMU.accel_bias_std, 'accelerometer bias sigma per axis, '
              'm/s^2 (datasheet raw 0 g offset: 0.39)', (0.0, 10.0), read_only=True),
    ParamSpec('gyro_bias_std', _IMU.gyro_bias_std, 'gyroscope bias sigma per axis, rad/s '
              '(datasheet raw ZRO: 0.70)', (0.0, 10.0), read_only=True),
    ParamSpec('mag_bias_std', _IMU.mag_bias_std, 'magnetometer hard-iron sigma per axis, T',
              (0.0, 1e-3), read_only=True),
    ParamSpec('mag_field', list(MAG_FIELD_WORLD), "Earth's field in world (east, north, up), T",
              read_only=True),
    ParamSpec('platform_pitch_deg', math.degrees(_OPT.platform_pitch),
              'platform scenarios: pitch amplitude alpha, deg', (0.0, 45.0), read_only=True),
    ParamSpec('platform_roll_deg', math.degrees(_OPT.platform_roll),
              'platform scenarios: roll amplitude beta, deg', (0.0, 45.0), read_only=True),
    ParamSpec('platform_rate_deg_s', math.degrees(_OPT.platform_rate),
              'platform scenarios: mean tilt rate, deg/s', (0.1, 180.0), read_only=True),
    ParamSpec('platform_hold', _OPT.platform_hold, 'platform scenarios: hold at each extreme, s',
              (0.0, 60.0), read_only=True),
    ParamSpec('pedestal_height', _OPT.pedestal_height, 'platform3: pedestal height, m',
              (0.0, 0.2), read_only=True),
    ParamSpec('block_height', _OPT.block_height, 'blocks: pad height when inserted, m',
              (0.0, 0.1), read_only=True),
    ParamSpec('block_interval', _OPT.block_interval, 'blocks: time between d1..d7, s',
              (0.6, 60.0), read_only=True),
    ParamSpec('roughness', _OPT.roughness, 'rough: RMS terrain height, m', (0.0, 0.1),
              read_only=True),
    ParamSpec('step_height', _OPT.step_height, 'step: height of the step, m', (0.001, 0.2),
              read_only=True),
    ParamSpec('step_length', _OPT.step_length, 'step: length of its top along x, m',
              (0.05, 5.0), read_only=True),
    ParamSpec('terrain_start', _OPT.terrain_start, 'table2_*, rough, step: distance from the '
              "robot's start to the terrain feature, m", (0.0, 5.0), read_only=True),
    ParamSpec('urdf_path', '', "robot URDF ('' = myrmex_kinematics' generated URDF)",
              read_only=True),
], cross_checks=[_check_rates])


def config_from_params(values: Mapping[str, Any]) -> SimConfig:
    """The :class:`SimConfig` for a checked set of ``sim`` parameter values."""
    imu = dataclasses.replace(_IMU, accel_bias_std=float(values['accel_bias_std']),
                              gyro_bias_std=float(values['gyro_bias_std']),
                              mag_bias_std=float(values['mag_bias_std']))
    options = ScenarioOptions(
        platform_pitch=math.radians(values['platform_pitch_deg']),
        platform_roll=math.radians(values['platform_roll_deg']),
        platform_rate=math.radians(values['platform_rate_deg_s']),
        platform_hold=float(values['platform_hold']),
        pedestal_height=float(values['pedestal_height']),
        block_height=float(values['block_height']),
        block_interval=float(values['block_interval']),
        roughness=float(values['roughness']),
        step_height=float(values['step_height']),
        step_length=float(values['step_length']),
        terrain_start=float(values['terrain_start']),
    )
    field = values['mag_field']
    return SimConfig(
        physics_rate=int(values['physics_rate']),
        joint_state_rate=int(values['joint_state_rate']),
        imu_rate=int(values['imu_rate']),
        ground_truth_rate=int(values['ground_truth_rate']),
        contacts_rate=int(values['contacts_rate']),
        scenario=str(values['scenario']),
        seed=int(values['seed']),
        gui=bool(values['gui']),
        noise=bool(values['noise']),
        bus_emulation=bool(values['bus_emulation']),
        bus_baud=int(values['bus_baud']),
        servo_voltage=str(values['servo_voltage']),
        servo_gain=float(values['servo_gain']),
        solver_iterations=int(values['solver_iterations']),
        imu=imu,
        mag_field=(float(field[0]), float(field[1]), float(field[2])),
        options=options,
        urdf_path=str(values['urdf_path']),
    )
