"""The Myrmex node graph as data, shared by the project launcher and the ``*.launch.py`` files.

One function, :func:`build_graph`, says which processes make up the robot for a hardware
choice, with which parameters and remappings. ``myrmex_launch`` starts that list as
processes; ``myrmex_bringup/launch/myrmex.launch.py`` turns the same list into
``launch_ros`` actions, so the two cannot drift (``tests/bringup`` checks it).

Hardware choices (the ``hardware`` argument, as ros2_control's ``use_mock_hardware``):

``sim``
    the pybullet ``sim`` node stands in for the servo bus and the IMU board.
``emulated``
    ``servo_emulator`` and ``imu_emulator`` speak the real protocols on pseudo-terminals, and
    the real ``servo_bridge`` and ``imu_driver`` talk to them.
``real``
    ``servo_bridge`` and ``imu_driver`` on the robot's serial ports.
``none``
    the control nodes only (for a bag replay or a robot started elsewhere).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import os
from pathlib import Path
import tempfile
from typing import Any

__all__ = [
    'CONTROL_NODES',
    'FOXGLOVE_NODE',
    'HARDWARE_CHOICES',
    'STATE_PUBLISHERS',
    'NodeLaunch',
    'build_graph',
    'parse_override',
]

HARDWARE_CHOICES = ('sim', 'emulated', 'real', 'none')


@dataclass(frozen=True)
class NodeLaunch:
    """One process of the graph.

    Attributes:
        package: ROS package that installs the executable.
        executable: executable name under ``lib/<package>``.
        name: node name (``__node``); also the prefix of its log lines.
        config: parameter file names under ``share/<package>/config`` loaded first.
        parameters: parameters set after the files (highest precedence last).
        remappings: topic remappings ``from -> to``.
        arguments: plain command-line arguments (for non-ROS processes such as emulators).
        ros: ``False`` for processes that are not ROS nodes (no ``--ros-args``).
        ready_path: for non-ROS processes, a file whose appearance means the process is ready.
    """

    package: str
    executable: str
    name: str
    config: tuple[str, ...] = ()
    parameters: Mapping[str, Any] = field(default_factory=dict)
    remappings: Mapping[str, str] = field(default_factory=dict)
    arguments: tuple[str, ...] = ()
    ros: bool = True
    ready_path: str | None = None


CONTROL_NODES = (
    NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',)),
    NodeLaunch('myrmex_control', 'gait_planner', 'gait_planner', ('gait_planner.yaml',)),
    NodeLaunch('myrmex_control', 'posture_controller', 'posture_controller',
               ('posture_controller.yaml',)),
    NodeLaunch('myrmex_description', 'description_publisher', 'description_publisher'),
    NodeLaunch('myrmex_description', 'state_publisher', 'state_publisher',
               ('state_publisher.yaml',)),
    NodeLaunch('myrmex_control', 'leg_odometry', 'leg_odometry', ('leg_odometry.yaml',)),
)

#: Who turns joint_states into tf: ours, or (on a ROS machine) robot_state_publisher, which
#: then also publishes robot_description from its parameter.
STATE_PUBLISHERS = ('myrmex', 'robot_state_publisher')

#: The Foxglove WebSocket server (loopback, no client commands; myrmex_viz README).
FOXGLOVE_NODE = NodeLaunch('myrmex_viz', 'foxglove_server', 'foxglove_server',
                           ('foxglove_server.yaml',))


def _robot_state_publisher() -> NodeLaunch:
    from myrmex_description.nodes.description_publisher import load_urdf

    return NodeLaunch('robot_state_publisher', 'robot_state_publisher',
                      'robot_state_publisher', parameters={'robot_description': load_urdf('')})


def _device_dir(namespace: str) -> Path:
    tag = namespace.strip('/').replace('/', '_') or 'root'
    return Path(tempfile.gettempdir()) / f'myrmex-{os.getuid()}-{tag}'


def _hardware_nodes(hardware: str, namespace: str,
                    sim_parameters: Mapping[str, Any]) -> list[NodeLaunch]:
    if hardware == 'sim':
        return [NodeLaunch('myrmex_sim', 'sim', 'sim', ('sim.yaml',), dict(sim_parameters))]
    if hardware == 'real':
        return [
            NodeLaunch('myrmex_hw', 'servo_bridge', 'servo_bridge', ('servo_bridge.yaml',)),
            NodeLaunch('myrmex_hw', 'imu_driver', 'imu_driver', ('imu_driver.yaml',)),
        ]
    if hardware == 'emulated':
        devices = _device_dir(namespace)
        servo_port = str(devices / 'servo_bus')
        imu_port = str(devices / 'imu_board')
        return [
            NodeLaunch('myrmex_hw', 'servo_emulator', 'servo_emulator',
                       arguments=('--link', servo_port), ros=False, ready_path=servo_port),
            NodeLaunch('myrmex_hw', 'imu_emulator', 'imu_emulator',
                       arguments=('--link', imu_port), ros=False, ready_path=imu_port),
            NodeLaunch('myrmex_hw', 'servo_bridge', 'servo_bridge', ('servo_bridge.yaml',),
                       {'port': servo_port}),
            NodeLaunch('myrmex_hw', 'imu_driver', 'imu_driver', ('imu_driver.yaml',),
                       {'port': imu_port}),
        ]
    if hardware == 'none':
        return []
    msg = f'hardware must be one of {", ".join(HARDWARE_CHOICES)}, got {hardware!r}'
    raise ValueError(msg)


# The servo bus publishes joint_states at its cycle rate: every ~72 ms on the paper's HMI
# bus, so the controller's default 0.1 s staleness limit would trip on ordinary jitter.
BUS_JOINT_STATES_TIMEOUT = 0.25


def build_graph(
    hardware: str = 'sim',
    namespace: str = '',
    scenario: str | None = None,
    use_sim_time: bool | None = None,
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
    control: bool = True,
    foxglove: bool = False,
    state_publisher: str = 'myrmex',
) -> list[NodeLaunch]:
    """The processes of the robot's graph, in start order.

    Args:
        hardware: one of :data:`HARDWARE_CHOICES`.
        namespace: ROS namespace of every node ('' for the root); the launcher applies it.
        scenario: simulator scenario (``sim`` only; ``None`` keeps the sim's default).
        use_sim_time: defaults to ``True`` with the simulator and ``False`` otherwise.
        overrides: per node name, parameters that win over every file and default.
        control: include the control nodes.
        foxglove: add the Foxglove WebSocket server.
        state_publisher: one of :data:`STATE_PUBLISHERS`.

    Raises:
        ValueError: unknown hardware, or an override for a node not in the graph.
    """
    sim_time = (hardware == 'sim') if use_sim_time is None else use_sim_time
    sim_parameters: dict[str, Any] = {}
    if scenario is not None:
        sim_parameters['scenario'] = scenario
    nodes = _hardware_nodes(hardware, namespace, sim_parameters)
    if control:
        nodes += list(CONTROL_NODES)
        if state_publisher == 'robot_state_publisher':
            nodes = [n for n in nodes
                     if n.name not in ('description_publisher', 'state_publisher')]
            nodes.append(_robot_state_publisher())
        elif state_publisher != 'myrmex':
            msg = (f'state_publisher must be one of {", ".join(STATE_PUBLISHERS)}, '
                   f'got {state_publisher!r}')
            raise ValueError(msg)
    if foxglove:
        nodes.append(FOXGLOVE_NODE)
    overrides = overrides or {}
    names = {n.name for n in nodes}
    unknown = sorted(set(overrides) - names)
    if unknown:
        msg = (f'parameter overrides for nodes not in the {hardware!r} graph: '
               f'{", ".join(unknown)} (nodes: {", ".join(sorted(names))})')
        raise ValueError(msg)
    result = []
    for node in nodes:
        parameters = dict(node.parameters)
        if node.ros:
            parameters['use_sim_time'] = sim_time
        if node.name == 'posture_controller' and hardware in ('emulated', 'real'):
            parameters['joint_states_timeout'] = BUS_JOINT_STATES_TIMEOUT
        parameters.update(overrides.get(node.name, {}))
        result.append(NodeLaunch(node.package, node.executable, node.name, node.config,
                                 parameters, node.remappings, node.arguments, node.ros,
                                 node.ready_path))
    return result


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``node:param:=value`` (value in YAML, as ``ros2 run -p``) into its three parts.

    Raises:
        ValueError: when the text is not of that form.
    """
    import yaml

    head, sep, raw = text.partition(':=')
    node, colon, param = head.partition(':')
    if not sep or not colon or not node or not param:
        msg = f'override {text!r} is not of the form node:parameter:=value'
        raise ValueError(msg)
    return node, param, yaml.safe_load(raw) if raw != '' else ''


def graph_summary(nodes: Sequence[NodeLaunch]) -> str:
    """One line per process: name, package/executable, and non-default parameters."""
    lines = []
    for node in nodes:
        params = ', '.join(f'{k}={v!r}' for k, v in sorted(node.parameters.items()))
        lines.append(f'{node.name:<20} {node.package}/{node.executable}'
                     + (f'  [{params}]' if params else ''))
    return '\n'.join(lines)
