"""``gait_planner``: rclpy adapter over :class:`myrmex_control.gait.GaitPlanner`.

Subscribes ``cmd_vel`` (geometry_msgs/Twist, reliable depth 10), ``joint_states``
(sensor_msgs/JointState, sensor-data QoS, history 100; ``effort``, when every joint has
one, gives the feet's loads) and ``joint_commands`` (sensor_msgs/JointState, reliable depth
10, all 18 joints: the servos' reference for the contact estimator's ``tracking`` source).

Every tick (``rate`` Hz on the node clock, sim time under ``use_sim_time``; with
``tick_source: joint_states``, on the first ``joint_states`` sample at least ``1 / rate``
after the last tick, at that sample's stamp, so that a simulator in lockstep whose sim time
advances in bursts gets every tick) it publishes, stamped with the tick time:

* ``gait/swing_targets`` (sensor_msgs/JointState): the joints of the legs in swing only,
  position rad and velocity rad/s; empty when all six legs stand;
* ``gait/body_twist`` (geometry_msgs/TwistStamped in ``base_link``);
* ``gait/foot_contacts`` (sensor_msgs/JointState): names ``leg1_foot`` .. ``leg6_foot``,
  ``position`` the contact state code of :class:`myrmex_control.contact.FootContact` (-1
  unknown, 0 air, 1 contact, 2 slip), ``effort`` the estimated vertical ground reaction, N
  (NaN where unknown).

``/diagnostics`` every ``diagnostics_period``. What the posture controller does with the
first two is in :mod:`myrmex_control.gait`.

The clock is read once per tick; ``cmd_vel`` carries no stamp, so its receive time on the
node clock is its age. Non-finite commands are refused (the previous command then ages out).
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from geometry_msgs.msg import Twist, TwistStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import JointState

from myrmex_control.contact import FootContact
from myrmex_control.errors import GaitError
from myrmex_control.gait import GaitPlanner, ServoCommand, VelocityCommand
from myrmex_control.gait_params import TABLE, config_from_params
from myrmex_ros_util.diagnostics import DiagnosticsReporter, Status
from myrmex_ros_util.health import OK, WARN, WindowedRate
from myrmex_ros_util.params import ParameterConfigError
from myrmex_ros_util.spinning import run_node
from myrmex_ros_util.stamps import StampGate

#: History depth of the joint_states subscription (samples).
JOINT_STATES_DEPTH = 100

_JOINT_INDEX = {f'leg{i + 1}_{j}': (i, k) for i in range(6)
                for k, j in enumerate(('thigh', 'femur', 'tibia'))}


class GaitPlannerNode(Node):
    """The gait and leg-trajectory planner node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('gait_planner', **kwargs)
        self._params = TABLE.declare(self, on_change=self._on_params)
        from myrmex_kinematics import load_model

        self._planner = GaitPlanner(load_model(), config_from_params(self._params.values))
        self._cmd: VelocityCommand | None = None
        self._q = np.full((6, 3), math.nan)
        self._effort = np.full((6, 3), math.nan)
        self._q_rx_ns: int | None = None
        self._command: ServoCommand | None = None
        self._command_rx_ns: int | None = None
        self._commands_refused = 0
        self._rejected = 0
        self._refused = WindowedRate(1.0)
        self._last_refusal = ''
        self._js_gate = StampGate()
        self._ticks = 0

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_swing = self.create_publisher(JointState, 'gait/swing_targets', reliable)
        self._pub_twist = self.create_publisher(TwistStamped, 'gait/body_twist', reliable)
        self._pub_contacts = self.create_publisher(JointState, 'gait/foot_contacts', reliable)
        self.create_subscription(JointState, 'joint_commands', self._on_joint_commands,
                                 reliable)
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, reliable)
        # A deep queue: in lockstep the samples come in bursts, and each may start a tick.
        js_qos = QoSProfile(depth=JOINT_STATES_DEPTH,
                            reliability=qos_profile_sensor_data.reliability,
                            durability=qos_profile_sensor_data.durability,
                            history=qos_profile_sensor_data.history)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, js_qos)
        self._period_ns = round(1e9 / float(self._params['rate']))
        self._last_tick_ns: int | None = None
        self._on_samples = self._params['tick_source'] == 'joint_states'
        if not self._on_samples:
            self.create_timer(1.0 / float(self._params['rate']), self._on_timer)
        self._diagnostics = DiagnosticsReporter(self, 'gait_planner', 'myrmex', self._status,
                                                float(self._params['diagnostics_period']))
        self.get_logger().info(
            f'gait planner: {self._params["gait"]}, cycle {self._params["cycle_time"]} s, '
            f'top speed {self._params["max_speed"]} m/s, {self._params["rate"]} Hz')

    def _on_params(self, values: Any) -> None:
        self._planner.configure(config_from_params(values))

    def _on_cmd(self, msg: Twist) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        try:
            self._cmd = VelocityCommand(now, float(msg.linear.x), float(msg.linear.y),
                                        float(msg.angular.z))
        except GaitError as exc:
            self._refuse(f'cmd_vel: {exc}')

    def _refuse(self, reason: str) -> None:
        self._rejected += 1
        self._last_refusal = reason
        self._refused.add(time.monotonic(), bad=1)
        self.get_logger().warning(f'{reason}: refused', throttle_duration_sec=2.0)

    def _on_joint_states(self, msg: JointState) -> None:
        # The time rule at the door, and no non-finite angle into the planner.
        stamp_s = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        reason = self._js_gate.check(stamp_s, self.get_clock().now().nanoseconds * 1e-9)
        if not reason and not all(math.isfinite(p) for p in msg.position):
            reason = 'a position is not finite'
        if reason:
            self._refuse(f'joint_states: {reason}')
            return
        efforts = msg.effort if len(msg.effort) == len(msg.name) else ()
        for k, (name, pos) in enumerate(zip(msg.name, msg.position, strict=False)):
            index = _JOINT_INDEX.get(name)
            if index is not None:
                self._q[index] = pos
                self._effort[index] = efforts[k] if efforts else math.nan
        self._q_rx_ns = self.get_clock().now().nanoseconds
        if self._on_samples:
            stamp = Time.from_msg(msg.header.stamp, clock_type=self.get_clock().clock_type)
            last = self._last_tick_ns
            if last is None or stamp.nanoseconds < last or \
                    stamp.nanoseconds - last >= self._period_ns:
                self._tick(stamp)

    def _on_joint_commands(self, msg: JointState) -> None:
        q = np.full((6, 3), math.nan)
        speed = np.zeros((6, 3))
        velocities = msg.velocity if len(msg.velocity) == len(msg.name) else ()
        for k, (name, pos) in enumerate(zip(msg.name, msg.position, strict=False)):
            index = _JOINT_INDEX.get(name)
            if index is not None:
                q[index] = pos
                speed[index] = abs(velocities[k]) if velocities else 0.0
        if not np.all(np.isfinite(q)) or not np.all(np.isfinite(speed)):
            self._commands_refused += 1
            self.get_logger().warning('joint_commands without all 18 finite joint positions: '
                                      'not a reference for contact tracking',
                                      throttle_duration_sec=2.0)
            return
        stamp = Time.from_msg(msg.header.stamp, clock_type=self.get_clock().clock_type)
        self._command = ServoCommand(stamp.nanoseconds * 1e-9, q, speed)
        self._command_rx_ns = self.get_clock().now().nanoseconds

    def _on_timer(self) -> None:
        self._tick(self.get_clock().now())

    def _tick(self, now: Time) -> None:
        self._last_tick_ns = now.nanoseconds
        t = now.nanoseconds * 1e-9
        q = effort = None
        timeout_ns = float(self._params['joint_states_timeout']) * 1e9
        if self._q_rx_ns is not None and now.nanoseconds - self._q_rx_ns <= timeout_ns:
            q, effort = self._q.copy(), self._effort.copy()
        command = None
        cmd_timeout_ns = float(self._params['joint_commands_timeout']) * 1e9
        if self._command_rx_ns is not None and \
                now.nanoseconds - self._command_rx_ns <= cmd_timeout_ns:
            command = self._command
        swing, twist = self._planner.step(t, self._cmd, q, effort, command)
        self._ticks += 1
        stamp = now.to_msg()
        targets = JointState()
        targets.header.stamp = stamp
        targets.name = swing.joint_names()
        targets.position = swing.positions()
        targets.velocity = swing.velocities()
        self._pub_swing.publish(targets)
        out = TwistStamped()
        out.header.stamp = stamp
        out.header.frame_id = 'base_link'
        out.twist.linear.x, out.twist.linear.y = float(twist.linear[0]), float(twist.linear[1])
        out.twist.angular.z = float(twist.angular[2])
        self._pub_twist.publish(out)
        estimate = self._planner.contacts
        contacts = JointState()
        contacts.header.stamp = stamp
        contacts.name = [f'leg{i + 1}_foot' for i in range(6)]
        contacts.position = [float(c) for c in estimate.state]
        contacts.effort = [float(f) for f in estimate.force]
        self._pub_contacts.publish(contacts)
        for message in self._planner.status.messages:
            self.get_logger().warning(message, throttle_duration_sec=2.0)

    def _status(self, now_ns: int) -> Status:
        st = self._planner.status
        level, message = OK, st.mode.value
        estimate = self._planner.contacts
        refused = self._refused.counts(time.monotonic())[1]
        texts = list(st.messages)
        if st.no_ground:
            texts.append(f'no ground under {", ".join(f"leg{i + 1}" for i in st.no_ground)}')
        if refused:
            texts.append(f'{refused} inputs refused in 1 s; last: {self._last_refusal}')
        if texts:
            level, message = WARN, '; '.join(texts)
        values = {
            'mode': st.mode.value,
            'gait': self._planner.active_config.gait,
            'phase': f'{st.phase:.3f}',
            'swing_legs': ''.join(str(i + 1) for i in range(6) if st.swing[i]),
            'command_limited': str(st.limited).lower(),
            'command_stale': str(st.stale_command).lower(),
            'inputs_refused': str(self._rejected),
            'joint_states': 'none' if self._q_rx_ns is None else 'ok',
            'ticks': str(self._ticks),
            'liftoff_waits': str(self._planner.liftoff_waits),
            'liftoff_wait_timeouts': str(self._planner.liftoff_timeouts),
            'swing_mode': self._planner.active_config.swing_mode,
            'swings_now': st.swing_mode,
            'contact_source': self._planner.active_config.contact.source,
            'foot_contacts': ' '.join(FootContact(int(c)).name.lower() for c in estimate.state),
            'contact_sources': ' '.join(s or '-' for s in estimate.source),
            'no_ground_legs': ''.join(str(i + 1) for i in st.no_ground),
            'no_ground_events': str(self._planner.no_ground_events),
            'joint_commands': 'none' if self._command_rx_ns is None else 'ok',
            'joint_commands_refused': str(self._commands_refused),
        }
        return level, message, values


def main(args: list[str] | None = None) -> int:
    """Run the gait planner until shutdown; returns 1 on a configuration error."""
    return run_node('gait_planner', GaitPlannerNode, (ParameterConfigError, GaitError), args)


if __name__ == '__main__':
    sys.exit(main())
