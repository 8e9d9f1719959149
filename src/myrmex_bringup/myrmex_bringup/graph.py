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

from myrmex_bringup.env import resolve_domain_id
from myrmex_bringup.overrides import check_overrides

__all__ = [
    'CONTROL_NODES',
    'FOXGLOVE_NODE',
    'HARDWARE_CHOICES',
    'STATE_PUBLISHERS',
    'NodeLaunch',
    'build_graph',
    'check_scenario',
    'experiment_scenarios',
    'scenario_names',
    'device_dir',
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


def device_dir(namespace: str, domain_id: int) -> Path:
    """The folder of an emulated graph's serial links: one per user, domain and namespace.

    Two emulated graphs of one user on different domains (or namespaces) never share a link.
    """
    tag = namespace.strip('/').replace('/', '_') or 'root'
    return Path(tempfile.gettempdir()) / f'myrmex-{os.getuid()}-d{int(domain_id)}-{tag}'


def scenario_names() -> tuple[str, ...]:
    """The simulator's scenarios (``myrmex_sim.scenarios.scenario_catalog``), the names
    ``scenario`` takes."""
    from myrmex_sim.scenarios import scenario_catalog

    return tuple(scenario_catalog())


def experiment_scenarios() -> dict[str, str]:
    """Per experiment (``experiments <name>``), the simulator scenario(s) it runs on."""
    from myrmex_bringup.experiments.spec import EXPERIMENTS

    return {name: ', '.join(dict.fromkeys(run.scenario for run in exp.runs))
            for name, exp in EXPERIMENTS.items()}


def check_scenario(name: str) -> None:
    """Refuse a name that is not a simulator scenario, pointing an experiment to its own.

    Raises:
        ValueError: ``name`` is not in :func:`scenario_names`.
    """
    names = scenario_names()
    if name in names:
        return
    experiments = experiment_scenarios()
    hint = (f"; {name!r} is an experiment (run it with 'experiments {name}'), on scenario "
            f'{experiments[name]}' if name in experiments else '')
    msg = f'unknown scenario {name!r}: the scenarios are {", ".join(names)}{hint}'
    raise ValueError(msg)


def _hardware_nodes(hardware: str, namespace: str, domain_id: int,
                    sim_parameters: Mapping[str, Any]) -> list[NodeLaunch]:
    if hardware == 'sim':
        return [NodeLaunch('myrmex_sim', 'sim', 'sim', ('sim.yaml',), dict(sim_parameters))]
    if hardware == 'real':
        return [
            NodeLaunch('myrmex_hw', 'servo_bridge', 'servo_bridge', ('servo_bridge.yaml',)),
            NodeLaunch('myrmex_hw', 'imu_driver', 'imu_driver', ('imu_driver.yaml',)),
        ]
    if hardware == 'emulated':
        devices = device_dir(namespace, domain_id)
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


# The simulated robot with its controller runs in lockstep at the controller's period, paced to
# the wall clock (the sim's real_time default): each tick's command is waited for, so a loaded
# machine slows the world down instead of making the controller late, and the robot walks as
# at real time (docs/decisions.md, Runtime). The tick waits for the inputs of its own time and
# the planner ticks on the sim's samples, as in the experiments.
CONTROL_PERIOD = 0.075  # s, posture_controller.yaml's period (the paper's T_s)
LOCKSTEP_WAIT_FOR_INPUTS = 0.5  # s of wall time a tick may wait for its inputs


def _lockstep_defaults(overrides: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per node, the parameters of a simulated graph in lockstep (overrides still win)."""
    if not overrides.get('sim', {}).get('lockstep', True):
        return {}
    period = overrides.get('posture_controller', {}).get('period', CONTROL_PERIOD)
    return {'sim': {'lockstep': True, 'lockstep_period': period},
            'posture_controller': {'wait_for_inputs': LOCKSTEP_WAIT_FOR_INPUTS},
            'gait_planner': {'tick_source': 'joint_states'}}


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
    domain_id: int | None = None,
) -> list[NodeLaunch]:
    """The processes of the robot's graph, in start order.

    Args:
        hardware: one of :data:`HARDWARE_CHOICES`.
        namespace: ROS namespace of every node ('' for the root); the launcher applies it.
        scenario: simulator scenario (``sim`` only; ``None`` keeps the sim's default).
        use_sim_time: defaults to ``True`` with the simulator and ``False`` otherwise.
        overrides: per node name, parameters that win over every file and default.
        foxglove: add the Foxglove WebSocket server.
        state_publisher: one of :data:`STATE_PUBLISHERS`.
        domain_id: the graph's ``ROS_DOMAIN_ID`` (default: ``$ROS_DOMAIN_ID`` or 42, as
            the launcher's); it names the emulated links' folder.

    Raises:
        ValueError: unknown hardware or scenario, an override for a node not in the graph, or
            one its node cannot take (:func:`myrmex_bringup.overrides.check_overrides`).
    """
    sim_time = (hardware == 'sim') if use_sim_time is None else use_sim_time
    sim_parameters: dict[str, Any] = {}
    if scenario is not None:
        check_scenario(scenario)
        sim_parameters['scenario'] = scenario
    nodes = _hardware_nodes(hardware, namespace, resolve_domain_id(domain_id), sim_parameters)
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
    if 'scenario' in overrides.get('sim', {}):
        check_scenario(str(overrides['sim']['scenario']))
    lockstep = _lockstep_defaults(overrides) if hardware == 'sim' and control else {}
    result = []
    for node in nodes:
        parameters = dict(node.parameters)
        parameters.update(lockstep.get(node.name, {}))
        if node.ros:
            parameters['use_sim_time'] = sim_time
        if node.name == 'posture_controller' and hardware in ('emulated', 'real'):
            parameters['joint_states_timeout'] = BUS_JOINT_STATES_TIMEOUT
        parameters.update(overrides.get(node.name, {}))
        result.append(NodeLaunch(node.package, node.executable, node.name, node.config,
                                 parameters, node.remappings, node.arguments, node.ros,
                                 node.ready_path))
    check_overrides(result, overrides)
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
