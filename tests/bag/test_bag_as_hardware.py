"""The "bag as the hardware" recipe of the myrmex_bag README, run as written.

A bag of the simulated robot (``myrmex_launch --hardware sim --no-control --record``) is
played in place of the simulator: its own ``/clock`` with ``/joint_states``,
``/imu/data_raw`` and ``/imu/mag``, into ``myrmex_launch --hardware none`` with
``use_sim_time`` on the three control nodes. The controller must then tick on fresh inputs:
``imu/data`` and ``joint_commands`` stamped in the bag's sim time, and its diagnostics
with every input fresh. The replay runs at half rate: what it checks is the clock and the
stamps, not how fast this loaded machine delivers a replayed sample.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState

from myrmex_bag.decode import decoder
from myrmex_bag.reader import BagReader
from myrmex_bringup.env import find_executable, node_env
from support.bags import decode_every_message

pytestmark = pytest.mark.integration

REPLAYED = ('/clock', '/joint_states', '/imu/data_raw', '/imu/mag')
SIM_TIME = ('imu_fusion:use_sim_time:=true', 'gait_planner:use_sim_time:=true',
            'posture_controller:use_sim_time:=true')


def test_a_sim_bag_drives_the_control_nodes_as_the_readme_says(
        tmp_path: Path, ros_domain: int, rclpy_context: Any) -> None:
    env = node_env(ros_domain)
    launch = str(find_executable('myrmex_bringup', 'myrmex_launch', env))
    bag_exe = str(find_executable('myrmex_bag', 'myrmex_bag', env))
    bag = tmp_path / 'sim_bag'
    recorded = subprocess.run([launch, '--hardware', 'sim', '--no-control', '--duration', '12',
                               '--record', str(bag)], env=env, capture_output=True,
                              text=True, timeout=180, check=False)
    assert recorded.returncode == 0, recorded.stdout + recorded.stderr
    reader = BagReader(bag)
    assert set(REPLAYED) <= set(reader.topics)
    # Every topic of a --record bag decodes with both independent readers.
    by_rosbags, by_mcap = decode_every_message(bag)
    assert by_rosbags == by_mcap and by_rosbags['/sim/foot_contacts'] > 0, by_rosbags
    clock = [m for m in reader.messages(['/clock'])]
    assert len(clock) > 100

    node = rclpy_context.node('bag_as_hardware_probe')
    got: dict[str, list[float]] = {'imu/data': [], 'joint_commands': []}
    stale: list[str] = []

    def stamp(msg: Any) -> float:
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    node.create_subscription(Imu, '/imu/data', lambda m: got['imu/data'].append(stamp(m)),
                             qos_profile_sensor_data)
    node.create_subscription(JointState, '/joint_commands',
                             lambda m: got['joint_commands'].append(stamp(m)), 10)

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == 'posture_controller':
                stale.extend(kv.value for kv in status.values if kv.key == 'stale_inputs')

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    log = (tmp_path / 'control.log').open('w')
    control = subprocess.Popen([launch, '--hardware', 'none', *SIM_TIME], env=env,
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert rclpy_context.spin_until(
            lambda: node.count_subscribers('/clock') >= 3
            and node.count_subscribers('/imu/data_raw') >= 1
            and node.count_subscribers('/joint_states') >= 2, 60.0), \
            (tmp_path / 'control.log').read_text()
        player = subprocess.Popen([bag_exe, 'play', str(bag), '--rate', '0.5',
                                   '--topics', *REPLAYED],
                                  env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        assert rclpy_context.spin_until(lambda: player.poll() is not None, 180.0)
        assert player.returncode == 0, player.stdout.read() if player.stdout else ''
        rclpy_context.spin_for(0.5)
    finally:
        os.killpg(control.pid, signal.SIGINT)
        control.wait(timeout=30)
        log.close()
    text = (tmp_path / 'control.log').read_text()
    decode = decoder('rosgraph_msgs/msg/Clock')
    sim = [decode(m.data).clock for m in clock]
    sim_start = sim[0].sec + sim[0].nanosec * 1e-9
    sim_end = sim[-1].sec + sim[-1].nanosec * 1e-9
    assert sim_end - sim_start > 3.0
    for topic, stamps in got.items():
        assert len(stamps) > 20, (topic, len(stamps), text)
        assert all(sim_start - 0.5 <= s <= sim_end + 0.5 for s in stamps), (topic, stamps[:5])
    # Ticks with every input fresh (the README's earlier recipe, on the wall clock, had
    # none: every sim-time stamp was hours old). Under this machine's load a replayed IMU
    # sample can still arrive later than imu_timeout, so not every tick is fresh.
    assert '' in stale, (stale, text[-3000:])
