"""Injectable faults shared by the emulators, and their command-line syntax."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
import random
import signal
import sys
import threading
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


def serve_until_signalled(emulator: Any, fault_texts: Sequence[str],
                          parser: argparse.ArgumentParser) -> int:
    """Run an emulator from its command line until SIGINT or SIGTERM; return the exit code.

    Injects the ``--fault`` options (a bad one is a usage error), starts the emulator,
    prints the pty path it serves on standard output and stops it on a signal.
    """
    try:
        for text in fault_texts:
            emulator.inject(parse_fault(text))
    except ValueError as exc:
        emulator.stop()
        parser.error(str(exc))
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    emulator.start()
    sys.stdout.write(emulator.path + '\n')
    sys.stdout.flush()
    while not done.wait(0.5):
        pass
    emulator.stop()
    return 0
