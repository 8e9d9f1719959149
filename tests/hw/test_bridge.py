"""Bridge core: command validation, clamping, watchdog, and the bus worker thread."""

from __future__ import annotations

import math
import queue
import re
import time

import pytest

from myrmex_hw.bridge import BusWorker, CommandGate, JointSample, WorkerEvent
from myrmex_hw.bus import CycleResult, MockServoBus
from myrmex_hw.calibration import JOINT_NAMES, load_calibration
from myrmex_hw.errors import CalibrationError, TransportError

LOWER = [-1.0] * 18
UPPER = [1.0] * 18


@pytest.fixture
def gate():
    return CommandGate(load_calibration(None, 'hmi'), LOWER, UPPER, reject_margin=0.2,
                       command_timeout=0.5)


def test_valid_command_becomes_ticks(gate):
    d = gate.submit(1.0, list(JOINT_NAMES), [0.1] * 18)
    assert d.accepted and not d.clamped
    assert gate.targets == dict.fromkeys(range(1, 19), round(1500 + 0.1 * 572.9578))


def test_small_excursion_is_clamped(gate):
    d = gate.submit(1.0, ['leg1_thigh'], [1.1])
    assert d.accepted and d.clamped == ('leg1_thigh',)
    assert gate.targets[1] == round(1500 + 572.9578)


@pytest.mark.parametrize(('names', 'positions', 'velocities', 'reason'), [
    (['leg1_thigh'], [math.nan], [], r'leg1_thigh: position nan is not finite'),
    (['leg1_thigh'], [math.inf], [], r'leg1_thigh: position inf is not finite'),
    (['leg7_thigh'], [0.0], [], r'unknown joints: leg7_thigh'),
    (['leg1_thigh'], [1.5], [], r'leg1_thigh: 1.5000 rad is outside the limits'),
    (['leg1_thigh', 'leg1_femur'], [0.0], [], r'3 names but 2 positions'),
    (['leg1_thigh', 'leg1_thigh'], [0.0, 0.0], [], r'a joint is named twice'),
    (['leg1_thigh'], [0.0], [math.nan], r'leg1_thigh: velocity nan is not finite'),
    ([], [], [], r'no joints'),
])
def test_invalid_commands_are_rejected_whole(gate, names, positions, velocities, reason):
    gate.submit(0.0, ['leg1_thigh', 'leg2_thigh'], [0.2, 0.2])
    before = dict(gate.targets)
    # A bad entry poisons the whole message: the valid joints in it are not sent either.
    d = gate.submit(1.0, [*names, 'leg2_thigh'] if names else names,
                    [*positions, 0.5] if names else positions,
                    [*velocities, 0.0] if velocities else velocities)
    assert not d.accepted
    assert re.search(reason, d.reason)
    assert gate.targets == before
    assert gate.rejected == 1


def test_watchdog(gate):
    assert gate.expired(0.0)
    gate.submit(10.0, ['leg1_thigh'], [0.0])
    assert not gate.expired(10.4)
    assert gate.expired(10.6)
    gate.submit(10.7, ['leg1_thigh'], [math.nan])  # an invalid command does not feed it
    assert gate.expired(10.8)


def test_limits_that_do_not_overlap_the_servo_range():
    with pytest.raises(CalibrationError, match=r'leg1_thigh: joint limits \[2.000, 3.000\]'):
        CommandGate(load_calibration(None, 'hmi'), [2.0] + LOWER[1:], [3.0] + UPPER[1:])


def drain(worker: BusWorker, n: int, timeout: float = 5.0) -> list:
    items = []
    deadline = time.monotonic() + timeout
    while len(items) < n and time.monotonic() < deadline:
        try:
            items.append(worker.out.get(timeout=0.1))
        except queue.Empty:
            pass
    return items


def test_worker_cycles_and_converts():
    cal = load_calibration(None, 'mock')
    bus = MockServoBus(cal.ids, 2048, max_step=10)
    bus.open()
    targets = dict.fromkeys(cal.ids, 2148)
    worker = BusWorker(bus, cal, lambda: targets, period=0.005)
    worker.start()
    try:
        samples = [s for s in drain(worker, 15) if isinstance(s, JointSample)]
    finally:
        worker.stop()
    # A servo's first reading is published once a second one confirms it.
    assert samples[0].names == () and samples[1].names == JOINT_NAMES
    assert samples[-1].positions[0] == pytest.approx(100 / 651.8986)
    assert all(math.isfinite(v) for v in samples[-1].velocities)
    assert bus.log and all(t == targets for t in bus.log)


