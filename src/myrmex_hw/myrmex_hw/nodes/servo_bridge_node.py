"""servo_bridge: lifecycle node between ``joint_commands`` / ``joint_states`` and a servo bus.

configure = port open and every servo answers a ping; activate = commands flow;
deactivate = hold (bus idle, servos keep their last goal); cleanup = port closed. With
``autostart`` (default) ``main`` runs configure and activate at start, since machines
without ros2cli have no other way to drive the transitions.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from myrmex_hw import hmi
from myrmex_hw.bridge import BusWorker, CommandGate, JointSample, WorkerEvent, limits_from_model
from myrmex_hw.bus import MockServoBus, SerialDynamixelBus, SerialHmiBus, ServoBus
from myrmex_hw.calibration import ServoCalibration, load_calibration
from myrmex_hw.errors import HwError, TransportError
from myrmex_hw.transport import SerialTransport
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'ServoBridgeNode', 'main']

DEFAULT_BAUD = {'hmi': 19200, 'dynamixel': 1_000_000, 'mock': 0}

PARAMS = ParamTable([
    ParamSpec('protocol', 'hmi', 'servo bus protocol', choices=('hmi', 'dynamixel', 'mock'),
              read_only=True),
    ParamSpec('port', '/dev/ttyUSB0', 'serial device, pty path or pyserial URL',
              read_only=True),
    ParamSpec('baudrate', 0, 'line rate in bit/s; 0 = protocol default (HMI 19200, '
              'Dynamixel 1000000)', range=(0, 10_000_000), read_only=True),
    ParamSpec('calibration_file', '', 'servo calibration YAML; empty = the package default',
              read_only=True),
    ParamSpec('robot_description_file', '', 'robot description YAML (joint limits, servo '
              'zero offsets, servo speed); empty = myrmex_kinematics default', read_only=True),
    ParamSpec('read_margin', 0.0, 'seconds a read waits beyond the wire time before the '
              'servos count as silent; 0 = protocol default (HMI 0.05, Dynamixel 0.003)',
              range=(0.0, 1.0), read_only=True),
    ParamSpec('hmi_read_mode', 'set_position_reply', 'HMI: read positions from the '
              'set-position reply (1 frame/servo) or with a separate 0xE9 frame (2 frames)',
              choices=('set_position_reply', 'separate'), read_only=True),
    ParamSpec('hmi_speed', 100, 'HMI speed byte of read frames (100 = full speed)',
              range=(0, 255), read_only=True),
    ParamSpec('dynamixel_fast_read', False, 'Dynamixel: use Fast Sync Read', read_only=True),
    ParamSpec('echo', 'auto', 'host reads back its own bytes (single wire): auto = HMI yes, '
              'Dynamixel no', choices=('auto', 'on', 'off'), read_only=True),
    ParamSpec('cycle_rate', 0.0, 'bus cycle rate in Hz; 0 = back to back (mock: 100 Hz)',
              range=(0.0, 2000.0), read_only=True),
    ParamSpec('command_timeout', 0.5, 'seconds without joint_commands before the watchdog '
              'fires', range=(0.02, 60.0)),
    ParamSpec('watchdog_action', 'hold', 'on watchdog: hold the last safe position, or '
              'release the servos (torque off)', choices=('hold', 'release')),
    ParamSpec('reject_margin', 0.2, 'rad beyond a joint limit at which a command is rejected '
              'instead of clamped', range=(0.0, 3.2)),
    ParamSpec('reconnect_period', 0.5, 'seconds between attempts to reopen a lost port',
              range=(0.05, 30.0), read_only=True),
    ParamSpec('max_joint_speed', 0.0, 'rad/s; faster apparent motion is a corrupt reading '
              '(0 = twice the servo speed of the robot description)', range=(0.0, 1000.0),
              read_only=True),
    ParamSpec('diagnostics_period', 1.0, 'seconds between /diagnostics messages',
              range=(0.1, 60.0), read_only=True),
    ParamSpec('autostart', True, 'configure and activate at start', read_only=True),
    ParamSpec('release_on_shutdown', False, 'torque off when the node shuts down',
              read_only=True),
])


class ServoBridgeNode(LifecycleNode):
    """Lifecycle bridge; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('servo_bridge', **kwargs)
        self.params = PARAMS.declare(self)
        self._lock = threading.Lock()
        self.bus: ServoBus | None = None
        self.calibration: ServoCalibration | None = None
        self.gate: CommandGate | None = None
        self.worker: BusWorker | None = None
        self._active = False
        self._pub: Any = None
        self._diag_pub: Any = None
        self._sub: Any = None
        self._timers: list[Any] = []
        self._guard: Any = None
        self._watchdog_fired = False
        self._durations: list[float] = []
        self._wire: list[float] = []
        self._lost = False
        self._max_speed = 20.0

    # -- lifecycle ------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        p = self.params
        protocol = p['protocol']
        try:
            from myrmex_kinematics import load_model

            model = load_model(p['robot_description_file'] or None)
            lower, upper = limits_from_model(model.q_lower, model.q_upper)
            zero = dict(zip(model.joint_names, model.servo_zero.reshape(-1).tolist(),
                            strict=True))
            self.calibration = load_calibration(p['calibration_file'] or None, protocol, zero)
            self._max_speed = p['max_joint_speed'] or 2.0 * model.max_joint_speed
            self.gate = CommandGate(self.calibration, lower, upper, p['reject_margin'],
                                    p['command_timeout'])
            self.bus = self._make_bus(protocol, self.calibration)
            self.bus.open()
            alive = self.bus.ping()
        except (HwError, ValueError) as exc:
            self.get_logger().error(f'configure failed: {exc}')
            self._close_bus()
            return TransitionCallbackReturn.FAILURE
        missing = [i for i in self.calibration.ids if i not in alive]
        if missing:
            names = [f'{self.calibration.by_id[i].name} (id {i})' for i in missing]
            self.get_logger().error(
                f'configure failed: {len(missing)} servos do not answer a ping on '
                f'{p["port"]}: {", ".join(names)}')
            self._close_bus()
            return TransitionCallbackReturn.FAILURE
        self._pub = self.create_lifecycle_publisher(JointState, 'joint_states', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._sub = self.create_subscription(JointState, 'joint_commands', self._on_command,
                                             reliable)
        self._guard = self.create_guard_condition(self._drain)
        self._timers = [self.create_timer(0.02, self._watchdog),
                        self.create_timer(p['diagnostics_period'], self._diagnostics)]
        self.get_logger().info(f'configured: {protocol} bus on {p["port"]}, '
                               f'{len(alive)} servos answer')
        return TransitionCallbackReturn.SUCCESS

    def _make_bus(self, protocol: str, cal: ServoCalibration) -> ServoBus:
        p = self.params
        if protocol == 'mock':
            return MockServoBus(cal.ids, {j.servo_id: j.center for j in cal}, max_step=20)
        baud = p['baudrate'] or DEFAULT_BAUD[protocol]
        echo = (protocol == 'hmi') if p['echo'] == 'auto' else p['echo'] == 'on'
        if protocol == 'hmi':
            if not echo:
                msg = 'echo must be on (or auto) for HMI: the bus is a single wire'
                raise ValueError(msg)
            low = min(j.tick_min for j in cal) - 50
            high = max(j.tick_max for j in cal) + 50
            return SerialHmiBus(SerialTransport(p['port'], baud, stopbits=2), cal.ids,
                                hmi.ReadMode(p['hmi_read_mode']), p['hmi_speed'],
                                plausible=(max(1, low), high),
                                margin=p['read_margin'] or 0.05)
        return SerialDynamixelBus(SerialTransport(p['port'], baud, stopbits=1), cal.ids,
                                  fast_read=p['dynamixel_fast_read'], echo=echo,
                                  margin=p['read_margin'] or 0.003)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        assert self.bus is not None and self.calibration is not None and self.gate is not None
        try:
            self.bus.enable()
        except TransportError as exc:
            self.get_logger().error(f'activate failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        with self._lock:
            self.gate.forget()  # commands received while inactive never move the robot
        rate = self.params['cycle_rate'] or (100.0 if self.params['protocol'] == 'mock' else 0)
        self.worker = BusWorker(self.bus, self.calibration, self._targets,
                                period=1.0 / rate if rate else 0.0,
                                reconnect_period=self.params['reconnect_period'],
                                notify=self._guard.trigger,
                                max_speed=self._max_speed)
        self.worker.start()
        self._active = True
        self._watchdog_fired = False
        self.get_logger().info('active: commands flow to the bus')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_worker()
        self.get_logger().info('inactive: bus idle, servos hold their last goal')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_worker()
        self._close_bus()
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_worker()
        if self.bus is not None and self.params['release_on_shutdown']:
            try:
                self.bus.release()
            except TransportError as exc:
                self.get_logger().warning(f'release at shutdown failed: {exc}')
        self._close_bus()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_worker()
        self._close_bus()
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def _stop_worker(self) -> None:
        self._active = False
        if self.worker is not None:
            self.worker.stop()
        if self.gate is not None:
            with self._lock:
                self.gate.forget()

    def _close_bus(self) -> None:
        if self.bus is not None:
            self.bus.close()

    def _destroy_entities(self) -> None:
        for t in self._timers:
            self.destroy_timer(t)
        self._timers = []
        if self._sub is not None:
            self.destroy_subscription(self._sub)
            self._sub = None
        if self._guard is not None:
            self.destroy_guard_condition(self._guard)
            self._guard = None
        for pub in (self._pub, self._diag_pub):
            if pub is not None:
                self.destroy_publisher(pub)
        self._pub = self._diag_pub = None

    # -- data path --------------------------------------------------------------------------
    def _targets(self) -> dict[int, int] | None:
        with self._lock:
            return dict(self.gate.targets) if self.gate and self.gate.targets else None

    def _on_command(self, msg: JointState) -> None:
        if not self._active or self.gate is None:
            return
        t = self.get_clock().now().nanoseconds * 1e-9
        with self._lock:
            decision = self.gate.submit(t, list(msg.name), list(msg.position),
                                        list(msg.velocity))
        if not decision.accepted:
            self.get_logger().warning(f'joint_commands rejected, nothing sent: '
                                      f'{decision.reason}', throttle_duration_sec=1.0)
        elif decision.clamped:
            self.get_logger().warning(f'clamped to joint limits: {", ".join(decision.clamped)}',
                                      throttle_duration_sec=1.0)
        if decision.accepted:
            self._watchdog_fired = False

    def _watchdog(self) -> None:
        if not self._active or self.gate is None or self._watchdog_fired:
            return
        t = self.get_clock().now().nanoseconds * 1e-9
        with self._lock:
            if self.gate.last_command_time is None or not self.gate.expired(t):
                return
            self._watchdog_fired = True
            action = self.params['watchdog_action']
            if action == 'release':
                self.gate.forget()
        if action == 'release' and self.worker is not None:
            self.worker.request_release()
        self.get_logger().warning(
            f'no joint_commands for {self.params["command_timeout"]} s: '
            f'{"holding the last position" if action == "hold" else "releasing the servos"}',
            throttle_duration_sec=5.0)

    def _drain(self) -> None:
        if self.worker is None:
            return
        while True:
            try:
                item = self.worker.out.get_nowait()
            except queue.Empty:
                return
            if isinstance(item, WorkerEvent):
                self._on_event(item)
            else:
                self._publish(item)

    def _on_event(self, event: WorkerEvent) -> None:
        if event.kind == 'lost':
            self._lost = True
            self.get_logger().error(f'servo bus lost, reconnecting: {event.detail}',
                                    throttle_duration_sec=2.0)
        elif event.kind == 'error':
            self.get_logger().error(f'bus cycle failed: {event.detail}',
                                    throttle_duration_sec=2.0)
        elif event.kind == 'reconnected':
            self._lost = False
            self.get_logger().info(f'servo bus reconnected: {event.detail}')
        elif event.kind == 'crashed':
            self.get_logger().fatal(f'servo bus thread died, no more commands reach the bus: '
                                    f'{event.detail}')

    def _publish(self, sample: JointSample) -> None:
        result = sample.result
        self._durations.append(result.duration)
        self._wire.append(result.wire_time)
        if result.timeouts:
            assert self.calibration is not None
            names = [self.calibration.by_id[i].name for i in result.timeouts]
            self.get_logger().warning(f'no answer from {", ".join(names)}',
                                      throttle_duration_sec=2.0)
        if result.errors:
            self.get_logger().warning(f'corrupt replies: {result.errors}',
                                      throttle_duration_sec=2.0)
        if not sample.names or self._pub is None:
            return
        msg = JointState()
        age = max(0.0, time.monotonic() - sample.read_time) if math.isfinite(
            sample.read_time) else 0.0
        msg.header.stamp = (self.get_clock().now() - Duration(seconds=age)).to_msg()
        msg.name = list(sample.names)
        msg.position = list(sample.positions)
        if all(math.isfinite(v) for v in sample.velocities):
            msg.velocity = list(sample.velocities)
        self._pub.publish(msg)

    def _diagnostics(self) -> None:
        if self._diag_pub is None or self.calibration is None:
            return
        status = DiagnosticStatus(name='servo_bridge: servo bus',
                                  hardware_id=str(self.params['port']))
        worker = self.worker
        durations, self._durations = self._durations, []
        wire, self._wire = self._wire, []
        values = {'protocol': self.params['protocol'], 'active': str(self._active)}
        total_timeouts = 0
        if durations:
            mean = sum(durations) / len(durations)
            values['cycle_time_mean_ms'] = f'{mean * 1e3:.2f}'
            values['cycle_time_max_ms'] = f'{max(durations) * 1e3:.2f}'
            values['cycle_rate_hz'] = f'{len(durations) / self.params["diagnostics_period"]:.1f}'
            values['wire_time_ms'] = f'{sum(wire) / len(wire) * 1e3:.2f}'
            values['bus_utilisation'] = f'{sum(wire) / max(sum(durations), 1e-9):.3f}'
        if worker is not None:
            values['cycles'] = str(worker.cycles)
            values['reconnects'] = str(worker.reconnects)
            values['cycle_failures'] = str(worker.failures)
            values['implausible_readings'] = str(worker.implausible)
            values['samples_dropped'] = str(worker.dropped)
            values['bus_thread'] = 'running' if worker.alive else (
                f'dead: {worker.crash}' if worker.crash else 'stopped')
            for joint in self.calibration:
                n = worker.timeouts.get(joint.servo_id, 0)
                total_timeouts += n
                if n:
                    values[f'timeouts {joint.name} (id {joint.servo_id})'] = str(n)
                e = worker.errors.get(joint.servo_id, 0)
                if e:
                    values[f'errors {joint.name} (id {joint.servo_id})'] = str(e)
            values['timeouts_total'] = str(total_timeouts)
            values['errors_total'] = str(sum(worker.errors.values()))
        if self.gate is not None:
            values['commands_accepted'] = str(self.gate.accepted)
            values['commands_rejected'] = str(self.gate.rejected)
            values['joints_clamped'] = str(self.gate.clamped)
        values['watchdog'] = 'fired' if self._watchdog_fired else 'ok'
        if worker is not None and worker.crash:
            status.level, status.message = DiagnosticStatus.ERROR, 'bus thread died'
        elif self._lost:
            status.level, status.message = DiagnosticStatus.ERROR, 'port lost, reconnecting'
        elif total_timeouts or self._watchdog_fired:
            status.level, status.message = DiagnosticStatus.WARN, 'timeouts or stale commands'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'ok'
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


def _autostart(node: ServoBridgeNode) -> int:
    """Configure and activate the node if its ``autostart`` parameter says so; exit code."""
    if not node.params['autostart']:
        return 0
    if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
        node.get_logger().fatal('autostart: configure failed (see above); exiting')
        return 1
    if node.trigger_activate() != TransitionCallbackReturn.SUCCESS:
        node.get_logger().fatal('autostart: activate failed (see above); exiting')
        return 1
    return 0


def _release_bus(node: ServoBridgeNode) -> None:
    node._stop_worker()
    node._close_bus()


def main(args: list[str] | None = None) -> int:
    """Entry point: build the node, autostart it, spin; returns 1 if it cannot start."""
    return run_node('servo_bridge', ServoBridgeNode, (ParameterConfigError,), args,
                    start=_autostart, cleanup=_release_bus)
