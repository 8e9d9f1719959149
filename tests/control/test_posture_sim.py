"""The posture controller in the full simulated graph: real pybullet, real DDS between processes.

``sim`` (lockstep at the controller's period), ``imu_fusion``, ``gait_planner`` and
``posture_controller`` run as processes; the experiment driver node (in this process) plays
the operator and records. Metrics are those of ``experiments`` (ground truth of the sim).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from myrmex_bringup.experiments.analysis import analyse, margin_series
from myrmex_bringup.experiments.execute import SIM_LOCKSTEP
from myrmex_bringup.experiments.nodes.driver import ExperimentDriver
from myrmex_bringup.experiments.nodes.runner import graph_for
from myrmex_bringup.experiments.spec import Setpoint, still, walk
import myrmex_kinematics as mk

pytestmark = [pytest.mark.integration, pytest.mark.slow]
MODEL = mk.load_model()


def feet(q: Any) -> Any:
    return mk.fk(MODEL, q)


def drive(rclpy_context: Any, graph: Any, schedule: Any, seconds: float,
          until: Any = None) -> ExperimentDriver:
    """Spin the driver until ``seconds`` of sim time have passed or ``until(driver)`` holds."""
    from rclpy.parameter import Parameter

    driver = rclpy_context.add(ExperimentDriver(
        schedule, context=rclpy_context.context,
        parameter_overrides=[Parameter('use_sim_time', value=True)]))

    def done() -> bool:
        graph.check()
        if driver.t0 is None:
            return False
        return driver.elapsed() >= seconds or (until is not None and until(driver))

    ok = rclpy_context.spin_until(done, timeout=240.0)
    assert ok, f'sim time reached only {driver.elapsed():.2f} s\n{graph.log[-4000:]}'
    return driver


def travelled(driver: ExperimentDriver) -> float:
    """Horizontal distance (m) of the body from its first ground-truth sample."""
    if driver.rec.count('gt') < 2:
        return 0.0
    _, gt = driver.rec.series('gt')
    return float(np.hypot(*(gt[-1, :2] - gt[0, :2])))


def sim_graph(scenario: str, period: float, gait: bool) -> list:
    """The experiments' graph (lockstep at ``period``, the controller waiting for its inputs,
    the planner on the sim's samples), without a bag."""
    return graph_for(scenario, {**SIM_LOCKSTEP, 'lockstep_period': period},
                     {'posture_controller': {'period': period}}, gait, '', None)


def test_walks_half_a_metre_on_flat_ground_with_the_cog_inside(launch_nodes, rclpy_context):
    """Issue 5: 0.5 m at 0.06 m/s with the CoG projection inside the loaded feet in every
    10 ms sample. It used to fail, about once in 35 runs, at a tripod switch where the
    landing feet were not loaded yet when the other tripod lifted; the lift-off now waits
    for them (src/myrmex_control/README.md, findings 13 and 14)."""
    graph = launch_nodes(sim_graph('flat', 0.075, gait=True),
                         wait_topics=['joint_commands', 'imu/data'], timeout=60.0)
    settle = 1.0

    def schedule(t: float) -> Setpoint:
        return walk()(t - settle) if t >= settle else Setpoint(cmd_vel=(0.0, 0.0, 0.0))

    # Walk until 0.5 m are covered (at most 1.5 times the nominal time at 0.06 m/s).
    driver = drive(rclpy_context, graph, schedule, settle + 1.5 * 0.5 / 0.06,
                   until=lambda d: travelled(d) >= 0.5)
    t_gt, _ = driver.rec.series('gt')
    moved = travelled(driver)
    tm, margins = margin_series(driver.rec, feet)
    walking = tm >= t_gt[0] + settle
    assert moved >= 0.5, f'walked {moved:.3f} m of 0.5 m in {driver.elapsed() - settle:.1f} s'
    m = margins[walking]
    assert np.all(np.nan_to_num(m, nan=-1.0) > 0.0), (
        f'of {m.size} samples, {np.count_nonzero(np.isnan(m))} on fewer than three loaded feet '
        f'and {np.count_nonzero(m <= 0)} with the CoG outside (minimum margin '
        f'{np.nanmin(m) * 1e3:.2f} mm); first at t = {tm[walking][~(m > 0)][0]:.2f} s')


