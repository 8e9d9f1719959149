"""Gait patterns: which legs swing at which phase of the cycle (no ROS).

Each leg ``i`` has a phase offset ``o_i`` (:data:`PATTERNS`); with the gait phase ``phi`` and
duty factor ``beta`` (support fraction ``T_sp / T_c``), leg ``i`` is in swing while
``frac(phi - o_i) < 1 - beta``. The table of patterns and their minimum duty factors is in
:mod:`myrmex_control.gait`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'ADJACENT_PAIRS',
    'GAITS',
    'MIN_DUTY_FACTOR',
    'PATTERNS',
    'leg_windows',
    'neighbours',
    'swing_mask',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

GAITS = ('tripod', 'ripple', 'wave')

#: Phase offset of each leg 1..6 (index 0..5), in cycles.
PATTERNS: Mapping[str, tuple[float, ...]] = {
    'tripod': (0.0, 0.5, 0.0, 0.5, 0.0, 0.5),
    'ripple': (4 / 6, 2 / 6, 0.0, 1 / 6, 5 / 6, 3 / 6),
    'wave': (2 / 6, 1 / 6, 0.0, 5 / 6, 4 / 6, 3 / 6),
}

#: Smallest duty factor with which a pattern never lifts two adjacent legs together.
MIN_DUTY_FACTOR: Mapping[str, float] = {'tripod': 0.5, 'ripple': 2 / 3, 'wave': 5 / 6}

#: Adjacent legs (indices 0..5): same-side neighbours and the two legs of each segment.
ADJACENT_PAIRS: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5))

_PHASE_TICKS = 720_000_000  # phase quantum (cycles / tick): windows partition exactly


def leg_windows(gait: str, duty_factor: float, phase: float) -> tuple[BoolArray, FloatArray]:
    """Swing windows of the pattern at gait phase ``phase`` (cycles).

    The phase is quantised to ``1 / 720e6`` cycle and the windows computed in integers, so
    windows that meet (tripod at ``beta = 1/2``, ripple at ``2/3``) partition the cycle
    exactly: no rounding ever puts two legs' windows on the same instant.

    Args:
        gait: one of :data:`GAITS`.
        duty_factor: support fraction of the cycle, ``0 < beta < 1``.
        phase: gait phase in cycles (any real; only its fractional part matters).

    Returns:
        ``(in_swing, tau)``: ``(6,)`` bool, and ``(6,)`` swing progress in ``[0, 1)``
        (0 where not in swing).
    """
    n = _PHASE_TICKS
    p = round((phase % 1.0) * n) % n
    offsets = np.array([round(o * n) for o in PATTERNS[gait]], dtype=np.int64)
    width = round((1.0 - duty_factor) * n)
    lp = np.mod(p - offsets, n)
    inside = lp < width
    tau = np.where(inside, lp / max(width, 1), 0.0)
    return np.asarray(inside), np.asarray(tau, dtype=float)


def swing_mask(gait: str, duty_factor: float, phase: float) -> BoolArray:
    """Which legs the pattern puts in swing at gait phase ``phase`` (cycles): ``(6,)`` bool."""
    return leg_windows(gait, duty_factor, phase)[0]


def neighbours(leg: int) -> tuple[int, ...]:
    """The legs adjacent to ``leg`` (indices 0..5, :data:`ADJACENT_PAIRS`)."""
    return tuple(b if a == leg else a for a, b in ADJACENT_PAIRS if leg in (a, b))
