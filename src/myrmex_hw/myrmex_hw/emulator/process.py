"""An emulator served in a child process of its own, driven from the parent over a pipe.

An emulator thread in a test's process shares that process's interpreter lock with the
test's ROS executor: whenever the executor's thread holds the lock and the kernel takes
its CPU away (a loaded machine), the emulated devices stop answering, and a driver rightly
counts readings missing that real hardware would have sent. In a process of its own (a
fresh interpreter, started with ``spawn``, so no DDS thread of the parent is copied) the
emulator waits only for a CPU. :class:`EmulatorProcess` builds the device there, serves it,
and forwards calls: ``call('inject', fault)``, ``call('applied')`` (an attribute's value).

Example::

    with EmulatorProcess(ServoEmulator, 'hmi', range(1, 19), link='/tmp/bus') as emu:
        emu.call('inject', Fault('silent', servo=5))
"""

from __future__ import annotations

from collections.abc import Callable
import multiprocessing
from multiprocessing.connection import Connection
from typing import Any, Self

__all__ = ['EmulatorProcess']

#: Seconds the parent waits for the child to start, answer a call, or stop.
TIMEOUT = 30.0


def _serve(conn: Connection, factory: Callable[..., Any], args: tuple[Any, ...],
           kwargs: dict[str, Any]) -> None:
    try:
        device = factory(*args, **kwargs)
    except (OSError, ValueError) as exc:
        conn.send(('error', f'{type(exc).__name__}: {exc}'))
        return
    device.start()
    conn.send(('ok', device.path))
    try:
        while True:
            try:
                name, call_args = conn.recv()
            except EOFError:
                return  # the parent is gone
            if name == 'stop':
                return
            try:
                value = getattr(device, name)
                conn.send(('ok', value(*call_args) if callable(value) else value))
            except (AttributeError, TypeError, ValueError) as exc:
                conn.send(('error', f'{name}: {type(exc).__name__}: {exc}'))
    finally:
        device.stop()
        conn.close()


class EmulatorProcess:
    """A :class:`~myrmex_hw.emulator.pty_link.PtyDevice` in a child process.

    Args:
        factory: the device class (or any importable callable returning a started-able
            device); built in the child as ``factory(*args, **kwargs)``.
        args, kwargs: its arguments (picklable).

    Raises:
        RuntimeError: the device could not be built, or the child did not answer.
    """

    def __init__(self, factory: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        ctx = multiprocessing.get_context('spawn')
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, factory, args, kwargs),
                                 name='emulator', daemon=True)
        self._proc.start()
        child.close()
        self.path: str = self._receive('start')

    def _receive(self, what: str) -> Any:
        if not self._conn.poll(TIMEOUT):
            self.stop()
            msg = f'emulator process: no answer to {what} within {TIMEOUT} s'
            raise RuntimeError(msg)
        try:
            status, value = self._conn.recv()
        except EOFError:
            msg = f'emulator process ended during {what} (exit code {self._proc.exitcode})'
            raise RuntimeError(msg) from None
        if status != 'ok':
            msg = f'emulator process: {value}'
            raise RuntimeError(msg)
        return value

    def call(self, name: str, *args: Any) -> Any:
        """Call the device's method ``name`` in the child (or read its attribute)."""
        self._conn.send((name, args))
        return self._receive(name)

    def stop(self) -> None:
        """Stop the device (its pty goes) and end the child; never raises."""
        if self._proc.is_alive():
            try:
                self._conn.send(('stop', ()))
            except (BrokenPipeError, OSError):
                pass  # the child already closed its end; join or kill below
            self._proc.join(TIMEOUT)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(TIMEOUT)
        self._conn.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
