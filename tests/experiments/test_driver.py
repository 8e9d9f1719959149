"""The experiment driver holds its schedule's start until the graph can act on it (real rclpy)."""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Twist
import pytest
from rclpy.node import Node

from myrmex_bringup.experiments.nodes.driver import ExperimentDriver
from myrmex_bringup.experiments.spec import Setpoint, still, walk

pytestmark = pytest.mark.integration


def test_schedule_waits_for_subscribers_ground_truth_and_joint_commands(rclpy_context: Any):
    driver = rclpy_context.add(ExperimentDriver(walk(), context=rclpy_context.context))
    sp = Setpoint(cmd_vel=(0.06, 0.0, 0.0))
    assert driver.waiting_for(sp) == ['cmd_vel', 'gt', 'cmd']
    # The planner-less schedules need subscribers of the planner's topics instead.
    assert driver.waiting_for(still()(0.0)) == ['gait/swing_targets', 'gait/body_twist', 'gt',
                                                'cmd']

    planner = rclpy_context.add(Node('fake_planner', context=rclpy_context.context))
    planner.create_subscription(Twist, 'cmd_vel', lambda _msg: None, 10)
    assert rclpy_context.spin_until(lambda: driver.waiting_for(sp) == ['gt', 'cmd'])
    driver.rec.add('gt', 1.0, [0.0] * 7)
    driver.rec.add('cmd', 1.0, [0.0] * 18)
    assert driver.waiting_for(sp) == []
    assert driver.t0 is None and driver.elapsed() == 0.0
