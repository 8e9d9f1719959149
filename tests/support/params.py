"""The parameter table of every node of the graph, by node (and executable) name."""

from __future__ import annotations

import importlib
from typing import Any

PARAM_TABLES = {
    'sim': 'myrmex_sim.params:SIM_PARAMS',
    'imu_fusion': 'myrmex_control.fusion_params:TABLE',
    'gait_planner': 'myrmex_control.gait_params:TABLE',
    'posture_controller': 'myrmex_control.posture_params:TABLE',
    'description_publisher': 'myrmex_description.nodes.description_publisher:PARAMS',
    'state_publisher': 'myrmex_description.nodes.state_publisher:PARAMS',
    'leg_odometry': 'myrmex_control.nodes.odometry_node:PARAMS',
    'foxglove_server': 'myrmex_viz.nodes.foxglove_server:PARAMS',
    'servo_bridge': 'myrmex_hw.nodes.servo_bridge_node:PARAMS',
    'imu_driver': 'myrmex_hw.nodes.imu_driver_node:PARAMS',
}


def param_table(node_name: str) -> Any:
    """The ``ParamTable`` of the node ``node_name``."""
    module, name = PARAM_TABLES[node_name].split(':')
    return getattr(importlib.import_module(module), name)
