"""Attitude filter: cost per sample and accuracy on synthetic IMU streams with known truth.

Prints numbers only (no pass/fail). Run: ``scripts/rosenv python bench/bench_fusion.py``.
Noise: ITG-3200 0.38 deg/s, ADXL345 4 mg, HMC5883L 0.3 uT rms; gyro bias (1.1, -1.7, 0.9)
deg/s; 100 Hz.
"""

from __future__ import annotations

import math
import sys
import time

from figures import figure
import numpy as np

from myrmex_control.fusion import FusionConfig, MahonyFilter
from myrmex_control.imu_synthetic import (
    GYRO_BIAS,
    Stream,
    impacts,
    make_stream,
    rocking,
    run_filter,
    static,
    tilt_errors_deg,
    vibration,
)
from myrmex_kinematics.quaternion import quat_from_euler


def tilt_errors(cfg: FusionConfig, s: Stream, q0: np.ndarray | None = None) -> np.ndarray:
    """Tilt error (deg) of a fresh filter with ``cfg`` over the stream ``s``."""
    return tilt_errors_deg(run_filter(MahonyFilter(cfg, q0=q0), s), s.q)


def main() -> None:
    out = sys.stdout
    data = make_stream(static(11.5, -5.7, 28.6), 20.0, bias=GYRO_BIAS)
    flt = MahonyFilter()
    t0 = time.perf_counter()
    for k in range(len(data.t)):
        flt.update(data.gyro[k], data.accel[k], data.mag[k], 0.01)
    per = (time.perf_counter() - t0) / len(data.t)
    out.write(f'MahonyFilter.update: {per * 1e6:.1f} us per sample (with magnetometer)\n')
    figure('bench_fusion', 'MahonyFilter.update', per * 1e6, 'us')

    default, plain = FusionConfig(), FusionConfig(accel_tau=0.0, accel_gate_low=10.0,
                                                  accel_gate_high=11.0)
    out.write('static tilt, start 17-57 deg off, max error over the last 10 s of 40 s (deg):\n')
    worst = 0.0
    for roll, pitch, yaw in ((0, 0, 0), (20, 0, 45), (0, -20, -120), (-15, 25, 170),
                             (30, -30, 10)):
        d = make_stream(static(roll, pitch, yaw), 40.0, bias=GYRO_BIAS, seed=1)
        err = tilt_errors(default, d, q0=quat_from_euler(0.3, -0.3, 1.0))
        worst = max(worst, float(err[d.t >= 30].max()))
        out.write(f'  roll {roll:4d} pitch {pitch:4d} yaw {yaw:5d}: {err[d.t >= 30].max():.3f}\n')
    figure('bench_fusion', 'static tilt error, worst of 5', worst, 'deg', at_most=0.5,
           source='test_fusion_sim static bound')

    cases = [('rocking +-8 deg roll, +-5 deg pitch', make_stream(rocking, 40.0, bias=GYRO_BIAS,
                                                                 seed=3)),
             ('2 g foot-impact doublets every 0.75 s',
              make_stream(static(5.0, -3.0, 30.0), 30.0, bias=GYRO_BIAS, seed=4,
                          accel_world=impacts)),
             ('0.5 g leg vibration at 37 Hz',
              make_stream(static(5.0, -3.0, 30.0), 30.0, bias=GYRO_BIAS, seed=4,
                          accel_world=vibration))]
    out.write('after 20 s: RMS / max tilt error (deg), this filter vs plain Mahony (no low-pass,'
              ' no gate):\n')
    for name, d in cases:
        last = d.t >= 20.0
        ours, base = tilt_errors(default, d)[last], tilt_errors(plain, d)[last]
        out.write(f'  {name:40s} {math.sqrt(np.mean(ours ** 2)):.3f} / {ours.max():.3f}   vs   '
                  f'{math.sqrt(np.mean(base ** 2)):.3f} / {base.max():.3f}\n')


if __name__ == '__main__':
    main()
