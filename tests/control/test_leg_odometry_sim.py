"""Leg odometry in the simulated graph against the simulator's ground truth, and the bag
of the run: every topic, /tf and /tf_static included, decodes with rosbags and with
mcap-ros2-support.

The experiments' graph (sim in lockstep, imu_fusion, gait_planner, posture_controller,
description_publisher, state_publisher, leg_odometry, the bag recorder) stands for
``SETTLE`` s and walks 0.5 m at 0.06 m/s; ``odom`` is compared with ``sim/ground_truth``
expressed in the start pose. The odometry learns its yaw-rate bias while the robot stands:
under load the node's subscriptions matched up to 1.4 s of sim time after the simulator's,
so the robot stands 3 s (with 1 s, one flat run learnt nothing: 3.5°/m).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from myrmex_bringup.experiments.execute import SIM_LOCKSTEP
from myrmex_bringup.experiments.nodes.runner import graph_for, run_graph
from myrmex_bringup.experiments.spec import Setpoint, walk
from myrmex_kinematics.frames import rot_z

pytestmark = [pytest.mark.integration, pytest.mark.slow]
SETTLE = 3.0
# The terrain case walks its 0.5 m on the patch itself, not on the flat run-up before it.
ON_PATCH = {'terrain_start': 0.0}
DISTANCE = 0.5


def schedule(t: float) -> Setpoint:
    return walk()(t - SETTLE) if t >= SETTLE else Setpoint(cmd_vel=(0.0, 0.0, 0.0))


def yaw(q: Any) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def read_poses(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(stamps ns, positions (N, 3), yaws (N,)) of a nav_msgs/Odometry topic, via rosbags."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    stamps, positions, yaws = [], [], []
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        for connection, _, raw in reader.messages(connections=connections):
            msg = store.deserialize_cdr(raw, connection.msgtype)
            p = msg.pose.pose.position
            stamps.append(stamp_ns(msg.header))
            positions.append([p.x, p.y, p.z])
            yaws.append(yaw(msg.pose.pose.orientation))
    return np.array(stamps), np.array(positions), np.unwrap(np.array(yaws))


def drift(bag: Path, since: float = SETTLE - 0.5) -> dict[str, float]:
    """Final and worst horizontal odometry error over the distance walked, heading error,
    both counted from the first sample stamped at or after ``since`` (s): the robot standing,
    settled. The simulator drops it onto the ground at start (45 mm onto terrain A, where
    the odometry then lost 7 mm in 0.3 s before a step was taken)."""
    t_od, p_od, y_od = read_poses(bag, '/odom')
    t_gt, p_gt, y_gt = read_poses(bag, '/sim/ground_truth')
    assert len(t_od) > 100, f'{len(t_od)} odom messages'
    k = np.searchsorted(t_gt, t_od).clip(0, len(t_gt) - 1)  # ground truth at odom stamps
    exact = t_gt[k] == t_od
    assert exact.mean() > 0.95, 'odom and ground truth stamps do not line up'
    k, t_od, p_od, y_od = k[exact], t_od[exact], p_od[exact], y_od[exact]
    after = t_od >= since * 1e9
    k, p_od, y_od = k[after], p_od[after], y_od[after]
    R0 = rot_z(-y_gt[k[0]])
    truth = (R0 @ (p_gt[k] - p_gt[k[0]]).T).T
    odom = (rot_z(-y_od[0]) @ (p_od - p_od[0]).T).T
    error = np.hypot(*(odom[:, :2] - truth[:, :2]).T)
    walked = float(np.sum(np.hypot(*np.diff(truth[:, :2], axis=0).T)))
    heading = np.degrees((y_od - y_od[0]) - (y_gt[k] - y_gt[k[0]]))
    return {'distance_m': walked, 'final_pct': 100 * error[-1] / walked,
            'worst_pct': 100 * error.max() / walked,
            'heading_deg_per_m': abs(heading[-1]) / walked,
            'z_error_m': float(abs(odom[-1, 2] - truth[-1, 2]))}


def run_walk(tmp_path: Path, domain: int, scenario: str) -> Path:
    bag = tmp_path / 'bag'
    sim = {**SIM_LOCKSTEP, 'lockstep_period': 0.075, **(ON_PATCH if scenario != 'flat' else {})}
    nodes = graph_for(scenario, sim, {'posture_controller': {'period': 0.075}}, True, '', bag)
    run_graph(nodes, schedule, SETTLE + DISTANCE / 0.06, domain_id=domain, wall_timeout=900.0)
    return bag


def check_every_topic_decodes(bag: Path) -> set[str]:
    """Decode every message of the bag with rosbags and with mcap-ros2-support."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            store.deserialize_cdr(raw, connection.msgtype)
    mcap_counts: dict[str, int] = {}
    for path in sorted(bag.glob('*.mcap')):
        with path.open('rb') as f:
            for _, channel, _, _ in make_reader(
                    f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                mcap_counts[channel.topic] = mcap_counts.get(channel.topic, 0) + 1
    assert mcap_counts == counts
    return set(counts)


def test_odometry_drift_on_flat_ground_and_the_bag_decodes(
        tmp_path: Path, ros_domain: int, record_property: Any) -> None:
    bag = run_walk(tmp_path, ros_domain, 'flat')
    numbers = drift(bag)
    record_property('odometry_flat', numbers)
    assert numbers['distance_m'] > 0.4
    # The targets: 3 % of the distance walked (at every sample), 2 deg per metre.
    assert numbers['worst_pct'] <= 3.0
    assert numbers['heading_deg_per_m'] <= 2.0
    topics = check_every_topic_decodes(bag)
    assert {'/tf', '/tf_static', '/robot_description', '/odom'} <= topics


@pytest.mark.xfail(
    strict=False,
    reason='issue 19 terrain-A target met in 8 of 10 graph runs: 0.5, 1.3, 2.0, 2.5, 2.5, '
           '3.2, 4.9, 6.7, 8.6 and 15.9 % of the distance (median 2.9 %); in the worst the '
           'robot slid 2.3 cm back off a block with every foot slipping, which leg odometry '
           'cannot see (docs/decisions.md)')
def test_odometry_drift_on_terrain_a(tmp_path: Path, ros_domain: int,
                                    record_property: Any) -> None:
    numbers = drift(run_walk(tmp_path, ros_domain, 'table2_A'))
    record_property('odometry_terrain_a', numbers)
    assert numbers['distance_m'] > 0.2
    # The targets: 8 % of the distance walked, 2 deg per metre.
    assert numbers['final_pct'] <= 8.0
    assert numbers['heading_deg_per_m'] <= 2.0
