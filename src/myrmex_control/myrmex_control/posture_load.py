"""Load sharing between the stance feet: the desired share of each foot, and the admittance
that moves a position-controlled foot until it carries it.

Frames and units: the gravity-aligned, yaw-free frame of ``base_link``
(:func:`myrmex_control.posture_attitude.rot_level`), metres, newtons, seconds.

The servos take positions only, so force is controlled through position: each stance foot's
commanded height along gravity moves at ``v = -load_gain * (share - force)`` (up positive),
with a dead band and a speed limit, so a foot carrying less than its share (over a lower
block) is pushed down and an overloaded one yields. The shares are the statics of the
support: the vertical forces that carry the measured total load with no moment about the
centre of gravity (for three feet the only solution; for more the least-norm one, which the
position servos' stiffness would also give on level ground). The total is the measured one,
so the shares and the forces have the same sum and the offsets add up to no net motion of
the body: the height and attitude laws keep the body where it is meant to be.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from myrmex_control import _kin

__all__ = ['admittance_rates', 'centre_of_mass', 'load_shares', 'normal_forces']

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def normal_forces(model: Any, q: FloatArray, effort: FloatArray,
                  R_level: FloatArray) -> FloatArray:
    """Ground reaction of each foot along gravity (6,) N, up positive, from joint efforts.

    ``myrmex_kinematics.foot_forces`` (``F = -J^-T tau``) rotated into the level frame by
    ``R_level`` (3, 3); NaN where a leg's force is unknown (singular Jacobian, no effort).
    """
    F = _kin.foot_forces(model, q, effort)
    return np.asarray(F @ np.asarray(R_level)[2], dtype=float)


def centre_of_mass(model: Any, q: FloatArray) -> FloatArray:
    """The robot's centre of mass (3,) m in base_link for joint angles ``q`` (6, 3) rad.

    The body's mass at base_link (the URDF's base inertial origin), each leg's links at their
    URDF centres: the coxa halfway along its drop and length, femur and tibia at their
    middles. The legs weigh 0.29 kg each of 3.6 kg, so a tripod swung 5 cm forward moves the
    centre of mass 1.2 cm: a share error of about 1.4 N on a tripod.
    """
    qa = np.asarray(q, dtype=float).reshape(6, 3)
    psi = np.asarray(model.hip_yaw) + qa[:, 0]
    c, s = np.cos(psi), np.sin(psi)

    def at(r: FloatArray, z: FloatArray) -> FloatArray:
        hip: FloatArray = np.asarray(model.p_base_hip, dtype=float)
        return np.asarray(hip + np.stack([r * c, r * s, z], axis=-1))

    a3, d3, a2 = model.coxa_length, model.coxa_drop, model.femur_length
    knee_r, knee_z = a3 + a2 * np.cos(qa[:, 1]), d3 - a2 * np.sin(qa[:, 1])
    foot = np.asarray(_kin.fk(model, qa), dtype=float).reshape(6, 3)
    coxa = at(np.full(6, a3 / 2), np.full(6, d3 / 2))
    femur = at((a3 + knee_r) / 2, (d3 + knee_z) / 2)
    tibia = (at(knee_r, knee_z) + foot) / 2
    legs = model.coxa_mass * coxa + model.femur_mass * femur + model.tibia_mass * tibia
    return np.asarray(legs.sum(axis=0) / model.total_mass)


def load_shares(feet_xy: FloatArray, total: float,
                cog_xy: FloatArray | None = None) -> FloatArray:
    """Vertical forces (N,) N of feet at ``feet_xy`` (N, 2) m carrying ``total`` N at ``cog_xy``.

    The least-norm forces with sum ``total`` and no moment about the CoG (default: the
    origin); negative ones (the CoG outside the feet's polygon) are set to 0 and the rest
    scaled to the total. Feet on a line share equally.
    """
    xy = np.asarray(feet_xy, dtype=float).reshape(-1, 2)
    n = len(xy)
    if n == 0:
        return np.zeros(0)
    c = np.zeros(2) if cog_xy is None else np.asarray(cog_xy, dtype=float).reshape(2)
    A = np.vstack([np.ones(n), (xy - c).T])
    M = A @ A.T
    if n < 3 or abs(np.linalg.det(M)) < 1e-12:
        return np.full(n, total / n)
    f = A.T @ np.linalg.solve(M, np.array([total, 0.0, 0.0]))
    f = np.maximum(f, 0.0)
    s = float(f.sum())
    return np.asarray(f * (total / s) if s > 0.0 else np.full(n, total / n))


def admittance_rates(force: FloatArray, share: FloatArray, gain: float, deadband: float,
                     max_rate: float) -> FloatArray:
    """Vertical speed (m/s, up positive) of each foot: ``-gain * (share - force)``.

    The force error is reduced by ``deadband`` (N) towards 0 and the speed limited to
    ``max_rate``; NaN forces or shares give 0.
    """
    err = np.asarray(share, dtype=float) - np.asarray(force, dtype=float)
    err = np.where(np.isfinite(err), err, 0.0)
    err = np.sign(err) * np.maximum(np.abs(err) - deadband, 0.0)
    return np.asarray(np.clip(-gain * err, -max_rate, max_rate))
