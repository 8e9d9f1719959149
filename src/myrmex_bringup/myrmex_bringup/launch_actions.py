"""``launch_ros`` actions built from :func:`~myrmex_bringup.graph.build_graph`.

The ``*.launch.py`` files of the packages call :func:`generate_launch_description`, so
``ros2 launch`` on a ROS machine starts exactly the processes, parameters and remappings that
``myrmex_launch`` starts here. ``launch`` and ``launch_ros`` are imported only when called:
they exist on ROS machines, not in the PyPI environment.
"""

from __future__ import annotations

from typing import Any

from myrmex_bringup.env import DEFAULT_DOMAIN_ID, DISCOVERY_RANGE, find_executable
from myrmex_bringup.graph import (
    HARDWARE_CHOICES,
    STATE_PUBLISHERS,
    build_graph,
    parse_override,
)
from myrmex_bringup.launcher import load_parameters

__all__ = ['LAUNCH_ARGUMENTS', 'generate_launch_description', 'graph_actions']

LAUNCH_ARGUMENTS = (
    ('hardware', 'sim', 'sim, emulated, real or none: what stands in for the robot'),
    ('scenario', '', 'simulator scenario (empty: the sim default)'),
    ('namespace', '', 'namespace of every node'),
    ('control', 'true', 'start the control nodes'),
    ('overrides', '', 'space-separated node:param:=value overrides'),
    ('foxglove', 'false', 'start the Foxglove WebSocket server (loopback; myrmex_viz README)'),
    ('state_publisher', 'myrmex', 'myrmex or robot_state_publisher: who publishes tf from '
     'joint_states (robot_state_publisher needs a ROS install)'),
)


def graph_actions(values: dict[str, str]) -> list[Any]:
    """The ``Node`` / ``ExecuteProcess`` actions for resolved launch argument ``values``."""
    from launch.actions import ExecuteProcess
    from launch_ros.actions import Node

    overrides: dict[str, dict[str, Any]] = {}
    for text in values.get('overrides', '').split():
        node_name, param, value = parse_override(text)
        overrides.setdefault(node_name, {})[param] = value
    namespace = values.get('namespace', '').strip('/')
    graph = build_graph(values.get('hardware', 'sim'), namespace,
                        values.get('scenario') or None, overrides=overrides,
                        control=values.get('control', 'true').lower() in ('true', '1', 'yes'),
                        foxglove=values.get('foxglove', 'false').lower() in ('true', '1', 'yes'),
                        state_publisher=values.get('state_publisher', 'myrmex'))
    actions: list[Any] = []
    for node in graph:
        if node.ros:
            actions.append(Node(
                package=node.package, executable=node.executable, name=node.name,
                namespace=namespace or None, parameters=[load_parameters(node)],
                remappings=list(node.remappings.items()), output='screen'))
        else:
            actions.append(ExecuteProcess(
                cmd=[str(find_executable(node.package, node.executable)), *node.arguments],
                name=node.name, output='screen'))
    return actions


def generate_launch_description(**defaults: str) -> Any:
    """A ``LaunchDescription`` with the graph's arguments; ``defaults`` override theirs."""
    from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
    from launch.substitutions import EnvironmentVariable, LaunchConfiguration

    from launch import LaunchDescription  # type: ignore[attr-defined]

    arguments = []
    for name, default, description in LAUNCH_ARGUMENTS:
        kwargs: dict[str, Any] = {'default_value': defaults.get(name, default),
                                  'description': description}
        if name == 'hardware':
            kwargs['choices'] = list(HARDWARE_CHOICES)
        if name == 'state_publisher':
            kwargs['choices'] = list(STATE_PUBLISHERS)
        arguments.append(DeclareLaunchArgument(name, **kwargs))

    # As myrmex_launch does: discovery on this machine and a domain, unless the user chose.
    environment = [
        SetEnvironmentVariable(name, EnvironmentVariable(name, default_value=default))
        for name, default in (('ROS_AUTOMATIC_DISCOVERY_RANGE', DISCOVERY_RANGE),
                              ('ROS_DOMAIN_ID', str(DEFAULT_DOMAIN_ID)))]

    def _resolve(context: Any) -> list[Any]:
        values = {name: LaunchConfiguration(name).perform(context)
                  for name, _, _ in LAUNCH_ARGUMENTS}
        return graph_actions(values)

    return LaunchDescription([*arguments, *environment, OpaqueFunction(function=_resolve)])
