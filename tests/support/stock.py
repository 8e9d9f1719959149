"""The part the stock clients of ``tests/interop`` share, and the check that they are stock.

A stock client is a script a user could write: it imports rclpy, standard message packages and
the standard library, nothing of ours. :func:`run_client` is its start and end (one node, one
JSON report on stdout, shutdown) and imports no more than that itself; a client finds it by
putting ``tests/`` on its path. :func:`imported_modules` is what the tests check.
"""

from __future__ import annotations

import ast
from collections.abc import Callable
import json
from pathlib import Path
import sys
from typing import Any

__all__ = ['imported_modules', 'run_client']


def run_client(name: str, body: Callable[[Any], dict[str, Any]]) -> int:
    """Make the rclpy node ``name``, write ``body(node)``'s report as one JSON line, shut down."""
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node(name)
    try:
        sys.stdout.write(json.dumps(body(node)) + '\n')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def imported_modules(path: Path) -> set[str]:
    """The top-level modules ``path`` imports, and those of the ``support`` modules it uses
    (``support`` itself not counted)."""
    modules: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            modules |= {alias.name.split('.')[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.startswith('support.'):
                helper = Path(__file__).with_name(node.module.split('.', 1)[1] + '.py')
                modules |= imported_modules(helper) - {'support'}
            else:
                modules.add(node.module.split('.')[0])
    return modules
