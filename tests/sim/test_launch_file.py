"""``myrmex_sim/launch/sim.launch.py`` against recording fakes of launch/launch_ros.

``launch`` and ``launch_ros`` are not on PyPI; the fakes (the only mocks here) record what
the file builds, and the test checks it starts the installed ``sim`` with its config file.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
import sys
import types
from typing import Any

import pytest
import yaml

from myrmex_sim.params import SIM_PARAMS

LAUNCH = Path(__file__).resolve().parents[2] / 'src' / 'myrmex_sim' / 'launch' / 'sim.launch.py'


class _Recorded:
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args = args
        self.kwargs = kwargs


@pytest.fixture
def fake_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    launch = types.ModuleType('launch')
    launch.LaunchDescription = _Recorded  # type: ignore[attr-defined]
    actions = types.ModuleType('launch.actions')
    actions.DeclareLaunchArgument = type('DeclareLaunchArgument', (_Recorded,), {})  # type: ignore[attr-defined]
    substitutions = types.ModuleType('launch.substitutions')
    substitutions.LaunchConfiguration = type('LaunchConfiguration', (_Recorded,), {})  # type: ignore[attr-defined]
    launch_ros = types.ModuleType('launch_ros')
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = type('Node', (_Recorded,), {})  # type: ignore[attr-defined]
    for name, module in (('launch', launch), ('launch.actions', actions),
                         ('launch.substitutions', substitutions), ('launch_ros', launch_ros),
                         ('launch_ros.actions', ros_actions)):
        monkeypatch.setitem(sys.modules, name, module)


@pytest.mark.usefixtures('fake_launch')
def test_launch_file_starts_the_sim_with_its_config() -> None:
    spec = importlib.util.spec_from_file_location('sim_launch', LAUNCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    entities = description.args[0]
    declared = {e.args[0]: e.kwargs['default_value'] for e in entities
                if type(e).__name__ == 'DeclareLaunchArgument'}
    assert declared['scenario'] == 'flat' and declared['lockstep'] == 'false'
    nodes = [e for e in entities if type(e).__name__ == 'Node']
    assert len(nodes) == 1
    node = nodes[0].kwargs
    assert (node['package'], node['executable'], node['name']) == ('myrmex_sim', 'sim', 'sim')
    config, overrides = node['parameters']
    assert Path(config).is_file()          # installed by `make build`
    values = yaml.safe_load(Path(config).read_text())['/**']['ros__parameters']
    assert SIM_PARAMS.check({**SIM_PARAMS.defaults(), **values}) == []
    assert set(overrides) <= {s.name for s in SIM_PARAMS}
