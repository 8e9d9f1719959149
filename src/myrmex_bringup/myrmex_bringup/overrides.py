"""The parameter table of every node of the graph, and the check of ``node:param:=value``.

Every override a user gives (``myrmex_launch``, the launch files' ``overrides``, the
``experiments`` options) is checked against the node's :class:`~myrmex_ros_util.params.ParamTable`
before any process starts: the parameter must exist, the value must have its type and lie in
its range or choices, and the node's values with it must pass the table's cross-field rules.
An override sets a start-up value, so read-only parameters (structural: geometry, ports,
rates, the scenario) take one as they take the parameter file's; read-only only refuses a
change while the node runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import difflib
import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from myrmex_bringup.graph import NodeLaunch

__all__ = ['NODE_PARAMETERS', 'PARAM_TABLES', 'check_node_values', 'check_overrides',
           'param_table']

#: Per node executable, where its ``ParamTable`` is (``module:attribute``, loaded when needed).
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

#: Parameters rclpy declares on every node itself.
NODE_PARAMETERS = ('use_sim_time',)


def param_table(executable: str) -> Any:
    """The ``ParamTable`` of the node executable ``executable``."""
    module, name = PARAM_TABLES[executable].split(':')
    return getattr(importlib.import_module(module), name)


def check_overrides(nodes: Sequence[NodeLaunch],
                    overrides: Mapping[str, Mapping[str, Any]]) -> None:
    """Refuse the first override that ``nodes`` (the built graph) cannot take.

    ``nodes`` carry the overrides in their parameters already: each node is checked with all
    the values the graph gives it (:func:`check_node_values`).

    Raises:
        ValueError: one line naming the override, the value and what the parameter takes.
    """
    by_name = {node.name: node for node in nodes}
    for node_name, values in overrides.items():
        node = by_name[node_name]
        if values and not node.ros:
            first = next(iter(values))
            msg = (f'{_text(node_name, first, values[first])} refused: {node_name} is not a '
                   'ROS node and takes no parameters')
            raise ValueError(msg)
        if values and node.executable in PARAM_TABLES:  # else not ours: its own checks apply
            check_node_values(node.executable, values, node.parameters, node_name)


def check_node_values(executable: str, values: Mapping[str, Any],
                      start: Mapping[str, Any] | None = None, node_name: str = '') -> None:
    """Refuse ``values`` (parameter -> value) that the node ``executable`` cannot take.

    Each must be a parameter of its table, of its type and in its range or choices; then
    the node's start-up values, its table's defaults (its parameter file holds the same,
    ``tests/bringup``) updated with ``start`` (default: ``values``), must pass the table's
    cross-field rules.

    Raises:
        ValueError: one line naming the override, the value and what the parameter takes.
    """
    node_name = node_name or executable
    table = param_table(executable)
    names = [spec.name for spec in table]
    for param, value in values.items():
        text = _text(node_name, param, value)
        if param in NODE_PARAMETERS:
            if not isinstance(value, bool):
                msg = f'{text} refused: {param} takes a bool, not {value!r}'
                raise ValueError(msg)
        elif param not in names:
            close = difflib.get_close_matches(param, names, n=1)
            hint = f' (did you mean {close[0]}?)' if close else ''
            msg = f'{text} refused: {node_name} has no parameter {param!r}{hint}'
            raise ValueError(msg)
        elif table[param].check(value):
            msg = f'{text} refused: {param} takes {table[param].allowed()}, not {value!r}'
            raise ValueError(msg)
    given = {k: v for k, v in (values if start is None else start).items()
             if k not in NODE_PARAMETERS}
    errors = table.check({**table.defaults(), **given})
    if errors:
        msg = f'{" ".join(_text(node_name, k, v) for k, v in values.items())} refused: {errors[0]}'
        raise ValueError(msg)


def _text(node: str, param: str, value: Any) -> str:
    """``node:param:=value`` as the user would write it (YAML value)."""
    import yaml

    raw = yaml.safe_dump(value, default_flow_style=True).strip()
    raw = raw.removesuffix('\n...').removesuffix('...').strip()
    return f'{node}:{param}:={raw}'
