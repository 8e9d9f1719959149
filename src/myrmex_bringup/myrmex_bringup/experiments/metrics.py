"""Metrics of the paper's experiments, computed from recorded series (pure numpy).

Every series is a pair ``(t, values)`` with ``t`` (N,) seconds of sim time. Angles are radians
in, degrees out where the name says ``_deg``.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import NDArray

from myrmex_kinematics import stability_margin
from myrmex_kinematics.quaternion import quats_to_euler

__all__ = [
    'attitude_from_quats',
    'p95_abs_deg',
    'settle_time',
    'support_series',
    'value_at',
]

FloatArray = NDArray[np.float64]


def attitude_from_quats(quats: FloatArray) -> FloatArray:
    """Roll and pitch (N, 2) rad (ZYX Euler angles) from quaternions (N, 4) in (x, y, z, w)."""
    return quats_to_euler(np.asarray(quats, dtype=float).reshape(-1, 4))[:, :2]


def p95_abs_deg(values: FloatArray) -> float:
    """95th percentile of |values| (rad in), in degrees; NaN for an empty series."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan
    return float(np.degrees(np.percentile(np.abs(v), 95.0)))


def value_at(t: FloatArray, values: FloatArray, at: float) -> float:
    """The sample of ``values`` at the first time >= ``at`` (NaN if none)."""
    idx = np.searchsorted(np.asarray(t), at)
    if idx >= len(t):
        return math.nan
    return float(np.asarray(values)[idx])


def settle_time(t: FloatArray, error: FloatArray, after: float, band: float,
                until: float | None = None) -> float:
    """Time (s) after ``after`` from which |error| stays within ``band`` up to ``until``.

    ``until`` defaults to the end of the series. Returns 0 if the error never leaves the band
    in ``[after, until]``, NaN if it is outside the band at ``until``.
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(error, dtype=float))
    sel = (t >= after) if until is None else (t >= after) & (t <= until)
    if not np.any(sel):
        return math.nan
    ts, es = t[sel], e[sel]
    if es[-1] > band:
        return math.nan
    outside = np.nonzero(es > band)[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    return float(ts[min(last + 1, len(ts) - 1)] - after)


def support_series(feet_world: FloatArray, contact: NDArray[np.bool_],
                   cog_world: FloatArray) -> FloatArray:
    """Stability margin S_M (m) per sample of the CoG projection in the contact feet's polygon.

    Args:
        feet_world: (N, 6, 3) foot positions in the world frame (z up), metres.
        contact: (N, 6) True for feet on the ground.
        cog_world: (N, 3) centre of gravity in the world frame, metres.

    Returns:
        (N,) margin (:func:`myrmex_kinematics.stability_margin`), positive inside, negative
        outside: with fewer than three contacts, minus the distance to the contact points.
    """
    feet = np.asarray(feet_world, dtype=float)
    out = np.full(len(feet), math.nan)
    for k in range(len(feet)):
        out[k] = stability_margin(feet[k], np.asarray(contact[k], dtype=bool),
                                  np.asarray(cog_world[k], dtype=float)).s_m
    return out


def fraction_inside(margins: Sequence[float] | FloatArray) -> float:
    """Fraction of samples with a positive margin, counting NaN (no tripod) as outside."""
    m = np.asarray(margins, dtype=float)
    if m.size == 0:
        return math.nan
    return float(np.mean(np.nan_to_num(m, nan=-1.0) > 0.0))
