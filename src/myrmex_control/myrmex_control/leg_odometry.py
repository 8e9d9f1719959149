"""Leg odometry: the body's pose in ``odom`` from the planted feet and the IMU attitude.

Pure Python and numpy, no ROS. A planted foot does not move in the world, so between two
joint samples k-1 and k the body moves by what the foot appears to move, seen from the
body and turned into the world by the IMU attitude:

    Δp_odom_base = R_{k-1} p_i(k-1) − R_k p_i(k)

for every foot i that counts at both samples (``p_i`` = ``fk(model, q)``, in ``base_link``;
``R`` = attitude of ``base_link`` in ``odom``). Which feet are planted is the caller's
decision (the stance set of the gait planner, less the feet the contact estimate does not
have in contact or has slipping); a planted foot counts from its ``touchdown_samples``-th
planted sample in a row on (a foot still settling after touchdown slides), and only when
at least ``min_feet`` count: one foot alone is as often a shank on a terrain edge as a
foot. The step is the mean of the counting feet's steps weighted by their normal force,
over the feet whose step agrees with the force-weighted median within ``slip_speed · Δt``;
a foot further off is slipping and left out of that step. With fewer feet the position
is held. The first sample after :meth:`LegOdometry.reset` (or a gap) takes its planted
feet as settled: the robot starts standing.

``odom`` is the frame of the body's first pose with roll and pitch taken out: origin at the
first ``base_link`` position, z up, x along the first heading. Roll and pitch are the
IMU's. The heading is, by default (``heading: gyro``), the integral of the yaw rate
``ψ̇ = (sin φ ω_y + cos φ ω_z) / cos θ`` of the IMU's bias-corrected gyro (trapezoids
between samples), less a yaw-rate bias learnt whenever the robot stands on six counting
feet: the rigid motion that best maps the feet of one sample onto the next (least squares,
in ``base_link``; no foot further than ``rigid_speed · Δt`` from it) is the body's own
motion over the planted feet, and the gyro's yaw rate less that motion's is its bias
(first-order filter of time constant ``bias_time``). Requiring the feet to stand still in
the body instead learnt nothing on terrain A, where the posture controller moves the body
over its feet while standing: 1.8–2.2°/m heading drift against 0.1–0.6°/m. The
fusion's absolute yaw leans on the magnetometer and, in the simulator, still turned 16°
in the first 3 s after start while the body stood still; its bias-corrected gyro still
drifted 0.1°/s then (docs/decisions.md, *Leg odometry*). ``heading: imu`` takes the IMU's
yaw less its first value instead, for a calibrated magnetometer.

Covariance (stated, not estimated): position standard deviation
``sqrt(σ0² + (drift_per_metre · s)²)`` on x, y and z, with ``s`` the path length so far;
roll and pitch from the IMU's own covariance; yaw ``heading_drift_per_metre · s`` with the
integrated heading, the IMU's with ``heading: imu``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray

from myrmex_kinematics.frames import rotation_from_rpy, rotvec_from_rotation, rpy_from_rotation

__all__ = ['LegOdometry', 'OdometryConfig', 'OdometryStep', 'rigid_fit', 'weighted_median',
           'yaw_of']

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def yaw_of(R: FloatArray) -> float:
    """Heading (rad) of a rotation: the angle of its x axis in the horizontal plane."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


@dataclass(frozen=True)
class OdometryConfig:
    """Numbers of the odometry.

    Attributes:
        slip_speed: m/s; a counting foot whose velocity differs from the force-weighted
            median of the counting feet by more is left out of that step.
        touchdown_samples: planted samples in a row, both ends of a step included, before
            a foot's step counts.
        min_feet: fewest counting feet for a step; with fewer the position is held.
        rigid_speed: m/s; six counting feet whose motion in ``base_link`` departs from one
            rigid motion by less than this all stand (the yaw-rate bias is learnt against
            the yaw rate of that motion).
        drift_per_metre: stated position standard deviation gained per metre walked.
        position_stddev: stated position standard deviation at the start, m.
        velocity_stddev: stated standard deviation of the linear velocity, m/s.
        max_dt: s; a longer gap between samples (or a backwards one) starts the feet over
            without a step.
        heading: ``gyro`` (integrated yaw rate) or ``imu`` (the IMU's yaw).
        bias_time: s, time constant of the yaw-rate bias learnt while standing on six feet.
        heading_drift_per_metre: stated yaw standard deviation gained per metre, rad.
    """

    slip_speed: float = 0.2
    touchdown_samples: int = 3
    min_feet: int = 2
    rigid_speed: float = 0.05
    drift_per_metre: float = 0.03
    position_stddev: float = 0.001
    velocity_stddev: float = 0.01
    max_dt: float = 0.5
    heading: str = 'gyro'
    bias_time: float = 0.5
    heading_drift_per_metre: float = 0.035


@dataclass(frozen=True)
class OdometryStep:
    """The odometry after one joint sample.

    Attributes:
        t: sample time, s.
        position: ``base_link`` origin in ``odom``, m.
        rotation: attitude of ``base_link`` in ``odom`` (3, 3).
        velocity: linear velocity of ``base_link`` in ``base_link``, m/s.
        used: (6,) feet whose step made this one.
        slipped: (6,) planted feet left out as slipping.
        distance: path length so far, m.
    """

    t: float
    position: FloatArray
    rotation: FloatArray
    velocity: FloatArray
    used: BoolArray
    slipped: BoolArray
    distance: float

    def position_variance(self, config: OdometryConfig) -> float:
        """Stated variance (m²) of each position coordinate."""
        return config.position_stddev ** 2 + (config.drift_per_metre * self.distance) ** 2


