"""The ground under the stance feet: a plane through the footholds and the body height over it.

Frames and units: the gravity-aligned, yaw-free frame of ``base_link`` (origin at base_link,
z up along gravity; :func:`myrmex_control.posture_attitude.rot_level`), metres.

With the body level, ``height`` (the body's height over the plane at base_link) is what the
height law regulates in ``adaptive`` mode; the paper's method uses the mean height of the
stance feet, which is the same on a plane under a centred support and differs by the plane's
slope times the offset of the feet's centroid otherwise. The clearances raise the height
reference where the plane or the highest foot says a link other than a foot would reach the
terrain: the body over a foot on a high block, a coxa over a rising slope.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['clearance_height', 'ground_plane', 'plane_height']

FloatArray = NDArray[np.float64]

#: Smallest singular value (m) of the centred footholds' (x, y) for a plane to be fitted: feet
#: closer than this to a line leave the plane's tilt across that line unknown.
_MIN_SPREAD = 0.01


def ground_plane(points: FloatArray) -> FloatArray | None:
    """Least-squares plane ``z = a + b x + c y`` through ``points`` (N, 3); ``(a, b, c)``.

    None for fewer than three points or points (nearly) on a line in (x, y).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 3:
        return None
    xy = pts[:, :2] - pts[:, :2].mean(axis=0)
    if np.linalg.svd(xy, compute_uv=False)[-1] < _MIN_SPREAD:
        return None
    A = np.column_stack([np.ones(len(pts)), pts[:, 0], pts[:, 1]])
    coef, *_ = np.linalg.lstsq(A, pts[:, 2], rcond=None)
    return np.asarray(coef, dtype=float)


def plane_height(plane: FloatArray, x: FloatArray, y: FloatArray) -> FloatArray:
    """Height (m) of ``plane`` ``(a, b, c)`` at (x, y) (arrays of one shape)."""
    return np.asarray(plane[0] + plane[1] * np.asarray(x) + plane[2] * np.asarray(y))


def clearance_height(feet: FloatArray, plane: FloatArray | None, low_points: FloatArray,
                     foot_clearance: float, hip_clearance: float) -> float:
    """Least body height over the plane at base_link (m) that keeps the clearances.

    Args:
        feet: (N, 3) stance feet in the level frame.
        plane: their plane, or None (then only the foot clearance counts).
        low_points: (M, 3) the lowest points of the body's links other than the legs below
            the knee (the coxae), in the level frame.
        foot_clearance: least height (m) of base_link over the highest stance foot.
        hip_clearance: least height (m) of every low point over the plane.

    Returns:
        The height (m) of base_link over the plane (or over the mean of the feet without a
        plane) that puts base_link ``foot_clearance`` over the highest foot and every low
        point ``hip_clearance`` over the plane; a clearance of 0 is off; ``-inf`` if both
        are, NaN without feet.
    """
    f = np.asarray(feet, dtype=float).reshape(-1, 3)
    if len(f) == 0:
        return math.nan
    height = -float(plane[0]) if plane is not None else -float(np.mean(f[:, 2]))
    need = -math.inf
    if foot_clearance > 0.0:
        need = height + foot_clearance + float(np.max(f[:, 2]))
    if plane is not None and hip_clearance > 0.0:
        lp = np.asarray(low_points, dtype=float).reshape(-1, 3)
        clear = lp[:, 2] - plane_height(plane, lp[:, 0], lp[:, 1])
        need = max(need, height + hip_clearance - float(np.min(clear)))
    return float(need)