class FlakyBus(MockServoBus):
    """A mock bus whose port is lost once, and whose replies can be corrupted."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.lose_at = 3
        self.corrupt_at = -1
        self.n = 0

    def cycle(self, targets):
        self.n += 1
        if self.n == self.lose_at:
            self.is_open = False
            msg = 'serial port /dev/ttyUSB0 lost: unplugged'
            raise TransportError(msg)
        result = super().cycle(targets)
        if self.n == self.corrupt_at:
            result.positions[1] += 1000  # a flipped high bit in an unprotected reply
        return result


def test_worker_survives_port_loss_and_filters_jumps():
    cal = load_calibration(None, 'mock')
    bus = FlakyBus(cal.ids, 2048)
    bus.corrupt_at = 6
    bus.open()
    worker = BusWorker(bus, cal, lambda: None, period=0.01, reconnect_period=0.05)
    worker.start()
    try:
        items = drain(worker, 10)
    finally:
        worker.stop()
    kinds = [i.kind for i in items if isinstance(i, WorkerEvent)]
    assert kinds == ['lost', 'reconnected']
    samples = [i for i in items if isinstance(i, JointSample)]
    assert all(p == pytest.approx(0.0) for s in samples for p in s.positions)
    assert worker.implausible == 1 and worker.reconnects == 1


def test_cycle_result_defaults():
    r = CycleResult()
    assert r.positions == {} and r.timeouts == [] and r.errors == {}


class RefusingBus(MockServoBus):
    """A bus whose codec refuses one cycle's frame."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.n = 0

    def cycle(self, targets):
        self.n += 1
        if self.n == 2:
            from myrmex_hw.errors import HmiProtocolError

            msg = 'HMI position of servo 1 must be 0..65535, got 70000'
            raise HmiProtocolError(msg)
        return super().cycle(targets)


def test_worker_survives_a_codec_error():
    cal = load_calibration(None, 'mock')
    bus = RefusingBus(cal.ids, 2048)
    bus.open()
    worker = BusWorker(bus, cal, lambda: None, period=0.01)
    worker.start()
    try:
        items = drain(worker, 6)
    finally:
        worker.stop()
    assert [i.kind for i in items if isinstance(i, WorkerEvent)] == ['error']
    assert worker.failures == 1 and sum(isinstance(i, JointSample) for i in items) == 5


def test_worker_queue_drops_oldest_samples_never_events_with_a_scripted_bus() -> None:
    # The scripted bus cannot be starved of a consumer on demand otherwise; it stands in
    # for a node that stopped draining.
    from myrmex_hw.bus import CycleResult

    worker = BusWorker.__new__(BusWorker)
    worker.out = __import__('queue').Queue(maxsize=3)
    worker.dropped = 0
    worker.notify = lambda: None
    result = CycleResult()

    def sample(k: float) -> JointSample:
        return JointSample(('leg1_thigh',), (k,), (0.0,), result, k)

    worker._put(WorkerEvent('lost', 'unplugged'))
    for k in range(4):
        worker._put(sample(float(k)))
    items = [worker.out.get_nowait() for _ in range(worker.out.qsize())]
    assert worker.dropped == 2
    assert [i.kind for i in items if isinstance(i, WorkerEvent)] == ['lost']
    assert [i.positions[0] for i in items if isinstance(i, JointSample)] == [2.0, 3.0]


def test_a_crashing_bus_thread_is_reported_not_silent_with_a_scripted_bus() -> None:
    # A real bus raises only its own errors; this one stands in for a bug below the codecs.
    class BrokenBus(FlakyBus):
        def cycle(self, targets):
            raise ZeroDivisionError('a bug')

    cal = load_calibration(None, 'mock')
    bus = BrokenBus(cal.ids, 2048)
    bus.open()
    worker = BusWorker(bus, cal, lambda: None, period=0.01)
    worker.start()
    event = worker.out.get(timeout=5.0)
    worker._thread.join(5.0)
    assert isinstance(event, WorkerEvent) and event.kind == 'crashed'
    assert event.detail == 'ZeroDivisionError: a bug'
    assert not worker.alive and worker.crash == 'ZeroDivisionError: a bug'
