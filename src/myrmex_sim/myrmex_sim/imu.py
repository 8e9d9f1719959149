"""Noise model of the Myrmex IMU board: ADXL345, ITG-3200 and HMC5883L sampled at 100 Hz.

Each reading is ``quantise(saturate(truth + bias + white noise))`` per axis, with the bias
drawn once per run from the seed. White-noise standard deviations follow from the
datasheets' noise densities and the sensor bandwidth:

ADXL345 (Analog Devices, Rev E), full resolution
    noise density 290 µg/√Hz (x, y) and 430 µg/√Hz (z); bandwidth = ODR / 2;
    3.9 mg/LSB; range ±16 g. At 100 Hz: σ ≈ 2.0 mg (x, y), 3.0 mg (z).
ITG-3200 (InvenSense PS-ITG-3200A rev 1.4)
    rate noise density 0.03 °/s/√Hz; equivalent noise bandwidth 1.57 × DLPF cut-off
    (42 Hz at a 100 Hz sample rate); 14.375 LSB/(°/s); range ±2000 °/s.
    σ ≈ 0.24 °/s.
HMC5883L (Honeywell), gain ±1.3 Ga
    0.92 mG/LSB; noise floor ≈ 2 mG; range ±1.3 Ga; continuous output rate up to 75 Hz,
    so a 100 Hz reader sees each conversion held (zero-order hold) until the next one.

The datasheets' raw offsets (ADXL345 0 g offset ±40 mg, ITG-3200 zero-rate output
±40 °/s) are what a board shows before calibration; the defaults here are the residuals
after a still-start calibration and can be raised to the raw figures.

Units: accelerometer readings are specific force in m/s², gyroscope readings rad/s,
magnetometer readings tesla, all in the sensor frame (``imu_link``, aligned with
``base_link``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['GRAVITY', 'ImuNoise', 'ImuReading', 'ImuSensor']

#: Standard gravity, m/s².
GRAVITY = 9.80665
_MICRO_G = 1e-6 * GRAVITY
_MILLI_GAUSS = 1e-7  # tesla


@dataclass(frozen=True)
class ImuNoise:
    """Noise, bias and quantisation figures of the three sensors (SI units).

    Attributes:
        rate: sample rate of the board, Hz.
        accel_density: accelerometer noise density per axis, (m/s²)/√Hz.
        accel_lsb: accelerometer resolution, m/s².
        accel_range: accelerometer full scale, m/s².
        accel_bias_std: per-axis standard deviation of the constant accelerometer bias, m/s².
        gyro_density: gyroscope noise density, (rad/s)/√Hz.
        gyro_dlpf: gyroscope low-pass cut-off, Hz.
        gyro_lsb: gyroscope resolution, rad/s.
        gyro_range: gyroscope full scale, rad/s.
        gyro_bias_std: per-axis standard deviation of the constant gyroscope bias, rad/s.
        mag_noise: magnetometer noise (σ per axis), T.
        mag_lsb: magnetometer resolution, T.
        mag_range: magnetometer full scale, T.
        mag_bias_std: per-axis standard deviation of the hard-iron offset, T.
        mag_rate: magnetometer conversion rate, Hz.
        enabled: ``False`` gives ideal readings (no noise, bias or quantisation).
    """

    rate: float = 100.0
    accel_density: tuple[float, float, float] = (290 * _MICRO_G, 290 * _MICRO_G,
                                                 430 * _MICRO_G)
    accel_lsb: float = 3.9e-3 * GRAVITY
    accel_range: float = 16.0 * GRAVITY
    accel_bias_std: float = 2e-3 * GRAVITY
    gyro_density: float = math.radians(0.03)
    gyro_dlpf: float = 42.0
    gyro_lsb: float = math.radians(1.0 / 14.375)
    gyro_range: float = math.radians(2000.0)
    gyro_bias_std: float = math.radians(0.3)
    mag_noise: float = 2.0 * _MILLI_GAUSS
    mag_lsb: float = 0.92 * _MILLI_GAUSS
    mag_range: float = 1.3e-4
    mag_bias_std: float = 10.0 * _MILLI_GAUSS
    mag_rate: float = 75.0
    enabled: bool = True

    def accel_sigma(self) -> NDArray[np.float64]:
        """White-noise standard deviation per accelerometer axis, m/s², shape ``(3,)``."""
        return np.asarray(self.accel_density) * math.sqrt(self.rate / 2.0)

    def gyro_sigma(self) -> float:
        """White-noise standard deviation per gyroscope axis, rad/s."""
        return self.gyro_density * math.sqrt(1.57 * self.gyro_dlpf)


@dataclass(frozen=True)
class ImuReading:
    """One sample of the board, in ``imu_link``.

    Attributes:
        stamp: sample time, s (simulation time).
        accel: specific force, m/s², shape ``(3,)``.
        gyro: angular velocity, rad/s, shape ``(3,)``.
        mag: magnetic field, T, shape ``(3,)`` (held between magnetometer conversions).
        mag_fresh: ``True`` when ``mag`` is a new conversion.
    """

    stamp: float
    accel: NDArray[np.float64]
    gyro: NDArray[np.float64]
    mag: NDArray[np.float64]
    mag_fresh: bool


def _quantise(x: NDArray[np.float64], lsb: float, full_scale: float) -> NDArray[np.float64]:
    limit = full_scale / lsb
    return np.minimum(np.maximum(np.rint(x / lsb), -limit), limit) * lsb


class ImuSensor:
    """The IMU board: turns true kinematics into noisy readings, deterministic for a seed.

    Args:
        noise: sensor figures.
        rng: random generator (the caller seeds it); biases are drawn here, once.
    """

    def __init__(self, noise: ImuNoise, rng: np.random.Generator) -> None:
        self.noise = noise
        self._rng = rng
        if noise.enabled:
            self.accel_bias = rng.normal(0.0, noise.accel_bias_std, 3)
            self.gyro_bias = rng.normal(0.0, noise.gyro_bias_std, 3)
            self.mag_bias = rng.normal(0.0, noise.mag_bias_std, 3)
        else:
            self.accel_bias = np.zeros(3)
            self.gyro_bias = np.zeros(3)
            self.mag_bias = np.zeros(3)
        self._accel_sigma = noise.accel_sigma()
        self._gyro_sigma = noise.gyro_sigma()
        self._mag_index = -1
        self._mag_held = np.zeros(3)

    def read(
        self,
        stamp: float,
        specific_force: NDArray[np.float64],
        angular_velocity: NDArray[np.float64],
        magnetic_field: NDArray[np.float64],
    ) -> ImuReading:
        """Sample the sensors.

        Args:
            stamp: simulation time, s.
            specific_force: true specific force (acceleration minus gravity) in imu_link,
                m/s², shape ``(3,)``; ``[0, 0, +9.81]`` at rest and level.
            angular_velocity: true angular velocity of imu_link in imu_link, rad/s, ``(3,)``.
            magnetic_field: true field in imu_link, T, shape ``(3,)``.
        """
        n = self.noise
        f = np.asarray(specific_force, dtype=np.float64)
        w = np.asarray(angular_velocity, dtype=np.float64)
        b = np.asarray(magnetic_field, dtype=np.float64)
        mag_index = math.floor(stamp * n.mag_rate + 1e-9)
        fresh = mag_index != self._mag_index
        if not n.enabled:
            if fresh:
                self._mag_held = b.copy()
                self._mag_index = mag_index
            return ImuReading(stamp, f.copy(), w.copy(), self._mag_held.copy(), fresh)
        accel = f + self.accel_bias + self._rng.normal(0.0, 1.0, 3) * self._accel_sigma
        gyro = w + self.gyro_bias + self._rng.normal(0.0, self._gyro_sigma, 3)
        if fresh:
            mag = b + self.mag_bias + self._rng.normal(0.0, n.mag_noise, 3)
            self._mag_held = _quantise(mag, n.mag_lsb, n.mag_range)
            self._mag_index = mag_index
        return ImuReading(
            stamp,
            _quantise(accel, n.accel_lsb, n.accel_range),
            _quantise(gyro, n.gyro_lsb, n.gyro_range),
            self._mag_held.copy(),
            fresh,
        )
