"""``posture_controller``: rclpy adapter over :class:`myrmex_control.posture.PostureCore`.

Subscribes ``imu/data`` (sensor QoS with a history of 200), ``joint_states`` (sensor QoS),
``gait/swing_targets``, ``gait/body_twist``, ``body_pose`` (reliable, depth 10). Publishes
``joint_commands`` (sensor_msgs/JointState, all 18 joints, header.stamp = the tick time),
``posture/stability_margin`` (std_msgs/Float64, m), ``posture/tick_inputs``
(diagnostic_msgs/DiagnosticStatus, format in :mod:`myrmex_control.posture`) and
``/diagnostics``.

A tick runs on a timer of period ``period`` on the node clock (sim time under
``use_sim_time``), or, with ``tick_source: imu``, on every ``imu/data`` sample (for a control
rate equal to the IMU rate with the least latency). The clock is read once per tick. With
``wait_for_inputs`` > 0 a timer tick whose newest ``imu/data`` or ``joint_states`` is
``wait_max_age`` old or older (a sample period behind the tick), or whose planner output is
``wait_gait_max_age`` old or older, waits up to that many wall seconds for the inputs of its
own time, then runs with what it has (meant for the simulator's lockstep mode, where sim
time stands still until the tick's command); its stamp stays the tick time.
"""

from __future__ import annotations

from array import array
import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from myrmex_control import posture_io
from myrmex_control.posture import (
    INPUT_KEYS,
    JOINT_NAMES,
    PostureCore,
    PostureInputs,
    PostureState,
)
from myrmex_control.posture_params import TABLE, config_from_params
from myrmex_ros_util.params import ParameterConfigError
from myrmex_ros_util.spinning import run_node

#: History of the ``imu/data`` subscription (sensor-data profile otherwise): 1 s at 200 Hz,
#: so that a descheduled process handles every sample late instead of dropping ticks.
IMU_DEPTH = 200


def _f64(values: Any) -> array:
    """(6, 3) float array as the array('d') a message field takes without conversion."""
    out = array('d')
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


