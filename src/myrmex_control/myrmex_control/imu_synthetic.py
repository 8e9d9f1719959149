"""Synthetic 9-DoF IMU streams with known truth, for the fusion tests and benchmark.

A stream samples a body moving along a given attitude ``q_world_body(t)`` (xyzw, ENU world)
at a fixed rate: the gyro is the exact body rate between samples (from the relative
rotation), the accelerometer the specific force ``R^T (g + a_world)``, the magnetometer the
Earth field in the body frame; then a constant gyro bias and white noise are added. Noise
defaults are the Myrmex sensors' data-sheet figures at 100 Hz: ITG-3200 0.38 deg/s rms,
ADXL345 about 4 mg rms, HMC5883L about 0.3 uT rms.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from myrmex_kinematics.quaternion import (
    quat_conjugate,
    quat_from_euler,
    quat_multiply,
    quat_to_matrix,
    tilt_between,
)

from .errors import FusionInputError
from .fusion import MahonyFilter

__all__ = [
    'G',
    'GYRO_BIAS',
    'MAG_WORLD',
    'Stream',
    'impacts',
    'make_stream',
    'rocking',
    'run_filter',
    'static',
    'tilt_errors_deg',
    'vibration',
]

FloatArray = NDArray[np.float64]
Attitude = Callable[[float], FloatArray]
Acceleration = Callable[[float], FloatArray]

#: Standard gravity, m/s^2.
G = 9.80665
#: Earth field in ENU, T: 22 uT horizontal towards north, 40 uT down (mid latitudes).
MAG_WORLD = np.array([0.0, 22e-6, -40e-6])
#: Gyro bias of an uncalibrated ITG-3200, rad/s (about 1-2 deg/s per axis).
GYRO_BIAS = (0.02, -0.03, 0.015)


@dataclass
class Stream:
    """Samples at times ``t`` (n,) s: truth ``q`` (n, 4) xyzw, ``gyro`` (n, 3) rad/s,
    ``accel`` (n, 3) m/s^2 and ``mag`` (n, 3) T, all in the body frame."""

    t: FloatArray
    q: FloatArray
    gyro: FloatArray
    accel: FloatArray
    mag: FloatArray


def make_stream(q_of_t: Attitude, duration: float, rate: float = 100.0,
                bias: tuple[float, float, float] = (0.0, 0.0, 0.0),
                gyro_noise: float = 0.0066, accel_noise: float = 0.04,
                mag_noise: float = 0.3e-6, seed: int = 0,
                accel_world: Acceleration | None = None) -> Stream:
    """Sample an IMU moving along ``q_of_t`` for ``duration`` s at ``rate`` Hz.

    Args:
        q_of_t: time (s) -> q_world_body (4,) xyzw.
        duration: length of the stream, s.
        rate: sample rate, Hz.
        bias: constant gyro bias, rad/s.
        gyro_noise, accel_noise, mag_noise: white-noise standard deviations, rad/s, m/s^2, T.
        seed: random seed of the noise.
        accel_world: time (s) -> body acceleration (3,) in the world frame, m/s^2.
    """
    rng = np.random.default_rng(seed)
    n = round(duration * rate)
    dt = 1.0 / rate
    t = np.arange(n, dtype=np.float64) * dt
    q = np.array([q_of_t(float(x)) for x in t])
    gyro = np.zeros((n, 3))
    for k in range(n):
        rel = quat_multiply(quat_conjugate(q[k]), q_of_t(float(t[k]) + dt))
        if rel[3] < 0:
            rel = -rel
        angle = 2.0 * math.atan2(float(np.linalg.norm(rel[:3])), float(rel[3]))
        axis = rel[:3] / np.linalg.norm(rel[:3]) if angle > 1e-12 else np.zeros(3)
        gyro[k] = axis * angle / dt
    # The rate that, integrated over the step ending at a sample, moves q[k-1] to q[k].
    gyro = np.roll(gyro, 1, axis=0)
    gyro[0] = gyro[1]
    R = quat_to_matrix(q)
    f_world = np.tile([0.0, 0.0, G], (n, 1))
    if accel_world is not None:
        f_world = f_world + np.array([accel_world(float(x)) for x in t])
    accel = np.einsum('nji,nj->ni', R, f_world)
    mag = np.einsum('nji,j->ni', R, MAG_WORLD)
    gyro = gyro + np.asarray(bias) + rng.normal(0.0, gyro_noise, (n, 3))
    accel = accel + rng.normal(0.0, accel_noise, (n, 3))
    mag = mag + rng.normal(0.0, mag_noise, (n, 3))
    return Stream(t, q, gyro, accel, mag)


def run_filter(flt: MahonyFilter, s: Stream, use_mag: bool = True) -> FloatArray:
    """Feed ``s`` to ``flt`` sample by sample; returns the (n, 4) xyzw estimates.

    Rows are NaN for the samples before the filter has an attitude (it refuses to start
    from an accelerometer sample that is not gravity, as the node skips them).
    """
    out = np.full_like(s.q, np.nan)
    dt = float(s.t[1] - s.t[0])
    for k in range(len(s.t)):
        try:
            out[k] = flt.update(s.gyro[k], s.accel[k], s.mag[k] if use_mag else None, dt)
        except FusionInputError:
            if flt.q is not None:
                raise
    return out


def tilt_errors_deg(est: FloatArray, truth: FloatArray) -> FloatArray:
    """Tilt (roll and pitch, heading ignored) between (n, 4) estimates and truth, degrees."""
    return np.degrees([tilt_between(a, b) for a, b in zip(est, truth, strict=True)])


def static(roll: float, pitch: float, yaw: float) -> Attitude:
    """A body at rest at roll, pitch, yaw (degrees)."""
    q = quat_from_euler(math.radians(roll), math.radians(pitch), math.radians(yaw))
    return lambda _t: q


def rocking(t: float) -> FloatArray:
    """Body rocking like a walking hexapod: +-8 deg roll, +-5 deg pitch, slow yaw drift."""
    return quat_from_euler(math.radians(8.0) * math.sin(2 * math.pi * 0.7 * t),
                           math.radians(5.0) * math.sin(2 * math.pi * 1.1 * t + 0.5),
                           0.05 * t)


def impacts(t: float) -> FloatArray:
    """Foot impacts, m/s^2: a 2 g, mostly vertical doublet (up, then down) every 0.75 s."""
    phase = (t % 0.75) / 0.75
    kick = np.array([4.0, -3.0, 20.0])
    return kick if phase < 0.027 else (-kick if phase < 0.054 else np.zeros(3))


def vibration(t: float) -> FloatArray:
    """Leg vibration, m/s^2: 0.5 g at 37 Hz, mostly horizontal."""
    return 5.0 * np.array([1.0, -0.7, 0.5]) * math.sin(2 * math.pi * 37.0 * t)
