"""Timing of the servo bus: the paper's 72 ms round-robin of one HMI frame per servo.

Myrmex drives its 18 HSR-5990TG servos on one half-duplex line at 19200 baud, 8N2. One
HMI transaction is a 7-byte frame (header, command, two parameters, checksum, and two
reply slots the servo fills in), 7 × 11 bits / 19200 baud = 4.01 ms, and a pass over all
18 servos takes 72.2 ms: the paper's "72 ms for complete actuation" (Section III).

:class:`BusSchedule` says which servo's frame completes when: at the end of frame ``n``
servo ``n mod 18`` takes its latest commanded position and reports its position, so a
command reaches the last servo up to one pass later and each read-back is up to one pass
old.
"""

from __future__ import annotations

import math

__all__ = ['HMI_BAUD', 'HMI_BITS_PER_BYTE', 'HMI_FRAME_BYTES', 'BusSchedule', 'hmi_frame_time']

HMI_BAUD = 19200
HMI_FRAME_BYTES = 7
HMI_BITS_PER_BYTE = 11  # start + 8 data + 2 stop


def hmi_frame_time(baud: int = HMI_BAUD) -> float:
    """Wire time of one HMI transaction, s (4.01 ms at 19200 baud)."""
    return HMI_FRAME_BYTES * HMI_BITS_PER_BYTE / baud


class BusSchedule:
    """Round-robin frame schedule of ``n_servos`` servos on one line.

    Args:
        n_servos: servos on the bus, served in index order.
        frame_time: duration of one transaction, s.
        t0: time at which the first frame starts, s.
    """

    def __init__(self, n_servos: int, frame_time: float = hmi_frame_time(),
                 t0: float = 0.0) -> None:
        if n_servos <= 0 or frame_time <= 0.0:
            msg = f'bus: need n_servos > 0 and frame_time > 0, got {n_servos}, {frame_time}'
            raise ValueError(msg)
        self.n_servos = n_servos
        self.frame_time = frame_time
        self.t0 = t0
        self._done = 0  # frames completed so far

    @property
    def cycle_time(self) -> float:
        """Time for one pass over every servo, s (72.2 ms for 18 HMI servos)."""
        return self.n_servos * self.frame_time

    def advance(self, t: float) -> list[int]:
        """Servo indices whose frame completed in ``(last t, t]``, in order of completion."""
        total = math.floor((t - self.t0) / self.frame_time + 1e-9)
        if total <= self._done:
            return []
        served = [n % self.n_servos for n in range(self._done, total)]
        self._done = total
        return served
