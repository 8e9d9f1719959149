"""Runtime parameters that a node accepts live are applied; the others are read-only.

Issue 16 found ``command_timeout`` and ``reject_margin`` accepting a live set, reporting
success and keeping the old value, and the documented ``echo: off`` read by YAML as a
boolean so that the bridge refused to start.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
import yaml

from myrmex_hw.nodes.servo_bridge_node import PARAMS, ServoBridgeNode

pytestmark = pytest.mark.integration


def test_servo_bridge_applies_its_live_parameters(rclpy_context):
    node = rclpy_context.add(ServoBridgeNode(context=rclpy_context.context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('protocol', value='mock'),
        Parameter('port', value='none')]))
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.set_parameters([Parameter('command_timeout', value=1.5)])[0].successful
    assert node.set_parameters([Parameter('reject_margin', value=0.05)])[0].successful
    assert node.gate is not None
    assert node.gate.command_timeout == 1.5 and node.gate.reject_margin == 0.05
    decision = node.gate.submit(0.0, ['leg1_thigh'], [node.gate.limits['leg1_thigh'][1] + 0.1])
    assert not decision.accepted  # 0.1 rad past the limit: beyond the new margin
    refused = node.set_parameters([Parameter('port', value='/dev/ttyUSB9')])[0]
    assert not refused.successful  # structural: read-only


def test_every_live_parameter_of_the_hardware_nodes_is_read_at_use():
    """The parameters not marked read_only are the ones the nodes read when they act."""
    from myrmex_hw.nodes.imu_driver_node import PARAMS as IMU_PARAMS

    live = {s.name for s in PARAMS if not s.read_only}
    assert live == {'command_timeout', 'watchdog_action', 'reject_margin'}
    assert {s.name for s in IMU_PARAMS if not s.read_only} == {'silence_timeout'}


def test_echo_values_survive_yaml():
    """Every documented ``echo`` value reads back from YAML as the string it is."""
    for value in PARAMS['echo'].choices or ():
        assert yaml.safe_load(f'echo: {value}')['echo'] == value
    readme = (Path(__file__).resolve().parents[2] / 'src/myrmex_hw/README.md').read_text()
    assert '`echo: off`' not in readme
