"""Fault matrix, time: ``/clock`` stops; every node that runs on it says so, then recovers.

imu_fusion, gait_planner and posture_controller run under ``use_sim_time`` on a ``/clock``
the probe publishes at 100 Hz. When it stops (the simulator died), each node's diagnostics,
checked on wall time, must turn ERROR naming the stopped clock within 1 s, and drop that
within 2 s once the clock runs again.
"""

from __future__ import annotations

import time

import pytest
from rosgraph_msgs.msg import Clock

from myrmex_bringup.graph import NodeLaunch
from support.fault_matrix import MATRIX, DiagLog

pytestmark = pytest.mark.integration
NODES = ('imu_fusion', 'gait_planner', 'posture_controller')


def test_a_stopped_clock_is_reported_by_every_node_on_it(rclpy_context, launch_nodes):
    probe = rclpy_context.node('clock_probe')
    pub = probe.create_publisher(Clock, '/clock', 10)
    sim = {'ns': 1_000_000_000, 'running': True}

    def tick():
        if sim['running']:
            sim['ns'] += 10_000_000
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(sim['ns'], 1_000_000_000)
            pub.publish(msg)

    probe.create_timer(0.01, tick)
    diags = DiagLog(NODES)
    diags.subscribe(probe)
    launch_nodes([NodeLaunch('myrmex_control', n, n, (f'{n}.yaml',), {'use_sim_time': True})
                  for n in NODES], wait_topics=['gait/body_twist'])
    rclpy_context.spin_for(2.0)
    stop = time.monotonic()
    sim['running'] = False
    rclpy_context.spin_for(1.5)
    resume = time.monotonic()
    sim['running'] = True
    rclpy_context.spin_for(2.5)
    for name in NODES:
        after_stop = [(t, lv, m) for t, n, lv, m in diags.entries if n == name and t >= stop]
        detect = next(t for t, lv, m in after_stop if lv == 2 and 'clock stopped' in m) - stop
        back = next(t for t, lv, m in after_stop if t > resume and 'clock stopped' not in m)
        MATRIX.append(f'{"/clock stopped 1.5 s":<34} {name:<26} ERROR detected {detect:.2f} s, '
                      f'cleared {back - resume:.2f} s after it ran again')
        assert detect <= 1.0, (name, diags.since(name, stop))
        assert back - resume <= 2.0, (name, diags.since(name, stop))
