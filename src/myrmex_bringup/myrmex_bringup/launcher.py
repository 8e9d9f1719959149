"""Start the Myrmex graph without ``ros2 launch``: each node its own process.

Every process is started through its installed executable, as ``ros2 run`` would, with its
package's YAML parameters and the command line's overrides. Each output line is prefixed
with the node's name. Ctrl-C, SIGTERM, the end of ``--duration`` or the death of any node
stops the whole graph (each process gets SIGTERM, then SIGKILL after a timeout); a node
that died is named, with its exit code, and makes the launcher exit non-zero. DDS discovery
stays on this machine and a domain ID is set unless the user chose them
(:mod:`myrmex_bringup.env`).

Each node runs in a session of its own (a Ctrl-C at the terminal reaches the launcher only,
which stops the graph in order), and is bound to the launcher's life: the kernel sends it
SIGTERM when the launcher dies, however it ends (SIGKILL, the end of a ``timeout``, a CI
job's cleanup), so no node outlives its launcher (``PR_SET_PDEATHSIG``, Linux).

The command line is :mod:`myrmex_bringup.launch_command`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import contextlib
import ctypes
import ctypes.util
import os
from pathlib import Path
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import IO, Any

import yaml

from myrmex_bringup.env import find_executable, node_env, package_share
from myrmex_bringup.graph import (
    NodeLaunch,
)

__all__ = ['LaunchError', 'Launcher', 'NodeDiedError', 'load_parameters', 'node_command']


JOBS = ('graph', 'demo')


class LaunchError(RuntimeError):
    """The graph could not be started or a process of it failed."""


class NodeDiedError(LaunchError):
    """A process of the graph exited while the graph was meant to be running."""

    def __init__(self, name: str, returncode: int) -> None:
        self.name = name
        self.returncode = returncode
        super().__init__(f'node {name!r} exited with {describe_returncode(returncode)}')


def describe_returncode(code: int) -> str:
    """``'code 1'`` or ``'signal SIGKILL'`` for a Popen return code."""
    if code < 0:
        try:
            return f'signal {signal.Signals(-code).name}'
        except ValueError:
            return f'signal {-code}'
    return f'code {code}'


def load_parameters(node: NodeLaunch, env: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The parameters of ``node``: its config files in order, then its inline parameters.

    A config file holds ``<node_name>:`` or ``/**:`` with a ``ros__parameters`` mapping (the
    ``ros2 run --params-file`` format); the first key's parameters are taken.

    Raises:
        LaunchError: a named config file is missing or malformed.
    """
    merged: dict[str, Any] = {}
    for filename in node.config:
        try:
            path = package_share(node.package, env) / 'config' / filename
        except FileNotFoundError as exc:
            raise LaunchError(str(exc)) from None
        if not path.is_file():
            msg = f'{node.name}: parameter file {path} does not exist'
            raise LaunchError(msg)
        with path.open() as stream:
            document = yaml.safe_load(stream) or {}
        sections = [v for v in document.values() if isinstance(v, dict)]
        if not sections or not isinstance(sections[0].get('ros__parameters', {}), dict):
            msg = f'{node.name}: {path} has no <node>: ros__parameters: mapping'
            raise LaunchError(msg)
        merged.update(sections[0].get('ros__parameters') or {})
    merged.update(node.parameters)
    return merged


def node_command(node: NodeLaunch, namespace: str, params_file: Path | None,
                 env: Mapping[str, str] | None = None) -> list[str]:
    """The command line that starts ``node``, as ``ros2 run`` would build it."""
    command = [str(find_executable(node.package, node.executable, env)), *node.arguments]
    if node.ros:
        command += ['--ros-args', '-r', f'__node:={node.name}']
        if namespace:
            command += ['-r', f'__ns:={namespace}']
        for source, target in node.remappings.items():
            command += ['-r', f'{source}:={target}']
        if params_file is not None:
            command += ['--params-file', str(params_file)]
    return command


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_prctl = ctypes.CDLL(ctypes.util.find_library('c'), use_errno=True).prctl
_prctl.argtypes = (ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong)
_prctl.restype = ctypes.c_int


def _bound_to(parent: int) -> Callable[[], None]:
    """A ``preexec_fn``: the child gets SIGTERM when ``parent`` (the launcher) dies.

    The death signal follows the thread that forked the child, so start processes from a
    thread that lives as long as the graph (the launcher's callers use the main thread).
    """
    def preexec() -> None:
        if _prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) != 0:
            os._exit(126)
        if os.getppid() != parent:  # the launcher died before the prctl took hold
            os._exit(126)
    return preexec


class _Process:
    def __init__(self, node: NodeLaunch, popen: subprocess.Popen[bytes],
                 reader: threading.Thread) -> None:
        self.node = node
        self.popen = popen
        self.reader = reader


