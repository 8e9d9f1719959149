"""``launch_ros`` actions built from :func:`~myrmex_bringup.graph.build_graph`.

The ``*.launch.py`` files of the packages call :func:`generate_launch_description`, so
``ros2 launch`` on a ROS machine starts exactly the processes, parameters and remappings that
``myrmex_launch`` starts here, and behaves as it does:

* a process that exits while the graph runs shuts the whole launch down, naming it and its
  exit code, and ``ros2 launch`` exits 1 (``OnProcessExit``);
* a process with a ``ready_path`` (the emulators) holds back everything after it until it
  says it is ready (it prints its link once the link exists: ``OnProcessIO``), so the
  drivers never open a port that is not there yet.

``launch`` and ``launch_ros`` are imported only when called: they exist on ROS machines, not
in the PyPI environment.
"""

from __future__ import annotations

import os
from typing import Any

from myrmex_bringup.env import DEFAULT_DOMAIN_ID, DISCOVERY_RANGE, find_executable
from myrmex_bringup.graph import (
    HARDWARE_CHOICES,
    STATE_PUBLISHERS,
    NodeLaunch,
    build_graph,
    parse_override,
    scenario_names,
)
from myrmex_bringup.launcher import NodeDiedError, load_parameters

__all__ = ['LAUNCH_ARGUMENTS', 'generate_launch_description', 'graph_actions']

LAUNCH_ARGUMENTS = (
    ('hardware', 'sim', 'sim, emulated, real or none: what stands in for the robot'),
    ('scenario', '', 'simulator scenario (empty: the sim default, flat)'),
    ('namespace', '', 'namespace of every node'),
    ('control', 'true', 'start the control nodes'),
    ('overrides', '', 'space-separated node:param:=value overrides'),
    ('foxglove', 'false', 'start the Foxglove WebSocket server (loopback; myrmex_viz README)'),
    ('state_publisher', 'myrmex', 'myrmex or robot_state_publisher: who publishes tf from '
     'joint_states (robot_state_publisher needs a ROS install)'),
)


def _process_action(node: NodeLaunch, namespace: str) -> Any:
    from launch.actions import ExecuteProcess
    from launch_ros.actions import Node

    if node.ros:
        return Node(package=node.package, executable=node.executable, name=node.name,
                    namespace=namespace or None, parameters=[load_parameters(node)],
                    remappings=list(node.remappings.items()), output='screen')
    return ExecuteProcess(
        cmd=[str(find_executable(node.package, node.executable)), *node.arguments],
        name=node.name, output='screen')


def _shutdown_on_exit(action: Any, name: str) -> Any:
    """Shut the launch down, naming ``name``, when its process exits while the graph runs.

    The handler raises: ``launch`` logs the error, shuts everything down with it as the
    reason and exits 1, as ``myrmex_launch`` does (a ``Shutdown`` event would exit 0).
    """
    from launch.actions import RegisterEventHandler
    from launch.event_handlers import OnProcessExit

    def on_exit(event: Any, context: Any) -> None:
        if not context.is_shutdown:
            raise NodeDiedError(name, event.returncode)

    return RegisterEventHandler(OnProcessExit(target_action=action, on_exit=on_exit))


def _after_ready(action: Any, ready_path: str, then: list[Any]) -> Any:
    """Start ``then`` once ``action``'s process has printed and ``ready_path`` exists."""
    from launch.actions import RegisterEventHandler
    from launch.event_handlers import OnProcessIO

    started: list[bool] = []

    def on_stdout(event: Any) -> list[Any] | None:
        if started or not os.path.exists(ready_path):
            return None
        started.append(True)
        return then

    return RegisterEventHandler(OnProcessIO(target_action=action, on_stdout=on_stdout))


def _start_in_order(nodes: list[NodeLaunch], namespace: str) -> list[Any]:
    actions: list[Any] = []
    for index, node in enumerate(nodes):
        action = _process_action(node, namespace)
        actions += [_shutdown_on_exit(action, node.name), action]
        if node.ready_path is not None:
            rest = _start_in_order(nodes[index + 1:], namespace)
            if rest:
                actions.append(_after_ready(action, node.ready_path, rest))
            break
    return actions


def graph_actions(values: dict[str, str]) -> list[Any]:
    """The actions for resolved launch argument ``values``: processes, in order, watched.

    ``values`` may hold ``ROS_DOMAIN_ID`` (the environment the launch runs in), which names
    the emulated links' folder as it does for ``myrmex_launch``.

    Raises:
        ValueError: a bad hardware, scenario or override, before anything starts.
    """
    overrides: dict[str, dict[str, Any]] = {}
    for text in values.get('overrides', '').split():
        node_name, param, value = parse_override(text)
        overrides.setdefault(node_name, {})[param] = value
    namespace = values.get('namespace', '').strip('/')
    domain = values.get('ROS_DOMAIN_ID') or None
    graph = build_graph(values.get('hardware', 'sim'), namespace,
                        values.get('scenario') or None, overrides=overrides,
                        control=values.get('control', 'true').lower() in ('true', '1', 'yes'),
                        foxglove=values.get('foxglove', 'false').lower() in ('true', '1', 'yes'),
                        state_publisher=values.get('state_publisher', 'myrmex'),
                        domain_id=int(domain) if domain is not None else None)
    return _start_in_order(graph, namespace)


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
        elif name == 'state_publisher':
            kwargs['choices'] = list(STATE_PUBLISHERS)
        elif name == 'scenario':
            # Listed, not 'choices': the graph's own check names an experiment given here.
            kwargs['description'] = (f'{description}, one of {", ".join(scenario_names())}; '
                                     "the experiments run with 'experiments NAME'")
        arguments.append(DeclareLaunchArgument(name, **kwargs))

    # As myrmex_launch does: discovery on this machine and a domain, unless the user chose.
    environment = [
        SetEnvironmentVariable(name, EnvironmentVariable(name, default_value=default))
        for name, default in (('ROS_AUTOMATIC_DISCOVERY_RANGE', DISCOVERY_RANGE),
                              ('ROS_DOMAIN_ID', str(DEFAULT_DOMAIN_ID)))]

    def _resolve(context: Any) -> list[Any]:
        values = {name: LaunchConfiguration(name).perform(context)
                  for name, _, _ in LAUNCH_ARGUMENTS}
        values['ROS_DOMAIN_ID'] = EnvironmentVariable(
            'ROS_DOMAIN_ID', default_value=str(DEFAULT_DOMAIN_ID)).perform(context)
        return graph_actions(values)

    return LaunchDescription([*arguments, *environment, OpaqueFunction(function=_resolve)])
