"""The one rule for trusting a message's header stamp, judged against the node clock.

A stamp is accepted when ``now - max_age <= stamp <= now + future_tolerance``; anything
else is rejected with a reason, counted, and never becomes the reference for later samples.
With ``ordered`` a stamp must also come after the last accepted one (a sensor stream); a
reference that the clock has left behind in the future (the clock jumped back: a simulator
restart, a bag looped) is forgotten, so the stream recovers on its own when good samples
return. :func:`fresh` judges an age both ways: a sample from the future is not fresh.

Pure Python (no ROS): nodes pass their clock's time in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

__all__ = ['DEFAULT_FUTURE_TOLERANCE', 'DEFAULT_MAX_AGE', 'StampGate', 'fresh']

#: s: twice a lockstep burst (the samples of one 75 ms control period) ahead of /clock.
DEFAULT_FUTURE_TOLERANCE = 0.2
DEFAULT_MAX_AGE = 1.0  # s: older samples are history, not state


def fresh(stamp: float | None, now: float, timeout: float,
          future_tolerance: float = DEFAULT_FUTURE_TOLERANCE) -> bool:
    """Whether a sample stamped ``stamp`` (s) is current at ``now`` (s), judged both ways.

    ``timeout`` <= 0 disables the age bound (never the future bound). ``None`` is not fresh.
    """
    if stamp is None or not math.isfinite(stamp):
        return False
    age = now - stamp
    if age < -future_tolerance:
        return False
    return timeout <= 0.0 or age <= timeout


@dataclass
class StampGate:
    """Judges the stamps of one input stream against the node clock.

    Attributes:
        future_tolerance: a stamp this far (s) ahead of the clock is still accepted.
        max_age: a stamp older than this (s) is rejected; 0 disables the bound.
        ordered: stamps must increase (a sensor stream integrated over its stamps).
        last: the last accepted stamp (s), the reference of ``ordered``.
        rejected: rejections so far.
        last_reason: why the last rejection happened ('' if none yet).
        step: seconds from the previous accepted stamp to the last accepted one (None for
            the first, or after the reference was forgotten).
    """

    future_tolerance: float = DEFAULT_FUTURE_TOLERANCE
    max_age: float = DEFAULT_MAX_AGE
    ordered: bool = False
    last: float | None = None
    rejected: int = 0
    last_reason: str = ''
    step: float | None = None
    _forgotten: int = field(default=0, repr=False)

    def check(self, stamp: float, now: float) -> str:
        """Judge ``stamp`` (s) at clock time ``now`` (s): '' if accepted, else the reason.

        An accepted stamp becomes :attr:`last`; a rejected one changes nothing but the count.
        """
        reason = self._reason(stamp, now)
        if reason:
            self.rejected += 1
            self.last_reason = reason
            return reason
        self.step = None if self.last is None else stamp - self.last
        self.last = stamp
        return ''

    def _reason(self, stamp: float, now: float) -> str:
        if not math.isfinite(stamp):
            return f'stamp {stamp!r} is not finite'
        if stamp > now + self.future_tolerance:
            return (f'stamp {stamp:.6f} s is {stamp - now:.3f} s in the future of the clock '
                    f'({now:.6f} s; tolerance {self.future_tolerance} s)')
        if self.max_age > 0.0 and stamp < now - self.max_age:
            return (f'stamp {stamp:.6f} s is {now - stamp:.3f} s old (limit {self.max_age} s)')
        if self.ordered and self.last is not None:
            if self.last > now + self.future_tolerance:
                self.last = None  # the clock went back past the reference: start again
                self._forgotten += 1
            elif stamp <= self.last:
                return f'stamp {stamp:.6f} s not after the previous {self.last:.6f} s'
        return ''

    @property
    def restarts(self) -> int:
        """How often the reference was forgotten because the clock went back past it."""
        return self._forgotten
