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
    truth: dict[int, float] = {}
    est: list[tuple[float, float]] = []

    def yaw(o: Any) -> float:
        return float(quat_to_euler(np.array([o.x, o.y, o.z, o.w]))[2])

    probe.create_subscription(Odometry, 'sim/ground_truth', lambda m: truth.__setitem__(
        round(_stamp(m.header) * 1000), yaw(m.pose.pose.orientation)), deep)
    probe.create_subscription(Imu, 'imu/data', lambda m: est.append(
        (_stamp(m.header), yaw(m.orientation))), deep)
    assert rclpy_context.spin_until(lambda: bool(est) and est[-1][0] > 6.0, timeout=120.0)
    errors = [math.degrees(math.remainder(y - truth[round(t * 1000)], math.tau))
              for t, y in est if t > 1.0 and round(t * 1000) in truth]
    assert len(errors) > 50
    median = float(np.median(np.abs(errors)))
    assert median < HEADING_BOUND_DEG, f'heading error median {median:.1f} deg'
