"""Injectable faults shared by the emulators, and their command-line syntax."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
import os
import random
import signal
import sys
from types import FrameType
from typing import Any

__all__ = ['FAULT_KINDS', 'Fault', 'parse_fault', 'serve_until_signalled']

FAULT_KINDS = ('drop', 'corrupt', 'delay', 'silent', 'vanish', 'lose', 'insert', 'saturate',
               'fail_flag')


@dataclass
class Fault:
    """One fault.

    Attributes:
        kind: ``drop`` (a reply is not sent), ``corrupt`` (one bit flipped on the wire),
            ``delay`` (replies ``delay`` s late), ``silent`` (servo stops answering),
            ``vanish`` (the port disappears for ``duration`` s, then comes back),
            ``lose`` (one byte of a reply never reaches the host), ``insert`` (one byte
            too many in a reply); IMU board only: ``saturate`` (the gyro reads 32767
            counts), ``fail_flag`` (the accelerometer and gyro read-failed flags set, their
            values garbage).
        servo: servo id it applies to, or None for every servo.
        rate: probability per frame (drop, corrupt, delay, lose, insert, saturate,
            fail_flag).
        delay: seconds (delay).
        duration: seconds (vanish); ``after`` s from injection.
        where: ``reply`` or ``request`` (corrupt): the byte flipped is in the servo's
            reply, or in the host's request as it crosses the wire (the servo then sees a
            bad checksum, and on a single wire the host reads the flipped echo).
        after: seconds from injection before the fault starts.
    """

    kind: str
    servo: int | None = None
    rate: float = 1.0
    delay: float = 0.0
    duration: float = 1.0
    where: str = 'reply'
    after: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            msg = f'unknown fault {self.kind!r} (expected one of {", ".join(FAULT_KINDS)})'
            raise ValueError(msg)
        if self.where not in ('reply', 'request'):
            msg = f'fault where={self.where!r}: expected reply or request'
            raise ValueError(msg)

    def hits(self, rng: random.Random, servo: int | None) -> bool:
        """Whether this fault applies to one frame of ``servo`` now."""
        if self.servo is not None and servo != self.servo:
            return False
        return self.rate >= 1.0 or rng.random() < self.rate


def parse_fault(text: str) -> Fault:
    """Parse ``KIND[:key=value,...]``, e.g. ``silent:servo=5`` or ``corrupt:rate=0.05``."""
    kind, _, rest = text.partition(':')
    kwargs: dict[str, object] = {}
    for item in filter(None, rest.split(',')):
        key, _, value = item.partition('=')
        if key == 'servo':
            kwargs[key] = int(value)
        elif key in ('rate', 'delay', 'duration', 'after'):
            kwargs[key] = float(value)
        elif key == 'where':
            kwargs[key] = value
        else:
            msg = f'fault {text!r}: unknown key {key!r}'
            raise ValueError(msg)
    return Fault(kind, **kwargs)  # type: ignore[arg-type]


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def serve_until_signalled(emulator: Any, fault_texts: Sequence[str],
                          parser: argparse.ArgumentParser) -> int:
    """Run an emulator from its command line until SIGINT or SIGTERM; return the exit code.

    Injects the ``--fault`` options (a bad one is a usage error), starts the emulator,
    prints the pty path it serves on standard output and stops it on a signal.

    The signal is read from a wakeup pipe, not acted on in a Python handler: a handler runs
    between any two bytecodes of the main thread, and one that sets a ``threading.Event``
    while that thread holds the Event's lock (inside ``Event.wait``) deadlocks, which left
    the emulator running for good after the kernel's SIGTERM of a killed launcher.
    """
    try:
        for text in fault_texts:
            emulator.inject(parse_fault(text))
    except ValueError as exc:
        emulator.stop()
        parser.error(str(exc))
    wakeup, notify = os.pipe()
    os.set_blocking(notify, False)
    previous_fd = signal.set_wakeup_fd(notify, warn_on_full_buffer=False)
    previous = {sig: signal.signal(sig, _ignore) for sig in STOP_SIGNALS}
    try:
        emulator.start()
        sys.stdout.write(emulator.path + '\n')
        sys.stdout.flush()
        while not set(os.read(wakeup, 64)) & set(STOP_SIGNALS):
            pass
    finally:
        emulator.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        signal.set_wakeup_fd(previous_fd)
        os.close(wakeup)
        os.close(notify)
    return 0


def _ignore(signum: int, frame: FrameType | None) -> None:
    """The Python side of a stop signal: nothing (the wakeup pipe carries it)."""
