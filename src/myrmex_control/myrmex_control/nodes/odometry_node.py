"""``leg_odometry``: rclpy adapter over :class:`myrmex_control.leg_odometry.LegOdometry`.

One odometry step per ``joint_states`` message (sensor-data QoS, history 100), at that
message's stamp, with the inputs of that stamp: the feet from ``fk`` of the joints; the
attitude from the ``imu/data`` sample nearest the stamp (sensor-data QoS, history 200;
none within ``imu_max_age``: the step is refused); the planted feet = the legs not in the
``gait/swing_targets`` set (reliable) in force at the stamp, less, when
``gait/foot_contacts`` (sensor_msgs/JointState, names ``leg<i>_foot``, position the
:class:`myrmex_control.contact.FootContact` code, effort the normal force N) has a sample
at most ``contact_max_age`` older than the stamp, the feet it has not in contact (air,
slip, unknown) or loaded by less than ``min_contact_force``; its forces weight the feet.
In the simulator's lockstep bursts the planner's sets and the fused IMU often arrive after
the joint sample they belong to, so a sample waits (up to ``input_wait`` of sample time)
until each of the three streams has a message stamped at or after it: taking the latest
swing set instead doubled the drift on terrain A, and refusing samples without an IMU
sample yet lost 163 of 980 steps in a flat run. Publishes ``odom`` (nav_msgs/Odometry,
frame ``odom_frame``, child ``base_frame``, twist in ``base_frame``, covariances as in
:mod:`myrmex_control.leg_odometry`) and the same pose on ``tf`` (tf2_msgs/TFMessage), and
``/diagnostics`` every ``diagnostics_period``.
"""

from __future__ import annotations

from collections import deque
import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from myrmex_control.contact import FootContact
from myrmex_control.leg_odometry import LegOdometry, OdometryConfig, OdometryStep
from myrmex_control.posture_io import put_joint_positions, stamp_s, swing_mask
import myrmex_kinematics as mk
from myrmex_kinematics.quaternion import quat_from_matrix, quat_to_matrix
from myrmex_ros_util.diagnostics import diagnostic_array, input_status
from myrmex_ros_util.health import OK, WARN
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'LegOdometryNode', 'main']

PARAMS = ParamTable([
    ParamSpec('odom_frame', 'odom', 'frame id of the odometry frame', read_only=True),
    ParamSpec('base_frame', 'base_link', 'frame id of the body', read_only=True),
    ParamSpec('publish_tf', True, 'also publish odom_frame -> base_frame on tf',
              read_only=True),
    ParamSpec('heading', 'gyro', 'heading source: gyro (integrated IMU yaw rate) or imu (the '
              'IMU yaw, for a calibrated magnetometer)', choices=('gyro', 'imu'),
              read_only=True),
    ParamSpec('bias_time', 0.5, 's: time constant of the yaw-rate bias learnt while the robot '
              'stands on six feet', range=(0.01, 100.0)),
    ParamSpec('heading_drift_per_metre', 0.035, 'stated yaw standard deviation gained per '
              'metre walked with heading: gyro, rad (0.035 rad = 2 deg)', range=(0.0, 1.0)),
    ParamSpec('slip_speed', 0.2, 'm/s: a planted foot whose velocity differs from the '
              'force-weighted median of the planted feet by more is left out of that step',
              range=(1e-4, 10.0)),
    ParamSpec('touchdown_samples', 3, 'planted samples in a row (both ends of a step '
              "included) before a foot's step counts", range=(2, 100)),
    ParamSpec('min_feet', 2, 'fewest planted feet for a step; with fewer the position is held',
              range=(1, 6)),
    ParamSpec('rigid_speed', 0.05, 'm/s: six counting feet within this of one rigid motion in '
              "base_link stand; the yaw-rate bias is learnt against that motion's yaw rate",
              range=(1e-4, 10.0)),
    ParamSpec('min_contact_force', 0.0, 'N: a stance foot in contact whose gait/foot_contacts '
              'force is lower is not planted (0: no threshold)', range=(0.0, 100.0)),
    ParamSpec('contact_max_age', 0.05, 's: the gait/foot_contacts sample used must be at most '
              'this older than the joint sample stamp', range=(0.0, 10.0)),
    ParamSpec('input_wait', 0.5, "s of sample time a joint sample waits for the planner's "
              'swing set, the contacts and imu/data of its stamp before the latest are used',
              range=(0.0, 10.0)),
    ParamSpec('imu_max_age', 0.05, 's: the imu/data sample used must be this close to the '
              'joint sample stamp', range=(0.001, 10.0)),
    ParamSpec('drift_per_metre', 0.03, 'stated position standard deviation gained per metre '
              'walked', range=(0.0, 1.0)),
    ParamSpec('position_stddev', 0.001, 'stated position standard deviation at start, m',
              range=(0.0, 10.0)),
    ParamSpec('velocity_stddev', 0.01, 'stated linear velocity standard deviation, m/s',
              range=(0.0, 10.0)),
    ParamSpec('input_timeout', 0.5, 's of the node clock before joint_states count as stale',
              range=(0.01, 60.0)),
    ParamSpec('diagnostics_period', 1.0, 'seconds between /diagnostics messages',
              range=(0.1, 60.0), read_only=True),
])

