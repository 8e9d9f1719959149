"""Run and spin a node, surviving the rclpy wheels' occasional failure to convert a message.

Under heavy CPU load the Jazzy rclpy wheels sometimes raise ``RuntimeError: Unable to convert
call argument '0' to Python object`` from ``Subscription.take_message`` (the message taken
from DDS could not be turned into a Python object; compare ros2/rclpy#848 and
ros/joint_state_publisher#117). ``rclpy.spin`` lets it end the process, and the launcher then
stops the whole graph. :func:`spin` drops that one message, logs it (throttled, with a count)
and goes on. A callback that publishes while Ctrl-C or SIGTERM shuts the context down (rclpy's
signal handler does it between two Python statements) gets ``RuntimeError: Failed to publish:
publisher's context is invalid``; :func:`spin` takes that as the shutdown it is and returns.
Every other exception still ends the spin.

Every Myrmex node's ``main`` is :func:`run_node`: init, build the node, spin it with
:func:`spin`, shut down, and turn a configuration error at start into a fatal log line and exit
code 1. rclpy is imported inside :func:`run_node` only, so the kinematics package imports
without it.

Signals: rclpy handles SIGINT and SIGTERM on a thread of its own, which triggers every
executor's signal guard condition and then shuts the contexts down. :func:`run_node` joins that
thread (``uninstall_signal_handlers``) before it destroys anything: an executor freed while the
thread still walks the guard-condition list made ``rcl_trigger_guard_condition`` read freed
memory and the process die with SIGSEGV after Ctrl-C (seen under CPU load, where the thread is
descheduled between two triggers). A signal is never raised as ``KeyboardInterrupt`` inside a
callback or the cleanup either (that could cut a bag's chunk or footer in half): once the node
spins, SIGINT and SIGTERM only shut the context down and the spin returns between callbacks;
while the node is being built, SIGINT and SIGTERM interrupt it as ``KeyboardInterrupt``; while
it is being destroyed they are ignored. ``faulthandler`` is on, so a crash still prints the
Python stack of every thread to stderr (the launcher's log).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import faulthandler
import signal
import sys
from types import FrameType
from typing import Any

__all__ = ['TAKE_FAILURE', 'run_node', 'spin']

TAKE_FAILURE = 'Unable to convert call argument'


def spin(node: Any, executor: Any) -> int:
    """Spin ``node`` on ``executor`` until its context shuts down; return the messages dropped.

    Args:
        node: an ``rclpy.node.Node`` (or lifecycle node).
        executor: an rclpy executor on the node's context, e.g. ``SingleThreadedExecutor()``.

    Raises:
        Whatever the callbacks or the executor raise, except the take failure above and
        errors raised while the context shuts down.
    """
    executor.add_node(node)
    dropped = 0
    try:
        while node.context.ok():
            try:
                executor.spin_once(timeout_sec=0.5)
            except RuntimeError as exc:
                if not node.context.ok():
                    break  # shut down while a callback ran: its error is the shutdown's
                if TAKE_FAILURE not in str(exc):
                    raise
                dropped += 1
                node.get_logger().error(
                    f'a message taken from DDS could not be converted and was dropped '
                    f'({dropped} so far): {exc}', throttle_duration_sec=5.0)
    finally:
        executor.remove_node(node)
    return dropped


class _SignalPolicy:
    """The Python-level SIGINT/SIGTERM handler of :func:`run_node` (rclpy's chains to it).

    ``starting``: a signal raises ``KeyboardInterrupt`` (building the node is interrupted);
    ``running``: noted only (rclpy's thread shuts the context down, the spin returns);
    ``stopping``: noted only (the cleanup runs to its end).
    """

    def __init__(self) -> None:
        self.phase = 'starting'
        self.received: list[int] = []

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)
        if self.phase == 'starting':
            raise KeyboardInterrupt


def _enable_faulthandler() -> None:
    """Print every thread's Python stack to stderr on SIGSEGV, SIGFPE, SIGABRT, SIGBUS."""
    if faulthandler.is_enabled() or sys.stderr is None:
        return
    try:
        faulthandler.enable(all_threads=True)
    except (AttributeError, ValueError, OSError) as exc:  # stderr has no file descriptor
        sys.stderr.write(f'faulthandler not enabled: {exc}\n')


def run_node(name: str, make: Callable[[], Any],
             startup_errors: tuple[type[BaseException], ...],
             args: Sequence[str] | None = None,
             start: Callable[[Any], int] | None = None,
             cleanup: Callable[[Any], None] | None = None) -> int:
    """The ``main`` of a node: ``rclpy.init``, build, spin until shutdown; the exit code.

    Call it from the main thread (it sets the SIGINT and SIGTERM handlers; see the module
    docstring for what a signal does in each phase).

    Args:
        name: logger name for the start-up failure.
        make: builds the node (after ``rclpy.init``).
        startup_errors: exceptions of ``make`` that mean "cannot start" (a bad parameter, a
            missing file): logged fatal as ``cannot start: <error>``, exit code 1.
        args: command-line arguments for ``rclpy.init``.
        start: run on the built node before spinning (e.g. lifecycle autostart); a non-zero
            result is the exit code, without spinning.
        cleanup: run on the node before ``destroy_node``.

    Returns:
        0 after Ctrl-C, SIGTERM or a shutdown while starting; 1 or ``start``'s code on failure.
    """
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import (
        SignalHandlerOptions,
        get_current_signal_handlers_options,
        uninstall_signal_handlers,
    )
    from rclpy.utilities import ok

    _enable_faulthandler()
    policy = _SignalPolicy()
    # Before rclpy.init, so that rclpy's handlers chain to this one.
    previous = {sig: signal.signal(sig, policy) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    code = 0
    try:
        rclpy.init(args=None if args is None else list(args))
        # Made before the node, which can take a while: an executor made on a context a signal
        # has shut down fails half-built, with an error and a second one from its __del__.
        executor = SingleThreadedExecutor()
        try:
            node = make()
        except startup_errors as exc:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {exc}')
            return 1
        if start is not None:
            code = start(node)
        policy.phase = 'running'
        if code == 0 and not policy.received:
            spin(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if ok():
            raise
        # shut down by a signal while starting
    finally:
        policy.phase = 'stopping'
        if get_current_signal_handlers_options() != SignalHandlerOptions.NO:
            uninstall_signal_handlers()  # joins rclpy's signal thread
        if node is not None:
            if cleanup is not None:
                cleanup(node)
            node.destroy_node()
        rclpy.try_shutdown()  # type: ignore[attr-defined]  # exported, not in __all__
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
