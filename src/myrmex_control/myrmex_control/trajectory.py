"""Swing-leg trajectories: the foot curve from PEP to AEP and its joint-space polynomial.

Two layers, as in Section VI-A of the paper:

1. **Cartesian swing curve** (:class:`SwingCurve`), in ``base_link`` metres, over the
   normalised swing time ``tau`` in ``[0, 1]``::

       p(tau) = PEP + (AEP - PEP) * s(tau) + (0, 0, h * b(tau))
       s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7        (progress, 0 -> 1)
       b(tau) = 64 tau^3 (1 - tau)^3                             (lift, 0 -> 1 -> 0)

   ``s`` has zero first, second and third derivatives at both ends and ``b`` zero first and
   second derivatives, so the foot leaves PEP and reaches AEP at rest and with zero
   acceleration (no jump in velocity or acceleration against a foot at rest on the ground in
   the body frame), and near the ends ``b`` (~tau^3) dominates ``s`` (~tau^4): the foot
   lifts before it moves forward and comes down before it stops. ``h`` is the step height
   above the straight PEP-AEP chord at mid-swing. With the straight stance segment from AEP
   back to PEP the foot path is a closed curve.

2. **Joint polynomial** (:class:`JointSpline`): the curve is sampled at ``n`` knots, each
   knot solved by the leg IK, with the joint velocity and acceleration at each knot from the
   leg Jacobian (``qd = J^-1 pd``, ``qdd = J^-1 (pdd - Jd qd)``). Consecutive knots are joined
   by quintic Hermite polynomials, so the joint trajectory is C2 (continuous position,
   velocity and acceleration) and starts and ends with zero velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'JointSpline',
    'SwingCurve',
    'lift_profile',
    'progress_profile',
    'vertical_profiles',
]

FloatArray = NDArray[np.float64]


def progress_profile(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Septic smoothstep ``s(tau)`` with its first and second derivatives in ``tau``.

    Args:
        tau: normalised swing time, any shape; clipped to ``[0, 1]``.
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = t**4 * (35.0 - 84.0 * t + 70.0 * t**2 - 20.0 * t**3)
    ds = 140.0 * t**3 * (1.0 - t) ** 3
    dds = 420.0 * t**2 * (1.0 - t) ** 2 * (1.0 - 2.0 * t)
    return s, ds, dds


def lift_profile(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Lift bump ``b(tau) = 64 tau^3 (1 - tau)^3`` (peak 1 at 0.5) and its derivatives."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    u = 1.0 - t
    b = 64.0 * t**3 * u**3
    db = 192.0 * t**2 * u**2 * (u - t)
    ddb = 384.0 * t * u * (u * u - 3.0 * t * u + t * t)
    return b, db, ddb


def _smoothstep(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Quintic smoothstep ``10u^3 - 15u^4 + 6u^5`` on ``[0, 1]`` (clipped) and its derivatives."""
    v = np.clip(u, 0.0, 1.0)
    inside = (u > 0.0) & (u < 1.0)
    f = v**3 * (10.0 - 15.0 * v + 6.0 * v * v)
    df = np.where(inside, 30.0 * v * v * (1.0 - v) ** 2, 0.0)
    ddf = np.where(inside, 60.0 * v * (1.0 - v) * (1.0 - 2.0 * v), 0.0)
    return f, df, ddf


