"""The posture controller's door: references checked on the way in, commands rate-limited out.

Pure functions (no ROS), used by ``posture_controller`` at its message edge:

* :func:`unit_quaternion`: a quaternion whose norm is within ``tolerance`` of 1 is
  normalised; a non-finite one, or one further from unit norm, is refused (a non-unit
  quaternion is not a rotation: used as it is, it tilts the body by an angle nobody asked).
* :func:`clamp_reference`: a body_pose height and attitude clamped to the reachable workspace
  (a box of heights and tilts the nominal stance reaches within the joint limits), with a
  note saying what was clamped.
* :func:`rate_limit`: every joint of a command moved at most ``max_step`` from the previous
  command (the servo's speed times the tick), so no tick asks more than a servo can do.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['ReferenceLimits', 'clamp_reference', 'rate_limit', 'unit_quaternion']


def unit_quaternion(x: float, y: float, z: float, w: float,
                    tolerance: float) -> tuple[tuple[float, float, float, float] | None, str]:
    """``((x, y, z, w) normalised, '')``, or ``(None, reason)`` when refused."""
    q = (float(x), float(y), float(z), float(w))
    if not all(math.isfinite(c) for c in q):
        return None, f'quaternion {q} is not finite'
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > tolerance:
        return None, f'quaternion norm {norm:.4f} is not 1 (tolerance {tolerance})'
    return (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm), ''


@dataclass(frozen=True)
class ReferenceLimits:
    """The reachable box of body references: heights (m) and |roll|, |pitch| (rad)."""

    min_height: float
    max_height: float
    max_tilt: float


def clamp_reference(height: float, roll: float, pitch: float,
                    limits: ReferenceLimits) -> tuple[float, float, float, str]:
    """``(height, roll, pitch, note)`` clamped to ``limits``; ``note`` is '' if nothing was.

    A NaN height means "the default height" and passes unchanged.
    """
    notes = []
    h = height
    if math.isfinite(height):
        h = min(max(height, limits.min_height), limits.max_height)
        if h != height:
            notes.append(f'height {height:.3f} m clamped to {h:.3f} m')
    r = min(max(roll, -limits.max_tilt), limits.max_tilt)
    p = min(max(pitch, -limits.max_tilt), limits.max_tilt)
    if r != roll:
        notes.append(f'roll {math.degrees(roll):.1f} deg clamped to {math.degrees(r):.1f} deg')
    if p != pitch:
        notes.append(f'pitch {math.degrees(pitch):.1f} deg clamped to {math.degrees(p):.1f} deg')
    return h, r, p, '; '.join(notes)


def rate_limit(q: NDArray[np.float64], q_prev: NDArray[np.float64] | None,
               max_step: float) -> tuple[NDArray[np.float64], int]:
    """``q`` with every joint within ``max_step`` (rad) of ``q_prev``; and how many were cut.

    With no previous command (``None``) or a non-finite one, ``q`` passes unchanged.
    """
    q = np.asarray(q, dtype=float)
    if q_prev is None:
        return q.copy(), 0
    prev = np.asarray(q_prev, dtype=float)
    if prev.shape != q.shape or not np.all(np.isfinite(prev)):
        return q.copy(), 0
    out = np.clip(q, prev - max_step, prev + max_step)
    return out, int(np.count_nonzero(out != q))