def rigid_fit(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares rotation R and translation t with ``b ≈ a Rᵀ + t`` (Kabsch), for
    point sets ``a`` and ``b`` (N, 3), N ≥ 3."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, cb - ca @ R.T


def weighted_median(values: FloatArray, weights: FloatArray) -> FloatArray:
    """Per column, the value at half the total weight of ``values`` (N, 3) sorted by it."""
    out = np.empty(values.shape[1])
    for j in range(values.shape[1]):
        order = np.argsort(values[:, j])
        cumulative = np.cumsum(weights[order])
        out[j] = values[order[np.searchsorted(cumulative, 0.5 * cumulative[-1])], j]
    return out


@dataclass
class LegOdometry:
    """Integrates the body's motion from successive joint samples."""

    config: OdometryConfig = field(default_factory=OdometryConfig)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget everything: the next sample defines ``odom`` again."""
        self.position = np.zeros(3)
        self.distance = 0.0
        self._yaw0: float | None = None
        self._yaw = 0.0
        self._yaw_rate = 0.0
        self.yaw_rate_bias = 0.0
        self._run = np.zeros(6, dtype=np.int64)  # planted samples in a row, per foot
        self._prev: tuple[float, FloatArray, FloatArray, BoolArray] | None = None

    def _heading(self, t: float, R_world_base: FloatArray, omega_base: FloatArray,
                 feet: FloatArray, settled: BoolArray) -> float:
        roll, pitch, yaw = rpy_from_rotation(R_world_base)
        if self.config.heading == 'imu':
            if self._yaw0 is None:
                self._yaw0 = yaw
            return yaw - self._yaw0
        w = np.asarray(omega_base, dtype=float)
        rate = (math.sin(roll) * w[1] + math.cos(roll) * w[2]) / math.cos(pitch)
        prev = self._prev
        if prev is not None and 0.0 < t - prev[0] <= self.config.max_dt:
            dt = t - prev[0]
            if settled.all() and prev[3].all():
                Rk, tk = rigid_fit(prev[2], feet)
                residual = float(np.linalg.norm(prev[2] @ Rk.T + tk - feet, axis=1).max())
                if residual < self.config.rigid_speed * dt:
                    w_feet = -rotvec_from_rotation(Rk) / dt
                    feet_rate = (math.sin(roll) * w_feet[1]
                                 + math.cos(roll) * w_feet[2]) / math.cos(pitch)
                    gain = min(1.0, dt / self.config.bias_time)
                    self.yaw_rate_bias += gain * (rate - feet_rate - self.yaw_rate_bias)
            self._yaw += (0.5 * (self._yaw_rate + rate) - self.yaw_rate_bias) * dt
        self._yaw_rate = rate
        return self._yaw

    def update(self, t: float, p_base_foot: FloatArray, R_world_base: FloatArray,
               omega_base: FloatArray, planted: BoolArray,
               force: FloatArray | None = None) -> OdometryStep:
        """One joint sample.

        Args:
            t: sample time, s.
            p_base_foot: (6, 3) foot positions in ``base_link`` (``fk`` of the joints), m.
            R_world_base: attitude of ``base_link`` from the IMU (3, 3).
            omega_base: angular velocity of ``base_link`` from the IMU (3,), rad/s.
            planted: (6,) feet on the ground, in contact and not slipping, at this sample.
            force: (6,) normal force on each foot, N, the weights of the feet's steps
                (``None`` or not finite: equal weights; at least 0.1 N each).
        """
        cfg = self.config
        feet = np.asarray(p_base_foot, dtype=float).reshape(6, 3)
        planted = np.asarray(planted, dtype=bool).reshape(6) & np.all(np.isfinite(feet), axis=1)
        prev = self._prev
        contiguous = prev is not None and 0.0 < t - prev[0] <= cfg.max_dt
        # A foot planted at the first sample (or after a gap) is taken as settled.
        self._run = (np.where(planted, self._run + 1, 0) if contiguous
                     else np.where(planted, cfg.touchdown_samples, 0))
        settled = self._run >= cfg.touchdown_samples - 1
        roll, pitch, _ = rpy_from_rotation(R_world_base)
        R = rotation_from_rpy(roll, pitch,
                              self._heading(t, R_world_base, omega_base, feet, settled))
        used = np.zeros(6, dtype=bool)
        slipped = np.zeros(6, dtype=bool)
        velocity = np.zeros(3)
        if prev is not None and contiguous:
            t0, R0, feet0, settled0 = prev
            both = settled & settled0 & (self._run >= cfg.touchdown_samples)
            if both.sum() >= max(1, cfg.min_feet):
                steps = (R0 @ feet0[both].T - R @ feet[both].T).T
                w = (np.ones(len(steps)) if force is None else
                     np.asarray(force, dtype=float).reshape(6)[both])
                w = np.where(np.isfinite(w), np.maximum(w, 0.1), 1.0)
                median = weighted_median(steps, w)
                agree = np.linalg.norm(steps - median, axis=1) <= cfg.slip_speed * (t - t0)
                idx = np.flatnonzero(both)
                slipped[idx[~agree]] = True
                if agree.sum() >= max(1, cfg.min_feet):
                    used[idx[agree]] = True
                    step = np.average(steps[agree], axis=0, weights=w[agree])
                    self.position = self.position + step
                    self.distance += float(np.linalg.norm(step))
                    velocity = R.T @ step / (t - t0)
        self._prev = (t, R, feet, settled)
        return OdometryStep(t, self.position.copy(), R, velocity, used, slipped, self.distance)
