"""Compiled (numba) kernels behind the public API; same equations as :mod:`.reference`.

Imported lazily by :mod:`myrmex_kinematics.leg` on the first call that needs it, so that
importing the package stays cheap. Compiled code is cached under the user's cache
directory (``$XDG_CACHE_HOME/myrmex_kinematics/numba`` or ``~/.cache/...``; override with
``NUMBA_CACHE_DIR``), never next to the sources.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ['fk_batch', 'ik_batch', 'jacobian_batch', 'wholebody_rates']

_config: Any = numba.config
if not _config.CACHE_DIR:
    _base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    _config.CACHE_DIR = str(Path(_base) / 'myrmex_kinematics' / 'numba')

FloatArray = NDArray[np.float64]
_TWO_PI = 2.0 * math.pi
_SINGULAR_RHO = 1e-9
_DET_TOL = 1e-12


@numba.njit(cache=True, nogil=True)
def fk_batch(q: FloatArray, hip: FloatArray, yaw: FloatArray, a3: float, d3: float,
             a2: float, a1: float, out: FloatArray) -> None:  # pragma: no cover - compiled
    """out[n, i] = foot of leg i for q[n, i]; q, out (N, 6, 3), hip (6, 3), yaw (6,)."""
    for n in range(q.shape[0]):
        for i in range(6):
            psi = yaw[i] + q[n, i, 0]
            q1 = q[n, i, 1]
            q12 = q1 + q[n, i, 2]
            r = a3 + a2 * math.cos(q1) + a1 * math.cos(q12)
            out[n, i, 0] = hip[i, 0] + r * math.cos(psi)
            out[n, i, 1] = hip[i, 1] + r * math.sin(psi)
            out[n, i, 2] = hip[i, 2] + d3 - a2 * math.sin(q1) - a1 * math.sin(q12)


@numba.njit(cache=True, nogil=True)
def jacobian_batch(q: FloatArray, yaw: FloatArray, a3: float, a2: float, a1: float,
                   out: FloatArray) -> None:  # pragma: no cover - compiled
    """out[n, i] = d foot / d q of leg i, (N, 6, 3, 3) [.., xyz, joint]."""
    for n in range(q.shape[0]):
        for i in range(6):
            psi = yaw[i] + q[n, i, 0]
            cp = math.cos(psi)
            sp = math.sin(psi)
            q1 = q[n, i, 1]
            q12 = q1 + q[n, i, 2]
            c12 = math.cos(q12)
            s12 = math.sin(q12)
            big_a = a2 * math.sin(q1) + a1 * s12
            big_b = a2 * math.cos(q1) + a1 * c12
            r = a3 + big_b
            out[n, i, 0, 0] = -r * sp
            out[n, i, 1, 0] = r * cp
            out[n, i, 2, 0] = 0.0
            out[n, i, 0, 1] = -big_a * cp
            out[n, i, 1, 1] = -big_a * sp
            out[n, i, 2, 1] = -big_b
            out[n, i, 0, 2] = -a1 * s12 * cp
            out[n, i, 1, 2] = -a1 * s12 * sp
            out[n, i, 2, 2] = -a1 * c12


@numba.njit(cache=True, nogil=True)
def _wrap(a: float) -> float:  # pragma: no cover - compiled
    return (a + math.pi) % _TWO_PI - math.pi


@numba.njit(cache=True, nogil=True)
def ik_batch(p: FloatArray, hip: FloatArray, yaw: FloatArray, a3: float, d3: float,
             a2: float, a1: float, lower: FloatArray, upper: FloatArray, thigh: int,
             knee: int, q_out: FloatArray,
             code_out: NDArray[np.int8]) -> None:  # pragma: no cover - compiled
    """Analytic IK of one branch for p (N, 6, 3); q_out (N, 6, 3), code_out (N, 6)."""
    ksign = 1.0 if knee >= 0 else -1.0
    for n in range(p.shape[0]):
        for i in range(6):
            dx = p[n, i, 0] - hip[i, 0]
            dy = p[n, i, 1] - hip[i, 1]
            dz = p[n, i, 2] - hip[i, 2]
            rho = math.hypot(dx, dy)
            singular = rho < _SINGULAR_RHO
            psi = yaw[i] if singular else math.atan2(dy, dx)
            if thigh < 0:
                psi += math.pi
                rho = -rho
            q0 = _wrap(psi - yaw[i])
            u = rho - a3
            w = d3 - dz
            c1 = (u * u + w * w - a2 * a2 - a1 * a1) / (2.0 * a1 * a2)
            unreachable = abs(c1) > 1.0 + 1e-12
            c1 = min(1.0, max(-1.0, c1))
            s1 = ksign * math.sqrt(1.0 - c1 * c1)
            q2 = math.atan2(s1, c1)
            q1 = _wrap(math.atan2(w, u) - math.atan2(a1 * s1, a2 + a1 * c1))
            limited = False
            vals = (q0, q1, q2)
            for j in range(3):
                v = vals[j]
                lo = lower[i, j]
                hi = upper[i, j]
                c = min(hi, max(lo, v))
                if abs(c - v) > 1e-12:
                    limited = True
                q_out[n, i, j] = c
            if unreachable:
                code_out[n, i] = 1
            elif singular:
                code_out[n, i] = 3
            elif limited:
                code_out[n, i] = 2
            else:
                code_out[n, i] = 0


@numba.njit(cache=True, nogil=True)
def wholebody_rates(q: FloatArray, mask: NDArray[np.bool_], v: FloatArray, w: FloatArray,
                    exact: bool, hip: FloatArray, yaw: FloatArray, a3: float, d3: float,
                    a2: float, a1: float, out: FloatArray) -> None:  # pragma: no cover
    """Stance-leg joint rates (6, 3): J_i qdot_i = -(v + w x p_i), p_i foot or hip.

    Near-singular legs (|det J| < 1e-12 m^3) use damped least squares (lambda = 1e-3 m).
    """
    for i in range(6):
        if not mask[i]:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
            continue
        psi = yaw[i] + q[i, 0]
        cp = math.cos(psi)
        sp = math.sin(psi)
        q1 = q[i, 1]
        q12 = q1 + q[i, 2]
        c12 = math.cos(q12)
        s12 = math.sin(q12)
        big_a = a2 * math.sin(q1) + a1 * s12
        big_b = a2 * math.cos(q1) + a1 * c12
        r = a3 + big_b
        if exact:
            px = hip[i, 0] + r * cp
            py = hip[i, 1] + r * sp
            pz = hip[i, 2] + d3 - big_a
        else:
            px = hip[i, 0]
            py = hip[i, 1]
            pz = hip[i, 2]
        # target foot velocity in base_link: -(v + w x p)
        bx = -(v[0] + w[1] * pz - w[2] * py)
        by = -(v[1] + w[2] * px - w[0] * pz)
        bz = -(v[2] + w[0] * py - w[1] * px)
        # Work in the leg plane: rotate b by -psi; J there is
        # [[0, -A, -a1 s12], [r, 0, 0], [0, -B, -a1 c12]] (columns thigh, femur, tibia).
        bu = cp * bx + sp * by
        bt = -sp * bx + cp * by
        det = r * a1 * a2 * math.sin(q[i, 2])
        if abs(det) > _DET_TOL:
            out[i, 0] = bt / r
            # [-A, -a1 s12; -B, -a1 c12] [qf, qt] = [bu, bz]
            d2 = big_a * a1 * c12 - a1 * s12 * big_b
            out[i, 1] = (-a1 * c12 * bu + a1 * s12 * bz) / d2
            out[i, 2] = (big_b * bu - big_a * bz) / d2
        else:
            lam2 = 1e-6
            # full 3x3 DLS in leg-plane coordinates: qdot = J^T (J J^T + lam2 I)^-1 b
            j00, j01, j02 = 0.0, -big_a, -a1 * s12
            j10, j11, j12 = r, 0.0, 0.0
            j20, j21, j22 = 0.0, -big_b, -a1 * c12
            m00 = j00 * j00 + j01 * j01 + j02 * j02 + lam2
            m01 = j00 * j10 + j01 * j11 + j02 * j12
            m02 = j00 * j20 + j01 * j21 + j02 * j22
            m11 = j10 * j10 + j11 * j11 + j12 * j12 + lam2
            m12 = j10 * j20 + j11 * j21 + j12 * j22
            m22 = j20 * j20 + j21 * j21 + j22 * j22 + lam2
            c00 = m11 * m22 - m12 * m12
            c01 = m02 * m12 - m01 * m22
            c02 = m01 * m12 - m02 * m11
            c11 = m00 * m22 - m02 * m02
            c12m = m01 * m02 - m00 * m12
            c22 = m00 * m11 - m01 * m01
            dm = m00 * c00 + m01 * c01 + m02 * c02
            x0 = (c00 * bu + c01 * bt + c02 * bz) / dm
            x1 = (c01 * bu + c11 * bt + c12m * bz) / dm
            x2 = (c02 * bu + c12m * bt + c22 * bz) / dm
            out[i, 0] = j00 * x0 + j10 * x1 + j20 * x2
            out[i, 1] = j01 * x0 + j11 * x1 + j21 * x2
            out[i, 2] = j02 * x0 + j12 * x1 + j22 * x2
