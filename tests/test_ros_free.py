"""The cores stay ROS-free: only modules in a ``nodes`` subpackage may import rclpy.

``myrmex_ros_util`` is the exception by design: it is the node glue every ``nodes`` module
starts through, so it is the one package whose job is ROS.
"""

from __future__ import annotations

import ast
from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]
ROS_GLUE = ('myrmex_ros_util',)
PACKAGES = tuple(sorted(path.parent.name for path in (REPO / 'src').glob('*/package.xml')
                        if path.parent.name not in ROS_GLUE))


def core_modules() -> list[tuple[str, Path]]:
    """Dotted name and path of every module outside a ``nodes`` subpackage."""
    modules = []
    for package in PACKAGES:
        root = REPO / 'src' / package
        for path in sorted((root / package).rglob('*.py')):
            parts = path.relative_to(root).with_suffix('').parts
            if 'nodes' in parts:
                continue
            if parts[-1] == '__init__':
                parts = parts[:-1]
            modules.append(('.'.join(parts), path))
    return modules


def test_there_are_core_modules_to_check() -> None:
    names = {name for name, _ in core_modules()}
    assert {'myrmex_kinematics', 'myrmex_control', 'myrmex_hw', 'myrmex_sim'} <= names


def test_no_core_module_names_rclpy_in_an_import() -> None:
    offenders = []
    for name, path in core_modules():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                targets = [node.module or '']
            else:
                continue
            if any(t == 'rclpy' or t.startswith('rclpy.') for t in targets):
                offenders.append(f'{name} (line {node.lineno})')
    assert not offenders, 'rclpy imported outside nodes/: ' + ', '.join(offenders)


def test_importing_every_core_module_loads_no_rclpy() -> None:
    names = [name for name, _ in core_modules()]
    script = (
        'import importlib, sys\n'
        f'for name in {names!r}:\n'
        '    importlib.import_module(name)\n'
        "    if 'rclpy' in sys.modules:\n"
        "        print('rclpy loaded by ' + name)\n"
        '        sys.exit(1)\n'
    )
    paths = [str(path.parent) for path in (REPO / 'src').glob('*/package.xml')]
    env_path = ':'.join(paths)
    result = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                            env={**__import__('os').environ, 'PYTHONPATH': env_path},
                            timeout=240, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
