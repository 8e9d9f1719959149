"""colcon installs every executable where ``ros2 run`` finds it, and each one starts."""

from __future__ import annotations

import ast
from pathlib import Path
import subprocess

import pytest

from myrmex_bringup.env import find_executable, node_env
from myrmex_bringup.graph import NodeLaunch

REPO = Path(__file__).resolve().parents[2]
# The Python packages (src/tf2_msgs is a CMake interface package without executables).
PACKAGES = tuple(sorted(path.parent.name for path in (REPO / 'src').glob('*/setup.py')))

COMMANDS = {
    'myrmex_launch': ['--list'],
    'myrmex_bag': ['--help'],
    'experiments': ['--help'],
    'posture_rerun': ['--help'],
    'generate_urdf': ['--check'],
    'servo_emulator': ['--help'],
    'imu_emulator': ['--help'],
}
NODES = {
    'sim': {},
    'imu_fusion': {},
    'gait_planner': {},
    'posture_controller': {},
    'description_publisher': {},
    'state_publisher': {},
    'leg_odometry': {},
    'foxglove_server': {'port': 0},
    'servo_bridge': {'protocol': 'mock'},
    'imu_driver': {'port': '/dev/null/no-such-port'},
}
# Needs a terminal: started on a pty by tests/bringup/test_teleop_keyboard.py.
TERMINAL = {'teleop_keyboard'}


def console_scripts() -> list[tuple[str, str]]:
    """(package, executable) of every console script the setup.py files declare."""
    found = []
    for package in PACKAGES:
        tree = ast.parse((REPO / 'src' / package / 'setup.py').read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and (
                    ' = ' in node.value and ':' in node.value):
                found.append((package, node.value.split(' = ')[0].strip()))
    return found


def test_every_executable_is_covered_here() -> None:
    assert {name for _, name in console_scripts()} == set(COMMANDS) | set(NODES) | TERMINAL


@pytest.mark.parametrize(('package', 'executable'), console_scripts())
def test_executable_is_installed_under_lib_package(package: str, executable: str) -> None:
    path = find_executable(package, executable)
    assert path.parent == REPO / 'ros2_ws' / 'install' / package / 'lib' / package


@pytest.mark.parametrize(('package', 'executable'),
                         [p for p in console_scripts() if p[1] in COMMANDS])
def test_command_line_tool_starts(package: str, executable: str, ros_domain: int) -> None:
    result = subprocess.run([str(find_executable(package, executable)), *COMMANDS[executable]],
                            env=node_env(ros_domain), capture_output=True, text=True,
                            timeout=120, check=False)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.integration
@pytest.mark.parametrize(('package', 'executable'),
                         [p for p in console_scripts() if p[1] in NODES])
def test_node_starts_and_appears_in_the_graph_under_its_name(package: str, executable: str,
                                                             launch_nodes) -> None:
    graph = launch_nodes([NodeLaunch(package, executable, executable,
                                     parameters=NODES[executable])], timeout=60.0)
    graph.check()
