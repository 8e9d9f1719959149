"""Leg odometry: the body's pose in ``odom`` from the planted feet and the IMU attitude.

Pure Python and numpy, no ROS. A planted foot does not move in the world, so between two
joint samples k-1 and k the body moves by what the foot appears to move, seen from the
body and turned into the world by the IMU attitude:

    Δp_odom_base = R_{k-1} p_i(k-1) − R_k p_i(k)

for every foot i planted at both samples (``p_i`` = ``fk(model, q)``, in ``base_link``;
``R`` = attitude of ``base_link`` in ``odom``). The step is the mean over the planted feet
whose step agrees with the median step within ``slip_speed · Δt``; a foot further off is
slipping, or touches the ground elsewhere than at its tip, and is left out of that step.
Which feet are planted is the caller's decision: the stance set of the gait planner, less
the feet whose contact estimate reports too little load.

``odom`` is the frame of the body's first pose with roll and pitch taken out: origin at the
first ``base_link`` position, z up, x along the first heading. Roll and pitch are the
IMU's. The heading is, by default (``heading: gyro``), the integral of the yaw rate
``ψ̇ = (sin φ ω_y + cos φ ω_z) / cos θ`` of the IMU's bias-corrected gyro (trapezoids
between samples), less a yaw-rate bias learnt whenever the robot stands still on six
feet (a zero-velocity update: the feet do not move in the body, so the body does not turn;
first-order filter of time constant ``bias_time``). The fusion's absolute yaw leans on the
magnetometer and, in the simulator, still turned 16° in the first 3 s after start while
the body stood still; its bias-corrected gyro still drifted 0.1°/s then
(docs/decisions.md, *Leg odometry*). ``heading: imu`` takes the IMU's yaw less its first
value instead, for a calibrated magnetometer.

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

from myrmex_kinematics.frames import rotation_from_rpy, rpy_from_rotation

__all__ = ['LegOdometry', 'OdometryConfig', 'OdometryStep', 'yaw_of']

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def yaw_of(R: FloatArray) -> float:
    """Heading (rad) of a rotation: the angle of its x axis in the horizontal plane."""
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


@dataclass(frozen=True)
class OdometryConfig:
    """Numbers of the odometry.

    Attributes:
        slip_speed: m/s; a planted foot whose velocity differs from the median of the
            planted feet by more is left out of that step.
        drift_per_metre: stated position standard deviation gained per metre walked.
        position_stddev: stated position standard deviation at the start, m.
        velocity_stddev: stated standard deviation of the linear velocity, m/s.
        max_dt: s; a longer gap between samples (or a backwards one) starts the feet over
            without a step.
        heading: ``gyro`` (integrated yaw rate) or ``imu`` (the IMU's yaw).
        bias_time: s, time constant of the yaw-rate bias learnt while standing still.
        heading_drift_per_metre: stated yaw standard deviation gained per metre, rad.
    """

    slip_speed: float = 0.02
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
        self._prev: tuple[float, FloatArray, FloatArray, BoolArray] | None = None

    def _heading(self, t: float, R_world_base: FloatArray, omega_base: FloatArray,
                 feet: FloatArray, planted: BoolArray) -> float:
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
            still = (planted.all() and prev[3].all()
                     and float(np.abs(feet - prev[2]).max()) < self.config.slip_speed * dt)
            if still:
                gain = min(1.0, dt / self.config.bias_time)
                self.yaw_rate_bias += gain * (rate - self.yaw_rate_bias)
            self._yaw += (0.5 * (self._yaw_rate + rate) - self.yaw_rate_bias) * dt
        self._yaw_rate = rate
        return self._yaw

    def update(self, t: float, p_base_foot: FloatArray, R_world_base: FloatArray,
               omega_base: FloatArray, planted: BoolArray) -> OdometryStep:
        """One joint sample.

        Args:
            t: sample time, s.
            p_base_foot: (6, 3) foot positions in ``base_link`` (``fk`` of the joints), m.
            R_world_base: attitude of ``base_link`` from the IMU (3, 3).
            omega_base: angular velocity of ``base_link`` from the IMU (3,), rad/s.
            planted: (6,) feet on the ground and loaded at this sample.
        """
        feet = np.asarray(p_base_foot, dtype=float).reshape(6, 3)
        planted = np.asarray(planted, dtype=bool).reshape(6) & np.all(np.isfinite(feet), axis=1)
        roll, pitch, _ = rpy_from_rotation(R_world_base)
        R = rotation_from_rpy(roll, pitch,
                              self._heading(t, R_world_base, omega_base, feet, planted))
        used = np.zeros(6, dtype=bool)
        slipped = np.zeros(6, dtype=bool)
        velocity = np.zeros(3)
        prev = self._prev
        if prev is not None and 0.0 < t - prev[0] <= self.config.max_dt:
            t0, R0, feet0, planted0 = prev
            both = planted & planted0
            if np.any(both):
                steps = (R0 @ feet0[both].T - R @ feet[both].T).T
                median = np.median(steps, axis=0)
                tolerance = self.config.slip_speed * (t - t0)
                agree = np.linalg.norm(steps - median, axis=1) <= tolerance
                idx = np.flatnonzero(both)
                used[idx[agree]] = True
                slipped[idx[~agree]] = True
                if np.any(agree):
                    step = steps[agree].mean(axis=0)
                    self.position = self.position + step
                    self.distance += float(np.linalg.norm(step))
                    velocity = R.T @ step / (t - t0)
        self._prev = (t, R, feet, planted)
        return OdometryStep(t, self.position.copy(), R, velocity, used, slipped, self.distance)
