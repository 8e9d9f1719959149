"""Fault matrix, IMU: the board emulator on a pty, imu_driver and imu_fusion as processes.

The emulated board lies level and still, so every true value is known: gravity on z, no
rotation. Board faults (gyro saturated, read-failed flags, silence, corrupt frames, unplug)
and bad messages put into the graph over DDS (a sample stamped 2e9 s, a rate of 100 rad/s)
must never reach ``imu/data_raw`` or ``imu/data`` as values, must be on ``/diagnostics`` at
WARN or worse within 1 s, and OK must return within 2 s of the fault's end.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu

from myrmex_bringup.graph import NodeLaunch
from myrmex_hw.emulator.faults import Fault
from myrmex_hw.emulator.imu_emulator import ImuEmulator
from myrmex_hw.emulator.process import EmulatorProcess
from myrmex_kinematics.quaternion import quat_to_euler
from support.fault_matrix import DiagLog

pytestmark = pytest.mark.integration
DRIVER, FUSION = 'imu_driver: IMU board', 'imu_fusion'
G = 9.80665


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_imu_fault_matrix(rclpy_context, launch_nodes, tmp_path):
    link = tmp_path / 'imu_board'
    # The board in a process of its own, as a real board is: a thread of this process would
    # wait for the test's executor on two busy CPUs and fall silent on its own.
    emu = EmulatorProcess(ImuEmulator, link=str(link), seed=5)
    try:
        probe = rclpy_context.node('imu_fault_probe')
        raw: list[tuple[float, Imu]] = []
        fused: list[tuple[float, Imu]] = []
        probe.create_subscription(Imu, 'imu/data_raw', lambda m: raw.append(
            (time.monotonic(), m)), qos_profile_sensor_data)
        probe.create_subscription(Imu, 'imu/data', lambda m: fused.append(
            (time.monotonic(), m)), 10)
        inject = probe.create_publisher(Imu, 'imu/data_raw', qos_profile_sensor_data)
        diags = DiagLog((DRIVER, FUSION))
        diags.subscribe(probe)
        launch_nodes([
            NodeLaunch('myrmex_hw', 'imu_driver', 'imu_driver', ('imu_driver.yaml',),
                       {'port': str(link)}),
            NodeLaunch('myrmex_control', 'imu_fusion', 'imu_fusion', ('imu_fusion.yaml',),
                       {'use_mag': False}),
        ], wait_topics=['imu/data'])
        assert rclpy_context.spin_until(
            lambda: diags.level(DRIVER) == 0 and diags.level(FUSION) == 0, 10.0), \
            diags.entries[-4:]
        rclpy_context.spin_for(1.0)

        def board_phase(label, fault, expect_driver, expect_fusion=None, seconds=1.0):
            start = time.monotonic()
            emu.call('inject', fault)
            rclpy_context.spin_for(seconds)
            if fault.kind != 'vanish':
                emu.call('clear_faults')
            end = time.monotonic()
            rclpy_context.spin_for(2.5)
            until = time.monotonic()
            for name, expected in ((DRIVER, expect_driver), (FUSION, expect_fusion)):
                if expected is None:
                    continue
                row = diags.phase(name, label, start, end, until)
                seen = diags.since(name, start)
                assert row['detect_s'] <= 1.0, (label, name, row, seen)
                assert row['worst'] >= expected, (label, name, row, seen)
                assert row['recover_s'] <= 2.0, (label, name, row, seen)

        # 1.5 s faults: imu_fusion reports no usable sample after 0.5 s (input_timeout), and
        # a loaded machine may deliver the driver's last good samples late.
        board_phase('gyro saturated (32767 counts)', Fault('saturate'), 2, 2, 1.5)
        board_phase('read-failed flags (50 %)', Fault('fail_flag', rate=0.5), 1)
        board_phase('board silent 1.5 s', Fault('drop'), 2, 2, 1.5)
        board_phase('corrupt frames (20 %)', Fault('corrupt', rate=0.2), 1)
        board_phase('board unplugged 1.5 s', Fault('vanish', duration=1.5), 2, 2, 1.5)

        def dds_phase(label, make):
            start = time.monotonic()
            inject.publish(make())
            rclpy_context.spin_for(0.05)
            end = time.monotonic()
            n = len(fused)
            rclpy_context.spin_for(2.5)
            row = diags.phase(FUSION, label, start, end, time.monotonic())
            assert row['detect_s'] <= 1.0 and row['worst'] >= 1, (label, row)
            assert row['recover_s'] <= 2.0, (label, row)
            assert len(fused) > n + 50  # the real samples kept flowing

        def sample(stamp_s, rate):
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(
                (stamp_s % 1) * 1e9)
            msg.header.frame_id = 'imu_link'
            msg.angular_velocity.x = rate
            msg.linear_acceleration.z = G
            return msg

        now = lambda: probe.get_clock().now().nanoseconds * 1e-9  # noqa: E731
        dds_phase('imu/data_raw stamped 2e9 s', lambda: sample(2e9, 0.0))
        dds_phase('imu/data_raw at 100 rad/s', lambda: sample(now(), 100.0))

        # Nothing invented: every raw sample is the still, level board's; every estimate too.
        gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                         for _, m in raw])
        accel = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                           m.linear_acceleration.z] for _, m in raw])
        driver_gyro = gyro[np.abs(gyro[:, 0]) < 99.0]  # the probe's own 100 rad/s sample
        assert np.abs(driver_gyro).max() < 0.1, np.abs(driver_gyro).max()
        assert np.all(np.abs(np.linalg.norm(accel, axis=1) - G) < 1.0)
        tilt = [max(abs(a) for a in quat_to_euler((m.orientation.x, m.orientation.y,
                                                   m.orientation.z, m.orientation.w))[:2])
                for _, m in fused]
        assert math.degrees(max(tilt)) < 2.0, math.degrees(max(tilt))
        assert all(_stamp(m) < 1e9 * 1.9 for _, m in fused)
        stamps = [_stamp(m) for _, m in fused]
        assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    finally:
        emu.stop()