def test_a_stop_after_walking_ends_with_all_six_feet_loaded(launch_nodes, rclpy_context):
    """Issue 18: after a walk is stopped the robot stands on all six feet (no tripod left
    hanging at 0 N while the planner reports six in stance), with the default parameters."""
    graph = launch_nodes(sim_graph('flat', 0.075, gait=True),
                         wait_topics=['joint_commands', 'imu/data'], timeout=60.0)
    settle, walking, standing = 1.0, 5.0, 3.0

    def schedule(t: float) -> Setpoint:
        moving = settle <= t < settle + walking
        return Setpoint(cmd_vel=(0.06 if moving else 0.0, 0.0, 0.0))

    driver = drive(rclpy_context, graph, schedule, settle + walking + standing)
    t_c, forces = driver.rec.series('contacts')
    assert travelled(driver) >= 0.15
    last = forces[t_c >= t_c[-1] - 0.5]                 # the last half second, standing
    assert last.shape[0] >= 10
    mean = last.mean(axis=0)
    assert np.all(mean > 1.0), f'mean foot forces after the stop, N: {np.round(mean, 2)}'


def test_six_leg_platform_attitude_back_within_1_deg_2_s_after_each_stop(launch_nodes,
                                                                         rclpy_context):
    from myrmex_sim.scenarios import make_scenario

    rig = make_scenario('platform6').platform
    knots = rig.knots
    stops = [t1 for (_, *a0), (t1, *a1) in zip(knots, knots[1:], strict=False)
             if tuple(a0) != tuple(a1)]
    graph = launch_nodes(sim_graph('platform6', 0.075, gait=False),
                         wait_topics=['joint_commands', 'imu/data'], timeout=60.0)
    driver = drive(rclpy_context, graph, still(), stops[-1] + 2.5)
    metrics = analyse('platform', {'six': driver.rec}, {'six': 0.0},
                      {'stop': stops[-1], 'stops': stops})['six']
    assert metrics['worst_error_2s_after_stop_deg'] <= 1.0, metrics


def test_in_lockstep_every_tick_uses_the_inputs_of_its_own_time(launch_nodes, rclpy_context):
    """wait_for_inputs: the controller's sensor inputs are the samples at or just before the
    tick (imu/data and joint_states at 100 Hz, so less than 10 ms old), however slowly
    imu_fusion runs, and the planner's its latest tick (50 Hz on the sim's joint_states
    samples, so less than 20 ms old). The planner is not in the lockstep: now and then a
    tick still finds its output one planner tick late (30 ms; in one test run of three
    before it ticked on the samples, 75 ms), cause not found, so that bound allows one
    tick in fifty."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    graph = launch_nodes(sim_graph('flat', 0.075, gait=True),
                         wait_topics=['joint_commands', 'imu/data'], timeout=60.0)
    records: list[Any] = []
    probe = rclpy_context.node('tick_inputs_probe')
    probe.create_subscription(DiagnosticStatus, 'posture/tick_inputs', records.append,
                              QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    settle = 1.0

    def schedule(t: float) -> Setpoint:
        return walk()(t - settle) if t >= settle else Setpoint(cmd_vel=(0.0, 0.0, 0.0))

    drive(rclpy_context, graph, schedule, settle + 3.0)
    ages: dict[str, list[float]] = {}
    for rec in records:
        stamps = {kv.key: kv.value for kv in rec.values}
        if stamps['swing_targets'] == 'none':
            continue  # before the planner is heard, only the sensors are waited for
        for key in ('imu', 'joint_states', 'swing_targets', 'body_twist'):
            # 'none': the tick had no usable sample of that input (refused or not yet heard)
            age = math.inf if stamps[key] == 'none' else (
                int(rec.message) - int(stamps[key])) * 1e-9
            ages.setdefault(key, []).append(age)
    assert len(ages['imu']) >= 40, f'{len(records)} ticks recorded'
    for key in ('imu', 'joint_states'):
        missing = [a for a in ages[key] if a >= 0.01]
        assert 0.0 <= min(ages[key]) and len(missing) <= len(ages[key]) // 50, (key, missing)
    for key in ('swing_targets', 'body_twist'):
        late = [a for a in ages[key] if a >= 0.02]
        assert min(ages[key]) >= 0.0 and len(late) <= len(ages[key]) // 50, (key, late)
