"""Core of the servo bridge: command validation, watchdog and the bus worker thread.

No ROS here. The node passes the time (its clock, sim-time aware) into
:class:`CommandGate`; :class:`BusWorker` owns the bus in a dedicated thread, takes the
latest targets from the gate and hands every cycle's result back through a queue, so the
executor never waits on the serial line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import contextlib
from dataclasses import dataclass, field
import math
import queue
import threading
import time

import numpy as np
from numpy.typing import NDArray

from myrmex_hw.bus import CycleResult, ServoBus
from myrmex_hw.calibration import JOINT_NAMES, ServoCalibration
from myrmex_hw.errors import CalibrationError, HwError, TransportError

__all__ = ['PENDING', 'BusWorker', 'CommandGate', 'GateDecision', 'JointSample',
           'ReadingFilter', 'WorkerEvent']


@dataclass(frozen=True)
class GateDecision:
    """Outcome of one command.

    Attributes:
        accepted: the command is valid; ``ticks`` were adopted as the new targets.
        reason: why it was rejected (empty when accepted).
        clamped: joints clamped to their limits.
        ticks: servo id -> tick of every joint in the command.
    """

    accepted: bool
    reason: str = ''
    clamped: tuple[str, ...] = ()
    ticks: dict[int, int] = field(default_factory=dict)


class CommandGate:
    """Validates joint commands, clamps them to the limits and keeps the watchdog.

    Args:
        calibration: the bus calibration.
        lower: (18,) lower joint limits (rad), :data:`JOINT_NAMES` order.
        upper: (18,) upper joint limits (rad).
        reject_margin: a value further than this outside a limit (rad) is rejected rather
            than clamped: it is a wrong command, not a rounding excursion.
        command_timeout: seconds without a valid command before the watchdog fires.
    """

    def __init__(self, calibration: ServoCalibration, lower: Sequence[float],
                 upper: Sequence[float], reject_margin: float = 0.2,
                 command_timeout: float = 0.5) -> None:
        lo = np.asarray(lower, float).reshape(-1)
        hi = np.asarray(upper, float).reshape(-1)
        if lo.shape != (18,) or hi.shape != (18,):
            msg = 'joint limits must have 18 entries each'
            raise CalibrationError(msg)
        self.calibration = calibration
        self.limits: dict[str, tuple[float, float]] = {}
        for k, name in enumerate(JOINT_NAMES):
            s_lo, s_hi = calibration.by_name[name].servo_limits()
            low, high = max(lo[k], s_lo), min(hi[k], s_hi)
            if not low < high:
                msg = (f'{name}: joint limits [{lo[k]:.3f}, {hi[k]:.3f}] rad and servo range '
                       f'[{s_lo:.3f}, {s_hi:.3f}] rad do not overlap; check the calibration')
                raise CalibrationError(msg)
            self.limits[name] = (low, high)
        self.reject_margin = reject_margin
        self.command_timeout = command_timeout
        self.targets: dict[int, int] = {}
        self.last_command_time: float | None = None
        self.accepted = 0
        self.rejected = 0
        self.clamped = 0

    def submit(self, t: float, names: Sequence[str], positions: Sequence[float],
               velocities: Sequence[float] = ()) -> GateDecision:
        """Check one command received at time ``t`` (s); adopt it if valid.

        Args:
            t: receive time (node clock, s).
            names: joint names.
            positions: joint angles (rad), same length as ``names``.
            velocities: optional joint rates (rad/s); checked for finiteness only.
        """
        decision = self._check(names, positions, velocities)
        if decision.accepted:
            self.targets.update(decision.ticks)
            self.last_command_time = t
            self.accepted += 1
            self.clamped += len(decision.clamped)
        else:
            self.rejected += 1
        return decision

    def _check(self, names: Sequence[str], positions: Sequence[float],
               velocities: Sequence[float]) -> GateDecision:
        if len(names) != len(positions):
            return GateDecision(False, f'{len(names)} names but {len(positions)} positions')
        if not names:
            return GateDecision(False, 'no joints in the command')
        if len(set(names)) != len(names):
            return GateDecision(False, 'a joint is named twice')
        unknown = [n for n in names if n not in self.limits]
        if unknown:
            return GateDecision(False, f'unknown joints: {", ".join(unknown)}')
        if velocities and len(velocities) != len(names):
            return GateDecision(False, f'{len(names)} names but {len(velocities)} velocities')
        for name, v in zip(names, velocities, strict=False):
            if not math.isfinite(v):
                return GateDecision(False, f'{name}: velocity {v!r} is not finite')
        ticks: dict[int, int] = {}
        clamped: list[str] = []
        for name, value in zip(names, positions, strict=True):
            q = float(value)
            if not math.isfinite(q):
                return GateDecision(False, f'{name}: position {q!r} is not finite')
            low, high = self.limits[name]
            if q < low - self.reject_margin or q > high + self.reject_margin:
                return GateDecision(False, f'{name}: {q:.4f} rad is outside the limits '
                                           f'[{low:.4f}, {high:.4f}] by more than '
                                           f'{self.reject_margin} rad')
            if q < low or q > high:
                clamped.append(name)
                q = min(max(q, low), high)
            joint = self.calibration.by_name[name]
            ticks[joint.servo_id] = joint.to_tick(q)
        return GateDecision(True, '', tuple(clamped), ticks)

    def expired(self, t: float) -> bool:
        """True when no valid command arrived for ``command_timeout`` s before ``t``."""
        return self.last_command_time is None or t - self.last_command_time > self.command_timeout

    def forget(self) -> None:
        """Drop the targets (after release or deactivate): hold without commanding."""
        self.targets = {}
        self.last_command_time = None


#: :meth:`ReadingFilter.judge` of a servo's first reading, before a second confirms it.
PENDING = 'pending'


@dataclass
class _Reference:
    t: float  # s, when the accepted reading was taken
    q: float  # rad, the accepted reading
    low: float  # rad, the range the goals since then span (the reading included)
    high: float


@dataclass
class _Candidate:
    t: float
    q: float
    count: int
    commanded: bool = False  # a goal was written while it waited


class ReadingFilter:
    """Plausibility of servo readings against the servo's speed and its goals.

    A reading of a servo is accepted when it is within ``max_speed * dt + tolerance`` of
    the last accepted reading (``dt`` since that reading) and inside the range spanned by
    that reading and every goal written since, widened by ``tolerance`` (a servo moves
    towards its goal, not away from it). Only accepted readings become the reference, so a
    corrupt value never moves it, however often it repeats. A servo the bridge does not
    command (released, or before its first goal) and that something else moved (by hand) is
    followed again once ``confirm`` consecutive rejected readings agree with each other at the
    servo's speed; while goals are written, readings outside the range stay rejected (the
    joint is missing from ``joint_states`` and diagnostics say so). A servo's first reading
    needs a second that agrees with it.

    Args:
        max_speed: the servo's speed, rad/s.
        tolerance: rad, for gear backlash, load and the host's timing of the reading.
        confirm: agreeing readings that re-establish the reference.
    """

    def __init__(self, max_speed: float, tolerance: float = 0.05, confirm: int = 3) -> None:
        self.max_speed = max_speed
        self.tolerance = tolerance
        self.confirm = confirm
        self._ref: dict[int, _Reference] = {}
        self._cand: dict[int, _Candidate] = {}
        self._goal: dict[int, float] = {}
        self.reacquired = 0

    def goal(self, servo: int, q: float) -> None:
        """A goal (rad) written to ``servo``."""
        self._goal[servo] = q
        cand = self._cand.get(servo)
        if cand is not None:
            cand.commanded = True
        ref = self._ref.get(servo)
        if ref is not None:
            ref.low, ref.high = min(ref.low, q), max(ref.high, q)

    def forget(self) -> None:
        """Drop every reference (the port was lost: anything may have happened)."""
        self._ref.clear()
        self._cand.clear()

    def reference(self, servo: int) -> tuple[float, float] | None:
        """(t, q) of the last accepted reading of ``servo``."""
        ref = self._ref.get(servo)
        return None if ref is None else (ref.t, ref.q)

    def judge(self, servo: int, t: float, q: float) -> str:
        """Judge the reading ``q`` (rad) of ``servo`` at ``t`` (s).

        Returns '' when accepted, :data:`PENDING` for a first reading awaiting its
        confirmation, otherwise why the reading is implausible.
        """
        ref = self._ref.get(servo)
        if ref is not None:
            reach = self.max_speed * max(0.0, t - ref.t) + self.tolerance
            inside = ref.low - self.tolerance <= q <= ref.high + self.tolerance
            if abs(q - ref.q) <= reach and inside:
                self._accept(servo, t, q)
                return ''
            reason = (f'reading {q:.3f} rad: the servo was at {ref.q:.3f} rad {t - ref.t:.3f} s '
                      f'ago, its goals span [{ref.low:.3f}, {ref.high:.3f}] rad, and it moves at '
                      f'most {self.max_speed:.2f} rad/s')
        else:
            reason = PENDING
        cand = self._cand.get(servo)
        if cand is not None and abs(q - cand.q) <= (
                self.max_speed * max(0.0, t - cand.t) + self.tolerance):
            cand = _Candidate(t, q, cand.count + 1, cand.commanded)
        else:
            cand = _Candidate(t, q, 1)
        self._cand[servo] = cand
        if ref is not None and cand.commanded:
            return reason
        if cand.count >= (self.confirm if ref is not None else 2):
            if ref is not None:
                self.reacquired += 1
            self._accept(servo, t, q)
            return ''
        return reason

    def _accept(self, servo: int, t: float, q: float) -> None:
        goal = self._goal.get(servo, q)
        self._ref[servo] = _Reference(t, q, min(q, goal), max(q, goal))
        self._cand.pop(servo, None)


@dataclass(frozen=True)
class JointSample:
    """Joint positions read in one cycle (radians), only joints that answered validly.

    Attributes:
        names: joint names.
        positions: joint angles (rad).
        velocities: finite-difference rates (rad/s), NaN when unknown.
        result: the raw bus cycle.
        read_time: ``time.monotonic()`` when the cycle's replies were read (s).
        implausible: servo id -> why its reading was rejected by the :class:`ReadingFilter`.
    """

    names: tuple[str, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    result: CycleResult
    read_time: float = math.nan
    implausible: dict[int, str] = field(default_factory=dict)


@dataclass(frozen=True)
class WorkerEvent:
    """A change of the worker's state: ``lost``, ``reconnected``, ``error`` or ``crashed``; or
    ``miss``: ``servo``'s reply is missing or unusable, known before its cycle ends (its
    sample follows)."""

    kind: str
    detail: str = ''
    servo: int = 0


Targets = Callable[[], dict[int, int] | None]


class BusWorker:
    """Runs bus cycles in its own thread.

    Each cycle writes ``targets()`` (a snapshot; ``None`` or empty = read only) and puts a
    :class:`JointSample` on :attr:`out`. A lost port puts a ``lost`` event, then the
    worker retries to open it every ``reconnect_period`` s; on success it pings and
    resumes. ``notify`` is called after anything is queued (the node's guard condition).

    Args:
        bus: the servo bus (already open).
        calibration: joint <-> servo mapping.
        targets: callable returning the current targets (thread-safe snapshot).
        period: minimum cycle period (s); 0 runs cycles back to back.
        reconnect_period: seconds between reopen attempts.
        notify: called from the worker thread when output is queued.
        max_speed: the servo speed (rad/s) readings are judged against
            (:class:`ReadingFilter`).
        tolerance: rad of slack in that judgement.
    """

    def __init__(self, bus: ServoBus, calibration: ServoCalibration, targets: Targets,
                 period: float = 0.0, reconnect_period: float = 0.5,
                 notify: Callable[[], None] | None = None, max_speed: float = 8.2,
                 tolerance: float = 0.05) -> None:
        self.bus = bus
        self.calibration = calibration
        self.targets = targets
        self.period = period
        self.reconnect_period = reconnect_period
        self.notify = notify or (lambda: None)
        self.max_speed = max_speed
        self.filter = ReadingFilter(max_speed, tolerance)
        self.out: queue.Queue[JointSample | WorkerEvent] = queue.Queue(maxsize=1000)
        self.dropped = 0
        self.crash = ''
        self.cycles = 0
        self.timeouts: dict[int, int] = dict.fromkeys(calibration.ids, 0)
        self.errors: dict[int, int] = dict.fromkeys(calibration.ids, 0)
        self.implausible = 0
        self.reconnects = 0
        self.failures = 0
        self.connected = True
        self.last_error = ''
        self._release = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        bus.on_miss = self._miss

    def _miss(self, servo: int) -> None:
        self._put(WorkerEvent('miss', servo=servo))

    def start(self) -> None:
        """Start the thread."""
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='servo-bus', daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop after the current cycle."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def request_release(self) -> None:
        """Ask for torque off at the start of the next cycle."""
        self._release.set()

    @property
    def alive(self) -> bool:
        """Whether the bus thread is running."""
        return self._thread is not None and self._thread.is_alive()

    def _put(self, item: JointSample | WorkerEvent) -> None:
        if self.out.full():
            self._drop_oldest_sample()
        with contextlib.suppress(queue.Full):
            self.out.put_nowait(item)
        self.notify()

    def _drop_oldest_sample(self) -> None:
        """Make room when the node does not drain: a stale reading is worthless, but an event
        (a lost port) must still be reported, so only the oldest sample goes (counted)."""
        events: list[WorkerEvent] = []
        while True:
            try:
                oldest = self.out.get_nowait()
            except queue.Empty:
                break
            if isinstance(oldest, JointSample):
                self.dropped += 1
                break
            events.append(oldest)
        for event in events:
            self.out.put_nowait(event)

    def _run(self) -> None:
        try:
            self._cycle_forever()
        except Exception as exc:
            # A bug below the codecs (they raise HwError): the thread ends, the servos hold
            # their last target by themselves, and the node reports it as an error.
            self.crash = f'{type(exc).__name__}: {exc}'
            self._put(WorkerEvent('crashed', self.crash))

    def _cycle_forever(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                if not self.connected:
                    self._reconnect()
                    continue
                if self._release.is_set():
                    self._release.clear()
                    self.bus.release()
                targets = self.targets()
                self._note_goals(targets)
                result = self.bus.cycle(targets)
            except TransportError as exc:
                self.bus.close()
                self.connected = False
                self.last_error = str(exc)
                self.filter.forget()
                self._put(WorkerEvent('lost', str(exc)))
                continue
            except HwError as exc:
                # A codec refused a frame: nothing was sent for it. Report, keep cycling.
                self.failures += 1
                self.last_error = str(exc)
                self._put(WorkerEvent('error', str(exc)))
                self._stop.wait(0.1)
                continue
            self.cycles += 1
            self._put(self._sample(result, time.monotonic()))
            if self.period > 0:
                next_t += self.period
                delay = next_t - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_t = time.monotonic()

    def _reconnect(self) -> None:
        if self._stop.wait(self.reconnect_period):
            return
        try:
            self.bus.open()
            alive = self.bus.ping()
        except TransportError as exc:
            self.bus.close()
            self.last_error = str(exc)
            return
        self.connected = True
        self.reconnects += 1
        self._put(WorkerEvent('reconnected', f'{len(alive)} of {len(self.bus.ids)} servos answer'))

    def _note_goals(self, targets: dict[int, int] | None) -> None:
        for i, tick in (targets or {}).items():
            joint = self.calibration.by_id.get(i)
            if joint is not None:
                self.filter.goal(i, joint.to_rad(tick))

    def _sample(self, result: CycleResult, t: float) -> JointSample:
        for i in result.timeouts:
            self.timeouts[i] = self.timeouts.get(i, 0) + 1
        for i in result.errors:
            self.errors[i] = self.errors.get(i, 0) + 1
        names, pos, vel = [], [], []
        implausible: dict[int, str] = {}
        for joint in self.calibration:
            tick = result.positions.get(joint.servo_id)
            if tick is None:
                continue
            q = joint.to_rad(tick)
            prev = self.filter.reference(joint.servo_id)
            # No checksum protects an HMI reply: a reading the servo cannot have reached
            # from its last accepted one is a corrupted value, not motion.
            reason = self.filter.judge(joint.servo_id, t, q)
            if reason == PENDING:
                continue
            if reason:
                self.implausible += 1
                implausible[joint.servo_id] = reason
                continue
            v = math.nan
            if prev is not None and t > prev[0]:
                v = (q - prev[1]) / (t - prev[0])
            names.append(joint.name)
            pos.append(q)
            vel.append(v)
        return JointSample(tuple(names), tuple(pos), tuple(vel), result, t, implausible)


def limits_from_model(q_lower: NDArray[np.float64],
                      q_upper: NDArray[np.float64]) -> tuple[list[float], list[float]]:
    """(6, 3) model limits to (18,) lists in :data:`JOINT_NAMES` order."""
    return (np.asarray(q_lower, float).reshape(18).tolist(),
            np.asarray(q_upper, float).reshape(18).tolist())
