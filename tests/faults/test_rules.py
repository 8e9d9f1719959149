"""The pure rules the nodes apply at their doors: time, windows, references, readings."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control.input_gate import (
    ReferenceLimits,
    clamp_reference,
    rate_limit,
    unit_quaternion,
)
from myrmex_hw.bridge import PENDING, ReadingFilter
from myrmex_kinematics import load_model
from myrmex_ros_util.health import (
    ERROR,
    OK,
    WARN,
    ClockWatch,
    Report,
    WindowedRate,
    level_from_ratio,
)
from myrmex_ros_util.stamps import StampGate, fresh


def test_a_future_stamp_is_refused_and_never_becomes_the_reference():
    gate = StampGate(future_tolerance=0.05, max_age=1.0, ordered=True)
    assert gate.check(100.00, 100.0) == ''
    assert 'future' in gate.check(2e9, 100.01)  # the 2e9 s sample of issue 16
    assert gate.last == 100.00
    assert gate.check(100.01, 100.01) == ''  # the next real sample is accepted
    assert gate.step == pytest.approx(0.01)
    assert gate.rejected == 1


def test_old_repeated_and_non_finite_stamps_are_refused():
    gate = StampGate(future_tolerance=0.05, max_age=1.0, ordered=True)
    assert gate.check(10.0, 10.0) == ''
    assert 'not after' in gate.check(10.0, 10.01)
    assert 'old' in gate.check(8.9, 10.0)
    assert 'finite' in gate.check(math.nan, 10.0)
    assert gate.rejected == 3 and gate.last == 10.0


def test_a_clock_that_goes_back_past_the_reference_recovers_on_its_own():
    gate = StampGate(ordered=True)
    assert gate.check(500.0, 500.0) == ''
    # The simulator restarted: the clock is at 1 s, the reference 499 s in its future.
    assert gate.check(1.0, 1.0) == ''
    assert gate.restarts == 1 and gate.step is None


@given(st.floats(-1e3, 1e3), st.floats(0.0, 10.0))
def test_freshness_is_judged_both_ways(offset, timeout):
    now = 1000.0
    stamp = now - offset
    age = now - stamp
    ok = fresh(stamp, now, timeout, future_tolerance=0.05)
    assert ok == (age >= -0.05 and (timeout <= 0.0 or age <= timeout))


def test_windowed_rate_clears_after_the_window():
    w = WindowedRate(1.0)
    w.add(0.0, good=5, bad=5)
    assert w.bad_ratio(0.5) == 0.5
    assert level_from_ratio(w.bad_ratio(0.5), 0.0, 0.5) == ERROR
    w.add(0.9, good=10)
    assert level_from_ratio(w.bad_ratio(0.95), 0.0, 0.5) == WARN
    assert w.counts(1.5) == (10, 0) and level_from_ratio(w.bad_ratio(1.5), 0.0, 0.5) == OK


def test_report_publishes_changes_at_once_and_repeats_every_period():
    r = Report(1.0)
    assert r.due(OK, 'ok', 0.0)
    assert not r.due(OK, 'ok', 0.5)
    assert r.due(WARN, 'x', 0.6)
    assert r.due(WARN, 'x', 1.7)


def test_clock_watch_sees_a_stopped_clock():
    c = ClockWatch(1.0)
    assert not c.stopped(5.0, 0.0)
    assert not c.stopped(5.0, 0.9)
    assert c.stopped(5.0, 1.2)
    assert not c.stopped(5.1, 1.3)


@given(st.tuples(*[st.floats(-2.0, 2.0)] * 4))
def test_quaternions_are_normalised_within_the_tolerance_and_refused_beyond(q):
    out, reason = unit_quaternion(*q, tolerance=0.01)
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) <= 0.01:
        assert out is not None and math.isclose(math.sqrt(sum(c * c for c in out)), 1.0)
    else:
        assert out is None and reason


def test_non_finite_quaternions_are_refused():
    assert unit_quaternion(math.nan, 0.0, 0.0, 1.0, 0.01)[0] is None
    assert unit_quaternion(0.0, 0.0, 0.0, math.inf, 0.01)[0] is None


def test_references_are_clamped_to_the_reachable_box():
    limits = ReferenceLimits(0.03, 0.20, 0.35)
    h, r, p, note = clamp_reference(10.0, 0.1, -1.0, limits)
    assert (h, r, p) == (0.20, 0.1, -0.35) and 'height' in note and 'pitch' in note
    h, r, p, note = clamp_reference(math.nan, 0.0, 0.0, limits)
    assert math.isnan(h) and note == ''


def test_the_reachable_box_is_reachable():
    """posture_controller's pose_min/max_height and pose_max_tilt: the nominal stance reaches
    them."""
    import myrmex_kinematics as mk

    model = load_model()
    feet = model.p_base_foot_stand.copy()
    for h in (0.03, 0.20):
        feet[:, 2] = -h
        res = mk.ik(model, feet)
        q = np.asarray(res.q)
        assert np.all(res.success) and np.all((q >= model.q_lower - 1e-9)
                                              & (q <= model.q_upper + 1e-9))
    for rpy in ((0.35, 0.0, 0.0), (-0.35, 0.0, 0.0), (0.0, 0.35, 0.0), (0.0, -0.35, 0.0)):
        res = mk.ik(model, model.p_base_foot_stand @ mk.rotation_from_rpy(*rpy))
        q = np.asarray(res.q)
        assert np.all(res.success) and np.all((q >= model.q_lower - 1e-9)
                                              & (q <= model.q_upper + 1e-9))


@given(st.lists(st.floats(-3.0, 3.0), min_size=18, max_size=18),
       st.lists(st.floats(-3.0, 3.0), min_size=18, max_size=18))
def test_rate_limit_never_moves_a_joint_more_than_a_step(q, prev):
    step = 7.48 * 0.075
    out, n = rate_limit(np.array(q), np.array(prev), step)
    assert np.all(np.abs(out - np.array(prev)) <= step + 1e-12)
    assert n == int(np.count_nonzero(out != np.array(q)))


def test_reading_filter_rejects_a_flip_and_keeps_its_reference():
    f = ReadingFilter(max_speed=7.48, tolerance=0.05)
    f.goal(5, 0.3)
    assert f.judge(5, 0.0, 0.3) == PENDING
    assert f.judge(5, 0.072, 0.3) == ''
    flipped = 0.3 + math.radians(25.6)  # bit 8 of an HMI reply: 256 units
    assert f.judge(5, 0.144, flipped)  # within the speed bound, but not towards any goal
    assert f.judge(5, 0.216, flipped + 0.01)  # the same wrong value a cycle later: still no
    assert f.judge(5, 0.288, 0.3) == ''  # the reference stayed 0.3
    assert f.reference(5) == (0.288, 0.3)


def test_reading_filter_follows_motion_towards_the_goal_and_bounds_its_speed():
    f = ReadingFilter(max_speed=7.48, tolerance=0.05)
    f.judge(1, 0.0, 0.0)
    f.judge(1, 0.01, 0.0)
    f.goal(1, 1.0)
    assert f.judge(1, 0.082, 0.5) == ''  # 0.5 rad in 72 ms: 6.9 rad/s, towards the goal
    assert f.judge(1, 0.154, 1.2)  # 1.2 is past the goal
    assert f.judge(1, 0.092, 0.4)


def test_reading_filter_reacquires_a_servo_moved_by_hand():
    f = ReadingFilter(max_speed=7.48, tolerance=0.05, confirm=3)
    f.judge(2, 0.0, 0.0)
    f.judge(2, 0.1, 0.0)
    results = [f.judge(2, 0.1 + 0.1 * k, 0.8) for k in range(1, 4)]
    assert results[0] and results[1] and results[2] == ''
    assert f.reacquired == 1 and f.reference(2)[1] == 0.8


def test_a_repeated_wrong_value_is_never_adopted_while_the_servo_is_commanded():
    """A stuck bit: the same wrong value every cycle, the goal written every cycle."""
    f = ReadingFilter(max_speed=7.48, tolerance=0.05, confirm=3)
    f.goal(4, 0.2)
    f.judge(4, 0.0, 0.2)
    f.judge(4, 0.07, 0.2)
    wrong = 0.2 + math.radians(25.6)
    for k in range(2, 30):
        f.goal(4, 0.2)
        assert f.judge(4, 0.07 * k, wrong)
    f.goal(4, 0.2)
    assert f.judge(4, 2.1, 0.2) == '' and f.reacquired == 0
