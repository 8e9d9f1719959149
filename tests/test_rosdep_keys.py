"""The ``package.xml`` keys resolve on a ROS 2 Jazzy machine, and the pip step matches them.

There is no rosdep database on this machine, so the keys are checked against the ones this
file copies from ros/rosdistro at commit ``ROSDISTRO_COMMIT`` (``jazzy/distribution.yaml``
for ROS packages, ``rosdep/python.yaml`` for system keys, with what each installs). Every
third-party module a package imports must come from a key its ``package.xml`` declares, and
every pip-only dependency must be pinned in ``requirements-ros.txt`` exactly as in
``requirements.txt`` (docs/ros2-install.md).
"""

from __future__ import annotations

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / 'src'
ROSDISTRO_COMMIT = '8468e88ccd523427f9131e39d2af0938f1c298b2'

# ROS packages of the Jazzy distribution the workspace depends on.
JAZZY_PACKAGES = {
    'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'nav_msgs', 'diagnostic_msgs',
    'rosgraph_msgs', 'rcl_interfaces', 'lifecycle_msgs', 'builtin_interfaces',
    'ament_index_python', 'launch', 'launch_ros', 'dynamixel_sdk', 'rosidl_parser',
    'ament_cmake', 'rosidl_default_generators', 'rosidl_default_runtime',
}
# rosdep/python.yaml: key -> (installer on Debian/Ubuntu, what it installs)
SYSTEM_KEYS = {
    'python3-numpy': ('apt', 'python3-numpy'),
    'python3-yaml': ('apt', 'python3-yaml'),
    'python3-matplotlib': ('apt', 'python3-matplotlib'),
    'python3-serial': ('apt', 'python3-serial'),
    'python3-numba': ('apt', 'python3-numba'),
    'python3-pytest': ('apt', 'python3-pytest'),
    'python3-hypothesis': ('apt', 'python3-hypothesis'),
    'python3-pybullet-pip': ('pip', 'pybullet'),
    'mcap-ros2-support': ('pip', 'mcap-ros2-support'),
    'python3-rosbags-pip': ('pip', 'rosbags'),
    'python3-ahrs-pip': ('pip', 'ahrs'),
}
# Python module -> the key that brings it (zstandard comes with mcap, mcap with
# mcap-ros2-support).
MODULE_KEYS = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'serial': 'python3-serial', 'numba': 'python3-numba', 'pybullet': 'python3-pybullet-pip',
    'mcap': 'mcap-ros2-support', 'mcap_ros2': 'mcap-ros2-support',
    'zstandard': 'mcap-ros2-support',
}
# Dependencies with no (recent enough) Debian package: the pip step installs them pinned.
PIP_ONLY = {'pybullet', 'mcap', 'mcap-ros2-support', 'numba', 'foxglove-sdk'}
# Python module -> PyPI package, for the modules no rosdep key provides (the pip step only).
PIP_STEP_MODULES = {'foxglove': 'foxglove-sdk'}


def _packages() -> list[Path]:
    return sorted(SRC.glob('*/package.xml'))


def _keys(package_xml: Path) -> dict[str, set[str]]:
    root = ET.parse(package_xml).getroot()
    tags = ('depend', 'exec_depend', 'build_depend', 'buildtool_depend', 'test_depend')
    return {tag: {e.text or '' for e in root.iter(tag)} for tag in tags}


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for raw in path.read_text().splitlines():
        line = raw.split('#')[0].strip()
        if line:
            name, _, version = line.partition('==')
            pins[name.split('[')[0].strip().lower()] = version.strip()
    return pins


@pytest.mark.parametrize('package_xml', _packages(), ids=lambda p: p.parent.name)
def test_every_key_is_a_jazzy_package_a_rosdep_key_or_ours(package_xml: Path) -> None:
    ours = {p.parent.name for p in _packages()}
    for tag, keys in _keys(package_xml).items():
        unknown = keys - ours - JAZZY_PACKAGES - set(SYSTEM_KEYS)
        assert not unknown, f'{package_xml.parent.name} <{tag}>: no rosdep key {sorted(unknown)}'


def _third_party_imports(package: Path) -> set[str]:
    modules: set[str] = set()
    for path in (package / package.name).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                modules |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split('.')[0])
    return {m for m in modules if m not in sys.stdlib_module_names
            and not m.startswith('myrmex_')}


@pytest.mark.parametrize('package_xml', _packages(), ids=lambda p: p.parent.name)
def test_every_import_comes_from_a_declared_key(package_xml: Path) -> None:
    keys = _keys(package_xml)
    declared = keys['depend'] | keys['exec_depend']
    pip_step = _pins(REPO / 'requirements-ros.txt')
    for module in sorted(_third_party_imports(package_xml.parent)):
        if module in PIP_STEP_MODULES:
            assert PIP_STEP_MODULES[module] in pip_step, f'{module}: not in the pip step'
            continue
        key = MODULE_KEYS.get(module, module)
        assert key in declared, f'{package_xml.parent.name} imports {module}: declare {key}'


def test_the_pip_step_pins_what_requirements_txt_pins() -> None:
    everything = _pins(REPO / 'requirements.txt')
    pip_step = _pins(REPO / 'requirements-ros.txt')
    assert PIP_ONLY <= set(pip_step)
    for name, version in pip_step.items():
        assert everything.get(name) == version, f'{name}: {version} vs {everything.get(name)}'
    pip_keys = {what for how, what in SYSTEM_KEYS.values() if how == 'pip'}
    declared = set().union(*(k for p in _packages() for k in _keys(p).values()))
    used = {SYSTEM_KEYS[k][1] for k in declared if k in SYSTEM_KEYS and SYSTEM_KEYS[k][0] == 'pip'}
    assert used <= set(pip_step) and used <= pip_keys
