"""The default graph keeps time: ``cmd_vel`` at 0.06 m/s walks the robot in wall time.

The graph ``myrmex_launch`` starts by default (``build_graph('sim')``: the simulator in
lockstep with the posture controller and paced to the wall clock, the control nodes) runs
as processes; ``cmd_vel_wall_client.py`` (rclpy and standard messages only) commands
0.06 m/s for 20 s of wall time, as a user at a keyboard would, and measures the walk on
``sim/ground_truth``.

What is asserted, and why with these margins:

* the simulator never runs ahead of the wall clock (free run was seen at 0.4 to 5.5 times
  real time): simulated time over the walk <= 1.02 x wall time (the sampling);
* when the machine cannot keep up (simulated time < 0.9 x wall time), the simulator says so
  on ``/diagnostics``;
* per simulated second the robot walks what the tripod gait gives on flat ground, whatever
  the load: at most the commanded 0.06 m/s (+5 % for the sway), at least 0.7 x of it (the
  start ramp costs 0.375 s, the feet slip: ``walk_flat`` covers 0.82 to 0.88 of its 0.5 m;
  seen here 0.91 to 0.96 at real-time factors 0.45 to 0.89, load averages 15 to 20 on
  2 cores, against 0.29 to 0.70 with the sim paced but not in lockstep).

So on a machine that keeps up, the robot moves 0.042 to 0.063 m per wall second; on a
loaded one, that times the real-time factor the simulator reports.

The run is recorded as ``myrmex_launch --record`` records it, and the recording must be
complete: ``posture_rerun`` finds every input of the controller's ticks in the bag and
reproduces its commands.
"""

from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import pytest

from myrmex_bringup.env import find_executable
from myrmex_bringup.graph import NodeLaunch, build_graph
from support.stock import imported_modules

pytestmark = [pytest.mark.integration, pytest.mark.slow]
LOG = logging.getLogger(__name__)

CLIENT = Path(__file__).with_name('cmd_vel_wall_client.py')
SPEED = 0.06
WALK_WALL_S = 20.0
RAMP_SIM_S = 2.0  # the start ramp and the first steps are left out of the speed


def test_the_client_uses_only_stock_packages() -> None:
    modules = imported_modules(CLIENT) - set(sys.stdlib_module_names)
    assert modules <= {'rclpy', 'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'diagnostic_msgs'}


def test_default_graph_walks_cmd_vel_in_wall_time(launch_nodes: Any, rclpy_context: Any,
                                                  tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    recorder = NodeLaunch('myrmex_bag', 'myrmex_bag', 'bag_recorder',
                          arguments=('record', '--all', '-o', str(bag)), ros=False)
    graph = launch_nodes([recorder, *build_graph('sim')],
                         wait_topics=['joint_commands', 'sim/ground_truth', 'imu/data',
                                      'gait/body_twist'], timeout=90.0)
    env = dict(os.environ, ROS_DOMAIN_ID=str(rclpy_context.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.run([sys.executable, str(CLIENT), str(WALK_WALL_S), '2'], env=env,
                          capture_output=True, text=True, timeout=200, check=False)
    graph.check()
    codes = graph.launcher.stop()
    assert proc.returncode == 0, proc.stderr
    assert set(codes.values()) == {0}, codes
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    walk = report['walk']
    t_sim0 = walk[0][1]
    walk = [s for s in walk if s[1] >= t_sim0 + RAMP_SIM_S]
    (w0, s0, x0, y0), (w1, s1, x1, y1) = walk[0], walk[-1]
    wall, sim = w1 - w0, s1 - s0
    rtf = sim / wall
    speed_sim = math.hypot(x1 - x0, y1 - y0) / sim
    status = report['sim_status']
    behind = [m for m in status['messages'] if m.startswith('cannot keep up with real time')]
    summary = (f'{sim:.2f} s sim in {wall:.2f} s wall (x{rtf:.2f}), {speed_sim:.4f} m per sim s '
               f'= {speed_sim * rtf:.4f} m per wall s; the sim said it could not keep up in '
               f'{len(behind)} of {len(status["messages"])} reports {behind[-1:]}; '
               f'{graph.log.count("imu stale")} "imu stale" lines')
    LOG.info(summary)
    assert status['values']['pacing'] == 'lockstep, real time x1', summary
    assert rtf <= 1.02, summary
    assert graph.log.count('imu stale') == 0, summary
    if rtf < 0.9:
        assert behind, summary
    assert 0.7 * SPEED <= speed_sim <= 1.05 * SPEED, summary
    rerun = subprocess.run([str(find_executable('myrmex_control', 'posture_rerun')), str(bag)],
                           env=env, capture_output=True, text=True, timeout=300, check=False)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert rerun.stdout.strip().endswith('PASS'), rerun.stdout
