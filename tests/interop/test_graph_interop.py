"""Everything the graph offers is reachable from a stock rclpy process (``stock_client.py``).

Two robots, ``/robot1`` and ``/robot2``, in one domain: each runs ``description_publisher``
and ``imu_fusion``, with a bag replay standing in for the IMU board. The stock client reads
each robot's latched URDF, echoes its ``imu/data``, and lists, describes, reads and sets
parameters through the standard parameter services.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys
from typing import Any

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, MagneticField

from myrmex_bag.qos import reliable_profile
from myrmex_bag.writer import BagWriter
from myrmex_bringup.graph import NodeLaunch
from support.stock import imported_modules

pytestmark = pytest.mark.integration

CLIENT = Path(__file__).with_name('stock_client.py')
#: Besides the standard library.
STOCK_MODULES = {'rclpy', 'rcl_interfaces', 'std_msgs', 'sensor_msgs', 'geometry_msgs'}


def imu_bag(path: Path, seconds: float = 150.0, rate: float = 50.0,
            t0: int = 1_750_000_000_000_000_000) -> Path:
    """A stationary, level IMU at ``rate`` Hz, long enough to outlast the test (no loop:
    imu_fusion rightly refuses stamps that go back in time)."""
    with BagWriter(path) as writer:
        writer.add_topic('/imu/data_raw', 'sensor_msgs/msg/Imu', [reliable_profile()])
        writer.add_topic('/imu/mag', 'sensor_msgs/msg/MagneticField', [reliable_profile()])
        for i in range(int(seconds * rate)):
            t = t0 + int(i * 1e9 / rate)
            raw = Imu()
            raw.header.frame_id = 'imu_link'
            raw.header.stamp.sec, raw.header.stamp.nanosec = divmod(t, 1_000_000_000)
            raw.orientation_covariance[0] = -1.0
            raw.linear_acceleration.z = 9.81
            mag = MagneticField()
            mag.header = raw.header
            mag.magnetic_field.x, mag.magnetic_field.z = 2.2e-5, -4.0e-5
            writer.write('/imu/data_raw', bytes(serialize_message(raw)), t)
            writer.write('/imu/mag', bytes(serialize_message(mag)), t + 1000)
    return path


def robot(bag: Path, remap_description: str = '') -> list[NodeLaunch]:
    remaps = {'robot_description': remap_description} if remap_description else {}
    return [
        NodeLaunch('myrmex_description', 'description_publisher', 'description_publisher',
                   remappings=remaps),
        NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',)),
        NodeLaunch('myrmex_bag', 'myrmex_bag', 'bag_player',
                   arguments=('play', str(bag), '--remap', '/imu/data_raw:=imu/data_raw',
                              '/imu/mag:=imu/mag', '--wait-for-subscribers', '60')),
    ]


def run_client(domain: int, *namespaces: str) -> dict[str, Any]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.pop('PYTHONPATH', None)  # nothing of ours on the path
    proc = subprocess.run([sys.executable, str(CLIENT), *namespaces], env=env,
                          capture_output=True, text=True, timeout=240, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_the_client_uses_only_stock_packages() -> None:
    modules = imported_modules(CLIENT) - set(sys.stdlib_module_names)
    assert modules <= STOCK_MODULES, modules - STOCK_MODULES


def test_two_robots_in_one_domain_from_a_stock_client(
        launch_nodes: Any, rclpy_context: Any, tmp_path: Path) -> None:
    bag = imu_bag(tmp_path / 'imu')
    first = launch_nodes(robot(bag), '/robot1', wait_topics=['imu/data', 'robot_description'])
    second = launch_nodes(robot(bag, remap_description='urdf'), '/robot2',
                          wait_topics=['imu/data', 'urdf'])
    report = run_client(rclpy_context.domain_id, '/robot1', '/robot2')
    first.check()
    second.check()

    for ns in ('/robot1', '/robot2'):
        for name in ('description_publisher', 'imu_fusion', 'bag_player'):
            assert f'{ns}/{name}' in report['nodes']
    published = report['published_topics']
    assert '/robot2/urdf' in published and '/robot2/robot_description' not in published
    assert {'/robot1/imu/data', '/robot2/imu/data', '/robot1/robot_description'} <= set(published)

    r1 = report['/robot1']
    assert r1['urdf_is_robot'] and r1['urdf_revolute'] == 18
    assert 'urdf_bytes' not in report['/robot2']  # its description went to /robot2/urdf
    for ns in ('/robot1', '/robot2'):
        r = report[ns]
        assert 'imu' in r, (report, first.log, second.log)
        imu = r['imu']
        assert imu['frame_id'] == 'imu_link' and imu['cov0'] >= 0.0
        norm = math.sqrt(imu['w'] ** 2 + imu['x'] ** 2 + imu['y'] ** 2 + imu['z'] ** 2)
        assert norm == pytest.approx(1.0, abs=1e-6)
        assert {'kp', 'ki', 'use_mag', 'diagnostics_period', 'use_sim_time'} <= set(
            r['param_names'])
        assert r['kp_range'] == [0.0, 20.0] and r['kp_description']
        assert r['period_read_only'] is True
        assert r['set']['valid'] == {'successful': True, 'reason': ''}
        assert r['set']['out_of_range']['successful'] is False
        assert 'kp' in r['set']['out_of_range']['reason']
        assert r['set']['read_only']['successful'] is False
        assert 'read-only' in r['set']['read_only']['reason'] or 'read only' in r['set'][
            'read_only']['reason']
        assert r['kp_after'] == 2.5


def test_robot2_sees_its_description_under_the_remapped_name(
        launch_nodes: Any, rclpy_context: Any) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    launch_nodes([NodeLaunch('myrmex_description', 'description_publisher',
                             'description_publisher',
                             remappings={'robot_description': 'urdf'})], '/robot2',
                 wait_topics=['urdf'])
    node = rclpy_context.node('late_joiner')
    got: list[str] = []
    node.create_subscription(String, '/robot2/urdf', lambda m: got.append(m.data),
                             QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert rclpy_context.spin_until(lambda: bool(got), 30.0)
    assert got[0].count('<joint ') >= 18


def test_description_publisher_refuses_a_missing_urdf(ros_domain: int) -> None:
    from myrmex_bringup.launcher import find_executable

    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    exe = find_executable('myrmex_description', 'description_publisher', env)
    proc = subprocess.run([str(exe), '--ros-args', '-p', 'urdf_path:=/nonexistent/robot.urdf'],
                          env=env, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 1
    assert 'urdf_path: no file /nonexistent/robot.urdf' in proc.stderr + proc.stdout


def test_a_sim_time_bag_drives_imu_fusion_on_its_clock(launch_nodes: Any, rclpy_context: Any,
                                                      tmp_path: Path) -> None:
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu as ImuMsg

    t0 = 100_000_000_000  # a recording made on sim time: stamps from 100 s
    bag = imu_bag(tmp_path / 'simtime', seconds=60.0, t0=t0)
    launch_nodes([
        NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',),
                   parameters={'use_sim_time': True}),
        NodeLaunch('myrmex_bag', 'myrmex_bag', 'bag_player',
                   arguments=('play', str(bag), '--clock', '100', '--wait-for-subscribers',
                              '60')),
    ], wait_topics=['/imu/data', '/clock'])
    from rosgraph_msgs.msg import Clock

    node = rclpy_context.node('simtime_listener')
    got: list[Any] = []
    clock: list[Any] = []
    node.create_subscription(ImuMsg, '/imu/data', got.append, qos_profile_sensor_data)
    node.create_subscription(Clock, '/clock', clock.append, 10)
    assert rclpy_context.spin_until(lambda: len(got) >= 20 and len(clock) >= 20, 60.0)
    assert all(100 <= c.clock.sec <= 160 for c in clock)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in got]
    assert all(100.0 <= s <= 160.0 for s in stamps), stamps[:5]
    assert stamps == sorted(stamps)
