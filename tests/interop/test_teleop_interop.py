"""``cmd_vel`` from a stock rclpy process walks, turns and stops the simulated robot.

The full simulated graph runs as processes (pybullet ``sim`` in lockstep with the controller,
``imu_fusion``, ``gait_planner``, ``posture_controller``, ``description_publisher``) under
``/robot1``; ``teleop_client.py`` (rclpy and standard messages only) drives it like
teleop_twist_keyboard and measures the motion on ``sim/ground_truth``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import pytest

from myrmex_bringup.graph import build_graph
from support.stock import imported_modules

pytestmark = [pytest.mark.integration, pytest.mark.slow]

CLIENT = Path(__file__).with_name('teleop_client.py')
#: Besides the standard library.
STOCK_MODULES = {'rclpy', 'geometry_msgs', 'nav_msgs'}


def test_the_teleop_uses_only_stock_packages() -> None:
    modules = imported_modules(CLIENT) - set(sys.stdlib_module_names)
    assert modules <= STOCK_MODULES, modules - STOCK_MODULES


def test_cmd_vel_walks_turns_and_stops_the_robot(launch_nodes: Any, rclpy_context: Any) -> None:
    graph = launch_nodes(build_graph('sim', overrides={
        'sim': {'lockstep': True, 'lockstep_period': 0.075},
        'posture_controller': {'period': 0.075}}),
                         namespace='/robot1',
                         wait_topics=['joint_commands', 'sim/ground_truth', 'imu/data'],
                         timeout=90.0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(rclpy_context.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('PYTHONPATH', None)
    proc = subprocess.run([sys.executable, str(CLIENT), '/robot1'], env=env,
                          capture_output=True, text=True, timeout=240, check=False)
    graph.check()
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    text = json.dumps(report)
    # Commanded: 0.06 m/s, then 0.3 rad/s, 5 s each (0.30 m, 1.5 rad). What the gait achieves
    # of that is the gait's own test; here the robot must clearly walk forward, stop, turn
    # left, stop again, and stay up. Seen: 0.14 m and 1.24 rad on an otherwise idle 2-core
    # machine (0.04-0.07 m and 0.42-0.69 rad under heavy load); under 1 mm and 0.001 rad at
    # rest after the walk and after the turn.
    assert report['walk_forward_m'] >= 0.03, text
    assert abs(report['walk_lateral_m']) <= 0.3 * report['walk_forward_m'], text
    assert report['stop_after_walk_m'] <= 0.01, text
    assert abs(report['stop_after_walk_yaw_rad']) <= 0.05, text
    assert report['turn_yaw_rad'] >= 0.3, text
    assert max(report['z_m']) - min(report['z_m']) <= 0.02, text
    assert report['stop_after_turn_m'] <= 0.01, text
    assert abs(report['stop_after_turn_yaw_rad']) <= 0.05, text
