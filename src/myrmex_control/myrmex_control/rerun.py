"""Offline re-run: the posture controller core over a bag's inputs, compared with its commands.

The ``posture_controller`` node publishes, per tick, ``posture/tick_inputs`` (format in
:mod:`myrmex_control.posture`): the tick time and the header stamp of every input sample the
tick used. For each recorded tick this module finds those exact messages in the bag, turns
them into core inputs the way the node does, runs :meth:`PostureCore.tick` with the state
carried from the previous tick, and compares the command with the ``joint_commands`` message
stamped with that tick time (positions and velocities). No DDS, no clock: the same code on
the same bag gives the same commands, to ``tolerance`` (1e-9 rad by default).

Parameters come from the table defaults, then the controller's parameter snapshot that
``myrmex_bag record`` stores (asked through the parameter services when the node appeared),
then every ``/parameter_events`` entry of the controller and every later snapshot, in time
order (the controller's send times; a snapshot's time is when the recorder asked), so runtime
gain changes are replayed between the ticks they fell between, then ``overrides``. A
declaration is a start-up value, applied in its place but not counted as a change.

The node's door is replayed with the parameters of the time: an ``imu/data`` or
``body_pose`` quaternion further than ``quat_tolerance`` from unit norm, a non-finite
``body_pose`` height, ``joint_states`` with a non-finite position and a non-finite
``gait/body_twist`` are refused (a refused ``joint_states`` is not merged); a ``body_pose`` is
clamped to ``pose_min_height``..``pose_max_height`` and ``+-pose_max_tilt``; every command is
rate-limited to the robot description's servo speed times ``period`` from the previous one,
and the limited command becomes the state, as the node does.

The core state (the last command and the legs in swing) is seeded from a recorded command:
the last one before the first tick record, or else the first tick's own (that tick is then
not compared), so a bag that starts after the controller did re-runs too. A tick naming an
input the bag lacks is not compared and re-seeds the state from its recorded command; it
fails the check unless the input predates or postdates its topic's recording (the recorder
had not subscribed yet, or had stopped) or ``max_unverified`` allows it.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
import math
import os
import sys
from typing import Any

import numpy as np

from myrmex_bag.decode import decoder, stamp_ns
from myrmex_bag.errors import BagError
from myrmex_bag.reader import BagReader
from myrmex_control.input_gate import (
    ReferenceLimits,
    clamp_reference,
    rate_limit,
    unit_quaternion,
)
from myrmex_control.posture import PostureCore
from myrmex_control.posture_io import input_from_msg, swing_mask
from myrmex_control.posture_params import TABLE, config_from_params
from myrmex_control.posture_types import INPUT_KEYS, BodyPoseRef, PostureInputs, PostureState
from myrmex_kinematics import load_model

__all__ = ['RerunReport', 'rerun_bag']

_KEYS_TOPICS = {
    'imu': 'imu/data',
    'joint_states': 'joint_states',
    'swing_targets': 'gait/swing_targets',
    'body_twist': 'gait/body_twist',
    'body_pose': 'body_pose',
}


@dataclass
class RerunReport:
    """Outcome of :func:`rerun_bag`.

    Attributes:
        ticks: tick records found in the bag.
        compared: ticks whose command was compared with a recorded ``joint_commands``.
        max_error: largest |difference| of a position (rad) or velocity (rad/s).
        mismatches: ``(tick_ns, error)`` of the ticks beyond the tolerance (first 20).
        missing_inputs: ``(tick_ns, key)`` of inputs named by a tick but absent from the bag,
            for ticks whose command the bag holds (those could not be checked).
        commands_not_recorded: ticks that produced a command the bag does not hold.
        resynced: ticks not checked because the state before them was unknown (the first
            tick with a recorded command, or one after a tick that could not be re-run); the
            state is seeded from their recorded command.
        outside_inputs: ticks at the start or end of the bag that used an input stamped before
            the first or after the last recorded message of its topic (the recorder had not
            yet subscribed, or had stopped); not checked, not a failure.
        snapshot: the controller's parameter snapshot was found in the bag.
        parameter_events: parameter changes of the controller replayed from the bag.
        tolerance: the comparison tolerance.
    """

    ticks: int = 0
    compared: int = 0
    max_error: float = 0.0
    mismatches: list[tuple[int, float]] = field(default_factory=list)
    missing_inputs: list[tuple[int, str]] = field(default_factory=list)
    commands_not_recorded: int = 0
    outside_inputs: int = 0
    resynced: int = 0
    snapshot: bool = False
    parameter_events: int = 0
    tolerance: float = 1e-9

    max_unverified: float = 0.0

    @property
    def unverified(self) -> int:
        """Ticks with a recorded command that could not be checked (an input was missing)."""
        return len({tick for tick, _ in self.missing_inputs})

    @property
    def passed(self) -> bool:
        """Every compared tick within tolerance, at least one compared, and at most
        ``max_unverified`` (a fraction) of the recorded commands left unchecked."""
        checked = self.compared + self.unverified
        return (self.compared > 0 and self.max_error <= self.tolerance and not self.mismatches
                and self.unverified <= self.max_unverified * checked)

    def summary(self) -> str:
        """A few lines for people."""
        lines = [
            f'ticks in bag: {self.ticks}, commands compared: {self.compared}, '
            f'max |error|: {self.max_error:.3g} (tolerance {self.tolerance:g})',
            f'parameters: {"snapshot from the bag" if self.snapshot else "table defaults"}, '
            f'{self.parameter_events} changes replayed',
        ]
        if self.resynced:
            lines.append(f'ticks that seed the state from their recorded command: '
                         f'{self.resynced} (not checked)')
        if self.outside_inputs:
            lines.append(f'ticks using inputs from before or after their recording: '
                         f'{self.outside_inputs} (not checked)')
        if self.unverified:
            checked = self.compared + self.unverified
            lines.append(f'ticks not checked (an input missing from the bag): '
                         f'{self.unverified} (allowed: {self.max_unverified:.0%} of {checked})')
        if self.commands_not_recorded:
            lines.append(f'ticks whose command is not in the bag: {self.commands_not_recorded}')
        for tick, key in self.missing_inputs[:5]:
            lines.append(f'tick {tick}: input {key} named but not in the bag')
        for tick, err in self.mismatches[:5]:
            lines.append(f'tick {tick}: |error| {err:.3g}')
        lines.append('PASS' if self.passed else 'FAIL')
        return '\n'.join(lines)


def _topic(namespace: str, name: str) -> str:
    ns = namespace.strip('/')
    return f'/{ns}/{name}' if ns else f'/{name}'


def _parameter_value(value: Any) -> Any:
    kinds = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
             5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
             8: 'double_array_value', 9: 'string_array_value'}
    attr = kinds.get(int(value.type))
    if attr is None:
        return None
    out = getattr(value, attr)
    return list(out) if isinstance(out, list | tuple) else out


class _Inputs:
    """Input samples of the bag, by input key and header stamp (ns), in recording order."""

    def __init__(self) -> None:
        self.by_stamp: dict[str, dict[int, list[tuple[int, Any]]]] = {
            k: {} for k in _KEYS_TOPICS}

    def add(self, key: str, stamp: int, log_time: int, sample: Any) -> None:
        self.by_stamp[key].setdefault(stamp, []).append((log_time, sample))

    def find(self, key: str, stamp: int, before_ns: int) -> Any:
        candidates = self.by_stamp[key].get(stamp, [])
        usable = [s for t, s in candidates if t <= before_ns] or [s for _, s in candidates]
        return usable[-1] if usable else None


def rerun_bag(bag_dir: str | os.PathLike[str], tolerance: float = 1e-9, namespace: str = '',
              overrides: Mapping[str, Any] | None = None, model: Any = None,
              max_unverified: float = 0.0) -> RerunReport:
    """Re-run the posture controller core over ``bag_dir`` and compare its commands.

    Args:
        bag_dir: a bag recorded with the controller's inputs, ``posture/tick_inputs`` and
            ``joint_commands``.
        tolerance: max allowed |difference| (rad, rad/s).
        namespace: namespace of the robot in the bag (``''`` for the root).
        overrides: parameter values applied on top of the bag's parameter events.
        model: robot model; default ``myrmex_kinematics.load_model()``.
        max_unverified: fraction of the recorded commands that may go unchecked because an
            input they used is missing from the bag (a recorder that lost messages).

    Raises:
        BagError: the bag has no ``posture/tick_inputs``.
    """
    reader = BagReader(bag_dir)
    topics = reader.topics
    tick_topic = _topic(namespace, 'posture/tick_inputs')
    cmd_topic = _topic(namespace, 'joint_commands')
    if tick_topic not in topics:
        msg = f"{bag_dir}: no {tick_topic} (record it with the controller's inputs)"
        raise BagError(msg)
    input_topics = {_topic(namespace, t): k for k, t in _KEYS_TOPICS.items()}
    node_name = _topic(namespace, 'posture_controller')
    wanted = [t for t in [tick_topic, cmd_topic, '/parameter_events', *input_topics]
              if t in topics]

    js_positions = np.full(18, math.nan)
    js_efforts = np.full(18, math.nan)
    inputs = _Inputs()
    commands: dict[int, Any] = {}
    stamp_range: dict[str, tuple[int, int]] = {}
    ticks: list[tuple[int, int, Any]] = []
    events: list[tuple[int, dict[str, Any]]] = []
    received: list[tuple[str, int, int, Any]] = []  # (key, stamp, log time, message)
    changes = 0
    for message in reader.messages(wanted):
        decoded = decoder(topics[message.topic].type)(message.data)
        if message.topic == tick_topic:
            ticks.append((message.log_time_ns, message.publish_time_ns, decoded))
        elif message.topic == cmd_topic:
            stamp = stamp_ns(decoded)
            assert stamp is not None
            commands[stamp] = decoded
        elif message.topic == '/parameter_events':
            if decoded.node == node_name:
                # Ordered against ticks by the controller's own send times: two topics of
                # one process may arrive at the recorder in either order. A declaration
                # states a start-up value: applied in its place, but not a change.
                events.append((message.publish_time_ns, {
                    p.name: _parameter_value(p.value)
                    for p in [*decoded.new_parameters, *decoded.changed_parameters]}))
                changes += len(decoded.changed_parameters)
        else:
            key = input_topics[message.topic]
            stamp = stamp_ns(decoded)
            assert stamp is not None
            low, high = stamp_range.get(key, (stamp, stamp))
            stamp_range[key] = (min(low, stamp), max(high, stamp))
            received.append((key, stamp, message.log_time_ns, decoded))

    snapshots = [(t, v) for t, node, v in reader.parameter_snapshots() if node == node_name]
    report = RerunReport(ticks=len(ticks), tolerance=tolerance, max_unverified=max_unverified,
                         parameter_events=changes)
    # Every snapshot takes its place among the events too (stamped when the recorder asked,
    # on the system clock like the controller's send times), the first one also serving as
    # the start values: a declaration recorded before it does not undo a change it holds but
    # the bag missed, and a recorded declaration gives the ticks before a change recorded
    # ahead of a late snapshot their start value.
    events.extend(snapshots)
    events.sort(key=lambda e: e[0])
    robot = model if model is not None else load_model()
    initial: dict[str, Any] = dict(TABLE.defaults())
    if snapshots:
        initial.update({k: v for k, v in snapshots[0][1].items() if k in initial})
        report.snapshot = True
    door_values = _Parameters(initial, events, overrides)
    for key, stamp, log_time, decoded in received:
        sample = _through_door(key, decoded, door_values.at(log_time), js_positions, js_efforts)
        if sample is not None:
            inputs.add(key, stamp, log_time, sample)
    values = _Parameters(initial, events, overrides)
    max_speed = float(robot.max_joint_speed)

    # Whether the bag holds the controller's first tick cannot be told from the bag, so the
    # state is unknown until a recorded command seeds it: the first tick with a recorded
    # command (or one recorded before the first tick record) seeds it and is not compared;
    # a tick that cannot be re-run makes it unknown again.
    state = PostureState()
    state_known = False
    if ticks:
        first_tick = int(ticks[0][2].message)
        earlier = [s for s in commands if s < first_tick]
        if earlier:
            state = _seed(commands[max(earlier)], None)
            state_known = True
    core = None
    core_config = None
    for log_time, publish_time, record in ticks:
        tick_ns = int(record.message)
        stamps = {kv.key: kv.value for kv in record.values}
        merged = values.at(publish_time)
        config = config_from_params(merged)
        if core is None or config != core_config:
            core, core_config = PostureCore(robot, config), config
        used: dict[str, Any] = {}
        missing = []
        outside = True
        for key in INPUT_KEYS:
            value = stamps.get(key, 'none')
            if value == 'none':
                used[key] = None
                continue
            sample = inputs.find(key, int(value), log_time)
            if sample is None:
                missing.append(key)
                span = stamp_range.get(key)
                outside = outside and (span is None or not span[0] <= int(value) <= span[1])
            used[key] = sample
        recorded = commands.get(tick_ns)
        if missing or not state_known:
            if recorded is None:
                state_known = False
                continue
            if not missing:
                report.resynced += 1
            elif outside:  # before the recording of that input began, or after it ended
                report.outside_inputs += 1
            else:
                report.missing_inputs.extend((tick_ns, key) for key in missing)
            state = _seed(recorded, used['swing_targets'])
            state_known = True
            continue
        q_before = state.q_cmd
        if q_before is None and used['joint_states'] is not None:
            q_before = used['joint_states'].q
        cmd, state = core.tick(tick_ns * 1e-9, state, PostureInputs(**used))
        if cmd.q is not None and q_before is not None:
            # The node's output limit: no joint moves more than the servo can in one period.
            period = float(merged['period'])
            q_lim, n_cut = rate_limit(cmd.q, q_before, max_speed * period)
            if n_cut:
                cmd = replace(cmd, q=q_lim, qdot=(q_lim - q_before) / period)
                state = replace(state, q_cmd=q_lim)
        if recorded is None:
            if cmd.q is not None:
                report.commands_not_recorded += 1
            continue
        if cmd.q is None:
            err = math.inf
        else:
            err = max(
                float(np.max(np.abs(np.asarray(recorded.position, dtype=float)
                                    - cmd.q.reshape(18)))),
                float(np.max(np.abs(np.asarray(recorded.velocity, dtype=float)
                                    - cmd.qdot.reshape(18)))) if len(recorded.velocity) else 0.0)
        report.compared += 1
        report.max_error = max(report.max_error, err)
        if err > tolerance and len(report.mismatches) < 20:
            report.mismatches.append((tick_ns, err))
    return report


class _Parameters:
    """The controller's parameter values over time: ``initial``, then ``events`` (sorted by
    time) up to the time asked, then ``overrides``. Times asked must not decrease."""

    def __init__(self, initial: Mapping[str, Any], events: Sequence[tuple[int, dict[str, Any]]],
                 overrides: Mapping[str, Any] | None) -> None:
        self._values = dict(initial)
        self._events = events
        self._next = 0
        self._overrides = dict(overrides or {})

    def at(self, t_ns: int) -> dict[str, Any]:
        while self._next < len(self._events) and self._events[self._next][0] <= t_ns:
            self._values.update({k: v for k, v in self._events[self._next][1].items()
                                 if k in self._values})
            self._next += 1
        merged = dict(self._values)
        merged.update(self._overrides)
        return merged


def _through_door(key: str, msg: Any, params: Mapping[str, Any], positions: Any,
                  efforts: Any) -> Any:
    """The core input the node stores for ``msg`` (as its callbacks do), or None if refused."""
    if key in ('imu', 'body_pose'):
        o = msg.orientation if key == 'imu' else msg.pose.orientation
        q, _ = unit_quaternion(o.x, o.y, o.z, o.w, float(params['quat_tolerance']))
        if q is None:
            return None
    if key == 'joint_states' and not all(math.isfinite(p) for p in msg.position):
        return None
    if key == 'body_twist':
        lin, ang = msg.twist.linear, msg.twist.angular
        if not all(math.isfinite(v) for v in (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)):
            return None
    if key == 'body_pose' and math.isinf(float(msg.pose.position.z)):
        return None
    sample = input_from_msg(key, msg, positions, efforts)
    if key == 'body_pose' and sample is not None:
        limits = ReferenceLimits(float(params['pose_min_height']),
                                 float(params['pose_max_height']),
                                 float(params['pose_max_tilt']))
        height, roll, pitch, note = clamp_reference(sample.height, sample.roll, sample.pitch,
                                                    limits)
        if note:
            sample = BodyPoseRef(sample.stamp, height, roll, pitch)
    return sample


def _seed(command: Any, swing: Any) -> PostureState:
    """The core state after a tick that published ``command`` with ``swing`` targets in use."""
    mask = swing_mask(swing.targets) if swing is not None else np.zeros(6, dtype=bool)
    return PostureState(q_cmd=np.array(command.position, dtype=float).reshape(6, 3),
                        swing_mask=mask)


def parser() -> argparse.ArgumentParser:
    """The command line of ``posture_rerun``."""
    parser = argparse.ArgumentParser(
        prog='posture_rerun',
        description='Re-run the posture controller core over a bag offline and compare with '
                    'its recorded joint_commands.')
    parser.add_argument('bag', help='a bag directory written by myrmex_bag record')
    parser.add_argument('--tolerance', type=float, default=1e-9, help='max |difference|, rad')
    parser.add_argument('--namespace', default='', help='namespace the bag was recorded in')
    parser.add_argument('--max-unverified', type=float, default=0.0,
                        help='fraction of recorded commands that may go unchecked because the '
                             'bag lacks an input they used (default 0)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``posture_rerun``: 0 if every compared tick matched, 3 if not, 2 on error."""
    args = parser().parse_args(argv)
    try:
        report = rerun_bag(args.bag, tolerance=args.tolerance, namespace=args.namespace,
                           max_unverified=args.max_unverified)
    except BagError as exc:
        sys.stderr.write(f'posture_rerun: {exc}\n')
        return 2
    sys.stdout.write(report.summary() + '\n')
    return 0 if report.passed else 3


if __name__ == '__main__':
    sys.exit(main())
