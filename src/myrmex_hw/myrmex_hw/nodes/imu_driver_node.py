"""imu_driver: reads the IMU board's frame stream, publishes ``imu/data_raw`` and ``imu/mag``.

A reader thread owns the port: it parses frames (corrupt ones are dropped and counted),
queues the samples and wakes the executor through a guard condition. A lost port is
reopened every ``reconnect_period`` s. Values are calibrated to SI in ``imu_link``.

Nothing the board did not measure is published: a sample whose accelerometer or gyro carries
the board's read-failed flag or a count beyond the sensor's range
(:func:`myrmex_hw.imu_protocol.sample_faults`) is dropped, and so is one whose stamp breaks
the time rule (:mod:`myrmex_ros_util.stamps`: ahead of the node clock, too old, or
not after the last). A magnetometer triple that is not new, overflowed or out of range is not
published. ``/diagnostics`` (checked every 0.1 s wall, published on change): ERROR when the
port is lost or no frame arrived for ``silence_timeout`` s, ERROR when half or more of the last
second's frames were corrupt, missing or refused, WARN when any were, OK otherwise.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from typing import Any

from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import Imu, MagneticField

from myrmex_hw.errors import HwError, TransportError
from myrmex_hw.imu_calibration import ImuCalibration, load_imu_calibration
from myrmex_hw.imu_clock import BoardClock
from myrmex_hw.imu_protocol import FrameReader, ImuSample, sample_faults
from myrmex_hw.transport import SerialTransport
from myrmex_ros_util.diagnostics import DiagnosticsReporter, Status
from myrmex_ros_util.health import ERROR, OK, WARN, WindowedRate, level_from_ratio
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node
from myrmex_ros_util.stamps import StampGate

__all__ = ['PARAMS', 'ImuDriverNode', 'main']

PARAMS = ParamTable([
    ParamSpec('port', '/dev/ttyUSB1', 'serial device or pty of the IMU board', read_only=True),
    ParamSpec('baudrate', 115200, 'line rate (bit/s)', range=(1200, 4_000_000),
              read_only=True),
    ParamSpec('calibration_file', '', 'IMU calibration YAML; empty = the package default',
              read_only=True),
    ParamSpec('frame_id', 'imu_link', 'frame of imu/data_raw and imu/mag', read_only=True),
    ParamSpec('reconnect_period', 0.5, 'seconds between attempts to reopen a lost port',
              range=(0.05, 30.0), read_only=True),
    ParamSpec('diagnostics_period', 1.0, 'seconds between repeats of an unchanged '
              '/diagnostics status (a change is published at once)', range=(0.1, 60.0),
              read_only=True),
    ParamSpec('silence_timeout', 0.2, 'seconds (wall) without a frame from the board before '
              'it is reported silent (ERROR); 20 sample periods at 100 Hz',
              range=(0.02, 10.0)),
])


class _Reader(threading.Thread):
    def __init__(self, transport: SerialTransport, reconnect_period: float,
                 notify: Any) -> None:
        super().__init__(name='imu-reader', daemon=True)
        self.transport = transport
        self.reconnect_period = reconnect_period
        self.notify = notify
        self.parser = FrameReader()
        self.out: queue.Queue[ImuSample | str] = queue.Queue(maxsize=1000)
        self.stop_event = threading.Event()
        self.reconnects = 0
        self.losses = 0

    def _put(self, item: ImuSample | str) -> None:
        try:
            self.out.put_nowait(item)
        except queue.Full:
            return  # nobody drains: stale samples are worthless
        self.notify()

    def run(self) -> None:
        connected = self.transport.is_open
        while not self.stop_event.is_set():
            if not connected:
                if self.stop_event.wait(self.reconnect_period):
                    return
                try:
                    self.transport.open()
                except TransportError:
                    continue
                connected = True
                self.reconnects += 1
                self.parser.reset()
                self._put('reconnected')
            try:
                data = self.transport.read_available(0.1)
            except TransportError as exc:
                connected = False
                self.losses += 1
                self._put(f'lost: {exc}')
                continue
            for sample in self.parser.feed(data):
                self._put(sample)


class ImuDriverNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('imu_driver', **kwargs)
        self.params = PARAMS.declare(self)
        self.calibration: ImuCalibration = load_imu_calibration(
            self.params['calibration_file'] or None)
        self.imu_pub = self.create_publisher(Imu, 'imu/data_raw', 10)
        self.mag_pub = self.create_publisher(MagneticField, 'imu/mag', 10)
        self.guard = self.create_guard_condition(self._drain)
        self.transport = SerialTransport(self.params['port'], self.params['baudrate'])
        try:
            self.transport.open()
        except TransportError as exc:
            self.get_logger().warning(f'{exc}; retrying every '
                                      f'{self.params["reconnect_period"]} s')
        self.reader = _Reader(self.transport, self.params['reconnect_period'],
                              self.guard.trigger)
        self.published = 0
        self.refused = 0
        self.last_refusal = ''
        self.board_clock = BoardClock()
        self.stamps = StampGate(ordered=True)
        self.lost = not self.transport.is_open
        self.last_frame = time.monotonic()
        self._window = WindowedRate(1.0)
        self._seen = (0, 0)  # parser crc_errors + seq_gaps, published + refused at last check
        self._diagnostics = DiagnosticsReporter(self, 'imu_driver: IMU board',
                                                str(self.params['port']), self._status,
                                                self.params['diagnostics_period'])
        self.reader.start()

    def _drain(self) -> None:
        while True:
            try:
                item = self.reader.out.get_nowait()
            except queue.Empty:
                return
            if isinstance(item, str):
                self.lost = item.startswith('lost')
                if self.lost:
                    self.get_logger().error(f'IMU port {item}; reconnecting',
                                            throttle_duration_sec=2.0)
                else:
                    self.get_logger().info('IMU port reconnected')
                continue
            self._publish(item)

    def _refuse(self, reason: str) -> None:
        self.refused += 1
        self.last_refusal = reason
        self.get_logger().warning(f'IMU sample dropped: {reason}', throttle_duration_sec=2.0)

    def _publish(self, sample: ImuSample) -> None:
        self.last_frame = time.monotonic()
        now = self.get_clock().now()
        t = self.board_clock.stamp(sample.t_ms, now.nanoseconds * 1e-9)
        reason, mag_ok = sample_faults(sample)
        if not reason:
            reason = self.stamps.check(t, now.nanoseconds * 1e-9)
        if reason:
            self._refuse(reason)
            return
        reading = self.calibration.convert(sample)
        stamp = Time(nanoseconds=round(t * 1e9), clock_type=now.clock_type).to_msg()
        cal = self.calibration
        msg = Imu()
        msg.header.stamp = stamp
        msg.header.frame_id = self.params['frame_id']
        msg.orientation_covariance[0] = -1.0
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
            float(v) for v in reading.gyro)
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (
            float(v) for v in reading.accel)
        for k in range(3):
            msg.angular_velocity_covariance[4 * k] = float(cal.gyro_variance[k])
            msg.linear_acceleration_covariance[4 * k] = float(cal.accel_variance[k])
        self.imu_pub.publish(msg)
        self.published += 1
        if reading.mag is not None and mag_ok:
            mag = MagneticField()
            mag.header = msg.header
            mag.magnetic_field.x, mag.magnetic_field.y, mag.magnetic_field.z = (
                float(v) for v in reading.mag)
            for k in range(3):
                mag.magnetic_field_covariance[4 * k] = float(cal.mag_variance[k])
            self.mag_pub.publish(mag)

    def _status(self, now_ns: int) -> Status:
        p = self.reader.parser
        wall = time.monotonic()
        bad_total, good_total = p.crc_errors + p.seq_gaps + self.refused, self.published
        self._window.add(wall, good=good_total - self._seen[1], bad=bad_total - self._seen[0])
        self._seen = (bad_total, good_total)
        good, bad = self._window.counts(wall)
        silent = wall - self.last_frame
        values = {'samples_published': self.published, 'samples_refused': self.refused,
                  'crc_errors': p.crc_errors, 'bytes_skipped': p.bytes_skipped,
                  'sequence_gaps': p.seq_gaps, 'port_losses': self.reader.losses,
                  'reconnects': self.reader.reconnects,
                  'board_clock_resets': self.board_clock.resets,
                  'bad_frames_last_1s': bad, 'good_frames_last_1s': good}
        if self.lost:
            return ERROR, 'port lost, reconnecting', values
        if silent > float(self.params['silence_timeout']):
            return ERROR, f'board silent: no frame for {silent:.2f} s', values
        level = level_from_ratio(self._window.bad_ratio(wall), 0.0, 0.5)
        if level == OK:
            return OK, 'ok', values
        last = self.last_refusal or p.last_error or 'sequence gap'
        message = f'{bad} of {good + bad} frames corrupt, missing or refused in 1 s; last: {last}'
        return (WARN if level == WARN else ERROR), message, values

    def destroy_node(self) -> None:
        """Stop the reader thread and close the port, then destroy the node."""
        self.reader.stop_event.set()
        self.reader.join(timeout=1.0)
        self.transport.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the IMU driver until shutdown; returns 1 if it cannot start."""
    return run_node('imu_driver', ImuDriverNode, (ParameterConfigError, HwError), args)


if __name__ == '__main__':
    sys.exit(main())
