"""Stamps for IMU samples from the board's own clock, mapped onto the host clock.

The board stamps every frame with ``millis() mod 65536``. Frames reach the node in bursts
(USB latency, a busy executor), so stamping with the time of arrival gives intervals of
0 followed by tens of milliseconds, and the filter downstream integrates the gyro over
those. The board's clock has the true spacing; only its offset to the host clock is
unknown. Arrival is always later than the sample, by the link latency plus queueing, so
the smallest ``host − board`` seen is the best offset estimate: it drops at once to any
lower value and rises only slowly, to follow a board clock that runs slow (the ATmega328's
resonator is good to about 0.5 %). A gap or a jump back in the board time (a reset, a
reconnect) starts the mapping again.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ['BoardClock']

_WRAP_MS = 1 << 16
_MIN_STEP = 1e-6


@dataclass
class BoardClock:
    """Maps board milliseconds (mod 65536) to host-clock seconds.

    Attributes:
        max_slew: how fast the offset may rise, s per s of board time (covers the board
            clock running slow and the latency creeping up).
        reset_gap: a board-time step (s) larger than this, forward or back, restarts.
    """

    max_slew: float = 0.005
    reset_gap: float = 2.0
    _last_ms: int | None = None
    _board_s: float = 0.0
    _offset: float = 0.0
    _last_stamp: float = float('-inf')
    resets: int = 0

    def stamp(self, t_ms: int, host_s: float) -> float:
        """Host-clock time (s) at which the board took the sample stamped ``t_ms``.

        Args:
            t_ms: the frame's board time, ms modulo 65536.
            host_s: host-clock time (s) of the frame's arrival.
        """
        if self._last_ms is None:
            return self._restart(t_ms, host_s)
        step = ((t_ms - self._last_ms) % _WRAP_MS) / 1000.0
        if step > self.reset_gap:
            self.resets += 1
            return self._restart(t_ms, host_s)
        self._last_ms = t_ms
        self._board_s += step
        candidate = host_s - self._board_s
        if candidate < self._offset:
            self._offset = candidate
        else:
            self._offset += min(candidate - self._offset, self.max_slew * step)
        if candidate - self._offset > self.reset_gap:
            self.resets += 1
            return self._restart(t_ms, host_s)
        # While the first offsets are still too high, a lower one can map a sample before its
        # predecessor; keep the stamps strictly increasing and never after the arrival.
        self._last_stamp = min(host_s, max(self._board_s + self._offset,
                                           self._last_stamp + _MIN_STEP))
        return self._last_stamp

    def _restart(self, t_ms: int, host_s: float) -> float:
        self._last_ms = t_ms
        self._board_s = 0.0
        self._offset = host_s
        self._last_stamp = host_s
        return host_s
