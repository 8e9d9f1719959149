r"""Static stability (Section IV-C, eqs. (25)-(26)) and the limiting angles (29)-(30).

Every function works in one frame chosen by the caller (``world`` or ``base_link``): foot
positions, centre of gravity, gravity and heading must all be expressed in it.

* Support polygon: convex hull of the stance feet projected along gravity.
* S_M (stability margin): shortest distance from the CoG projection to the polygon edges;
  negative when the projection is outside.
* S_L (longitudinal margin): shortest distance from the CoG projection to the front and
  rear boundary of the polygon along the heading.
* NESM (eqs. (25)-(26)): min over edges of h_i = |R_i| (1 - cos alpha_i) cos beta_i, the
  rise of the CoG when the robot tips about edge i (R_i: CoG to the edge axis, alpha_i:
  angle of R_i to the vertical plane through the axis, beta_i: axis inclination).
* Limiting angles (29)-(30): alpha_max = atan(h_b / P_y), beta_max = atan(h_b / P_x), the
  steepest slopes on which the legs can still level the body: the uphill foot would have to
  rise more than the body height h_b. P_y is the paper's longitudinal foot distance
  (base_link |x|) and P_x the lateral one (base_link |y|).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ShapeError

if TYPE_CHECKING:
    from .model import HexapodModel

__all__ = [
    'StabilityMargins',
    'SupportPolygon',
    'limiting_angles',
    'stability_margin',
    'support_polygon',
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SupportPolygon:
    """Support polygon of the stance feet.

    Attributes:
        legs: leg indices (0..5) of the hull vertices, counter-clockwise seen from above
            (against gravity).
        vertices: (k, 3) m, the corresponding foot positions.
        vertices_2d: (k, 2) m, the feet in the horizontal basis ``basis``.
        basis: (2, 3) orthonormal horizontal axes (first: the heading projected).
    """

    legs: tuple[int, ...]
    vertices: FloatArray
    vertices_2d: FloatArray
    basis: FloatArray


@dataclass(frozen=True)
class StabilityMargins:
    """Static stability measures (m).

    Attributes:
        s_m: stability margin, negative when the CoG projection is outside the polygon.
        s_l: longitudinal stability margin along the heading (equal to s_m when unstable).
        nesm: normalized energy stability margin (m of CoG rise; 0 when unstable).
        stable: CoG projection strictly inside a polygon of at least three feet.
    """

    s_m: float
    s_l: float
    nesm: float
    stable: bool


def _basis(gravity: FloatArray, heading: FloatArray) -> tuple[FloatArray, FloatArray]:
    up = -gravity / np.linalg.norm(gravity)
    e1 = heading - (heading @ up) * up
    n1 = np.linalg.norm(e1)
    if n1 < 1e-9:
        msg = 'heading: must not be parallel to gravity'
        raise ValueError(msg)
    e1 = e1 / n1
    e2 = np.cross(up, e1)
    return up, np.stack([e1, e2])


def _hull(points: FloatArray) -> list[int]:
    """Indices of the convex hull (counter-clockwise, no collinear points) of (n, 2)."""
    order = sorted(range(len(points)), key=lambda k: (points[k, 0], points[k, 1]))

    def cross(o: int, a: int, b: int) -> float:
        return float((points[a, 0] - points[o, 0]) * (points[b, 1] - points[o, 1])
                     - (points[a, 1] - points[o, 1]) * (points[b, 0] - points[o, 0]))

    lower: list[int] = []
    for k in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], k) <= 1e-15:
            lower.pop()
        lower.append(k)
    upper: list[int] = []
    for k in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], k) <= 1e-15:
            upper.pop()
        upper.append(k)
    hull = lower[:-1] + upper[:-1]
    return hull if len(hull) > 1 else order[:1]


def support_polygon(
        p_foot: ArrayLike, stance_mask: ArrayLike, gravity: ArrayLike = (0.0, 0.0, -9.81),
        heading: ArrayLike = (1.0, 0.0, 0.0)) -> SupportPolygon:
    """Convex hull of the stance feet seen along gravity.

    Args:
        p_foot: (6, 3) m, foot positions.
        stance_mask: (6,) bool.
        gravity: (3,) gravity direction (any magnitude) in the same frame.
        heading: (3,) forward direction; its horizontal part is the first basis axis.
    """
    feet = np.asarray(p_foot, dtype=np.float64)
    if feet.shape != (6, 3):
        msg = f'p_foot: expected shape (6, 3), got {feet.shape}'
        raise ShapeError(msg)
    mask = np.asarray(stance_mask, dtype=bool)
    if mask.shape != (6,):
        msg = f'stance_mask: expected shape (6,), got {mask.shape}'
        raise ShapeError(msg)
    _, basis = _basis(np.asarray(gravity, dtype=np.float64), np.asarray(heading, dtype=float))
    legs = [i for i in range(6) if mask[i]]
    if not legs:
        return SupportPolygon((), np.zeros((0, 3)), np.zeros((0, 2)), basis)
    pts2 = feet[legs] @ basis.T
    hull = _hull(pts2)
    hull_legs = tuple(legs[k] for k in hull)
    return SupportPolygon(hull_legs, feet[list(hull_legs)], pts2[hull], basis)


def _segment_distance(c: FloatArray, a: FloatArray, b: FloatArray) -> float:
    ab = b - a
    t = 0.0 if float(ab @ ab) == 0.0 else min(1.0, max(0.0, float((c - a) @ ab / (ab @ ab))))
    return float(np.linalg.norm(c - (a + t * ab)))


def stability_margin(
        p_foot: ArrayLike, stance_mask: ArrayLike, p_cog: ArrayLike,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        heading: ArrayLike = (1.0, 0.0, 0.0)) -> StabilityMargins:
    """S_M, S_L and NESM of a stance for a centre of gravity.

    Args:
        p_foot: (6, 3) m, foot positions.
        stance_mask: (6,) bool.
        p_cog: (3,) m, centre of gravity.
        gravity: (3,) gravity direction.
        heading: (3,) direction of travel for S_L.
    """
    g = np.asarray(gravity, dtype=np.float64)
    up, basis = _basis(g, np.asarray(heading, dtype=np.float64))
    poly = support_polygon(p_foot, stance_mask, g, heading)
    cog = np.asarray(p_cog, dtype=np.float64)
    if cog.shape != (3,):
        msg = f'p_cog: expected shape (3,), got {cog.shape}'
        raise ShapeError(msg)
    c2 = basis @ cog
    v2 = poly.vertices_2d
    k = len(poly.legs)
    if k < 3:
        if k == 0:
            return StabilityMargins(-math.inf, -math.inf, 0.0, False)
        d = min(_segment_distance(c2, v2[i], v2[(i + 1) % k]) for i in range(k))
        return StabilityMargins(-d, -d, 0.0, False)
    signed = []
    for i in range(k):
        a, b = v2[i], v2[(i + 1) % k]
        e = b - a
        signed.append(float(e[0] * (c2[1] - a[1]) - e[1] * (c2[0] - a[0])) / float(
            np.linalg.norm(e)))
    inside = min(signed) > 0.0
    if not inside:
        s_m = -min(_segment_distance(c2, v2[i], v2[(i + 1) % k]) for i in range(k))
        if min(signed) == 0.0:
            s_m = 0.0
        return StabilityMargins(s_m, s_m, 0.0, False)
    s_m = min(signed)
    # S_L: ray from the CoG projection along +-heading (first basis axis) to the boundary.
    front, rear = math.inf, math.inf
    for i in range(k):
        a, b = v2[i], v2[(i + 1) % k]
        e = b - a
        if abs(e[1]) < 1e-15:
            continue
        t = (c2[1] - a[1]) / e[1]
        if -1e-12 <= t <= 1.0 + 1e-12:
            x = a[0] + t * e[0] - c2[0]
            if x >= 0.0:
                front = min(front, float(x))
            else:
                rear = min(rear, float(-x))
    s_l = min(front, rear)
    # NESM: rise of the CoG when tipping about each edge (3D foot positions).
    heights = []
    v3 = poly.vertices
    for i in range(k):
        a, b = v3[i], v3[(i + 1) % k]
        axis = (b - a) / np.linalg.norm(b - a)
        rel = cog - a
        centre = a + (rel @ axis) * axis
        radius = float(np.linalg.norm(cog - centre))
        cos_incl = math.sqrt(max(0.0, 1.0 - float(axis @ up) ** 2))
        heights.append(float(centre @ up) + radius * cos_incl - float(cog @ up))
    return StabilityMargins(float(s_m), float(s_l), float(min(heights)), True)


def limiting_angles(
        model: HexapodModel, p_base_foot: ArrayLike | None = None,
        body_height: float | None = None) -> tuple[float, float]:
    """Eqs. (29)-(30): (alpha_max, beta_max) in rad for a stance.

    Args:
        model: the robot (its nominal stance is the default).
        p_base_foot: (6, 3) m feet in base_link; default ``model.p_base_foot_stand``.
        body_height: h_b, m, base_link origin above the feet; default minus the mean foot z.

    alpha_max (the paper's pitch) uses the largest longitudinal foot distance |x|, beta_max
    (roll) the largest lateral one |y|.
    """
    feet = np.asarray(model.p_base_foot_stand if p_base_foot is None else p_base_foot,
                      dtype=np.float64)
    if feet.shape != (6, 3):
        msg = f'p_base_foot: expected shape (6, 3), got {feet.shape}'
        raise ShapeError(msg)
    h = float(-feet[:, 2].mean()) if body_height is None else float(body_height)
    p_y = float(np.abs(feet[:, 0]).max())
    p_x = float(np.abs(feet[:, 1]).max())
    return math.atan2(h, p_y), math.atan2(h, p_x)
