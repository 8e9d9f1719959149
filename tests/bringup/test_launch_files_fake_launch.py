"""The ``*.launch.py`` files start what ``myrmex_launch`` starts.

``launch`` and ``launch_ros`` are not on PyPI, so this test loads each launch file against
recording fakes of the few classes it uses (the only mock in this test, named as such) and
compares the resulting actions with the launcher's command lines and parameters for every
hardware choice. The fakes keep the event handlers the launch file registers, so the tests
can fire them as ``launch`` would: a process exit (the graph must shut down, naming the
node) and an emulator's first output line (the drivers must wait for it and its link).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
import sys
import types
from typing import Any

import pytest

from myrmex_bringup.env import find_executable
from myrmex_bringup.graph import HARDWARE_CHOICES, build_graph, device_dir
from myrmex_bringup.launcher import NodeDiedError, load_parameters
from myrmex_sim.scenarios import SCENARIOS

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


class FakeEnvironmentVariable(_Recorded):
    def perform(self, context: dict[str, str]) -> str:
        return context.get(self.args[0], self.kwargs.get('default_value', ''))


class FakeContext:
    def __init__(self, is_shutdown: bool = False) -> None:
        self.is_shutdown = is_shutdown


class FakeProcessEvent:
    def __init__(self, returncode: int = 0, text: bytes = b'') -> None:
        self.returncode = returncode
        self.text = text


@pytest.fixture
def fake_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    launch = types.ModuleType('launch')
    launch.LaunchDescription = _Recorded  # type: ignore[attr-defined]
    actions = types.ModuleType('launch.actions')
    for name in ('DeclareLaunchArgument', 'OpaqueFunction', 'ExecuteProcess',
                 'SetEnvironmentVariable', 'RegisterEventHandler'):
        setattr(actions, name, type(name, (_Recorded,), {}))
    handlers = types.ModuleType('launch.event_handlers')
    for name in ('OnProcessExit', 'OnProcessIO'):
        setattr(handlers, name, type(name, (_Recorded,), {}))
    substitutions = types.ModuleType('launch.substitutions')
    substitutions.LaunchConfiguration = FakeLaunchConfiguration  # type: ignore[attr-defined]
    substitutions.EnvironmentVariable = FakeEnvironmentVariable  # type: ignore[attr-defined]
    launch_ros = types.ModuleType('launch_ros')
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = type('Node', (_Recorded,), {})  # type: ignore[attr-defined]
    for name, module in (('launch', launch), ('launch.actions', actions),
                         ('launch.event_handlers', handlers),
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


def _resolve_all(description: Any, **chosen: str) -> list[Any]:
    """Every action the launch file returns: processes and the event handlers on them."""
    arguments = {a.args[0]: a.kwargs['default_value'] for a in description.args[0]
                 if type(a).__name__ == 'DeclareLaunchArgument'}
    arguments.update(chosen)
    opaque = [a for a in description.args[0] if type(a).__name__ == 'OpaqueFunction']
    assert len(opaque) == 1
    return opaque[0].kwargs['function'](arguments)


def _processes(actions: list[Any]) -> list[Any]:
    return [a for a in actions if type(a).__name__ in ('Node', 'ExecuteProcess')]


def _handlers(actions: list[Any], kind: str) -> list[Any]:
    return [a.args[0] for a in actions if type(a).__name__ == 'RegisterEventHandler'
            and type(a.args[0]).__name__ == kind]


def _launch_all(actions: list[Any]) -> list[Any]:
    """Every action in launch order, each emulator's output line fired once it is ready."""
    launched = list(actions)
    for handler in _handlers(actions, 'OnProcessIO'):
        more = handler.kwargs['on_stdout'](FakeProcessEvent(text=b'/dev/pts/9\n'))
        assert more is not None, 'an emulator ready, and nothing started after it'
        launched += _launch_all(more)
    return launched


def _start_all(actions: list[Any]) -> list[Any]:
    """The processes in start order, each emulator's output line fired once it is ready."""
    return _processes(_launch_all(actions))


def _resolve(description: Any, **chosen: str) -> list[Any]:
    return _processes(_resolve_all(description, **chosen))


@pytest.fixture
def emulated_links(ros_domain: int) -> Any:
    """The emulated links' folder of the test's domain, standing in for ready emulators."""
    folder = device_dir('r1', ros_domain)
    folder.mkdir(parents=True, exist_ok=True)
    made = []

    def make(name: str) -> None:
        (folder / name).touch()
        made.append(folder / name)

    yield make
    for path in made:
        path.unlink(missing_ok=True)


