"""servo_bridge and imu_driver end to end: real processes over DDS, emulators on real ptys.

The emulators run in the test process (so faults can be injected and the servo side
inspected); the nodes are the installed executables, started by ``launch_nodes``.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState, MagneticField

from myrmex_bringup.graph import NodeLaunch
from myrmex_hw.calibration import JOINT_NAMES, load_calibration
from myrmex_hw.emulator.faults import Fault
from myrmex_hw.emulator.imu_emulator import ImuEmulator
from myrmex_hw.emulator.servo_emulator import ServoEmulator
from myrmex_kinematics import load_model

pytestmark = pytest.mark.integration
IDS = list(range(1, 19))


def calibration(protocol):
    model = load_model()
    zero = dict(zip(model.joint_names, model.servo_zero.reshape(-1).tolist(), strict=True))
    return load_calibration(None, protocol, zero), model


class Probe:
    """Test-side node: publishes joint_commands, collects joint_states and diagnostics."""

    def __init__(self, harness):
        self.node = harness.node('probe')
        self.states: list[JointState] = []
        self.diags: list[DiagnosticArray] = []
        self.node.create_subscription(JointState, 'joint_states', self.states.append,
                                      qos_profile_sensor_data)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, 10)
        self.pub = self.node.create_publisher(JointState, 'joint_commands', 10)

    def command(self, names, positions):
        self.pub.publish(JointState(name=list(names), position=[float(p) for p in positions]))

    def diag_value(self, key):
        for msg in reversed(self.diags):
            for status in msg.status:
                if status.name.startswith('servo_bridge'):
                    for kv in status.values:
                        if kv.key == key:
                            return kv.value
        return None


def spin_commanding(harness, probe, q, seconds, predicate=None):
    """Publish ``q`` at 20 Hz while spinning; stop early when ``predicate()``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        probe.command(JOINT_NAMES, q)
        harness.spin_for(0.05)
        if predicate is not None and predicate():
            return True
    return predicate() if predicate else True


def last_positions(probe):
    if not probe.states:
        return None
    msg = probe.states[-1]
    return dict(zip(msg.name, msg.position, strict=True))


@pytest.mark.parametrize('protocol', ['hmi', 'dynamixel'])
def test_servo_bridge_end_to_end_with_faults(rclpy_context, launch_nodes, tmp_path, protocol):
    cal, model = calibration(protocol)
    link = tmp_path / 'servo_bus'
    stand = model.q_stand.reshape(-1)
    start_ticks = {j.servo_id: j.to_tick(q) for j, q in zip(cal, stand, strict=True)}
    emu = ServoEmulator(protocol, IDS, link=str(link), initial=None)
    for i, servo in emu.servos.items():
        servo.pos = servo.goal = start_ticks[i]
    emu.start()
    try:
        probe = Probe(rclpy_context)
        params = {'port': str(link), 'protocol': protocol, 'command_timeout': 0.4,
                  'reconnect_period': 0.1}
        if protocol == 'dynamixel':
            params['cycle_rate'] = 100.0
            params['read_margin'] = 0.02  # the test process shares two busy CPUs
        launch_nodes([NodeLaunch('myrmex_hw', 'servo_bridge', 'servo_bridge',
                                 ('servo_bridge.yaml',), params)],
                     wait_topics=['joint_states'])
        # 1. Command in -> bytes on the wire -> emulated servos move -> joint state out.
        target = stand + 0.15
        allowed = {j.to_tick(q) for j, q in zip(cal, target, strict=True)}
        allowed |= set(start_ticks.values())

        def arrived():
            pos = last_positions(probe)
            return pos is not None and len(pos) == 18 and all(
                abs(pos[n] - q) < 0.01 for n, q in zip(JOINT_NAMES, target, strict=True))

        assert spin_commanding(rclpy_context, probe, target, 10.0, arrived)
        assert emu.frames > 0 and set(i for _, i, _ in emu.applied) == set(IDS)

        # 2. Invalid commands are rejected and never reach the bus.
        for names, positions in [
            (JOINT_NAMES, [math.nan] + list(target[1:])),
            (JOINT_NAMES, [math.inf] + list(target[1:])),
            (['leg9_thigh'], [0.0]),
            (JOINT_NAMES, list(target[:-1]) + [target[-1] + 2.0]),
        ]:
            probe.command(names, positions)
            rclpy_context.spin_for(0.2)

        # 3. A servo stops answering: its joint disappears from joint_states, is counted.
        emu.inject(Fault('silent', servo=5))
        spin_commanding(rclpy_context, probe, target, 1.5)
        recent = probe.states[-3:]
        assert all('leg2_femur' not in m.name for m in recent), [m.name for m in recent]
        assert any(len(m.name) == 17 for m in recent), [m.name for m in recent]
        emu.clear_faults()

        # 4. Corrupt and dropped replies, then the port vanishes and comes back.
        emu.inject(Fault('corrupt', rate=0.2, where='request'))
        emu.inject(Fault('drop', rate=0.2))
        spin_commanding(rclpy_context, probe, target, 1.0)
        emu.clear_faults()
        emu.inject(Fault('vanish', duration=1.0))
        spin_commanding(rclpy_context, probe, target, 1.5)
        n = len(probe.states)
        assert spin_commanding(rclpy_context, probe, target, 8.0,
                               lambda: len(probe.states) > n + 3 and arrived())

        # 5. Watchdog: commands stop, the bridge holds; nothing new reaches the servos.
        rclpy_context.spin_for(1.0)
        applied_before = len(emu.applied)
        rclpy_context.spin_for(1.0)
        assert {t for _, _, t in emu.applied[applied_before:]} <= allowed
        assert rclpy_context.spin_until(lambda: probe.diag_value('watchdog') == 'fired', 5.0)

        # Never a wrong command on the bus, never a wrong position published.
        wrong = [(i, t) for _, i, t in emu.applied if t not in allowed]
        assert wrong == []
        truth = {j.name: j.to_rad(emu.servos[j.servo_id].pos) for j in cal}
        pos = last_positions(probe)
        assert all(abs(pos[name] - truth[name]) < 0.01 for name in pos)
        assert int(probe.diag_value('commands_rejected')) >= 4
        assert int(probe.diag_value('timeouts_total')) > 0
        assert int(probe.diag_value('reconnects')) >= 1
    finally:
        emu.stop()


