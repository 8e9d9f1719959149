"""The ``*.launch.py`` files start what ``myrmex_launch`` starts.

``launch`` and ``launch_ros`` are not on PyPI, so this test loads each launch file against
recording fakes of the few classes it uses (the only mock in this test, named as such) and
compares the resulting actions with the launcher's command lines and parameters for every
hardware choice.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
import sys
import types
from typing import Any

import pytest

from myrmex_bringup.env import find_executable
from myrmex_bringup.graph import HARDWARE_CHOICES, build_graph
from myrmex_bringup.launcher import load_parameters

LAUNCH_DIR = Path(__file__).resolve().parents[2] / 'src' / 'myrmex_bringup' / 'launch'


class _Recorded:
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args = args
        self.kwargs = kwargs


class FakeLaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


@pytest.fixture
def fake_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    launch = types.ModuleType('launch')
    launch.LaunchDescription = _Recorded  # type: ignore[attr-defined]
    actions = types.ModuleType('launch.actions')
    for name in ('DeclareLaunchArgument', 'OpaqueFunction', 'ExecuteProcess',
                 'SetEnvironmentVariable'):
        setattr(actions, name, type(name, (_Recorded,), {}))
    substitutions = types.ModuleType('launch.substitutions')
    substitutions.LaunchConfiguration = FakeLaunchConfiguration  # type: ignore[attr-defined]
    substitutions.EnvironmentVariable = type(  # type: ignore[attr-defined]
        'EnvironmentVariable', (_Recorded,), {})
    launch_ros = types.ModuleType('launch_ros')
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = type('Node', (_Recorded,), {})  # type: ignore[attr-defined]
    for name, module in (('launch', launch), ('launch.actions', actions),
                         ('launch.substitutions', substitutions), ('launch_ros', launch_ros),
                         ('launch_ros.actions', ros_actions)):
        monkeypatch.setitem(sys.modules, name, module)


def _describe(filename: str) -> Any:
    spec = importlib.util.spec_from_file_location(filename.replace('.', '_'),
                                                  LAUNCH_DIR / filename)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def _resolve(description: Any, **chosen: str) -> list[Any]:
    arguments = {a.args[0]: a.kwargs['default_value'] for a in description.args[0]
                 if type(a).__name__ == 'DeclareLaunchArgument'}
    arguments.update(chosen)
    opaque = [a for a in description.args[0] if type(a).__name__ == 'OpaqueFunction']
    assert len(opaque) == 1
    return opaque[0].kwargs['function'](arguments)


@pytest.mark.usefixtures('fake_launch')
@pytest.mark.parametrize('hardware', HARDWARE_CHOICES)
def test_main_launch_file_matches_launcher_graph(hardware: str) -> None:
    actions = _resolve(_describe('myrmex.launch.py'), hardware=hardware, namespace='r1',
                       scenario='flat' if hardware == 'sim' else '')
    graph = build_graph(hardware, 'r1', 'flat' if hardware == 'sim' else None)
    assert [a.kwargs['name'] for a in actions] == [n.name for n in graph]
    for action, node in zip(actions, graph, strict=True):
        if node.ros:
            assert type(action).__name__ == 'Node'
            assert action.kwargs['package'] == node.package
            assert action.kwargs['executable'] == node.executable
            assert action.kwargs['namespace'] == 'r1'
            assert action.kwargs['parameters'] == [load_parameters(node)]
            assert action.kwargs['remappings'] == list(node.remappings.items())
        else:
            assert type(action).__name__ == 'ExecuteProcess'
            assert action.kwargs['cmd'] == [
                str(find_executable(node.package, node.executable)), *node.arguments]


@pytest.mark.usefixtures('fake_launch')
def test_launch_overrides_reach_the_node_parameters() -> None:
    actions = _resolve(_describe('myrmex.launch.py'),
                       overrides='posture_controller:k_pitch:=0.3 sim:seed:=7')
    by_name = {a.kwargs['name']: a for a in actions}
    assert by_name['posture_controller'].kwargs['parameters'][0]['k_pitch'] == 0.3
    assert by_name['sim'].kwargs['parameters'][0]['seed'] == 7


@pytest.mark.usefixtures('fake_launch')
@pytest.mark.parametrize(('filename', 'hardware'), [('sim.launch.py', 'sim'),
                                                   ('hardware.launch.py', 'real')])
def test_partial_launch_files_start_the_hardware_side_only(filename: str, hardware: str) -> None:
    actions = _resolve(_describe(filename))
    graph = build_graph(hardware, control=False)
    assert [a.kwargs['name'] for a in actions] == [n.name for n in graph]


@pytest.mark.usefixtures('fake_launch')
@pytest.mark.parametrize('filename', ['myrmex.launch.py', 'sim.launch.py', 'hardware.launch.py'])
def test_launch_files_keep_discovery_local_unless_the_user_chose(filename: str) -> None:
    description = _describe(filename)
    settings = {a.args[0]: a.args[1] for a in description.args[0]
                if type(a).__name__ == 'SetEnvironmentVariable'}
    assert set(settings) == {'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID'}
    discovery = settings['ROS_AUTOMATIC_DISCOVERY_RANGE']
    assert discovery.args == ('ROS_AUTOMATIC_DISCOVERY_RANGE',)
    assert discovery.kwargs == {'default_value': 'LOCALHOST'}
    assert settings['ROS_DOMAIN_ID'].kwargs == {'default_value': '42'}
    names = [type(a).__name__ for a in description.args[0]]
    assert names.index('SetEnvironmentVariable') < names.index('OpaqueFunction')
