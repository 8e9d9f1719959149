"""One ``/diagnostics`` status per node, checked on wall time, published on change.

:class:`DiagnosticsReporter` asks the node for its status every ``check_period`` wall
seconds (a steady-clock timer, so it keeps running when ``/clock`` stops), publishes it at
once when the level or message changes and otherwise every ``period``
(:class:`~myrmex_ros_util.health.Report`). Under ``use_sim_time`` it also watches the
node clock: a clock that has not moved for ``clock_timeout`` wall seconds (the simulator died
or paused) turns the status into an ERROR saying so. rclpy is imported only when a reporter
is built.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import time
from typing import Any

from myrmex_ros_util.health import ERROR, OK, WARN, ClockWatch, Report

__all__ = ['CHECK_PERIOD', 'CLOCK_TIMEOUT', 'DiagnosticsReporter', 'Status', 'diagnostic_array',
           'input_status']

CHECK_PERIOD = 0.1  # s (wall) between status checks: a change is published within this
CLOCK_TIMEOUT = 0.8  # s (wall) of a node clock standing still before it is reported

#: (level, message, values) of a status; level is a DiagnosticStatus level (0..3).
Status = tuple[int, str, Mapping[str, object]]


class DiagnosticsReporter:
    """Publishes a node's status on ``/diagnostics``.

    Args:
        node: the rclpy node.
        name, hardware_id: fields of the DiagnosticStatus.
        compute: called with the node clock time (ns); returns the status now.
        period: wall seconds between repeats of an unchanged status.
        publisher: an existing ``/diagnostics`` publisher (default: one is created).
        check_period: wall seconds between checks.
        clock_timeout: wall seconds a stopped sim clock is tolerated.
    """

    def __init__(self, node: Any, name: str, hardware_id: str,
                 compute: Callable[[int], Status], period: float = 1.0,
                 publisher: Any = None, check_period: float = CHECK_PERIOD,
                 clock_timeout: float = CLOCK_TIMEOUT) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.clock import Clock
        from rclpy.clock_type import ClockType
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.node = node
        self.name = name
        self.hardware_id = hardware_id
        self.compute = compute
        self.report = Report(period)
        self.watch = ClockWatch(clock_timeout)
        self.sim_time = bool(node.get_parameter('use_sim_time').value)
        self.publisher = publisher if publisher is not None else node.create_publisher(
            DiagnosticArray, '/diagnostics',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))  # type: ignore[no-untyped-call]
        self.timer = node.create_timer(check_period, self.check,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.last_level = -1

    def status(self) -> Status:
        """The status now, the stopped-clock check included."""
        now_ns = self.node.get_clock().now().nanoseconds
        level, message, values = self.compute(now_ns)
        if self.sim_time:
            stalled = self.watch.stalled_for(now_ns, time.monotonic())
            if stalled > self.watch.timeout:
                level = ERROR
                message = (f'clock stopped: node time {now_ns * 1e-9:.3f} s has not moved for '
                           f'{stalled:.1f} s (no /clock?); ' + message)
        return level, message, values

    def check(self) -> None:
        """Compute the status; publish it if it changed or is due."""
        level, message, values = self.status()
        if not self.report.due(level, message, time.monotonic()):
            return
        self.last_level = level
        self.publisher.publish(diagnostic_array(
            self.node.get_clock().now().to_msg(), self.name, self.hardware_id,
            (level, message, values)))


def input_status(now_ns: int, last_ns: int | None, timeout: float, topic: str,
                 refusal: str = '') -> tuple[int, str]:
    """Level and message of a node fed by ``topic``: WARN before its first message, ERROR
    once the last is more than ``timeout`` s old (node clock, ns), WARN after a refused one
    (``refusal``, its reason), OK otherwise."""
    if last_ns is None:
        return WARN, f'no {topic} received yet'
    if now_ns - last_ns > timeout * 1e9:
        return ERROR, f'{topic} stale: last {(now_ns - last_ns) * 1e-9:.2f} s ago'
    if refusal:
        return WARN, f'refused {topic}: {refusal}'
    return OK, 'ok'


def diagnostic_array(stamp: Any, name: str, hardware_id: str, status: Status) -> Any:
    """The ``DiagnosticArray`` of one status, stamped ``stamp`` (a ``Time`` message)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from std_msgs.msg import Header

    level, message, values = status
    # The level field is a byte: an int would be serialised as garbage, not as the level.
    msg = DiagnosticStatus(level=bytes((level,)), name=name, hardware_id=hardware_id,
                           message=message)
    msg.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return DiagnosticArray(header=Header(stamp=stamp), status=[msg])