def test_imu_driver_end_to_end_with_faults(rclpy_context, launch_nodes, tmp_path):
    link = tmp_path / 'imu_board'
    roll, pitch = math.radians(10), math.radians(-5)
    emu = ImuEmulator(str(link), roll=roll, pitch=pitch).start()
    try:
        node = rclpy_context.node('imu_probe')
        imu: list[Imu] = []
        mag: list[MagneticField] = []
        diags: list[DiagnosticArray] = []
        node.create_subscription(Imu, 'imu/data_raw', imu.append, qos_profile_sensor_data)
        node.create_subscription(MagneticField, 'imu/mag', mag.append, qos_profile_sensor_data)
        node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
        launch_nodes([NodeLaunch('myrmex_hw', 'imu_driver', 'imu_driver', ('imu_driver.yaml',),
                                 {'port': str(link), 'reconnect_period': 0.1})],
                     wait_topics=['imu/data_raw'])
        assert rclpy_context.spin_until(lambda: len(imu) >= 100, 10.0)
        acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                         m.linear_acceleration.z] for m in imu[-100:]]).mean(axis=0)
        g = 9.80665
        assert acc == pytest.approx(g * np.array([-math.sin(pitch), math.sin(roll) * math.cos(
            pitch), math.cos(roll) * math.cos(pitch)]), abs=0.05)
        assert imu[-1].orientation_covariance[0] == -1.0
        assert imu[-1].header.frame_id == 'imu_link'
        # Stamped from the board's clock: the 100 Hz spacing, whatever the arrival bursts.
        stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
                           for m in imu[-60:]])
        assert np.median(np.diff(stamps)) == pytest.approx(0.010, abs=2e-4)
        assert np.all(np.diff(stamps) > 0)
        assert mag and 20 < len(mag) / len(imu) * 100 < 80  # new mag every second frame
        assert np.linalg.norm([mag[-1].magnetic_field.y, mag[-1].magnetic_field.z]) < 1e-4
        # Corrupt frames, then the port vanishes and comes back.
        emu.inject(Fault('corrupt', rate=0.3))
        n = len(imu)
        rclpy_context.spin_for(1.0)
        emu.clear_faults()
        assert 40 < len(imu) - n < 90
        emu.inject(Fault('vanish', duration=0.5))
        rclpy_context.spin_for(1.0)
        n = len(imu)
        assert rclpy_context.spin_until(lambda: len(imu) > n + 50, 10.0)
        for m in imu:
            assert abs(m.linear_acceleration.z - g * math.cos(roll) * math.cos(pitch)) < 0.5

        def value(key):
            for msg in reversed(diags):
                for st in msg.status:
                    for kv in st.values:
                        if kv.key == key:
                            return int(kv.value)
            return -1

        assert rclpy_context.spin_until(lambda: value('reconnects') >= 1, 5.0)
        assert value('crc_errors') > 0
    finally:
        emu.stop()
