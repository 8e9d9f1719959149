"""Shared fixtures: an isolated DDS domain per test, node processes, in-process rclpy nodes.

Every test that speaks DDS gets its own ``ROS_DOMAIN_ID`` (held with a lock file, so
concurrent test runs on one machine never share one) and discovery on localhost only.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import io
import os
from pathlib import Path
import signal
import threading

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
# The commands the tests start and interrupt get SIGINT's default disposition, as from a
# terminal: a suite started as a background job of a non-interactive shell (a CI script's
# `&`) has it ignored, every child would inherit that, and a Ctrl-C sent before a child installs
# its own handler would be lost.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

from myrmex_bringup.env import reserve_domain
from myrmex_bringup.graph import NodeLaunch
from myrmex_bringup.launcher import Launcher
from support.ros import RclpyHarness

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID reserved for this test."""
    with reserve_domain() as domain:
        yield domain


@pytest.fixture
def rclpy_context(ros_domain: int) -> Iterator[RclpyHarness]:
    """In-process nodes on a private rclpy context in the test's own domain."""
    harness = RclpyHarness(ros_domain)
    try:
        yield harness
    finally:
        harness.close()


class _Capture(io.StringIO):
    """Thread-safe log sink that also keeps every line."""

    def __init__(self) -> None:
        super().__init__()
        self._guard = threading.Lock()

    def write(self, text: str) -> int:
        with self._guard:
            return super().write(text)

    def text(self) -> str:
        with self._guard:
            return self.getvalue()


def node_names(harness: RclpyHarness) -> set[str]:
    """Fully qualified names of the nodes the harness can see in the graph."""
    names = set()
    probe = harness._nodes[0] if harness._nodes else harness.node('_probe')
    for name, namespace in probe.get_node_names_and_namespaces():
        names.add((namespace.rstrip('/') + '/' + name) if namespace != '/' else '/' + name)
    return names


def topic_names(harness: RclpyHarness) -> set[str]:
    """Names of the topics the harness can see in the graph."""
    probe = harness._nodes[0] if harness._nodes else harness.node('_probe')
    return {name for name, _ in probe.get_topic_names_and_types()}


class GraphProcesses:
    """The processes started by :func:`launch_nodes`, with their captured log."""

    def __init__(self, launcher: Launcher, log: _Capture) -> None:
        self.launcher = launcher
        self._log = log

    @property
    def log(self) -> str:
        """Everything the processes printed so far, prefixed by node name."""
        return self._log.text()

    def check(self) -> None:
        """Fail the test if any process has exited."""
        try:
            self.launcher.check()
        except Exception as exc:
            pytest.fail(f'{exc}\n--- process log ---\n{self.log}')


@pytest.fixture
def launch_nodes(rclpy_context: RclpyHarness) -> Iterator[Callable[..., GraphProcesses]]:
    """Start installed executables as processes in the test's domain; always torn down.

    Call it with a list of :class:`NodeLaunch` (see ``myrmex_bringup.graph``), the
    namespace, and what to wait for: every ROS node of the list in the graph (always) and
    ``wait_topics`` among the graph's topics, within ``timeout`` seconds. A failure reports
    the processes' output.
    """
    started: list[Launcher] = []

    def start(nodes: Sequence[NodeLaunch], namespace: str = '',
              wait_topics: Sequence[str] = (), timeout: float = 30.0) -> GraphProcesses:
        log = _Capture()
        launcher = Launcher(nodes, namespace, rclpy_context.domain_id, output=log)
        started.append(launcher)
        try:
            launcher.start()
        except Exception as exc:
            pytest.fail(f'could not start the graph: {exc}\n--- process log ---\n{log.text()}')
        processes = GraphProcesses(launcher, log)
        prefix = launcher.namespace
        wanted_nodes = {f'{prefix}/{n.name}' for n in nodes if n.ros}
        wanted_topics = {t if t.startswith('/') else f'{prefix}/{t}' for t in wait_topics}

        def ready() -> bool:
            processes.check()
            return (wanted_nodes <= node_names(rclpy_context)
                    and wanted_topics <= topic_names(rclpy_context))

        if not rclpy_context.spin_until(ready, timeout):
            missing = sorted((wanted_nodes - node_names(rclpy_context))
                             | (wanted_topics - topic_names(rclpy_context)))
            pytest.fail(f'not in the graph after {timeout} s: {", ".join(missing)}\n'
                        f'--- process log ---\n{log.text()}')
        return processes

    try:
        yield start
    finally:
        for launcher in reversed(started):
            launcher.stop()
