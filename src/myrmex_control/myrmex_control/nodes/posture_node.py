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

The door (:mod:`myrmex_control.input_gate`, :mod:`myrmex_ros_util.stamps`): an input
stamped more than ``future_tolerance`` ahead of the node clock or more than
``max_input_age`` behind it is refused; a stored input that the clock has fallen behind
(stamped in the future of the tick) is not used, so the core holds and reports it missing.
``body_pose`` and ``imu/data`` quaternions are normalised within ``quat_tolerance`` and
refused beyond it or when not finite; ``body_pose`` height and attitude are clamped to
``pose_min_height``..``pose_max_height`` and ``+-pose_max_tilt`` with a WARN until a reachable
reference arrives. Every published joint moves at most the servo speed of the robot
description times ``period`` from the previous command (the clipped command becomes the core's
state).
Refusals are logged (throttled), counted and on ``/diagnostics`` (WARN) for 1 s.
"""

from __future__ import annotations

from array import array
from dataclasses import replace
import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped
import numpy as np
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from myrmex_control import posture_io
from myrmex_control.input_gate import (
    ReferenceLimits,
    clamp_reference,
    rate_limit,
    unit_quaternion,
)
from myrmex_control.posture import PostureCore
from myrmex_control.posture_params import TABLE, config_from_params
from myrmex_control.posture_types import (
    INPUT_KEYS,
    JOINT_NAMES,
    BodyPoseRef,
    PostureInputs,
    PostureState,
)
from myrmex_ros_util.diagnostics import DiagnosticsReporter, Status
from myrmex_ros_util.health import ERROR, OK, WARN, WindowedRate, worst
from myrmex_ros_util.params import ParameterConfigError
from myrmex_ros_util.spinning import run_node
from myrmex_ros_util.stamps import StampGate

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

        model = load_model()
        self._core = PostureCore(model, config_from_params(self._params.values))
        self._max_speed = float(model.max_joint_speed)
        self._gates = {k: StampGate() for k in INPUT_KEYS}
        self._apply_door(self._params.values)
        self._refused = WindowedRate(1.0)
        self._limited = WindowedRate(1.0)
        self._last_refusal = ''
        self._pose_note = ''
        self._last_cmd: Any = None
        self._state = PostureState()
        self._latest: dict[str, Any] = dict.fromkeys(INPUT_KEYS)
        self._stamps_ns: dict[str, int | None] = dict.fromkeys(INPUT_KEYS)
        self._js_positions = np.full(18, math.nan)
        self._js_efforts = np.full(18, math.nan)
        self._ticks = 0
        self._pending: Any = None  # (tick time, wall deadline) of a tick waiting for inputs
        self._names = list(JOINT_NAMES)

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_cmd = self.create_publisher(JointState, 'joint_commands', reliable)
        self._pub_margin = self.create_publisher(Float64, 'posture/stability_margin', reliable)
        self._pub_inputs = self.create_publisher(DiagnosticStatus, 'posture/tick_inputs',
                                                 reliable)
        self._diagnostics = DiagnosticsReporter(self, 'posture_controller', 'myrmex',
                                                self._status, 1.0)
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
        self._apply_door(values)

    def _apply_door(self, values: Any) -> None:
        for gate in self._gates.values():
            gate.future_tolerance = float(values['future_tolerance'])
            gate.max_age = float(values['max_input_age'])
        self._limits = ReferenceLimits(float(values['pose_min_height']),
                                       float(values['pose_max_height']),
                                       float(values['pose_max_tilt']))

    # -- inputs

    def _refuse(self, key: str, reason: str) -> None:
        self._last_refusal = f'{key}: {reason}'
        self._refused.add(time.monotonic(), bad=1)
        self.get_logger().warning(f'{key} refused: {reason}', throttle_duration_sec=2.0)

    def _admit(self, key: str, header: Any) -> bool:
        # The time rule at the door: whether the message of input ``key`` may be used.
        now = self.get_clock().now().nanoseconds * 1e-9
        reason = self._gates[key].check(posture_io.stamp_s(header), now)
        if reason:
            self._refuse(key, reason)
        return not reason

    def _on_imu(self, msg: Imu) -> None:
        if not self._admit('imu', msg.header):
            return
        o = msg.orientation
        q, reason = unit_quaternion(o.x, o.y, o.z, o.w, float(self._params['quat_tolerance']))
        sample = None if q is None else posture_io.imu_attitude(msg)
        if sample is None:
            self._refuse('imu', reason or 'zero quaternion')
            return
        # posture_io's conversion, as posture_rerun's: a re-run reproduces the tick exactly.
        self._latest['imu'] = sample
        self._stamps_ns['imu'] = posture_io.stamp_ns(msg.header)
        if self._params['tick_source'] == 'imu':
            self._tick(self.get_clock().now())
        else:
            self._retry_pending()

    def _on_joint_states(self, msg: JointState) -> None:
        if not self._admit('joint_states', msg.header):
            return
        if not all(math.isfinite(p) for p in msg.position):
            self._refuse('joint_states', 'a position is not finite')
            return
        sample = posture_io.merge_joint_states(msg, self._js_positions,
                                                 self._js_efforts)
        if sample is not None:
            self._latest['joint_states'] = sample
            self._stamps_ns['joint_states'] = posture_io.stamp_ns(msg.header)
            self._retry_pending()

    def _on_swing(self, msg: JointState) -> None:
        if not self._admit('swing_targets', msg.header):
            return
        self._latest['swing_targets'] = posture_io.swing_targets(msg)
        self._stamps_ns['swing_targets'] = posture_io.stamp_ns(msg.header)
        self._retry_pending()

    def _on_twist(self, msg: TwistStamped) -> None:
        if not self._admit('body_twist', msg.header):
            return
        lin, ang = msg.twist.linear, msg.twist.angular
        if not all(math.isfinite(v) for v in (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)):
            self._refuse('body_twist', 'a component is not finite')
            return
        self._latest['body_twist'] = posture_io.body_twist(msg)
        self._stamps_ns['body_twist'] = posture_io.stamp_ns(msg.header)
        self._retry_pending()

    def _on_pose(self, msg: PoseStamped) -> None:
        if not self._admit('body_pose', msg.header):
            return
        o, z = msg.pose.orientation, float(msg.pose.position.z)
        q, reason = unit_quaternion(o.x, o.y, o.z, o.w, float(self._params['quat_tolerance']))
        sample = None if q is None or math.isinf(z) else posture_io.body_pose(msg)
        if sample is None:
            self._refuse('body_pose', reason or f'height {z} is not finite')
            return
        height, roll, pitch, note = clamp_reference(sample.height, sample.roll, sample.pitch,
                                                    self._limits)
        if note:
            self.get_logger().warning(f'body_pose outside the reachable workspace: {note}',
                                      throttle_duration_sec=2.0)
            sample = BodyPoseRef(sample.stamp, height, roll, pitch)
        self._pose_note = note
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
        # Freshness both ways: a sample the clock has fallen behind (the clock went back) is
        # not the present; the core sees it as missing and holds.
        tol = float(self._params['future_tolerance'])
        latest = {k: (None if v is None or v.stamp > t + tol else v)
                  for k, v in self._latest.items()}
        inputs = PostureInputs(**latest)
        stamps_ns = {k: (None if latest[k] is None else v) for k, v in self._stamps_ns.items()}
        q_before = self._state.q_cmd
        if q_before is None and inputs.joint_states is not None:
            q_before = inputs.joint_states.q
        cmd, self._state = self._core.tick(t, self._state, inputs)
        if cmd.q is not None:
            period = float(self._params['period'])
            q_lim, n_cut = rate_limit(cmd.q, q_before, self._max_speed * period)
            if n_cut and q_before is not None:
                self._limited.add(time.monotonic(), bad=n_cut)
                self.get_logger().warning(f'{n_cut} joints limited to the servo speed '
                                          f'{self._max_speed} rad/s', throttle_duration_sec=2.0)
                cmd = replace(cmd, q=q_lim, qdot=(q_lim - q_before) / period)
                self._state = replace(self._state, q_cmd=q_lim)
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
        self._report(cmd)

    def _report(self, cmd: Any) -> None:
        st = cmd.status
        self._last_cmd = cmd
        if st.held or st.unreachable or st.clamped:
            self.get_logger().warning('; '.join(st.messages), throttle_duration_sec=2.0)

    def _status(self, now_ns: int) -> Status:
        cmd = self._last_cmd
        wall = time.monotonic()
        if cmd is None:
            return WARN, 'no tick yet', {'ticks': self._ticks}
        st = cmd.status
        texts = list(st.messages)
        level = OK
        if st.held or st.unreachable:
            level = ERROR if (st.held and cmd.q is None) else WARN
        elif st.clamped:
            level = WARN
        refused = self._refused.counts(wall)[1]
        if refused:
            level = worst(level, WARN)
            texts.append(f'{refused} inputs refused in 1 s; last: {self._last_refusal}')
        if self._pose_note:
            level = worst(level, WARN)
            texts.append(f'body_pose clamped to the reachable workspace: {self._pose_note}')
        limited = self._limited.counts(wall)[1]
        if limited:
            level = worst(level, WARN)
            texts.append(f'{limited} joint commands limited to the servo speed in 1 s')
        values = {
            'stance_legs': ''.join(str(i + 1) for i in range(6) if cmd.stance[i]),
            'stability_margin_m': f'{cmd.margin:.4f}',
            'roll_error_deg': f'{math.degrees(cmd.roll_error):.3f}',
            'pitch_error_deg': f'{math.degrees(cmd.pitch_error):.3f}',
            'height_m': f'{cmd.height:.4f}',
            'stale_inputs': ','.join(st.stale),
            'unreachable': str(st.unreachable).lower(),
            'refused_inputs': str(sum(g.rejected for g in self._gates.values())),
            'ticks': str(self._ticks),
        }
        return level, '; '.join(texts) or 'ok', values


def main(args: list[str] | None = None) -> int:
    """Run the posture controller until shutdown; returns 1 on a configuration error."""
    return run_node('posture_controller', PostureControllerNode,
                    (ParameterConfigError, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
