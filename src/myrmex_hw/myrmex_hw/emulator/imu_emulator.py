"""IMU-board emulator on a pty: the 27-byte frames of :mod:`myrmex_hw.imu_protocol` at 100 Hz.

A static board tilted by ``roll``/``pitch`` with the sensor noise of the reference notes
(ADXL345 290/430 ug/sqrt(Hz), ITG-3200 0.03 deg/s/sqrt(Hz) plus a turn-on bias,
HMC5883L 2 mG), quantised to counts. The magnetometer is new every second frame (50 Hz).
Frames leave the emulated line at 115200 8N1 timing. Faults: ``corrupt`` (bit flip),
``drop`` (frame not sent; at rate 1 the board is silent), ``vanish`` (pty gone for a while),
``saturate`` (the gyro's x axis reads 32767 counts), ``fail_flag`` (accelerometer and gyro
read-failed flags set, their values garbage).

Run by hand::

    ros2 run myrmex_hw imu_emulator --link /tmp/myrmex_imu --roll 5 --pitch -3
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
import math
import os
import random
import sys
import time

import numpy as np

from myrmex_hw import imu_protocol as proto
from myrmex_hw.emulator.faults import Fault, serve_until_signalled
from myrmex_hw.emulator.pty_link import PtyDevice

__all__ = ['ImuEmulator', 'main']

G = 9.80665
EARTH_FIELD_T = np.array([0.0, 2.2e-5, -1.2e-5])  # imu_link at zero yaw: north = +y


class ImuEmulator(PtyDevice):
    """Streams board frames on a pty (:meth:`start` in a thread, :meth:`stop`).

    Args:
        link: optional stable symlink to the pty slave.
        rate: frame rate (Hz).
        baudrate: emulated line rate.
        roll: board roll (rad), about x.
        pitch: board pitch (rad), about y.
        gyro_bias: turn-on gyro bias (rad/s, (3,)).
        seed: noise seed.
    """

    thread_name = 'imu-emulator'

    def __init__(self, link: str | None = None, rate: float = 100.0, baudrate: int = proto.BAUD,
                 roll: float = 0.0, pitch: float = 0.0,
                 gyro_bias: Sequence[float] = (0.0, 0.0, 0.0), seed: int = 0) -> None:
        super().__init__(link)
        self.rate = rate
        self.wire = proto.FRAME_LEN * 10 / baudrate
        self.roll = roll
        self.pitch = pitch
        self.gyro_bias = np.asarray(gyro_bias, float)
        self.np_rng = np.random.default_rng(seed)
        self.rng = random.Random(seed)
        self.faults: list[Fault] = []
        self.sent = 0
        self.vanished = 0
        self._vanish: tuple[float, float] | None = None

    def inject(self, fault: Fault) -> None:
        """Add a fault (``vanish`` happens ``after`` s from now)."""
        if fault.kind == 'vanish':
            self._vanish = (time.monotonic() + fault.after, fault.duration)
        else:
            self.faults.append(fault)

    def clear_faults(self) -> None:
        """Remove every fault."""
        self.faults.clear()

    def sample(self, seq: int, t_ms: int) -> proto.ImuSample:
        """The next noisy sample in counts."""
        sr, cr = math.sin(self.roll), math.cos(self.roll)
        sp, cp = math.sin(self.pitch), math.cos(self.pitch)
        f = G * np.array([-sp, sr * cp, cr * cp])
        sigma_a = np.array([290e-6, 290e-6, 430e-6]) * math.sqrt(self.rate / 2) * G
        acc = (f + self.np_rng.normal(0, 1, 3) * sigma_a) / (0.0039 * G)
        sigma_g = math.radians(0.03) * math.sqrt(1.57 * self.rate)
        gyr = (self.gyro_bias + self.np_rng.normal(0, sigma_g, 3)) / math.radians(1 / 14.375)
        # Earth field seen by the tilted board: R^T b with R = Ry(pitch) Rx(roll).
        rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        b = (ry @ rx).T @ EARTH_FIELD_T + self.np_rng.normal(0, 2e-7, 3)
        mag = b / 1e-4 * 1090
        new = seq % 2 == 0

        def counts(v: np.ndarray) -> tuple[int, int, int]:
            c = np.clip(np.round(v), -32768, 32767).astype(int)
            return (int(c[0]), int(c[1]), int(c[2]))

        return proto.ImuSample(seq, t_ms, counts(acc), counts(gyr), counts(mag),
                               proto.FLAG_MAG_NEW if new else 0)

    def run(self) -> None:
        """Stream until :meth:`stop`."""
        t0 = time.monotonic()
        k = 0
        while not self._stop.is_set():
            due = t0 + k / self.rate + self.wire
            delay = due - time.monotonic()
            if delay > 0 and self._stop.wait(delay):
                break
            if self._vanish and time.monotonic() >= self._vanish[0]:
                self.pty.close()
                self.vanished += 1
                self._stop.wait(self._vanish[1])
                self._vanish = None
                if self._stop.is_set():
                    break
                self.pty.open()
                t0, k = time.monotonic(), 0
                continue
            sample = self.sample(k % 256, int((due - t0) * 1000) % 65536)
            k += 1
            if any(f.kind == 'saturate' and f.hits(self.rng, None) for f in self.faults):
                sample = replace(sample, gyro=(32767, sample.gyro[1], sample.gyro[2]))
            if any(f.kind == 'fail_flag' and f.hits(self.rng, None) for f in self.faults):
                sample = replace(sample, accel=(-1, -1, -1), gyro=(-1, -1, -1),
                                 flags=sample.flags | proto.FLAG_ACCEL_FAIL
                                 | proto.FLAG_GYRO_FAIL)
            frame = proto.encode_frame(sample)
            if any(f.kind == 'drop' and f.hits(self.rng, None) for f in self.faults):
                continue
            if any(f.kind == 'corrupt' and f.hits(self.rng, None) for f in self.faults):
                buf = bytearray(frame)
                buf[self.rng.randrange(len(buf))] ^= 1 << self.rng.randrange(8)
                frame = bytes(buf)
            try:
                os.write(self.pty.master, frame)
                self.sent += 1
            except OSError:
                pass  # nobody reading and the pty buffer is full, or the pty is gone


def main(args: Sequence[str] | None = None) -> int:
    """Command-line entry point (``ros2 run myrmex_hw imu_emulator``)."""
    parser = argparse.ArgumentParser(prog='imu_emulator', description=__doc__.split('\n')[0])
    parser.add_argument('--link', default=None, help='stable symlink to the pty slave')
    parser.add_argument('--rate', type=float, default=100.0, help='frame rate (Hz)')
    parser.add_argument('--roll', type=float, default=0.0, help='board roll (deg)')
    parser.add_argument('--pitch', type=float, default=0.0, help='board pitch (deg)')
    parser.add_argument('--fault', action='append', default=[], help='KIND[:key=value,...]')
    parser.add_argument('--seed', type=int, default=0)
    argv = list(sys.argv[1:] if args is None else args)
    if '--ros-args' in argv:
        argv = argv[:argv.index('--ros-args')]
    opts = parser.parse_args(argv)
    emulator = ImuEmulator(opts.link, rate=opts.rate, roll=math.radians(opts.roll),
                           pitch=math.radians(opts.pitch), seed=opts.seed)
    return serve_until_signalled(emulator, opts.fault, parser)


if __name__ == '__main__':
    sys.exit(main())
