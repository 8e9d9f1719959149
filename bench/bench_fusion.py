"""Attitude filter: cost per sample and accuracy on synthetic IMU streams with known truth.

Prints numbers only (no pass/fail). Run: ``scripts/rosenv python bench/bench_fusion.py``.
Noise: ITG-3200 0.38 deg/s, ADXL345 4 mg, HMC5883L 0.3 uT rms; gyro bias (1.1, -1.7, 0.9)
deg/s; 100 Hz.
"""

from __future__ import annotations

from collections.abc import Callable
import math
import sys
import time

import numpy as np

from myrmex_control.fusion import FusionConfig, MahonyFilter
from myrmex_control.quaternion import (
    quat_conjugate,
    quat_from_euler,
    quat_multiply,
    quat_to_matrix,
    tilt_between,
)

G = 9.80665
MAG = np.array([0.0, 22e-6, -40e-6])
BIAS = np.array([0.02, -0.03, 0.015])
RATE = 100.0


def stream(q_of_t: Callable[[float], np.ndarray], duration: float, seed: int,
           accel_world: Callable[[float], np.ndarray] | None = None):
    rng = np.random.default_rng(seed)
    n = round(duration * RATE)
    t = np.arange(n) / RATE
    q = np.array([q_of_t(x) for x in t])
    gyro = np.zeros((n, 3))
    for k in range(1, n):
        rel = quat_multiply(quat_conjugate(q[k - 1]), q[k])
        rel = -rel if rel[3] < 0 else rel
        angle = 2.0 * math.atan2(np.linalg.norm(rel[:3]), rel[3])
        if angle > 1e-12:
            gyro[k] = rel[:3] / np.linalg.norm(rel[:3]) * angle * RATE
    accel = np.array([quat_to_matrix(qk).T @ (np.array([0.0, 0.0, G]) + (
        accel_world(tk) if accel_world else 0.0)) for qk, tk in zip(q, t, strict=True)])
    mag = np.array([quat_to_matrix(qk).T @ MAG for qk in q])
    gyro += BIAS + rng.normal(0, 0.0066, (n, 3))
    accel += rng.normal(0, 0.04, (n, 3))
    mag += rng.normal(0, 0.3e-6, (n, 3))
    return t, q, gyro, accel, mag


def tilt_errors(cfg: FusionConfig, data, q0=None) -> np.ndarray:
    t, q, gyro, accel, mag = data
    flt = MahonyFilter(cfg, q0=q0)
    return np.degrees([tilt_between(flt.update(gyro[k], accel[k], mag[k], 1 / RATE), q[k])
                       for k in range(len(t))])


def main() -> None:
    out = sys.stdout
    data = stream(lambda _t: quat_from_euler(0.2, -0.1, 0.5), 20.0, 0)
    flt = MahonyFilter()
    t0 = time.perf_counter()
    for k in range(len(data[0])):
        flt.update(data[2][k], data[3][k], data[4][k], 0.01)
    per = (time.perf_counter() - t0) / len(data[0])
    out.write(f'MahonyFilter.update: {per * 1e6:.1f} us per sample (with magnetometer)\n')

    default, plain = FusionConfig(), FusionConfig(accel_tau=0.0, accel_gate_low=10.0,
                                                  accel_gate_high=11.0)
    out.write('static tilt, start 17-57 deg off, max error over the last 10 s of 40 s (deg):\n')
    for roll, pitch, yaw in ((0, 0, 0), (20, 0, 45), (0, -20, -120), (-15, 25, 170),
                             (30, -30, 10)):
        q = quat_from_euler(*(math.radians(x) for x in (roll, pitch, yaw)))
        d = stream(lambda _t, q=q: q, 40.0, 1)
        err = tilt_errors(default, d, q0=quat_from_euler(0.3, -0.3, 1.0))
        out.write(f'  roll {roll:4d} pitch {pitch:4d} yaw {yaw:5d}: {err[d[0] >= 30].max():.3f}\n')

    def rocking(t: float) -> np.ndarray:
        return quat_from_euler(math.radians(8) * math.sin(2 * math.pi * 0.7 * t),
                               math.radians(5) * math.sin(2 * math.pi * 1.1 * t + 0.5), 0.05 * t)

    def impacts(t: float) -> np.ndarray:
        phase = (t % 0.75) / 0.75
        kick = np.array([4.0, -3.0, 20.0])
        return kick if phase < 0.027 else (-kick if phase < 0.054 else np.zeros(3))

    def vibration(t: float) -> np.ndarray:
        return 5.0 * np.array([1.0, -0.7, 0.5]) * math.sin(2 * math.pi * 37.0 * t)

    static_q = quat_from_euler(math.radians(5), math.radians(-3), math.radians(30))
    cases = [('rocking +-8 deg roll, +-5 deg pitch', stream(rocking, 40.0, 3)),
             ('2 g foot-impact doublets every 0.75 s', stream(lambda _t: static_q, 30.0, 4,
                                                              impacts)),
             ('0.5 g leg vibration at 37 Hz', stream(lambda _t: static_q, 30.0, 4, vibration))]
    out.write('after 20 s: RMS / max tilt error (deg), this filter vs plain Mahony (no low-pass,'
              ' no gate):\n')
    for name, d in cases:
        last = d[0] >= 20.0
        ours, base = tilt_errors(default, d)[last], tilt_errors(plain, d)[last]
        out.write(f'  {name:40s} {np.sqrt(np.mean(ours ** 2)):.3f} / {ours.max():.3f}   vs   '
                  f'{np.sqrt(np.mean(base ** 2)):.3f} / {base.max():.3f}\n')


if __name__ == '__main__':
    main()
