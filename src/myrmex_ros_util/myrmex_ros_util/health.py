"""Diagnostics that say what is true now: windowed rates, levels, a stalled-clock watch.

Pure Python (no ROS). A node counts good and bad events in a :class:`WindowedRate` (a sliding
window of ``window`` seconds), turns the rate of bad events into a level with
:func:`level_from_ratio`, and lets :class:`Report` decide when to publish: at once when
the level or message changes, otherwise every ``period``. So a WARN clears by itself once
the window holds no more faults, and a new fault is on ``/diagnostics`` within one check.
:class:`ClockWatch` sees a node clock that stopped (``/clock`` gone) against wall time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import math

__all__ = ['ERROR', 'OK', 'STALE', 'WARN', 'ClockWatch', 'Report', 'WindowedRate',
           'level_from_ratio', 'worst']

# The levels of diagnostic_msgs/DiagnosticStatus (bytes there), as plain ints here.
OK, WARN, ERROR, STALE = 0, 1, 2, 3


def worst(*levels: int) -> int:
    """The most severe of ``levels`` (OK if none)."""
    return max(levels, default=OK)


def level_from_ratio(ratio: float, warn: float, error: float) -> int:
    """OK below ``warn``, WARN from ``warn``, ERROR from ``error`` (fractions 0..1).

    A ratio of 0 is always OK, so ``warn`` = 0 means "any bad event warns".
    """
    if not ratio > 0.0:
        return OK
    if ratio >= error:
        return ERROR
    if ratio >= warn:
        return WARN
    return OK


@dataclass
class WindowedRate:
    """Good and bad events in the last ``window`` seconds (of any monotonic time).

    Attributes:
        window: length of the window, s.
    """

    window: float = 1.0
    _events: deque[tuple[float, int, int]] = field(default_factory=deque, repr=False)
    _good: int = 0
    _bad: int = 0

    def add(self, t: float, good: int = 0, bad: int = 0) -> None:
        """Record ``good`` and ``bad`` events at time ``t`` (s)."""
        self._expire(t)
        if good or bad:
            self._events.append((t, good, bad))
            self._good += good
            self._bad += bad

    def _expire(self, t: float) -> None:
        while self._events and (self._events[0][0] <= t - self.window or self._events[0][0] > t):
            _, g, b = self._events.popleft()
            self._good -= g
            self._bad -= b

    def counts(self, t: float) -> tuple[int, int]:
        """(good, bad) events in the window ending at ``t``."""
        self._expire(t)
        return self._good, self._bad

    def bad_ratio(self, t: float) -> float:
        """Fraction of bad events in the window (0 when it holds none)."""
        good, bad = self.counts(t)
        total = good + bad
        return bad / total if total else 0.0

    def clear(self) -> None:
        """Forget every event."""
        self._events.clear()
        self._good = self._bad = 0


@dataclass
class ClockWatch:
    """Sees the node clock stand still while wall time goes on.

    Attributes:
        timeout: wall seconds without the node clock moving that count as stopped.
    """

    timeout: float = 1.0
    _node_t: float | None = None
    _wall_t: float = 0.0

    def stalled_for(self, node_t: float, wall_t: float) -> float:
        """Wall seconds the node clock has not moved (0 while it moves)."""
        if self._node_t is None or node_t != self._node_t:
            self._node_t, self._wall_t = node_t, wall_t
            return 0.0
        return wall_t - self._wall_t

    def stopped(self, node_t: float, wall_t: float) -> bool:
        """Whether the node clock has stood still for longer than :attr:`timeout`."""
        return self.stalled_for(node_t, wall_t) > self.timeout


@dataclass
class Report:
    """When to publish a status: on any change of level or message, else every ``period``.

    Attributes:
        period: seconds (wall) between repeats of an unchanged status.
    """

    period: float = 1.0
    _last: tuple[int, str] | None = None
    _last_t: float = -math.inf

    def due(self, level: int, message: str, wall_t: float) -> bool:
        """Whether the status (``level``, ``message``) should be published at ``wall_t``.

        Returns True (and remembers it as published) on a change or when ``period`` elapsed.
        """
        if (level, message) != self._last or wall_t - self._last_t >= self.period:
            self._last, self._last_t = (level, message), wall_t
            return True
        return False
