"""The package layout: one job per package, and every dependency arrow points down.

Each package may import only the packages below it (``LAYERS``), and only those its
``package.xml`` declares, so ``rosdep`` and ``colcon`` see the same arrows as Python does.
"""

from __future__ import annotations

import ast
from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / 'src'

# What each package may import. Siblings (control, hw, sim, bag, description, viz) never
# import each other, except that posture_rerun in myrmex_control reads bags.
ALLOWED: dict[str, set[str]] = {
    'myrmex_kinematics': set(),
    'myrmex_ros_util': {'myrmex_kinematics'},
    'myrmex_bag': {'myrmex_kinematics', 'myrmex_ros_util'},
    'myrmex_description': {'myrmex_kinematics', 'myrmex_ros_util'},
    'myrmex_hw': {'myrmex_kinematics', 'myrmex_ros_util'},
    'myrmex_sim': {'myrmex_kinematics', 'myrmex_ros_util'},
    'myrmex_viz': {'myrmex_kinematics', 'myrmex_ros_util'},
    'myrmex_control': {'myrmex_kinematics', 'myrmex_ros_util', 'myrmex_bag'},
}
TOP = 'myrmex_bringup'  # the bringup package on top may import every other one


def packages() -> list[str]:
    return sorted(p.parent.name for p in SRC.glob('*/package.xml')
                  if p.parent.name.startswith('myrmex_'))


def imported_packages(package: str) -> dict[str, list[str]]:
    """First-party packages imported anywhere in ``package`` (lazily too), with where."""
    found: dict[str, list[str]] = {}
    for path in sorted((SRC / package / package).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top.startswith('myrmex_') and top != package:
                    where = f'{path.relative_to(SRC)}:{node.lineno}'
                    found.setdefault(top, []).append(where)
    return found


def declared_dependencies(package: str) -> set[str]:
    root = ET.parse(SRC / package / 'package.xml').getroot()
    return {e.text or '' for tag in ('depend', 'exec_depend') for e in root.iter(tag)}


def test_every_package_has_a_place_in_the_layers() -> None:
    assert set(packages()) - set(ALLOWED) <= {TOP}
    assert TOP in packages()


@pytest.mark.parametrize('package', packages())
def test_imports_point_down(package: str) -> None:
    if package == TOP:
        return
    wrong = {dep: where for dep, where in imported_packages(package).items()
             if dep not in ALLOWED[package]}
    assert not wrong, f'{package} imports packages beside or above it: {wrong}'


@pytest.mark.parametrize('package', packages())
def test_imports_are_declared_in_package_xml(package: str) -> None:
    missing = set(imported_packages(package)) - declared_dependencies(package)
    assert not missing, f'{package}/package.xml does not declare {sorted(missing)}'


def test_the_kinematics_package_has_no_ros_at_all() -> None:
    ros = ('rclpy', 'rcl_interfaces', 'std_msgs', 'sensor_msgs', 'geometry_msgs',
           'ament_index_python', 'launch', 'launch_ros')
    offenders = []
    for path in sorted((SRC / 'myrmex_kinematics').rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            else:
                continue
            offenders += [f'{path.name}:{node.lineno} {n}' for n in names
                          if n.split('.')[0] in ros]
    declared = declared_dependencies('myrmex_kinematics')
    assert not offenders, offenders
    assert not declared & set(ros), declared & set(ros)


def test_no_import_cycle_between_modules() -> None:
    """No module imports itself through others (lazy imports too; not TYPE_CHECKING ones)."""
    modules: dict[str, Path] = {}
    for package in packages():
        root = SRC / package
        for path in root.joinpath(package).rglob('*.py'):
            parts = path.relative_to(root).with_suffix('').parts
            name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
            modules[name] = path
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        pkg = name if path.name == '__init__.py' else name.rpartition('.')[0]
        tree = ast.parse(path.read_text(), str(path))
        typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                       and 'TYPE_CHECKING' in ast.unparse(block.test)
                       for n in ast.walk(block)}
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ''
                if node.level:
                    anchor = pkg.split('.')[:len(pkg.split('.')) - node.level + 1]
                    base = '.'.join([*anchor, *([base] if base else [])])
                targets = [base, *(f'{base}.{a.name}' for a in node.names)]
            deps |= {t for t in targets if t in modules and t != name}
        graph[name] = deps
    # Package __init__ modules re-export their children; a child importing its own package's
    # __init__ is not a cycle of the layout, so edges into an ancestor __init__ are dropped.
    for name, deps in graph.items():
        graph[name] = {d for d in deps if not name.startswith(d + '.')}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                cycles.append([*stack[stack.index(dep):], dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    assert not cycles, 'import cycles: ' + '; '.join(' -> '.join(c) for c in cycles[:5])
