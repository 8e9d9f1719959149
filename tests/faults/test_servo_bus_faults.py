"""Fault matrix, servo bus: servo_bridge (installed executable) on an emulated bus over a pty.

The servos hold a stand pose the bridge is commanded to, so every true position is known:
whatever the fault (a reply byte lost or inserted, reply bits flipped, a servo silent, the
adapter unplugged), no published position may differ from it by more than the reading
tolerance, no goal other than the commanded one may reach a servo, the fault must be on
``/diagnostics`` at WARN or worse within 1 s, and OK must be back within 2 s of its end.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from myrmex_bringup.graph import NodeLaunch
from myrmex_hw.calibration import JOINT_NAMES, load_calibration
from myrmex_hw.emulator.faults import Fault
from myrmex_hw.emulator.process import EmulatorProcess
from myrmex_hw.emulator.servo_emulator import ServoEmulator
from myrmex_kinematics import load_model
from support.fault_matrix import DiagLog

pytestmark = pytest.mark.integration
IDS = list(range(1, 19))
NAME = 'servo_bridge: servo bus'
TOLERANCE = 0.05  # rad: reading_tolerance of servo_bridge

#: (label, faults, expected worst level, fault duration s); vanish ends by itself.
PHASES = [
    ('reply byte lost (servo 5)', [Fault('lose', servo=5)], 2, 1.0),
    ('reply byte inserted (servo 5)', [Fault('insert', servo=5)], 2, 1.0),
    ('reply bits flipped (30 %)', [Fault('corrupt', rate=0.3, where='reply')], 1, 1.0),
    ('request bits flipped (30 %)', [Fault('corrupt', rate=0.3, where='request')], 1, 1.0),
    ('servo 5 silent', [Fault('silent', servo=5)], 2, 1.0),
    ('adapter unplugged 1 s', [Fault('vanish', duration=1.0)], 2, 1.0),
]


@pytest.mark.parametrize('protocol', ['hmi', 'dynamixel'])
def test_servo_bus_fault_matrix(rclpy_context, launch_nodes, tmp_path, protocol):
    model = load_model()
    zero = dict(zip(model.joint_names, model.servo_zero.reshape(-1).tolist(), strict=True))
    cal = load_calibration(None, protocol, zero)
    stand = model.q_stand.reshape(-1)
    ticks = {j.servo_id: j.to_tick(q) for j, q in zip(cal, stand, strict=True)}
    truth = {j.name: j.to_rad(ticks[j.servo_id]) for j in cal}
    link = tmp_path / 'servo_bus'
    # The emulator gets a process of its own: in this one it would wait for the interpreter
    # lock whenever the test's executor holds it, and a busy machine would make its servos
    # miss replies that real ones send (the bridge rightly counts them, and OK comes late).
    emu = EmulatorProcess(ServoEmulator, protocol, IDS, link=str(link), seed=3)
    emu.call('hold', ticks)
    try:
        probe = rclpy_context.node('fault_probe')
        states: list[JointState] = []
        probe.create_subscription(JointState, 'joint_states', states.append,
                                  qos_profile_sensor_data)
        diags = DiagLog((NAME,))
        diags.subscribe(probe)
        pub = probe.create_publisher(JointState, 'joint_commands', 10)
        params = {'port': str(link), 'protocol': protocol, 'reconnect_period': 0.1,
                  'command_timeout': 2.0}
        # A read margin for two busy CPUs, where the emulator's process may wait 100-270 ms
        # for a CPU (measured at a load of 10): bytes later than the margin cost readings
        # (counted, a WARN if a few fall in one second) but must invent none. A cycle waits
        # the margin only when its read-back is short (HMI) or the last servo's packet is
        # missing (Dynamixel).
        params['read_margin'] = 0.2
        if protocol == 'dynamixel':
            params['cycle_rate'] = 50.0
        launch_nodes([NodeLaunch('myrmex_hw', 'servo_bridge', 'servo_bridge',
                                 ('servo_bridge.yaml',), params)], wait_topics=['joint_states'])

        def run(seconds, until=None):
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                pub.publish(JointState(name=list(JOINT_NAMES), position=[float(q) for q in stand]))
                rclpy_context.spin_for(0.05)
                if until is not None and until():
                    return True
            return until is None

        assert run(10.0, lambda: diags.level(NAME) == 0), diags.entries[-3:]
        run(1.0)
        rows = {}
        for label, faults, expected, duration in PHASES:
            start = time.monotonic()
            for fault in faults:
                emu.call('inject', fault)
            run(duration)
            if faults[0].kind != 'vanish':
                emu.call('clear_faults')
            end = time.monotonic()
            run(2.5)
            rows[label] = diags.phase(NAME, f'{protocol}: {label}', start, end,
                                      time.monotonic())
            row = rows[label]
            assert row['detect_s'] <= 1.0, (label, row)
            assert row['worst'] >= expected, (label, row)
            assert row['recover_s'] <= 2.0, (label, row, diags.since(NAME, end))

        # Nothing invented: every published position is the servo's, within the tolerance.
        errors = [abs(p - truth[n]) for m in states for n, p in zip(m.name, m.position,
                                                                     strict=True)]
        assert len(errors) > 1000
        assert max(errors) <= TOLERANCE, max(errors)
        # No goal but the commanded one ever reached a servo.
        assert {(i, t) for _, i, t in emu.call('applied')} <= set(ticks.items())
        assert np.isfinite(errors).all()
    finally:
        emu.stop()
