"""Lockstep protocol: simulated time waits at every control tick for the controller.

With period ``P`` the simulation stops at every ``t = k·P`` (k = 0, 1, …) until a joint
command stamped ``>= k·P`` has been accepted, or until ``timeout`` wall-clock seconds have
passed; a timeout is counted and the simulation continues. Times are integer nanoseconds
of simulated time, so the boundaries are exact. The caller passes the wall-clock reading
in (a monotonic clock), which is only used for the timeout.
"""

from __future__ import annotations

__all__ = ['LockstepGate']


class LockstepGate:
    """Decides whether simulated time may advance past a lockstep boundary.

    Args:
        period_ns: controller period ``P``, ns of simulated time (> 0).
        timeout: wall-clock time to wait for a command at one boundary, s (> 0).
    """

    def __init__(self, period_ns: int, timeout: float) -> None:
        if period_ns <= 0 or timeout <= 0.0:
            msg = f'lockstep: need period > 0 and timeout > 0, got {period_ns} ns, {timeout} s'
            raise ValueError(msg)
        self.period_ns = period_ns
        self.timeout = timeout
        self.latest_stamp_ns = -1
        self.timeouts = 0
        self._passed_ns = -1
        self._waiting_since: float | None = None

    def note_command(self, stamp_ns: int) -> None:
        """Record an accepted command stamped ``stamp_ns`` (simulated time, ns)."""
        self.latest_stamp_ns = max(self.latest_stamp_ns, stamp_ns)

    def is_boundary(self, t_ns: int) -> bool:
        """``True`` if ``t_ns`` is a multiple of the period."""
        return t_ns % self.period_ns == 0

    def next_boundary(self, t_ns: int) -> int:
        """The first boundary strictly after ``t_ns``, ns."""
        return (t_ns // self.period_ns + 1) * self.period_ns

    def blocked(self, t_ns: int) -> bool:
        """``True`` if ``t_ns`` is an unpassed boundary that no command covers yet."""
        return (self.is_boundary(t_ns) and t_ns > self._passed_ns
                and self.latest_stamp_ns < t_ns)

    def may_pass(self, t_ns: int, wall: float) -> bool:
        """Whether simulated time may advance from ``t_ns``; starts or ends the wait.

        Args:
            t_ns: current simulated time, ns.
            wall: current monotonic wall-clock time, s.

        Returns:
            ``True`` if ``t_ns`` is not a boundary, a command stamped at or after it has
            arrived, or the wait has lasted ``timeout`` (then :attr:`timeouts` grows).
        """
        if not self.blocked(t_ns):
            if self.is_boundary(t_ns):
                self._passed_ns = max(self._passed_ns, t_ns)
            self._waiting_since = None
            return True
        if self._waiting_since is None:
            self._waiting_since = wall
            return False
        if wall - self._waiting_since >= self.timeout:
            self.timeouts += 1
            self._passed_ns = t_ns
            self._waiting_since = None
            return True
        return False

    @property
    def waiting_since(self) -> float | None:
        """Wall-clock time at which the current wait started, or ``None``."""
        return self._waiting_since