JOINT_STATES_DEPTH = 100
IMU_DEPTH = 200
IMU_BUFFER = 50  # imu/data samples kept to find the one nearest a joint sample (0.5 s)
SWING_BUFFER = 50  # gait/swing_targets sets kept to find the one in force at a sample (1 s)
CONTACTS_BUFFER = 50  # gait/foot_contacts samples kept likewise (1 s at 50 Hz)


def config_from(values: Any) -> OdometryConfig:
    return OdometryConfig(heading=str(values['heading']), bias_time=float(values['bias_time']),
                          heading_drift_per_metre=float(values['heading_drift_per_metre']),
                          slip_speed=float(values['slip_speed']),
                          touchdown_samples=int(values['touchdown_samples']),
                          min_feet=int(values['min_feet']),
                          rigid_speed=float(values['rigid_speed']),
                          drift_per_metre=float(values['drift_per_metre']),
                          position_stddev=float(values['position_stddev']),
                          velocity_stddev=float(values['velocity_stddev']))


class LegOdometryNode(Node):
    """``joint_states`` + ``imu/data`` + stance/contacts -> ``odom`` and ``tf``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('leg_odometry', **kwargs)
        self.params = PARAMS.declare(self, on_change=self.on_params)
        self.model = mk.load_model()
        self.odometry = LegOdometry(config_from(self.params.values))
        self.q = np.full(18, math.nan)
        self.imu: deque[tuple[float, np.ndarray, np.ndarray, list[float]]] = deque(
            maxlen=IMU_BUFFER)
        self.swings: deque[tuple[float, np.ndarray]] = deque(maxlen=SWING_BUFFER)
        self.pending: deque[tuple[Header, np.ndarray]] = deque(maxlen=JOINT_STATES_DEPTH)
        self.contacts: deque[tuple[float, np.ndarray, np.ndarray]] = deque(
            maxlen=CONTACTS_BUFFER)
        self.counts = {'steps': 0, 'refused': 0, 'slipped_feet': 0, 'no_support': 0,
                       'inputs_late': 0}
        self.last_refusal = ''
        self.last_rx_ns: int | None = None
        self.last: OdometryStep | None = None
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_odom = self.create_publisher(Odometry, 'odom', reliable)
        self.pub_tf = (self.create_publisher(TFMessage, 'tf', QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE))
            if self.params['publish_tf'] else None)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)

        def sensor(depth: int) -> QoSProfile:
            return QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                              durability=qos_profile_sensor_data.durability)

        self.create_subscription(Imu, 'imu/data', self.on_imu, sensor(IMU_DEPTH))
        self.create_subscription(JointState, 'gait/swing_targets', self.on_swing, reliable)
        self.create_subscription(JointState, 'gait/foot_contacts', self.on_contacts, reliable)
        self.create_subscription(JointState, 'joint_states', self.on_joint_states,
                                 sensor(JOINT_STATES_DEPTH))
        self.create_timer(float(self.params['diagnostics_period']), self.on_diagnostics)

    def on_params(self, values: Any) -> None:
        self.odometry.config = config_from(values)

    def refuse(self, reason: str) -> None:
        self.counts['refused'] += 1
        self.last_refusal = reason
        self.get_logger().warning(f'odometry step refused: {reason}', throttle_duration_sec=2.0)

    def on_imu(self, msg: Imu) -> None:
        o = msg.orientation
        q = np.array([o.x, o.y, o.z, o.w], dtype=float)
        norm = float(np.linalg.norm(q))
        if not math.isfinite(norm) or norm < 0.5:
            self.refuse('imu/data orientation is not a unit quaternion')
            return
        w = msg.angular_velocity
        omega = np.array([w.x, w.y, w.z], dtype=float)
        if not np.all(np.isfinite(omega)):
            self.refuse('imu/data angular velocity is not finite')
            return
        self.imu.append((stamp_s(msg.header), quat_to_matrix(q / norm), omega,
                         list(msg.orientation_covariance)))
        self.process()

    def on_swing(self, msg: JointState) -> None:
        self.swings.append((stamp_s(msg.header), swing_mask(msg.name)))
        self.process()

    def swing_at(self, t: float) -> np.ndarray | None:
        """The legs in swing at ``t``: the last swing set stamped at or before ``t``;
        ``None`` while the planner's set for ``t`` may still come."""
        if not self.swings:
            return np.zeros(6, dtype=bool)  # no planner: every leg stands
        if self.swings[-1][0] < t - 1e-9:
            return None
        masks = [mask for stamp, mask in self.swings if stamp <= t + 1e-9]
        return masks[-1] if masks else self.swings[0][1]

    def on_contacts(self, msg: JointState) -> None:
        force = np.full(6, math.nan)
        state = np.full(6, int(FootContact.UNKNOWN))
        efforts = list(msg.effort) if len(msg.effort) == len(msg.name) else []
        if len(msg.position) != len(msg.name):
            self.refuse(f'gait/foot_contacts: {len(msg.name)} names, '
                        f'{len(msg.position)} states')
            return
        for k, name in enumerate(msg.name):
            if name.startswith('leg') and name.endswith('_foot') and name[3:-5].isdigit():
                i = int(name[3:-5]) - 1
                code = msg.position[k]
                if 0 <= i < 6 and math.isfinite(code):
                    state[i] = round(code)
                    if efforts:
                        force[i] = efforts[k]
        self.contacts.append((stamp_s(msg.header), state, force))
        self.process()

    def contacts_at(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(states, forces) of the last contact sample stamped at or before ``t``, if it is
        at most ``contact_max_age`` older."""
        for stamp, state, force in reversed(self.contacts):
            if stamp <= t + 1e-9:
                if t - stamp <= float(self.params['contact_max_age']):
                    return state, force
                return None
        return None

    def attitude_at(self, t: float) -> tuple[np.ndarray, np.ndarray, list[float]] | None:
        if not self.imu:
            return None
        stamp, R, omega, cov = min(self.imu, key=lambda s: abs(s[0] - t))
        if abs(stamp - t) > float(self.params['imu_max_age']):
            return None
        return R, omega, cov

    def planted(self, t: float, swing: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The planted feet at ``t`` and their normal forces (``None``: no contact sample)."""
        stance = ~swing
        contacts = self.contacts_at(t)
        if contacts is None:
            return stance, None
        state, force = contacts
        threshold = float(self.params['min_contact_force'])
        with np.errstate(invalid='ignore'):
            loaded = ~(force < threshold) if threshold > 0.0 else np.ones(6, dtype=bool)
        return stance & (state == int(FootContact.CONTACT)) & loaded, force

    def waiting(self, t: float) -> bool:
        """Whether an input stream that is running has no message stamped at or after ``t``
        yet (the planner's swing set, the contacts, the IMU)."""
        return any(stream and stream[-1][0] < t - 1e-9
                   for stream in (self.swings, self.contacts, self.imu))

    def on_joint_states(self, msg: JointState) -> None:
        self.last_rx_ns = self.get_clock().now().nanoseconds
        if len(msg.name) != len(msg.position):
            self.refuse(f'joint_states: {len(msg.name)} names, {len(msg.position)} positions')
            return
        put_joint_positions(msg, self.q)
        if not np.all(np.isfinite(self.q)):
            self.refuse('joint_states: not every joint has a finite position yet')
            return
        self.pending.append((msg.header, self.q.reshape(6, 3).copy()))
        self.process()

    def process(self) -> None:
        """Step the odometry on the waiting joint samples, in order, once the swing set, the
        contacts and the IMU of each are known (they may arrive after the sample; all are
        stamped), or once a sample has waited ``input_wait`` of sample time."""
        while self.pending:
            header, q = self.pending[0]
            t = stamp_s(header)
            if self.waiting(t):
                if stamp_s(self.pending[-1][0]) - t < float(self.params['input_wait']):
                    return
                self.counts['inputs_late'] += 1
            swing = self.swing_at(t)
            self.pending.popleft()
            self.step(header, t, q, self.swings[-1][1] if swing is None else swing)

    def step(self, header: Header, t: float, q: np.ndarray, swing: np.ndarray) -> None:
        attitude = self.attitude_at(t)
        if attitude is None:
            self.refuse(f'no imu/data within {self.params["imu_max_age"]} s of {t:.3f} s')
            return
        R, omega, imu_cov = attitude
        planted, force = self.planted(t, swing)
        step = self.odometry.update(t, mk.fk(self.model, q), R, omega, planted, force)
        self.counts['steps'] += 1
        self.counts['slipped_feet'] += int(step.slipped.sum())
        if not step.used.any():
            self.counts['no_support'] += 1
        self.last = step
        self.publish(header, step, imu_cov)

    def publish(self, header: Header, step: OdometryStep, imu_cov: list[float]) -> None:
        config = self.odometry.config
        odom = Odometry()
        odom.header.stamp = header.stamp
        odom.header.frame_id = str(self.params['odom_frame'])
        odom.child_frame_id = str(self.params['base_frame'])
        p, o = odom.pose.pose.position, odom.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in step.position)
        o.x, o.y, o.z, o.w = (float(v) for v in quat_from_matrix(step.rotation))
        cov = np.zeros((6, 6))
        cov[0, 0] = cov[1, 1] = cov[2, 2] = step.position_variance(config)
        cov[3:, 3:] = np.asarray(imu_cov, dtype=float).reshape(3, 3)
        if config.heading == 'gyro':  # the integrated heading: the stated yaw drift per metre
            cov[5, 5] = (config.heading_drift_per_metre * step.distance) ** 2
        odom.pose.covariance = [float(v) for v in cov.ravel()]
        v = odom.twist.twist.linear
        v.x, v.y, v.z = (float(x) for x in step.velocity)
        twist_cov = np.zeros((6, 6))
        twist_cov[0, 0] = twist_cov[1, 1] = twist_cov[2, 2] = config.velocity_stddev ** 2
        twist_cov[3, 3] = twist_cov[4, 4] = twist_cov[5, 5] = -1.0  # angular: not estimated
        odom.twist.covariance = [float(x) for x in twist_cov.ravel()]
        self.pub_odom.publish(odom)
        if self.pub_tf is not None:
            tf = TransformStamped()
            tf.header = odom.header
            tf.child_frame_id = odom.child_frame_id
            tr = tf.transform.translation
            tr.x, tr.y, tr.z = p.x, p.y, p.z
            tf.transform.rotation = o
            self.pub_tf.publish(TFMessage(transforms=[tf]))

    def on_diagnostics(self) -> None:
        now = self.get_clock().now()
        level, message = input_status(now.nanoseconds, self.last_rx_ns,
                                      float(self.params['input_timeout']), 'joint_states',
                                      self.last_refusal)
        if level == OK and self.last is not None and not self.last.used.any():
            level, message = WARN, 'no planted foot: position held'
        self.last_refusal = ''
        values: dict[str, object] = dict(self.counts)
        if self.last is not None:
            values['distance_m'] = f'{self.last.distance:.4f}'
            values['yaw_rate_bias_rad_s'] = f'{self.odometry.yaw_rate_bias:.5f}'
            values['planted_used'] = ''.join(str(i + 1) for i in range(6) if self.last.used[i])
        self.pub_diag.publish(diagnostic_array(now.to_msg(), 'leg_odometry', 'myrmex',
                                               (level, message, values)))


def main(args: list[str] | None = None) -> int:
    """Run the odometry node until shutdown; returns 1 on a configuration error."""
    return run_node('leg_odometry', LegOdometryNode, (ParameterConfigError,), args)


if __name__ == '__main__':
    sys.exit(main())
