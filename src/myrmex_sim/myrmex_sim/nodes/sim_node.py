"""The ``sim`` node: the pybullet simulator on the robot's topics.

Stands in for ``servo_bridge`` and ``imu_driver``: subscribes ``joint_commands`` and
publishes ``joint_states``, ``imu/data_raw``, ``imu/mag``, ``/clock``, ``sim/ground_truth``,
``sim/foot_contacts`` and ``/diagnostics``. The simulated time is the node's own step
count; stepping runs on a steady-clock timer, paced to the wall clock (``real_time``, the
default), as fast as possible (free run) or held at lockstep stops (``lockstep``).

Paced to the wall clock, the sim never catches up in a burst: when it falls more than
``_MAX_LAG`` behind (``_MAX_LAG_LOCKSTEP`` in lockstep) because the machine cannot keep up,
it lets the lag go, so simulated time runs slower than the wall clock but never faster, and
it says so (log and ``/diagnostics``).
"""

from __future__ import annotations

from array import array
import math
import sys
import time
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, MagneticField

from myrmex_ros_util.params import ParameterConfigError
from myrmex_ros_util.spinning import run_node
from myrmex_sim.errors import CommandError, SimError
from myrmex_sim.lockstep import LockstepGate
from myrmex_sim.nodes.cdr import SerializedMessage
from myrmex_sim.params import SIM_PARAMS, config_from_params
from myrmex_sim.robot import JOINT_NAMES, foot_names, load_robot_info
from myrmex_sim.sim import NS_PER_S, Simulator

__all__ = ['SimNode', 'main']

_THROTTLE = 2.0
_BUDGET = 0.005  # s of wall time per stepping callback
_REPEAT_CLOCK = 0.25  # s of wall time between repeats of /clock at a lockstep stop
# s of simulated time the sim may be behind its wall-clock target before the lag is dropped:
# two sample periods, well inside the controllers' 0.1 s input timeouts; in lockstep, where
# the controller gates every stop, 0.1 s, so the waits at the stops are made up for but a
# stall is not (the sim never runs ahead of the wall clock over more than that).
_MAX_LAG = 0.02
_MAX_LAG_LOCKSTEP = 0.1
# RTF below this fraction of real_time_factor (over one diagnostics period) is 'cannot keep up'.
_KEEP_UP = 0.9
_SLOW_LOG = 10.0  # s of wall time between 'cannot keep up' warnings
_OUTPUTS = ('joint_state_rate', 'imu_rate', 'ground_truth_rate', 'contacts_rate')


def _stamp(ns: int) -> Time:
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def _f64(values: Any) -> array:
    a = array('d')
    a.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return a


def _set(target: Any, v: Any) -> None:
    target.x, target.y, target.z = float(v[0]), float(v[1]), float(v[2])


def _set_quaternion(target: Any, v: Any) -> None:
    target.x, target.y, target.z, target.w = (float(x) for x in v)


