"""The entry points of ``myrmex_launch`` and ``experiments``: a Ctrl-C at any moment is one line.

A command's modules take a second or more to import (numpy, rclpy, pybullet, matplotlib), and
a Ctrl-C meanwhile ended the import with a traceback. This module imports nothing heavy, and
each entry point imports its command inside the ``try`` that turns a KeyboardInterrupt into
the command's one line and exit code 130, as the commands do for a later Ctrl-C. (Before the
interpreter has installed its own handler, in the first few tens of milliseconds, a Ctrl-C
ends the process silently with SIGINT's default action.)
"""

from __future__ import annotations

import importlib
import signal
import sys

__all__ = ['experiments', 'myrmex_launch']


def _run(prog: str, module: str) -> int:
    try:
        return int(importlib.import_module(module).main() or 0)
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # a second Ctrl-C: no second traceback
        sys.stderr.write(f'{prog}: interrupted\n')
        return 130


def myrmex_launch() -> int:
    """``myrmex_launch`` (:mod:`myrmex_bringup.launch_command`)."""
    return _run('myrmex_launch', 'myrmex_bringup.launch_command')


def experiments() -> int:
    """``experiments`` (:mod:`myrmex_bringup.experiments.cli`)."""
    return _run('experiments', 'myrmex_bringup.experiments.cli')
