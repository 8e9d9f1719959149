"""Every installed parameter file is valid for its node, with each graph's overrides on top."""

from __future__ import annotations

import pytest

from myrmex_bringup.graph import HARDWARE_CHOICES, build_graph
from myrmex_bringup.launcher import load_parameters
from support.params import PARAM_TABLES, param_table


@pytest.mark.parametrize('hardware', HARDWARE_CHOICES)
def test_graph_parameters_pass_their_node_tables(hardware: str) -> None:
    for node in build_graph(hardware, foxglove=True):
        if not node.ros:
            continue
        table = param_table(node.name)
        values = load_parameters(node)
        values.pop('use_sim_time')
        unknown = sorted(set(values) - {s.name for s in table})
        assert not unknown, f'{node.name}: parameters its table does not declare: {unknown}'
        assert table.check({**table.defaults(), **values}) == [], node.name


@pytest.mark.parametrize('node_name', sorted(PARAM_TABLES))
def test_config_file_defaults_equal_the_table_defaults(node_name: str) -> None:
    nodes = {n.name: n for h in HARDWARE_CHOICES for n in build_graph(h, foxglove=True)}
    node = nodes[node_name]
    table = param_table(node_name)
    bare = type(node)(node.package, node.executable, node.name, node.config)
    values = load_parameters(bare)
    differing = {k: (v, table[k].default) for k, v in values.items()
                 if table[k].default != v}
    assert not differing, f'{node_name}: file value vs table default: {differing}'
