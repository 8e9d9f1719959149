"""``imu/data``'s heading in the default graph agrees with the simulator's truth.

The simulated world's magnetic field and ``imu_fusion``'s default ``declination`` must
describe the same world: with the field 21.5° west of the world's north and the fusion
assuming 0, ``imu/data`` was 16-21° off the truth in the graph ``myrmex_launch`` starts.
Real parts: the default graph (sim, imu_fusion, gait_planner, posture_controller as
processes, their default parameters); the probe compares yaw sample by sample.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from myrmex_bringup.graph import build_graph
from myrmex_control import fusion_params
from myrmex_kinematics.quaternion import quat_to_euler
from myrmex_sim.params import SIM_PARAMS

pytestmark = pytest.mark.integration

#: The sim's hard-iron offsets (1 µT sigma per axis against a 17.7 µT horizontal field)
#: leave a few degrees; a declination mismatch shows 20°.
HEADING_BOUND_DEG = 8.0


def test_the_sims_field_has_the_declination_the_fusion_assumes() -> None:
    east, north, _ = SIM_PARAMS.validated({})['mag_field']
    assert math.atan2(east, north) == pytest.approx(
        fusion_params.TABLE.validated({})['declination'], abs=1e-9)


def _stamp(header: Any) -> float:
    return float(header.stamp.sec + 1e-9 * header.stamp.nanosec)


def test_heading_of_imu_data_in_the_default_graph(launch_nodes: Any, rclpy_context: Any) -> None:
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    nodes = [n for n in build_graph('sim') if n.name != 'description_publisher']
    launch_nodes(nodes, wait_topics=['imu/data', 'sim/ground_truth'], timeout=60.0)
    probe = rclpy_context.node('heading_probe')
    deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
    truth: list[tuple[float, float]] = []
    est: list[tuple[float, float]] = []

    def yaw(o: Any) -> float:
        return float(quat_to_euler(np.array([o.x, o.y, o.z, o.w]))[2])

    probe.create_subscription(Odometry, 'sim/ground_truth', lambda m: truth.append(
        (_stamp(m.header), yaw(m.pose.pose.orientation))), deep)
    probe.create_subscription(Imu, 'imu/data', lambda m: est.append(
        (_stamp(m.header), yaw(m.orientation))), deep)
    def matched() -> list[float]:
        """Heading error (deg) of each imu/data sample after 1 s with a truth sample <= 11 ms
        away (both 100 Hz; under load either stream can arrive seconds behind the other)."""
        if not truth:
            return []
        t_true = np.array([t for t, _ in truth])
        order = np.argsort(t_true)
        t_true, y_true = t_true[order], np.array([y for _, y in truth])[order]
        out = []
        for t, y in list(est):
            k = int(np.clip(np.searchsorted(t_true, t), 1, len(t_true) - 1))
            k = k if abs(t_true[k] - t) < abs(t_true[k - 1] - t) else k - 1
            if t > 1.0 and abs(t_true[k] - t) <= 0.011:
                out.append(math.degrees(math.remainder(y - y_true[k], math.tau)))
        return out

    done = rclpy_context.spin_until(lambda: len(matched()) >= 100, timeout=180.0)
    errors = matched()
    summary = (f'{len(errors)} samples matched of {len(est)} imu/data, {len(truth)} truth; '
               f'|heading error| median {np.median(np.abs(errors)) if errors else math.nan:.1f}'
               f' deg, max {np.max(np.abs(errors)) if errors else math.nan:.1f} deg')
    assert done, summary
    assert float(np.median(np.abs(errors))) < HEADING_BOUND_DEG, summary
