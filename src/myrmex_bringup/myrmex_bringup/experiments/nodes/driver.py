"""The experiment driver: publishes an experiment's references on sim time and records the run.

It plays the operator (``cmd_vel``, ``body_pose``) and, for the static experiments that run
without the gait planner, the planner's outputs (``gait/swing_targets``, ``gait/body_twist``).
As a diagnostic (``experiments --truth-attitude``) it republishes the simulator's true
attitude as ``diagnostic/truth_imu`` for a posture controller remapped to it.
It records, with their header stamps (sim time), ground truth, fused attitude, joint states,
joint commands, the controller's stability margin and the foot contacts.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from typing import Any

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.spec import Setpoint
from myrmex_control.posture_attitude import roll_pitch_to_quat
from myrmex_control.posture_io import put_joint_positions, stamp_s

_FOOT_INDEX = {f'leg{i}_foot': i - 1 for i in range(1, 7)}


class ExperimentDriver(Node):
    """Publishes ``schedule(t)`` every ``publish_period`` of sim time and records the topics.

    Args:
        schedule: sim time (s, since the first tick) -> :class:`Setpoint`.
        publish_period: period of the reference publications (s of sim time).
        kwargs: forwarded to ``Node`` (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, schedule: Callable[[float], Setpoint], publish_period: float = 0.025,
                 truth_imu: bool = False, **kwargs: Any) -> None:
        super().__init__('experiment_driver', **kwargs)
        self._schedule = schedule
        self.rec = Recording()
        self.t0: float | None = None
        self.now_s = 0.0
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_cmd_vel = self.create_publisher(Twist, 'cmd_vel', reliable)
        self._pub_pose = self.create_publisher(PoseStamped, 'body_pose', reliable)
        self._pub_swing = self.create_publisher(JointState, 'gait/swing_targets', reliable)
        self._pub_twist = self.create_publisher(TwistStamped, 'gait/body_twist', reliable)
        # Diagnostic: the true attitude as an Imu message, for a controller remapped to it.
        self._pub_truth_imu = (self.create_publisher(Imu, 'diagnostic/truth_imu', reliable)
                               if truth_imu else None)
        sensor = qos_profile_sensor_data
        self.create_subscription(Odometry, 'sim/ground_truth', self._on_gt, sensor)
        self.create_subscription(Imu, 'imu/data', self._on_imu, sensor)
        self.create_subscription(JointState, 'joint_states', self._on_js, sensor)
        self.create_subscription(JointState, 'sim/foot_contacts', self._on_contacts, sensor)
        self.create_subscription(JointState, 'joint_commands', self._on_cmd, reliable)
        self.create_subscription(Float64, 'posture/stability_margin', self._on_margin, reliable)
        self.create_timer(publish_period, self._on_timer)

    # -- time

    def elapsed(self) -> float:
        """Sim time (s) since the schedule started, 0 before it."""
        return 0.0 if self.t0 is None else self.now_s - self.t0

    def waiting_for(self, sp: Setpoint) -> list[str]:
        """What the graph still lacks before ``sp`` can take effect (empty: connected).

        Every topic ``sp`` publishes needs a subscriber, and the simulator's ground truth and
        the controller's joint commands must have arrived: without this the schedule's time
        would run while DDS discovery, which takes seconds on a loaded machine, still drops
        its first commands.
        """
        missing = [topic for topic, value, pub in (
            ('cmd_vel', sp.cmd_vel, self._pub_cmd_vel),
            ('body_pose', sp.body_pose, self._pub_pose),
            ('gait/swing_targets', sp.swing_targets, self._pub_swing),
            ('gait/body_twist', sp.body_twist, self._pub_twist),
        ) if value is not None and pub.get_subscription_count() == 0]
        missing += [name for name in ('gt', 'cmd') if self.rec.count(name) == 0]
        return missing

    def _on_timer(self) -> None:
        now = self.get_clock().now()
        self.now_s = now.nanoseconds * 1e-9
        if self.now_s <= 0.0:
            return
        if self.t0 is None:
            sp0 = self._schedule(0.0)
            if self.waiting_for(sp0):
                self._publish(sp0, now)  # the schedule's start holds until it can act
                return
            self.t0 = self.now_s
            self.rec.add('start', self.now_s, [self.now_s])
        sp = self._schedule(self.now_s - self.t0)
        self._publish(sp, now)

    def _publish(self, sp: Setpoint, now: Any) -> None:
        stamp = now.to_msg()
        if sp.cmd_vel is not None:
            msg = Twist()
            msg.linear.x, msg.linear.y, msg.angular.z = (float(v) for v in sp.cmd_vel)
            self._pub_cmd_vel.publish(msg)
        if sp.body_pose is not None:
            height, roll, pitch = sp.body_pose
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.header.frame_id = 'base_footprint'
            pose.pose.position.z = float(height)
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = roll_pitch_to_quat(roll, pitch)
            self._pub_pose.publish(pose)
            self.rec.add('ref', self.now_s, [height, roll, pitch])
        if sp.swing_targets is not None:
            js = JointState()
            js.header.stamp = stamp
            js.name = list(sp.swing_targets)
            js.position = [float(v) for v in sp.swing_targets.values()]
            self._pub_swing.publish(js)
        if sp.body_twist is not None:
            tw = TwistStamped()
            tw.header.stamp = stamp
            tw.header.frame_id = 'base_link'
            l, a = tw.twist.linear, tw.twist.angular
            l.x, l.y, l.z, a.x, a.y, a.z = (float(v) for v in sp.body_twist)
            self._pub_twist.publish(tw)
            self.rec.add('twist_ref', self.now_s, list(sp.body_twist))

    # -- recording

    def _on_gt(self, msg: Odometry) -> None:
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        self.rec.add('gt', stamp_s(msg.header), [p.x, p.y, p.z, o.x, o.y, o.z, o.w])
        if self._pub_truth_imu is not None:
            imu = Imu()
            imu.header.stamp = msg.header.stamp
            imu.header.frame_id = 'imu_link'
            imu.orientation = o
            imu.angular_velocity = msg.twist.twist.angular  # base_link axes, as imu_link's
            self._pub_truth_imu.publish(imu)

    def _on_imu(self, msg: Imu) -> None:
        o = msg.orientation
        self.rec.add('imu', stamp_s(msg.header), [o.x, o.y, o.z, o.w])

    def _on_js(self, msg: JointState) -> None:
        self._add_joints('js', msg)

    def _on_cmd(self, msg: JointState) -> None:
        self._add_joints('cmd', msg)

    def _add_joints(self, series: str, msg: JointState) -> None:
        row = np.full(18, math.nan)
        put_joint_positions(msg, row)
        self.rec.add(series, stamp_s(msg.header), row)

    def _on_margin(self, msg: Float64) -> None:
        self.rec.add('margin', self.now_s, [msg.data])

    def _on_contacts(self, msg: JointState) -> None:
        row = np.zeros(6)
        for name, force in zip(msg.name, msg.effort, strict=False):
            k = _FOOT_INDEX.get(name)
            if k is not None:
                row[k] = force
        self.rec.add('contacts', stamp_s(msg.header), row)
