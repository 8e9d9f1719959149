"""IMU-board calibration: raw counts of :mod:`myrmex_hw.imu_protocol` to SI in imu_link.

``accel = axes @ (scale * counts * lsb - bias)`` in m/s^2 (specific force, +g up when
level), ``gyro`` likewise in rad/s, ``mag = axes @ (soft_iron @ (counts * lsb -
hard_iron))`` in tesla. The file format is ``config/imu_calibration.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
import yaml

from myrmex_hw.errors import CalibrationError
from myrmex_hw.imu_protocol import ImuSample

__all__ = ['ImuCalibration', 'ImuReading', 'default_imu_calibration_path',
           'load_imu_calibration']

Vec3 = NDArray[np.float64]


@dataclass(frozen=True)
class ImuReading:
    """One sample in SI units, imu_link axes.

    Attributes:
        accel: specific force (3,), m/s^2.
        gyro: angular rate (3,), rad/s.
        mag: magnetic field (3,), T, or None when the board sent no new mag sample.
    """

    accel: Vec3
    gyro: Vec3
    mag: Vec3 | None


@dataclass(frozen=True)
class ImuCalibration:
    """Scale, bias and axis mapping of the board; variances for the message covariances."""

    axes: NDArray[np.float64]
    accel_lsb: float
    accel_scale: Vec3
    accel_bias: Vec3
    accel_variance: Vec3
    gyro_lsb: float
    gyro_scale: Vec3
    gyro_bias: Vec3
    gyro_variance: Vec3
    mag_lsb: float
    mag_hard_iron: Vec3
    mag_soft_iron: NDArray[np.float64]
    mag_variance: Vec3

    def convert(self, sample: ImuSample) -> ImuReading:
        """Counts to SI (see the module docstring)."""
        acc = self.accel_scale * np.asarray(sample.accel, float) * self.accel_lsb
        gyr = self.gyro_scale * np.asarray(sample.gyro, float) * self.gyro_lsb
        mag = None
        if sample.mag_new and -4096 not in sample.mag:
            m = np.asarray(sample.mag, float) * self.mag_lsb - self.mag_hard_iron
            mag = self.axes @ (self.mag_soft_iron @ m)
        return ImuReading(self.axes @ (acc - self.accel_bias), self.axes @ (gyr - self.gyro_bias),
                          mag)


def default_imu_calibration_path() -> Path:
    """``config/imu_calibration.yaml`` of this package."""
    return Path(__file__).resolve().parents[1] / 'config' / 'imu_calibration.yaml'


def _array(where: str, value: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        msg = f'IMU calibration {where}: expected finite numbers of shape {shape}, got {value!r}'
        raise CalibrationError(msg)
    return arr


def _scalar(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value) or value <= 0:
        msg = f'IMU calibration {where}: expected a positive number, got {value!r}'
        raise CalibrationError(msg)
    return float(value)


def load_imu_calibration(path: str | Path | None = None) -> ImuCalibration:
    """Load an IMU calibration file (``None``: the package default).

    Raises:
        CalibrationError: unreadable file or invalid entry (named in the message).
    """
    file = Path(path) if path else default_imu_calibration_path()
    try:
        doc = yaml.safe_load(file.read_text())
        acc, gyr, mag = doc['accel'], doc['gyro'], doc['mag']
        axes = _array('axes', doc.get('axes', np.eye(3)), (3, 3))
    except (OSError, yaml.YAMLError, TypeError) as exc:
        msg = f'IMU calibration file {file}: {exc}'
        raise CalibrationError(msg) from None
    except KeyError as exc:
        msg = f'IMU calibration file {file}: missing section {exc.args[0]}'
        raise CalibrationError(msg) from None
    try:
        return ImuCalibration(
            axes=axes,
            accel_lsb=_scalar('accel.lsb', acc['lsb']),
            accel_scale=_array('accel.scale', acc.get('scale', [1, 1, 1]), (3,)),
            accel_bias=_array('accel.bias', acc.get('bias', [0, 0, 0]), (3,)),
            accel_variance=_array('accel.variance', acc.get('variance', [0, 0, 0]), (3,)),
            gyro_lsb=_scalar('gyro.lsb', gyr['lsb']),
            gyro_scale=_array('gyro.scale', gyr.get('scale', [1, 1, 1]), (3,)),
            gyro_bias=_array('gyro.bias', gyr.get('bias', [0, 0, 0]), (3,)),
            gyro_variance=_array('gyro.variance', gyr.get('variance', [0, 0, 0]), (3,)),
            mag_lsb=_scalar('mag.lsb', mag['lsb']),
            mag_hard_iron=_array('mag.hard_iron', mag.get('hard_iron', [0, 0, 0]), (3,)),
            mag_soft_iron=_array('mag.soft_iron', mag.get('soft_iron', np.eye(3)), (3, 3)),
            mag_variance=_array('mag.variance', mag.get('variance', [0, 0, 0]), (3,)),
        )
    except (KeyError, TypeError) as exc:
        msg = f'IMU calibration file {file}: missing or invalid key {exc}'
        raise CalibrationError(msg) from None
