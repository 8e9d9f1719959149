"""servo_bridge: lifecycle node between ``joint_commands`` / ``joint_states`` and a servo bus.

configure = port open and every servo answers a ping; activate = commands flow;
deactivate = hold (bus idle, servos keep their last goal); cleanup = port closed. With
``autostart`` (default) ``main`` runs configure and activate at start, since machines
without ros2cli have no other way to drive the transitions.

``joint_states`` carries only readings that passed the bus's frame checks
(:mod:`myrmex_hw.bus`) and the plausibility filter (:class:`myrmex_hw.bridge.ReadingFilter`);
a joint whose reading failed is left out of that cycle's message. ``/diagnostics`` is
checked every 0.1 s wall, after every faulty bus cycle and, on HMI, as soon as a servo's
reply slots pass on the wire empty or out of frame (mid-cycle), and published on change:
over the last second of cycles, ERROR when the port is lost, the bus thread died, or a servo
had half or more of its readings missing or rejected (:data:`ERROR_RATIO`); WARN from 5 %
(:data:`WARN_RATIO`), or when the command watchdog fired; OK otherwise, so it clears one
second after the fault ends.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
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
from myrmex_ros_util.diagnostics import DiagnosticsReporter, Status
from myrmex_ros_util.health import ERROR, OK, WARN, WindowedRate, level_from_ratio
from myrmex_ros_util.params import ParameterConfigError, ParamSpec, ParamTable
from myrmex_ros_util.spinning import run_node

__all__ = ['PARAMS', 'ServoBridgeNode', 'main']

#: Levels from the fraction of a servo's readings missing or rejected in the last second.
WARN_RATIO = 0.05  # HMI: any bad reading (1 of ~14 cycles); Dynamixel at 100 Hz: 5 of 100
ERROR_RATIO = 0.5  # the joint is missing from joint_states half the time or more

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
    ParamSpec('echo', 'auto', 'host reads back its own bytes: auto = HMI yes, Dynamixel no; '
              'single_wire = yes; none = no (words YAML cannot read as booleans)',
              choices=('auto', 'single_wire', 'none'), read_only=True),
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
    ParamSpec('max_joint_speed', 0.0, 'rad/s; a reading the servo cannot have reached at this '
              'speed from its last accepted one is rejected (0 = 1.1 x the servo speed of the '
              'robot description)', range=(0.0, 1000.0), read_only=True),
    ParamSpec('reading_tolerance', 0.05, 'rad of slack in judging a reading against the '
              "servo's speed and goals (backlash, load, read timing)", range=(0.0, 1.0),
              read_only=True),
    ParamSpec('diagnostics_period', 1.0, 'seconds between repeats of an unchanged '
              '/diagnostics status (a change is published at once)', range=(0.1, 60.0),
              read_only=True),
    ParamSpec('autostart', True, 'configure and activate at start', read_only=True),
    ParamSpec('release_on_shutdown', False, 'torque off when the node shuts down',
              read_only=True),
])


class ServoBridgeNode(LifecycleNode):
    """Lifecycle bridge; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('servo_bridge', **kwargs)
        self.params = PARAMS.declare(self, on_change=self._on_params)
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
        self._max_speed = 8.2
        self._diag: DiagnosticsReporter | None = None
        self._windows: dict[int, WindowedRate] = {}
        self._resyncs = WindowedRate(1.0)
        self._last_fault = ''
        self._missed: set[int] = set()  # servos counted as missing before their cycle ended

    def _on_params(self, values: Any) -> None:
        # command_timeout and reject_margin act in the gate; watchdog_action is read when the
        # watchdog fires. Every other parameter is read_only.
        with self._lock:
            if self.gate is not None:
                self.gate.command_timeout = float(values['command_timeout'])
                self.gate.reject_margin = float(values['reject_margin'])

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
            self._max_speed = p['max_joint_speed'] or 1.1 * model.max_joint_speed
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
        self._windows = {i: WindowedRate(1.0) for i in self.calibration.ids}
        self._diag = DiagnosticsReporter(self, 'servo_bridge: servo bus', str(p['port']),
                                         self._status, p['diagnostics_period'],
                                         publisher=self._diag_pub)
        self._timers = [self.create_timer(0.02, self._watchdog), self._diag.timer]
        self.get_logger().info(f'configured: {protocol} bus on {p["port"]}, '
                               f'{len(alive)} servos answer')
        return TransitionCallbackReturn.SUCCESS

    def _make_bus(self, protocol: str, cal: ServoCalibration) -> ServoBus:
        p = self.params
        if protocol == 'mock':
            return MockServoBus(cal.ids, {j.servo_id: j.center for j in cal}, max_step=20)
        baud = p['baudrate'] or DEFAULT_BAUD[protocol]
        echo = (protocol == 'hmi') if p['echo'] == 'auto' else p['echo'] == 'single_wire'
        if protocol == 'hmi':
            if not echo:
                msg = 'echo must be single_wire (or auto) for HMI: the bus is a single wire'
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
                                max_speed=self._max_speed,
                                tolerance=self.params['reading_tolerance'])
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
        self._diag = None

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
        elif event.kind == 'miss':
            # Counted now, so the status changes within the cycle that saw the silence.
            window = self._windows.get(event.servo)
            if window is not None and event.servo not in self._missed:
                window.add(time.monotonic(), bad=1)
                self._missed.add(event.servo)
                self._last_fault = 'no answer or a framing slip'
                if self._diag is not None:
                    self._diag.check()
        elif event.kind == 'crashed':
            self.get_logger().fatal(f'servo bus thread died, no more commands reach the bus: '
                                    f'{event.detail}')

    def _count(self, sample: JointSample) -> bool:
        # Window every servo's reading (good or missing/rejected); True if any was bad.
        result, wall = sample.result, time.monotonic()
        bad_ids = set(result.timeouts) | set(result.errors) | set(sample.implausible)
        for i, window in self._windows.items():
            if i in self._missed:
                continue  # already counted by its 'miss' event
            if i in bad_ids:
                window.add(wall, bad=1)
            elif i in result.positions:
                window.add(wall, good=1)
        self._missed.clear()
        self._resyncs.add(wall, good=1, bad=result.resyncs)
        if sample.implausible:
            self._last_fault = f'implausible reading: {next(iter(sample.implausible.values()))}'
        elif result.errors:
            self._last_fault = f'corrupt reply: {next(iter(result.errors.values()))}'
        elif result.timeouts:
            self._last_fault = 'no answer'
        return bool(bad_ids or result.resyncs)

    def _publish(self, sample: JointSample) -> None:
        result = sample.result
        self._durations.append(result.duration)
        self._wire.append(result.wire_time)
        assert self.calibration is not None
        if result.timeouts:
            names = [self.calibration.by_id[i].name for i in result.timeouts]
            self.get_logger().warning(f'no answer from {", ".join(names)}',
                                      throttle_duration_sec=2.0)
        if result.errors:
            self.get_logger().warning(f'corrupt replies: {result.errors}',
                                      throttle_duration_sec=2.0)
        if sample.implausible:
            self.get_logger().warning(
                'implausible readings left out of joint_states: ' + '; '.join(
                    f'{self.calibration.by_id[i].name}: {why}'
                    for i, why in sample.implausible.items()), throttle_duration_sec=2.0)
        if self._count(sample) and self._diag is not None:
            self._diag.check()  # a fault is on /diagnostics within the cycle that saw it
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

    def _status(self, now_ns: int) -> Status:
        assert self.calibration is not None
        wall = time.monotonic()
        worker = self.worker
        durations, self._durations = self._durations, []
        wire, self._wire = self._wire, []
        values: dict[str, object] = {'protocol': self.params['protocol'],
                                     'active': str(self._active)}
        if durations:
            values['cycle_time_mean_ms'] = f'{sum(durations) / len(durations) * 1e3:.2f}'
            values['cycle_time_max_ms'] = f'{max(durations) * 1e3:.2f}'
            values['wire_time_ms'] = f'{sum(wire) / len(wire) * 1e3:.2f}'
            values['bus_utilisation'] = f'{sum(wire) / max(sum(durations), 1e-9):.3f}'
        worst_ratio, worst_name, missing = 0.0, '', 0
        for joint in self.calibration:
            window = self._windows.get(joint.servo_id)
            if window is None:
                continue
            good, bad = window.counts(wall)
            ratio = window.bad_ratio(wall)
            if bad:
                key = f'bad_readings_1s {joint.name} (id {joint.servo_id})'
                values[key] = f'{bad}/{good + bad}'
            if good + bad and not good:
                missing += 1
            if ratio > worst_ratio:
                worst_ratio, worst_name = ratio, joint.name
        cycles, resyncs = self._resyncs.counts(wall)
        values['cycles_1s'] = cycles
        values['resyncs_1s'] = resyncs
        values['joints_missing_1s'] = missing
        if worker is not None:
            values['cycles'] = worker.cycles
            values['reconnects'] = worker.reconnects
            values['cycle_failures'] = worker.failures
            values['implausible_readings'] = worker.implausible
            values['reacquired'] = worker.filter.reacquired
            values['samples_dropped'] = worker.dropped
            values['bus_thread'] = 'running' if worker.alive else (
                f'dead: {worker.crash}' if worker.crash else 'stopped')
            values['timeouts_total'] = sum(worker.timeouts.values())
            values['errors_total'] = sum(worker.errors.values())
        if self.gate is not None:
            values['commands_accepted'] = self.gate.accepted
            values['commands_rejected'] = self.gate.rejected
            values['joints_clamped'] = self.gate.clamped
        values['watchdog'] = 'fired' if self._watchdog_fired else 'ok'
        if worker is not None and worker.crash:
            return ERROR, 'bus thread died', values
        if self._lost:
            return ERROR, 'port lost, reconnecting', values
        level = level_from_ratio(worst_ratio, WARN_RATIO, ERROR_RATIO)
        if level != OK:
            message = (f'{worst_name}: {worst_ratio:.0%} of readings missing or rejected in 1 s'
                       f'{f", {missing} joints without a reading" if missing else ""}'
                       f'{f", {resyncs} frame resyncs" if resyncs else ""}; '
                       f'last: {self._last_fault}')
            return (WARN if level == WARN else ERROR), message, values
        if self._watchdog_fired:
            return WARN, 'no joint_commands: watchdog fired', values
        return OK, 'ok', values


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