class PostureControllerNode(Node):
    """The whole-body posture controller node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('posture_controller', **kwargs)
        self._params = TABLE.declare(self, on_change=self._on_params)
        from myrmex_kinematics import load_model

        self._core = PostureCore(load_model(), config_from_params(self._params.values))
        self._state = PostureState()
        self._latest: dict[str, Any] = dict.fromkeys(INPUT_KEYS)
        self._stamps_ns: dict[str, int | None] = dict.fromkeys(INPUT_KEYS)
        self._js_positions = np.full(18, math.nan)
        self._js_efforts = np.full(18, math.nan)
        self._ticks = 0
        self._last_status_log = ''
        self._pending: Any = None  # (tick time, wall deadline) of a tick waiting for inputs
        self._names = list(JOINT_NAMES)

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_cmd = self.create_publisher(JointState, 'joint_commands', reliable)
        self._pub_margin = self.create_publisher(Float64, 'posture/stability_margin', reliable)
        self._pub_inputs = self.create_publisher(DiagnosticStatus, 'posture/tick_inputs',
                                                 reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        imu_qos = QoSProfile(depth=IMU_DEPTH, reliability=qos_profile_sensor_data.reliability,
                             durability=qos_profile_sensor_data.durability,
                             history=qos_profile_sensor_data.history)
        self.create_subscription(Imu, 'imu/data', self._on_imu, imu_qos)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states,
                                 qos_profile_sensor_data)
        self.create_subscription(JointState, 'gait/swing_targets', self._on_swing, reliable)
        self.create_subscription(TwistStamped, 'gait/body_twist', self._on_twist, reliable)
        self.create_subscription(PoseStamped, 'body_pose', self._on_pose, reliable)
        self._timer = None
        if self._params['tick_source'] == 'timer':
            self._timer = self.create_timer(float(self._params['period']), self._on_timer)
        # Wall-clock check of a tick waiting for inputs (wait_for_inputs), so that it runs
        # at its deadline even if no input ever arrives.
        self._wait_timer = self.create_timer(0.02, self._retry_pending,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._wait_timer.cancel()
        k_pitch, k_roll = self._core.config.attitude_gains()
        self.get_logger().info(
            f'posture controller: period {self._params["period"]} s, '
            f'control_mode {self._params["control_mode"]}, '
            f'wbk_form {self._params["wbk_form"]}, k_pitch {k_pitch}, '
            f'k_roll {k_roll}, tick on {self._params["tick_source"]}')

    # -- parameters

    def _on_params(self, values: Any) -> None:
        self._core = self._core.with_config(config_from_params(values))

    # -- inputs

    def _on_imu(self, msg: Imu) -> None:
        sample = posture_io.imu_attitude(msg)
        if sample is None:
            self.get_logger().warning('imu/data with a zero quaternion ignored',
                                      throttle_duration_sec=5.0)
            return
        self._latest['imu'] = sample
        self._stamps_ns['imu'] = posture_io.stamp_ns(msg.header)
        if self._params['tick_source'] == 'imu':
            self._tick(self.get_clock().now())
        else:
            self._retry_pending()

    def _on_joint_states(self, msg: JointState) -> None:
        sample = posture_io.merge_joint_states(msg, self._js_positions,
                                                 self._js_efforts)
        if sample is not None:
            self._latest['joint_states'] = sample
            self._stamps_ns['joint_states'] = posture_io.stamp_ns(msg.header)
            self._retry_pending()

    def _on_swing(self, msg: JointState) -> None:
        self._latest['swing_targets'] = posture_io.swing_targets(msg)
        self._stamps_ns['swing_targets'] = posture_io.stamp_ns(msg.header)
        self._retry_pending()

    def _on_twist(self, msg: TwistStamped) -> None:
        self._latest['body_twist'] = posture_io.body_twist(msg)
        self._stamps_ns['body_twist'] = posture_io.stamp_ns(msg.header)
        self._retry_pending()

    def _on_pose(self, msg: PoseStamped) -> None:
        sample = posture_io.body_pose(msg)
        if sample is None:
            self.get_logger().warning('body_pose with a zero quaternion ignored',
                                      throttle_duration_sec=5.0)
            return
        self._latest['body_pose'] = sample
        self._stamps_ns['body_pose'] = posture_io.stamp_ns(msg.header)

    # -- the tick

    def _on_timer(self) -> None:
        now = self.get_clock().now()
        wait = float(self._params['wait_for_inputs'])
        if self._pending is not None:
            self._tick(self._pending[0])  # the previous tick waited a whole period: run it
            self._pending = None
        if wait > 0.0 and not self._inputs_current(now.nanoseconds):
            # Under lockstep the sim holds its time until this tick's command, so waiting a
            # little (wall time) for the sensor samples and planner output of this tick costs
            # nothing and keeps the result independent of how fast the other processes run.
            self._pending = (now, time.monotonic() + wait)
            self._wait_timer.reset()
            return
        self._tick(now)

    def _inputs_current(self, t_ns: int) -> bool:
        max_age_ns = round(float(self._params['wait_max_age']) * 1e9)
        for key in ('imu', 'joint_states'):
            stamp = self._stamps_ns[key]
            if stamp is None or t_ns - stamp >= max_age_ns:
                return False
        gait_age_ns = round(float(self._params['wait_gait_max_age']) * 1e9)
        if gait_age_ns > 0:
            for key in ('swing_targets', 'body_twist'):
                stamp = self._stamps_ns[key]
                if stamp is not None and t_ns - stamp >= gait_age_ns:
                    return False
        return True

    def _retry_pending(self) -> None:
        if self._pending is None:
            self._wait_timer.cancel()
            return
        now, deadline = self._pending
        if self._inputs_current(now.nanoseconds) or time.monotonic() >= deadline:
            self._pending = None
            self._wait_timer.cancel()
            self._tick(now)

    def _tick(self, now: Any) -> None:
        t = now.nanoseconds * 1e-9
        inputs = PostureInputs(**self._latest)
        stamps_ns = dict(self._stamps_ns)
        cmd, self._state = self._core.tick(t, self._state, inputs)
        self._ticks += 1
        stamp = now.to_msg()
        if cmd.q is not None:
            out = JointState()
            out.header.stamp = stamp
            out.name = self._names
            out.position = _f64(cmd.q)
            out.velocity = _f64(cmd.qdot)
            self._pub_cmd.publish(out)
            if math.isfinite(cmd.margin):
                self._pub_margin.publish(Float64(data=float(cmd.margin)))
        record = DiagnosticStatus(name='posture_controller/tick_inputs',
                                  message=str(now.nanoseconds), hardware_id='myrmex')
        record.values = [KeyValue(key=k, value='none' if stamps_ns[k] is None else
                                  str(stamps_ns[k])) for k in INPUT_KEYS]
        self._pub_inputs.publish(record)
        self._report(cmd, stamp)

    def _report(self, cmd: Any, stamp: Any) -> None:
        st = cmd.status
        text = '; '.join(st.messages)
        if st.held or st.unreachable or st.clamped:
            self.get_logger().warning(text, throttle_duration_sec=2.0)
        every = max(1, round(1.0 / float(self._params['period'])))
        if text == self._last_status_log and self._ticks % every:
            return
        self._last_status_log = text
        level = DiagnosticStatus.OK
        if st.held or st.unreachable:
            level = DiagnosticStatus.WARN if not (st.held and cmd.q is None) else \
                DiagnosticStatus.ERROR
        elif st.clamped:
            level = DiagnosticStatus.WARN
        status = DiagnosticStatus(level=level, name='posture_controller', hardware_id='myrmex',
                                  message=text or 'ok')
        status.values = [
            KeyValue(key='stance_legs', value=''.join(
                str(i + 1) for i in range(6) if cmd.stance[i])),
            KeyValue(key='stability_margin_m', value=f'{cmd.margin:.4f}'),
            KeyValue(key='roll_error_deg', value=f'{math.degrees(cmd.roll_error):.3f}'),
            KeyValue(key='pitch_error_deg', value=f'{math.degrees(cmd.pitch_error):.3f}'),
            KeyValue(key='height_m', value=f'{cmd.height:.4f}'),
            KeyValue(key='stale_inputs', value=','.join(st.stale)),
            KeyValue(key='unreachable', value=str(st.unreachable).lower()),
            KeyValue(key='ticks', value=str(self._ticks)),
        ]
        self._pub_diag.publish(DiagnosticArray(header=_header(stamp), status=[status]))


def _header(stamp: Any) -> Any:
    from std_msgs.msg import Header

    return Header(stamp=stamp)


def main(args: list[str] | None = None) -> int:
    """Run the posture controller until shutdown; returns 1 on a configuration error."""
    return run_node('posture_controller', PostureControllerNode,
                    (ParameterConfigError, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