@pytest.mark.usefixtures('fake_launch')
@pytest.mark.parametrize('hardware', HARDWARE_CHOICES)
def test_main_launch_file_matches_launcher_graph(hardware: str, ros_domain: int,
                                                 emulated_links: Any) -> None:
    emulated_links('servo_bus')
    emulated_links('imu_board')
    actions = _start_all(_resolve_all(
        _describe('myrmex.launch.py'), hardware=hardware, namespace='r1',
        scenario='flat' if hardware == 'sim' else '', ROS_DOMAIN_ID=str(ros_domain)))
    graph = build_graph(hardware, 'r1', 'flat' if hardware == 'sim' else None,
                        domain_id=ros_domain)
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


@pytest.mark.usefixtures('fake_launch')
@pytest.mark.parametrize('hardware', ['sim', 'emulated'])
def test_any_process_that_exits_shuts_the_launch_down_naming_it(
        hardware: str, ros_domain: int, emulated_links: Any) -> None:
    emulated_links('servo_bus')
    emulated_links('imu_board')
    actions = _launch_all(_resolve_all(_describe('myrmex.launch.py'), hardware=hardware,
                                       namespace='r1', ROS_DOMAIN_ID=str(ros_domain)))
    watched = {id(h.kwargs['target_action']): h for h in _handlers(actions, 'OnProcessExit')}
    assert len(_processes(actions)) == len(build_graph(hardware))
    for process in _processes(actions):
        assert id(process) in watched, f'{process.kwargs["name"]} exits unnoticed'
        on_exit = watched[id(process)].kwargs['on_exit']
        name = process.kwargs['name']
        # launch turns an error raised by a handler into a shutdown and exit code 1.
        with pytest.raises(NodeDiedError, match=rf"^node '{name}' exited with signal SIGKILL$"):
            on_exit(FakeProcessEvent(returncode=-9), FakeContext())
        # While the launch is already shutting down, exits are expected and say nothing.
        assert on_exit(FakeProcessEvent(returncode=0), FakeContext(is_shutdown=True)) is None


@pytest.mark.usefixtures('fake_launch')
def test_emulated_drivers_start_only_once_their_emulator_is_ready(
        ros_domain: int, emulated_links: Any) -> None:
    top = _resolve_all(_describe('myrmex.launch.py'), hardware='emulated', namespace='r1',
                       ROS_DOMAIN_ID=str(ros_domain))
    assert [p.kwargs['name'] for p in _processes(top)] == ['servo_emulator']
    (servo_ready,) = _handlers(top, 'OnProcessIO')
    assert servo_ready.kwargs['target_action'] is _processes(top)[0]
    # Output before the link exists starts nothing.
    assert servo_ready.kwargs['on_stdout'](FakeProcessEvent(text=b'starting')) is None
    emulated_links('servo_bus')
    second = servo_ready.kwargs['on_stdout'](FakeProcessEvent(text=b'/dev/pts/3\n'))
    assert [p.kwargs['name'] for p in _processes(second)] == ['imu_emulator']
    assert servo_ready.kwargs['on_stdout'](FakeProcessEvent(text=b'again')) is None
    (imu_ready,) = _handlers(second, 'OnProcessIO')
    assert imu_ready.kwargs['on_stdout'](FakeProcessEvent(text=b'x')) is None
    emulated_links('imu_board')
    drivers = imu_ready.kwargs['on_stdout'](FakeProcessEvent(text=b'/dev/pts/4\n'))
    assert [p.kwargs['name'] for p in _processes(drivers)] == [
        n.name for n in build_graph('emulated', 'r1', domain_id=ros_domain)][2:]
    ports = {p.kwargs['name']: p.kwargs['parameters'][0].get('port') for p in
             _processes(drivers)}
    assert ports['servo_bridge'] == str(device_dir('r1', ros_domain) / 'servo_bus')


@pytest.mark.usefixtures('fake_launch')
@pytest.mark.parametrize(('chosen', 'refusal'), [
    ({'scenario': 'terrain_a'}, r"'terrain_a' is an experiment"),
    ({'overrides': 'sim:scenario:=platform'}, r"unknown scenario 'platform'"),
    ({'overrides': 'simulator:seed:=1'}, r'overrides for nodes not in the'),
])
def test_bad_names_are_refused_before_any_process_starts(chosen: dict[str, str],
                                                         refusal: str) -> None:
    with pytest.raises(ValueError, match=refusal):
        _resolve_all(_describe('myrmex.launch.py'), **chosen)


@pytest.mark.usefixtures('fake_launch')
def test_the_launch_arguments_list_the_scenarios() -> None:
    (scenario,) = [a for a in _describe('myrmex.launch.py').args[0]
                   if type(a).__name__ == 'DeclareLaunchArgument' and a.args[0] == 'scenario']
    assert 'one of ' + ', '.join(SCENARIOS) + ';' in scenario.kwargs['description']
