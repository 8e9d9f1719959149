"""In-process rclpy for tests: a private context in a given domain, with a spinning helper."""

from __future__ import annotations

from collections.abc import Callable
import time
from typing import Any

__all__ = ['RclpyHarness']


class RclpyHarness:
    """In-process rclpy on a private context in the test's domain.

    Attributes:
        context: the private ``rclpy.Context``.
        executor: a ``SingleThreadedExecutor`` on that context.
        domain_id: the test's ROS domain.
    """

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.domain_id = domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self._nodes: list[Any] = []

    @property
    def nodes(self) -> tuple[Any, ...]:
        """The nodes this harness created or spins (test probes, in-process nodes)."""
        return tuple(self._nodes)

    def add(self, node: Any) -> Any:
        """Spin ``node`` on the harness executor and destroy it at teardown; returns it."""
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def node(self, name: str, **kwargs: Any) -> Any:
        """A plain ``rclpy.node.Node`` on the private context (for probes and test clients)."""
        from rclpy.node import Node

        return self.add(Node(name, context=self.context, **kwargs))

    def spin_for(self, seconds: float) -> None:
        """Spin the executor for ``seconds`` of wall time."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Spin until ``predicate()`` is true or ``timeout`` wall seconds pass; returns it."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return bool(predicate())
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def close(self) -> None:
        import rclpy

        for node in reversed(self._nodes):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