class Launcher:
    """Starts, watches and stops the processes of a graph.

    Use as a context manager: the processes are stopped on exit, whatever happens inside.

    Args:
        nodes: the graph, in start order (from :func:`build_graph`).
        namespace: namespace applied to every ROS node.
        domain_id: ``ROS_DOMAIN_ID`` for every process (default: the caller's or 42).
        output: where prefixed log lines go (default: standard output).
        ready_timeout: seconds to wait for a non-ROS process's ``ready_path``.
    """

    def __init__(self, nodes: Sequence[NodeLaunch], namespace: str = '',
                 domain_id: int | None = None, output: IO[str] | None = None,
                 ready_timeout: float = 15.0) -> None:
        self.nodes = list(nodes)
        self.namespace = ('/' + namespace.strip('/')) if namespace.strip('/') else ''
        self.env = node_env(domain_id)
        self.domain_id = int(self.env['ROS_DOMAIN_ID'])
        self.output = output if output is not None else sys.stdout
        self.ready_timeout = ready_timeout
        self._processes: list[_Process] = []
        self._lock = threading.Lock()
        self._tmp = tempfile.TemporaryDirectory(prefix='myrmex-launch-')
        width = max([len('launch'), *(len(n.name) for n in self.nodes)])
        self._width = width

    def __enter__(self) -> Launcher:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def emit(self, name: str, line: str) -> None:
        """Write one log line prefixed with ``[name]``."""
        with self._lock:
            self.output.write(f'[{name:<{self._width}}] {line}\n')
            self.output.flush()

    def _pump(self, name: str, stream: IO[bytes]) -> None:
        for raw in iter(stream.readline, b''):
            self.emit(name, raw.decode(errors='replace').rstrip('\n'))
        stream.close()

    def _params_file(self, node: NodeLaunch) -> Path | None:
        if not node.ros:
            return None
        parameters = load_parameters(node, self.env)
        path = Path(self._tmp.name) / f'{node.name}.yaml'
        with path.open('w') as stream:
            yaml.safe_dump({'/**': {'ros__parameters': parameters}}, stream)
        return path

    def start(self) -> None:
        """Start every process in order; raise :class:`LaunchError` (after stopping) on failure."""
        try:
            for node in self.nodes:
                command = node_command(node, self.namespace, self._params_file(node), self.env)
                if node.ready_path:
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(node.ready_path)
                popen = subprocess.Popen(
                    command, env=self.env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT, start_new_session=True,
                    # Safe with the log threads: it takes no lock (a prctl and a getppid).
                    preexec_fn=_bound_to(os.getpid()))  # noqa: PLW1509
                assert popen.stdout is not None
                reader = threading.Thread(target=self._pump, args=(node.name, popen.stdout),
                                          name=f'log-{node.name}', daemon=True)
                reader.start()
                self._processes.append(_Process(node, popen, reader))
                self.emit('launch', f'started {node.name} (pid {popen.pid}): '
                          + shlex.join(command))
                if node.ready_path:
                    self._wait_ready(node, popen)
        except (LaunchError, FileNotFoundError, OSError) as exc:
            self.stop()
            raise LaunchError(str(exc)) from None

    def _wait_ready(self, node: NodeLaunch, popen: subprocess.Popen[bytes]) -> None:
        deadline = time.monotonic() + self.ready_timeout
        assert node.ready_path is not None
        while not os.path.exists(node.ready_path):
            if popen.poll() is not None:
                raise NodeDiedError(node.name, popen.returncode)
            if time.monotonic() > deadline:
                msg = f'{node.name} did not create {node.ready_path} in {self.ready_timeout} s'
                raise LaunchError(msg)
            time.sleep(0.02)

    @property
    def pids(self) -> dict[str, int]:
        """Process id of every started process, by node name."""
        return {p.node.name: p.popen.pid for p in self._processes}

    def check(self) -> None:
        """Raise :class:`NodeDiedError` for the first process that has exited."""
        for process in self._processes:
            code = process.popen.poll()
            if code is not None:
                raise NodeDiedError(process.node.name, code)

    def wait(self, duration: float | None = None, poll: float = 0.1) -> None:
        """Block until ``duration`` seconds pass (forever if ``None``) or a process exits.

        Raises:
            NodeDiedError: a process exited first.
        """
        deadline = None if duration is None else time.monotonic() + duration
        while deadline is None or time.monotonic() < deadline:
            self.check()
            time.sleep(poll)

    def stop(self, timeout: float = 8.0) -> dict[str, int]:
        """Stop every process (SIGTERM, then SIGKILL); return exit codes by name.

        SIGTERM, not SIGINT: a running node shuts down on either (rclpy's handler, the
        emulators' wakeup pipe), but a Python process still importing its modules dies
        silently on SIGTERM where SIGINT prints a KeyboardInterrupt traceback.
        """
        codes: dict[str, int] = {}
        running = [p for p in reversed(self._processes) if p.popen.poll() is None]
        for sig, wait_s in ((signal.SIGTERM, timeout), (signal.SIGKILL, 3.0)):
            for process in running:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(process.popen.pid, sig)
            deadline = time.monotonic() + wait_s
            for process in running:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    process.popen.wait(max(0.0, deadline - time.monotonic()))
            running = [p for p in running if p.popen.poll() is None]
            if not running:
                break
        for process in self._processes:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.popen.pid, signal.SIGKILL)
            process.popen.wait()
            process.reader.join(timeout=2.0)
            codes[process.node.name] = process.popen.returncode
        self._processes.clear()
        self._tmp.cleanup()
        return codes