def vertical_profiles(tau: ArrayLike, lift: float) -> tuple[tuple[FloatArray, FloatArray,
                                                                  FloatArray], ...]:
    """Progress ``s`` and lift ``b`` profiles (each with its d/dtau and d2/dtau2) of a swing
    that lifts before it moves forward and comes down vertically onto its touchdown point.

    ``b`` rises 0 -> 1 over ``[0, lift]`` and falls 1 -> 0 over ``[1 - lift, 1]`` (quintic
    smoothsteps, flat at the top); ``s`` goes 0 -> 1 over ``[lift / 2, 1 - lift / 2]``, so
    the foot is half its height up before it moves forward and the last half of its descent
    is vertical. Both are C2 with zero velocity and acceleration at the ends, as the paper's.

    Args:
        tau: normalised swing time, any shape; clipped to ``[0, 1]``.
        lift: fraction of the swing spent lifting (and as much coming down), in ``(0, 0.5]``.
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    up, dup, ddup = _smoothstep(t / lift)
    down, ddown, dddown = _smoothstep((1.0 - t) / lift)
    b = np.minimum(up, down)
    rising = t < 0.5
    db = np.where(rising, dup / lift, -ddown / lift)
    ddb = np.where(rising, ddup, dddown) / (lift * lift)
    span = 1.0 - lift
    s, ds, dds = _smoothstep((t - 0.5 * lift) / span)
    return (s, ds / span, dds / (span * span)), (b, db, ddb)


@dataclass(frozen=True)
class SwingCurve:
    """Foot path of one swing in ``base_link``.

    Attributes:
        pep: ``(3,)`` m, lift-off point (posterior extreme position).
        aep: ``(3,)`` m, touchdown point (anterior extreme position).
        height: m, lift above the PEP-AEP chord at mid-swing.
        lift: 0 for the paper's profiles (:func:`progress_profile`, :func:`lift_profile`);
            otherwise the fraction of the swing spent lifting vertically (and coming down)
            of :func:`vertical_profiles`.
    """

    pep: FloatArray
    aep: FloatArray
    height: float
    lift: float = 0.0

    def evaluate(self, tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, d/dtau and d2/dtau2 of the foot, each ``(*tau.shape, 3)`` (m, m, m)."""
        t = np.asarray(tau, dtype=float)
        if self.lift > 0.0:
            (s, ds, dds), (b, db, ddb) = vertical_profiles(t, self.lift)
        else:
            s, ds, dds = progress_profile(t)
            b, db, ddb = lift_profile(t)
        chord = np.asarray(self.aep, dtype=float) - np.asarray(self.pep, dtype=float)
        up = np.array([0.0, 0.0, 1.0])
        p = self.pep + s[..., None] * chord + (self.height * b)[..., None] * up
        dp = ds[..., None] * chord + (self.height * db)[..., None] * up
        ddp = dds[..., None] * chord + (self.height * ddb)[..., None] * up
        return p, dp, ddp


class JointSpline:
    """Piecewise quintic Hermite interpolation of joint knots, C2 in time.

    Each segment matches position, velocity and acceleration at both of its knots, so the
    whole trajectory is continuous in position, velocity and acceleration.
    """

    def __init__(self, t: ArrayLike, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> None:
        """Build the spline.

        Args:
            t: ``(n,)`` strictly increasing knot times (any time unit; derivatives are per
                that unit), ``n >= 2``.
            q: ``(n, m)`` positions at the knots.
            qd: ``(n, m)`` first derivatives at the knots.
            qdd: ``(n, m)`` second derivatives at the knots.

        Raises:
            ValueError: shapes disagree, fewer than two knots or times not increasing.
        """
        self.t = np.asarray(t, dtype=float)
        q_a = np.asarray(q, dtype=float)
        n = self.t.shape[0]
        if self.t.ndim != 1 or n < 2 or not np.all(np.diff(self.t) > 0.0):
            msg = f'JointSpline: knot times must be (n >= 2,) increasing, got {self.t.tolist()}'
            raise ValueError(msg)
        q_a = q_a.reshape(n, -1)
        qd_a = np.asarray(qd, dtype=float).reshape(q_a.shape)
        qdd_a = np.asarray(qdd, dtype=float).reshape(q_a.shape)
        self.shape = np.asarray(q).shape[1:]
        h = np.diff(self.t)[:, None]
        q0, q1 = q_a[:-1], q_a[1:]
        v0, v1 = qd_a[:-1] * h, qd_a[1:] * h
        a0, a1 = qdd_a[:-1] * h * h, qdd_a[1:] * h * h
        # Coefficients of x(u) = sum c_k u^k on u in [0, 1] for each segment.
        self._c = np.stack([
            q0,
            v0,
            0.5 * a0,
            10.0 * (q1 - q0) - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1,
            -15.0 * (q1 - q0) + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1,
            6.0 * (q1 - q0) - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1,
        ])  # (6, n - 1, m)
        self._h = h[:, 0]

    @property
    def duration(self) -> float:
        """Time from the first to the last knot."""
        return float(self.t[-1] - self.t[0])

    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at time ``t`` (clamped to the knot span).

        Returns arrays of the knots' per-sample shape (``q.shape[1:]``).
        """
        tc = min(max(float(t), float(self.t[0])), float(self.t[-1]))
        k = int(np.clip(np.searchsorted(self.t, tc, side='right') - 1, 0, len(self._h) - 1))
        h = float(self._h[k])
        u = (tc - float(self.t[k])) / h
        c = self._c[:, k]
        x = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))))
        dx = c[1] + u * (2 * c[2] + u * (3 * c[3] + u * (4 * c[4] + u * 5 * c[5])))
        ddx = 2 * c[2] + u * (6 * c[3] + u * (12 * c[4] + u * 20 * c[5]))
        return (x.reshape(self.shape), (dx / h).reshape(self.shape),
                (ddx / (h * h)).reshape(self.shape))
