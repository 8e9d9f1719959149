"""Every installed parameter file is valid for its node, with each graph's overrides on top."""

from __future__ import annotations

import importlib

import pytest

from myrmex_bringup.graph import HARDWARE_CHOICES, build_graph
from myrmex_bringup.launcher import load_parameters

TABLES = {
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


def _table(node_name: str):
    module, name = TABLES[node_name].split(':')
    return getattr(importlib.import_module(module), name)


@pytest.mark.parametrize('hardware', HARDWARE_CHOICES)
def test_graph_parameters_pass_their_node_tables(hardware: str) -> None:
    for node in build_graph(hardware, foxglove=True):
        if not node.ros:
            continue
        table = _table(node.name)
        values = load_parameters(node)
        values.pop('use_sim_time')
        unknown = sorted(set(values) - {s.name for s in table})
        assert not unknown, f'{node.name}: parameters its table does not declare: {unknown}'
        assert table.check({**table.defaults(), **values}) == [], node.name


@pytest.mark.parametrize('node_name', sorted(TABLES))
def test_config_file_defaults_equal_the_table_defaults(node_name: str) -> None:
    nodes = {n.name: n for h in HARDWARE_CHOICES for n in build_graph(h, foxglove=True)}
    node = nodes[node_name]
    table = _table(node_name)
    bare = type(node)(node.package, node.executable, node.name, node.config)
    values = load_parameters(bare)
    differing = {k: (v, table[k].default) for k, v in values.items()
                 if table[k].default != v}
    assert not differing, f'{node_name}: file value vs table default: {differing}'
