"""Issue 15 over the whole graph: reactive swings and adaptive stance from flat ground onto
terrain A and up a 50 mm step, in the simulator.

``sim`` (lockstep at the controller's period, paced at real time), ``imu_fusion``,
``gait_planner`` (``swing_mode: reactive``) and ``posture_controller``
(``control_mode: adaptive``) run as processes over DDS; the experiment driver in this
process commands 0.06 m/s from flat ground 0.5 m before the feature (the paper's start, the
``sim`` node's ``terrain_start``) and records the simulator's ground truth. The paper's
swing stalls at the first riser in both cases (0.26 m in 30 s, docs/decisions.md). The
bounds are the in-process loop's worst runs with some room; the issue's targets (1.5 m and
the CoG inside the loaded feet 0.99 of the time on terrain A) are not reached yet (the
control README's results table).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from test_posture_sim import drive, feet, travelled

from myrmex_bringup.experiments.analysis import margin_series
from myrmex_bringup.experiments.execute import SIM_LOCKSTEP
from myrmex_bringup.experiments.nodes.runner import graph_for
from myrmex_bringup.experiments.spec import Setpoint, walk

pytestmark = [pytest.mark.integration, pytest.mark.slow]
PERIOD = 0.075
SETTLE = 1.0
WALK = 30.0
CONTACT_AWARE = {'gait_planner': {'swing_mode': 'reactive'},
                 'posture_controller': {'control_mode': 'adaptive', 'period': PERIOD}}


def _walk(launch_nodes: Any, rclpy_context: Any, scenario: str,
          sim: dict[str, Any] | None = None) -> Any:
    nodes = graph_for(scenario, {**SIM_LOCKSTEP, 'lockstep_period': PERIOD, **(sim or {})},
                      CONTACT_AWARE, True, '', None)
    graph = launch_nodes(nodes, wait_topics=['joint_commands', 'imu/data'], timeout=60.0)

    def schedule(t: float) -> Setpoint:
        return walk()(t - SETTLE) if t >= SETTLE else Setpoint(cmd_vel=(0.0, 0.0, 0.0))

    return drive(rclpy_context, graph, schedule, SETTLE + WALK)


def _tilt_deg(driver: Any) -> float:
    _, gt = driver.rec.series('gt')
    x, y, z, w = gt[:, 3], gt[:, 4], gt[:, 5], gt[:, 6]
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return math.degrees(float(np.max(np.abs(np.concatenate([pitch, roll])))))


def test_walks_from_flat_ground_onto_terrain_a_and_up_its_slope(launch_nodes, rclpy_context):
    """Past the first 15 mm riser where the paper's swing stalls, up the 15° rise, no fall;
    the CoG inside the loaded feet most of the time (in-process, 4 runs: 1.10-1.18 m,
    0.86-0.89 inside)."""
    driver = _walk(launch_nodes, rclpy_context, 'table2_A')
    moved = travelled(driver)
    t_gt, _ = driver.rec.series('gt')
    tm, margins = margin_series(driver.rec, feet)
    inside = float(np.mean(np.nan_to_num(margins[tm >= t_gt[0] + SETTLE], nan=-1.0) >= 0.0))
    tilt = _tilt_deg(driver)
    summary = f'{moved:.2f} m, CoG inside {inside:.3f}, largest tilt {tilt:.1f} deg'
    assert moved >= 0.8, summary
    assert tilt < 30.0, summary
    assert inside >= 0.75, summary


def test_climbs_a_50_mm_step_from_flat_ground(launch_nodes, rclpy_context):
    """A 50 mm step 0.5 m ahead: the feet blocked by the riser lift higher and land on top;
    the body climbs onto it (in-process: 1.18 m, the body 50 mm up)."""
    driver = _walk(launch_nodes, rclpy_context, 'step', {'step_height': 0.05})
    _, gt = driver.rec.series('gt')
    moved = travelled(driver)
    rise = float(np.max(gt[:, 2]) - gt[0, 2])
    summary = f'{moved:.2f} m, body {1000 * rise:.0f} mm up, tilt {_tilt_deg(driver):.1f} deg'
    assert moved >= 0.8, summary
    assert rise >= 0.04, summary