class SimNode(Node):
    """pybullet simulator node (node name ``sim``)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('sim', **kwargs)
        self._params = SIM_PARAMS.declare(self, on_change=self._on_params)
        values = self._params.values
        config = config_from_params(values)
        robot = load_robot_info(values['urdf_path'] or None)
        self._sim = Simulator(config, robot)
        sim = self._sim
        rate = config.physics_rate
        self._clock_every = rate // int(values['clock_rate'])
        self._gate: LockstepGate | None = None
        # Steps between instants where something happens: every output and lockstep stop
        # falls on a multiple, so the stepping loop only looks at those.
        periods = [rate // r for r in config.rates().values()] + [self._clock_every]
        if values['lockstep']:
            period_steps = round(values['lockstep_period'] * rate)
            self._gate = LockstepGate(period_steps * sim.step_ns,
                                      float(values['lockstep_timeout']))
            periods.append(period_steps)
        self._chunk = math.gcd(*periods)

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_clock = self.create_publisher(ClockMsg, '/clock', reliable)
        self._pub_joints = self.create_publisher(JointState, 'joint_states', reliable)
        self._pub_imu = self.create_publisher(Imu, 'imu/data_raw', reliable)
        self._pub_mag = self.create_publisher(MagneticField, 'imu/mag', reliable)
        self._pub_truth = self.create_publisher(Odometry, 'sim/ground_truth', reliable)
        self._pub_contacts = self.create_publisher(JointState, 'sim/foot_contacts', reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        self.create_subscription(JointState, 'joint_commands', self._on_command, reliable)

        noise = sim.imu_sensor.noise
        a_var = (noise.accel_sigma() ** 2 + noise.accel_lsb ** 2 / 12) if config.noise else \
            np.zeros(3)
        g_var = (noise.gyro_sigma() ** 2 + noise.gyro_lsb ** 2 / 12) if config.noise else 0.0
        m_var = (noise.mag_noise ** 2 + noise.mag_lsb ** 2 / 12) if config.noise else 0.0
        self._accel_cov = _f64(np.diag(a_var).reshape(-1))
        self._gyro_cov = _f64(np.diag([g_var] * 3).reshape(-1))
        self._mag_cov = _f64(np.diag([m_var] * 3).reshape(-1))
        self._no_orientation = _f64([-1.0] + [0.0] * 8)
        self._make_messages()

        self.accepted = 0
        self.rejected = 0
        self._last_clock_ns = -1
        self._clock_wall = 0.0
        self._blocked = False
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall0 = time.monotonic()
        self._sim0_ns = 0
        self._diag_wall = self._wall0
        self._diag_sim_ns = 0
        self._rtf = 0.0
        self._slow = False
        # 1 ms: overdue at once while free-running (each call steps for _BUDGET), and a
        # gentle poll when paced to the wall clock (real_time may be switched at run time).
        self._step_timer = self.create_timer(0.001, self._tick, clock=self._steady)
        self._watch_timer: Timer | None = None
        if self._gate is not None:
            # Runs only while the sim waits at a lockstep stop (an idle timer still costs
            # the executor a wake-up per period).
            watch = min(0.02, self._gate.timeout / 4)
            self._watch_timer = self.create_timer(watch, self._watch, clock=self._steady)
            self._watch_timer.cancel()
        self.create_timer(1.0, self._diagnose, clock=self._steady)
        self._publish_samples(initial=True)
        self._publish_clock()
        if self._gate is not None:
            mode = (f'lockstep (every {values["lockstep_period"]} s waits for the controller)'
                    + (f', real time (x{values["real_time_factor"]:g} the wall clock)'
                       if values['real_time'] else ', otherwise free run'))
        elif values['real_time']:
            mode = f'real time (x{values["real_time_factor"]:g} the wall clock)'
        else:
            mode = ('free run (as fast as the CPU allows, not paced to the wall clock: for '
                    'benchmarks; real_time:=true to drive the robot)')
        self.get_logger().info(
            f'scenario {config.scenario}, {rate} Hz physics, {mode}, '
            f'{"bus emulation, " if config.bus_emulation else ""}'
            f'{"noisy" if config.noise else "ideal"} sensors, standing at '
            f'{sim.stand_height:.4f} m')

    # ------------------------------------------------------------------ params
    def _on_params(self, values: Any) -> None:
        if self._gate is not None:
            self._gate.timeout = float(values['lockstep_timeout'])
        self._wall0 = time.monotonic()
        self._sim0_ns = self._sim.t_ns

    # ---------------------------------------------------------------- commands
    def _on_command(self, msg: JointState) -> None:
        try:
            self._sim.command(list(msg.name), list(msg.position), list(msg.velocity))
        except CommandError as exc:
            self.rejected += 1
            self.get_logger().warning(f'{exc} (command ignored)',
                                      throttle_duration_sec=_THROTTLE)
            return
        self.accepted += 1
        if self._gate is not None:
            stamp = msg.header.stamp
            self._gate.note_command(stamp.sec * NS_PER_S + stamp.nanosec)
            if self._blocked and not self._gate.blocked(self._sim.t_ns):
                self._resume()

    # -------------------------------------------------------------------- step
    def _resume(self) -> None:
        self._blocked = False
        if self._watch_timer is not None:
            self._watch_timer.cancel()
        self._step_timer.reset()

    def _watch(self) -> None:
        gate = self._gate
        if gate is None or not self._blocked:
            return
        now = time.monotonic()
        if now - self._clock_wall >= _REPEAT_CLOCK:
            # Repeat the stop's time for nodes that joined late (volatile /clock).
            self._publish_clock(force=True)
        before = gate.timeouts
        if gate.may_pass(self._sim.t_ns, time.monotonic()):
            if gate.timeouts > before and self.accepted == 0:
                self.get_logger().info(
                    'lockstep: waiting for the first joint command of the controller (the robot '
                    'holds its stand pose meanwhile)', once=True)
            elif gate.timeouts > before:
                self.get_logger().warning(
                    f'lockstep: no joint command stamped >= {self._sim.t:.3f} s within '
                    f'{gate.timeout} s; continuing ({gate.timeouts} timeouts so far)',
                    throttle_duration_sec=_THROTTLE)
            self._resume()

    def _tick(self) -> None:
        sim = self._sim
        gate = self._gate
        chunk = self._chunk
        # Step for up to _BUDGET of wall time (whole chunks), then let the executor deliver
        # commands; in lockstep the stops also end the callback.
        deadline = time.monotonic() + _BUDGET
        limit = None
        if self._params['real_time']:
            limit = self._paced_limit(time.monotonic())
        while self.context.ok():
            if gate is not None and not gate.may_pass(sim.t_ns, time.monotonic()):
                self._publish_clock()
                self._blocked = True
                self._step_timer.cancel()
                if self._watch_timer is not None:
                    self._watch_timer.reset()
                return
            if limit is not None and sim.steps + chunk > limit:
                return
            sim.advance(chunk)
            self._publish_samples()
            if sim.steps % self._clock_every == 0:
                self._publish_clock()
            if time.monotonic() >= deadline:
                return

    def _paced_limit(self, wall: float) -> int:
        """Step count the wall clock allows now; drops any lag beyond ``_MAX_LAG``."""
        rtf = float(self._params['real_time_factor'])
        allowed_ns = self._sim0_ns + (wall - self._wall0) * rtf * NS_PER_S
        max_lag = _MAX_LAG if self._gate is None else _MAX_LAG_LOCKSTEP
        excess = allowed_ns - self._sim.t_ns - max_lag * NS_PER_S
        if excess > 0:
            self._wall0 += excess / (rtf * NS_PER_S)
            allowed_ns -= excess
        return int(allowed_ns // self._sim.step_ns)

    # ---------------------------------------------------------------- publish
    def _publish_clock(self, force: bool = False) -> None:
        ns = self._sim.t_ns
        if force or ns != self._last_clock_ns:
            self._pub_clock.publish(self._msg_clock.bytes(ns // NS_PER_S, ns % NS_PER_S))
            self._last_clock_ns = ns
            self._clock_wall = time.monotonic()

    def _make_messages(self) -> None:
        # Serialized once with their constant fields; each publication rewrites the stamp
        # and the numbers in place (see cdr.py).
        n = len(JOINT_NAMES)
        joints = JointState(name=list(JOINT_NAMES))
        self._msg_joints = SerializedMessage(joints, [
            (n, lambda m, v: setattr(m, 'position', array('d', v))),
            (n, lambda m, v: setattr(m, 'velocity', array('d', v))),
            (n, lambda m, v: setattr(m, 'effort', array('d', v)))])
        imu = Imu()
        imu.header.frame_id = 'imu_link'
        imu.orientation_covariance = self._no_orientation
        imu.angular_velocity_covariance = self._gyro_cov
        imu.linear_acceleration_covariance = self._accel_cov
        self._msg_imu = SerializedMessage(imu, [
            (3, lambda m, v: _set(m.angular_velocity, v)),
            (3, lambda m, v: _set(m.linear_acceleration, v))])
        mag = MagneticField()
        mag.header.frame_id = 'imu_link'
        mag.magnetic_field_covariance = self._mag_cov
        self._msg_mag = SerializedMessage(mag, [(3, lambda m, v: _set(m.magnetic_field, v))])
        truth = Odometry(child_frame_id='base_link')
        truth.header.frame_id = 'world'
        self._msg_truth = SerializedMessage(truth, [
            (3, lambda m, v: _set(m.pose.pose.position, v)),
            (4, lambda m, v: _set_quaternion(m.pose.pose.orientation, v)),
            (3, lambda m, v: _set(m.twist.twist.linear, v)),
            (3, lambda m, v: _set(m.twist.twist.angular, v))])
        feet = foot_names()
        contacts = JointState(name=list(feet))
        self._msg_contacts = SerializedMessage(contacts, [
            (len(feet), lambda m, v: setattr(m, 'effort', array('d', v)))])
        self._msg_clock = SerializedMessage(ClockMsg(), [])

    def _publish_samples(self, initial: bool = False) -> None:
        sim = self._sim
        due = [initial or sim.due(name) for name in _OUTPUTS]
        if not any(due):
            return
        joints_due, imu_due, truth_due, contacts_due = due
        sec, nanosec = divmod(sim.t_ns, NS_PER_S)
        if joints_due:
            js = sim.joint_state()
            self._pub_joints.publish(self._msg_joints.bytes(
                sec, nanosec, js.position.tolist(), js.velocity.tolist(), js.effort.tolist()))
        if imu_due:
            r = sim.imu()
            self._pub_imu.publish(self._msg_imu.bytes(sec, nanosec, r.gyro.tolist(),
                                                      r.accel.tolist()))
            self._pub_mag.publish(self._msg_mag.bytes(sec, nanosec, r.mag.tolist()))
        if truth_due:
            gt = sim.ground_truth()
            self._pub_truth.publish(self._msg_truth.bytes(
                sec, nanosec, gt.position.tolist(), gt.orientation.tolist(), gt.linear.tolist(),
                gt.angular.tolist()))
        if contacts_due:
            self._pub_contacts.publish(self._msg_contacts.bytes(
                sec, nanosec, sim.contacts().force.tolist()))

    def _diagnose(self) -> None:
        sim = self._sim
        wall = time.monotonic()
        if wall > self._diag_wall:
            self._rtf = (sim.t_ns - self._diag_sim_ns) / NS_PER_S / (wall - self._diag_wall)
        self._diag_wall = wall
        self._diag_sim_ns = sim.t_ns
        timeouts = self._gate.timeouts if self._gate is not None else 0
        real_time = bool(self._params['real_time'])
        target = float(self._params['real_time_factor'])
        # Before the controller's first command a lockstep sim waits for it to start.
        self._slow = (real_time and self._rtf < _KEEP_UP * target
                      and (self._gate is None or self.accepted > 0))
        status = DiagnosticStatus()
        status.name = f'{self.get_fully_qualified_name()}: simulator'
        status.hardware_id = 'myrmex_sim'
        status.level = DiagnosticStatus.WARN if (timeouts or self.rejected or self._slow) \
            else DiagnosticStatus.OK
        if self._slow:
            status.message = (f'cannot keep up with real time: running at {self._rtf:.2f} x '
                              'the wall clock')
            waits = ' and the controller at every stop' if self._gate is not None else ''
            self.get_logger().warning(
                f'{status.message} (target {target:g}): the machine is too loaded for the '
                f'{sim.config.physics_rate} Hz physics{waits}', throttle_duration_sec=_SLOW_LOG)
        elif self._blocked:
            status.message = 'blocked at lockstep stop'
        else:
            status.message = 'running'
        items = {
            'scenario': sim.config.scenario,
            'sim_time': f'{sim.t:.3f}',
            'steps': str(sim.steps),
            'real_time_factor': f'{self._rtf:.2f}',
            'pacing': ', '.join(
                (['lockstep'] if self._gate is not None else [])
                + ([f'real time x{target:g}'] if real_time else
                   [] if self._gate is not None else ['free run'])),
            'physics_rate': str(sim.config.physics_rate),
            'lockstep': str(self._gate is not None).lower(),
            'lockstep_timeouts': str(timeouts),
            'commands_accepted': str(self.accepted),
            'commands_rejected': str(self.rejected),
            'commands_clamped': str(sim.clamped_commands),
        }
        status.values = [KeyValue(key=k, value=v) for k, v in items.items()]
        msg = DiagnosticArray()
        msg.header.stamp = _stamp(sim.t_ns)
        msg.status = [status]
        self._pub_diag.publish(msg)

    def destroy_node(self) -> None:
        """Destroy the node and release the physics client."""
        self._sim.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the ``sim`` node; returns non-zero if it cannot start."""
    return run_node('sim', SimNode, (ParameterConfigError, SimError, ValueError), args)


if __name__ == '__main__':
    sys.exit(main())
