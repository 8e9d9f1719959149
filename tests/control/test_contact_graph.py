"""``gait/foot_contacts`` while the whole graph walks in the simulator, against its contacts.

Real parts only: ``sim`` (pybullet, lockstep, paced at real time), ``imu_fusion``,
``gait_planner`` and ``posture_controller`` as processes over DDS. The probe commands
0.06 m/s and matches each ``gait/foot_contacts`` message with the ``sim/foot_contacts``
sample of the same stamp (the planner ticks on ``joint_states`` samples): the estimated state
against the simulator's normal force, where the foot is clearly loaded (> 2 N) or clearly
in the air (< 0.05 N). With ``contact_source: tracking`` the efforts are ignored: the
estimate comes from ``joint_commands`` and the measured positions alone.
"""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest

from myrmex_bringup.graph import build_graph

pytestmark = [pytest.mark.integration, pytest.mark.slow]
LOG = logging.getLogger(__name__)
SIM = {'lockstep': True, 'real_time': True, 'real_time_factor': 1.0}


def _stamp(header) -> int:
    return round((header.stamp.sec + 1e-9 * header.stamp.nanosec) * 1000)


@pytest.mark.parametrize(('source', 'agreement'), [('effort', 0.97), ('tracking', 0.65)])
def test_foot_contacts_follow_the_simulated_contacts_while_walking(launch_nodes, rclpy_context,
                                                                   source, agreement):
    from geometry_msgs.msg import Twist
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    overrides = {'sim': SIM, 'gait_planner': {'tick_source': 'joint_states',
                                              'contact_source': source}}
    graph = launch_nodes(build_graph('sim', overrides=overrides),
                         wait_topics=['gait/foot_contacts', 'sim/foot_contacts',
                                      'joint_commands'], timeout=90.0)
    probe = rclpy_context.node('contacts_probe')
    deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
    truth: dict[int, list[float]] = {}
    est: list[tuple[int, list[float], list[float]]] = []
    probe.create_subscription(JointState, 'sim/foot_contacts',
                              lambda m: truth.__setitem__(_stamp(m.header), list(m.effort)),
                              deep)
    probe.create_subscription(JointState, 'gait/foot_contacts', lambda m: est.append(
        (_stamp(m.header), list(m.position), list(m.effort))), deep)
    pub = probe.create_publisher(Twist, 'cmd_vel', 10)
    assert rclpy_context.spin_until(lambda: len(est) > 50, timeout=60.0), graph.log[-3000:]
    t_start = est[-1][0]
    cmd = Twist()
    cmd.linear.x = 0.06
    deadline = time.monotonic() + 120.0
    while est[-1][0] < t_start + 8000 and time.monotonic() < deadline:
        pub.publish(cmd)
        rclpy_context.spin_for(0.1)
    graph.check()

    pairs = [(np.array(state), np.array(truth[t])) for t, state, _ in est
             if t > t_start + 1000 and t in truth]
    assert len(pairs) > 200, len(pairs)
    state = np.array([p[0] for p in pairs])
    force = np.array([p[1] for p in pairs])
    loaded, air = force > 2.0, force < 0.05
    assert loaded.any() and air.any()
    assert np.all(state >= 0)  # known once walking, from either source
    on = state >= 1
    agree = float(np.mean(np.concatenate([on[loaded], ~on[air]])))
    summary = (f'{source}: estimated state agrees with the simulated contact on {agree:.3f} '
               f'of {int(loaded.sum() + air.sum())} foot samples')
    LOG.info(summary)
    assert agree >= agreement, summary
