"""The contact estimator (myrmex_control.contact) on synthetic force and position traces."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control.contact import (
    ContactConfig,
    ContactEstimator,
    FootContact,
    ServoCommand,
    normal_forces,
    servo_setpoint,
    slip_distances,
    tracking_effort,
)
from myrmex_control.errors import GaitError
from myrmex_control.trajectory import SwingCurve
from myrmex_kinematics import fk, ik, jacobian, load_model

MODEL = load_model()
G = 9.81


def efforts_for(q: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Motor torques (6, 3) that balance foot forces F (6, 3): tau = -J^T F."""
    return -np.einsum('lji,lj->li', jacobian(MODEL, q), F)


def feed(est: ContactEstimator, forces_z, dt: float = 0.02, leg: int = 0):
    """Feed a trace of vertical forces on ``leg`` (others carry 5 N); states of ``leg``."""
    q = MODEL.q_stand
    out = []
    for k, fz in enumerate(forces_z):
        F = np.zeros((6, 3))
        F[:, 2] = 5.0
        F[leg, 2] = fz
        out.append(est.update(k * dt, q, efforts_for(q, F)))
    return out


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.0, 30.0), min_size=6, max_size=6),
       st.floats(-0.02, 0.02), st.floats(-0.02, 0.02))
def test_forces_from_efforts_are_the_statics_inverse(fz, dx, dz):
    p = MODEL.p_base_foot_stand + np.array([dx, 0.0, dz])
    q = ik(MODEL, p).q
    F = np.zeros((6, 3))
    F[:, 2] = fz
    F[:, 0] = 0.3 * np.array(fz)  # a horizontal part does not leak into the vertical
    np.testing.assert_allclose(normal_forces(MODEL, q, efforts_for(q, F)), fz, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 30.0), min_size=6, max_size=6), st.floats(100.0, 2000.0))
def test_a_servo_pushed_by_the_ground_lags_into_the_force_that_pushes_it(fz, k):
    """A joint spring of stiffness k holding foot force F lags its set-point by
    e = -J^T F / k; reading the lag back gives F_z."""
    q_sp = MODEL.q_stand
    F = np.zeros((6, 3))
    F[:, 2] = fz
    q_meas = q_sp - efforts_for(q_sp, F) / k
    tau = tracking_effort(q_meas, q_sp, k, 0.0)
    # evaluated at the measured joints: first order in the (small) lag
    np.testing.assert_allclose(normal_forces(MODEL, q_meas, tau), fz, rtol=0.02, atol=0.05)


def test_the_tracking_deadband_reads_an_encoder_step_as_no_force():
    e = np.full((6, 3), math.radians(0.1))
    assert np.all(np.abs(tracking_effort(MODEL.q_stand + e, MODEL.q_stand, 100.0,
                                         math.radians(0.1))) < 1e-12)


def test_the_servo_set_point_slews_at_the_commanded_speed_and_stops_on_the_target():
    start, target = np.zeros(3), np.array([0.1, -0.2, 0.0])
    speed = np.array([1.0, 0.0, 2.0])  # 0: the no-load speed
    np.testing.assert_allclose(servo_setpoint(start, target, speed, 0.05, 7.0),
                               [0.05, -0.2, 0.0])
    np.testing.assert_allclose(servo_setpoint(start, target, speed, 1.0, 7.0), target)
    np.testing.assert_allclose(servo_setpoint(start, target, [50.0, 50.0, 50.0], 0.01, 7.0),
                               [0.07, -0.07, 0.0])


def test_touchdown_and_lift_off_are_reported_after_the_stated_ticks():
    cfg = ContactConfig(touchdown_ticks=2, liftoff_ticks=2)
    est = ContactEstimator(MODEL, cfg)
    est.reset(np.array([False, True, True, True, True, True]))
    trace = [-0.8] * 10 + [0.5, 2.0, 6.0, 10.0] + [10.0] * 10 + [3.0, 0.2, -0.8] + [-0.8] * 5
    states = feed(est, trace)
    crossing_up = 11  # first sample >= 1 N
    touch = [k for k, s in enumerate(states) if 0 in s.touchdown]
    assert touch == [crossing_up + cfg.touchdown_ticks - 1]
    crossing_down = 25  # first sample < 0.5 N
    lift = [k for k, s in enumerate(states) if 0 in s.liftoff]
    assert lift == [crossing_down + cfg.liftoff_ticks - 1]
    assert states[15].state[0] == FootContact.CONTACT
    assert states[-1].state[0] == FootContact.AIR


def test_a_one_tick_transient_is_no_touchdown_and_a_bounce_no_lift_off():
    est = ContactEstimator(MODEL)
    est.reset(np.array([False, True, True, True, True, True]))
    states = feed(est, [-0.8] * 5 + [4.0] + [-0.8] * 5)  # a swing's jerk, one tick
    assert not any(0 in s.touchdown for s in states)
    est.reset()
    states = feed(est, [8.0] * 5 + [0.0] + [8.0] * 5)  # a landing foot bouncing once
    assert not any(0 in s.liftoff for s in states)


@pytest.mark.parametrize(('cycle_time', 'height'), [(1.5, 0.08), (0.75, 0.03)])
def test_the_swing_accelerations_give_no_touchdown(cycle_time, height):
    """A leg in the air reads its weight and inertia: -m (g + a_z) with the foot's vertical
    acceleration along the swing curve (the whole leg's mass at the foot, the worst case).
    The curve's largest downward acceleration, at mid-swing, is 24 h / T_sw^2: below g for
    the default 1.5 s cycle up to the largest step height (80 mm: 3.4 m/s^2) and for a 0.75 s
    cycle at the default 30 mm (5.1 m/s^2), so the reading stays negative and no touchdown
    is reported (faster swings, T_sw < sqrt(24 h / g), would need the plan's acceleration
    removed)."""
    m_leg = 0.3  # kg, more than a leg of the model weighs
    t_sw = 0.5 * cycle_time
    pep = MODEL.p_base_foot_stand[0] + np.array([-0.05, 0.0, 0.0])
    aep = MODEL.p_base_foot_stand[0] + np.array([0.05, 0.0, 0.0])
    curve = SwingCurve(pep, aep, height)
    est = ContactEstimator(MODEL)
    est.reset(np.array([False, True, True, True, True, True]))
    taus = np.linspace(0.0, 1.0, round(t_sw / 0.02) + 1)
    p, _, ddp = curve.evaluate(taus)
    reading = []
    for k, tau in enumerate(taus):
        feet = MODEL.p_base_foot_stand.copy()
        feet[0] = p[k]
        q = ik(MODEL, feet).q
        F = np.zeros((6, 3))
        F[1:, 2] = 7.0
        F[0] = -m_leg * (np.array([0.0, 0.0, G]) + ddp[k] / t_sw**2)
        e = est.update(0.02 * k, q, efforts_for(q, F))
        assert e.state[0] == FootContact.AIR, tau
        reading.append(e.force[0])
    assert max(reading) < 0.0


def test_auto_uses_efforts_where_a_leg_has_them_and_the_tracking_error_elsewhere():
    est = ContactEstimator(MODEL, ContactConfig(source='auto'))
    q = MODEL.q_stand
    est.command(ServoCommand(0.0, q.copy(), np.zeros((6, 3))), q)
    F = np.zeros((6, 3))
    F[:, 2] = 6.0
    tau = efforts_for(q, F)
    tau[2] = math.nan  # leg 3 has no effort reading
    e = est.update(0.02, q, tau)
    assert e.source == ('effort', 'effort', 'tracking', 'effort', 'effort', 'effort')
    assert e.force[2] == pytest.approx(0.0)  # on its command: no lag, no force
    e = ContactEstimator(MODEL, ContactConfig(source='effort')).update(0.0, q, tau)
    assert e.state[2] == FootContact.UNKNOWN and math.isnan(e.force[2])
    assert ContactEstimator(MODEL).update(0.0, None).state.tolist() == [-1] * 6


def test_the_tracking_source_follows_the_servo_through_a_command():
    """A command moves the set-point at its speed: a measured joint that follows it reads no
    force, one left behind by a ground push reads it."""
    cfg = ContactConfig(source='tracking', servo_stiffness=200.0)
    est = ContactEstimator(MODEL, cfg)
    q0 = MODEL.q_stand
    feet = MODEL.p_base_foot_stand.copy()
    feet[0, 2] -= 0.01
    q1 = ik(MODEL, feet).q
    speed = np.abs(q1 - q0) / 0.075
    est.command(ServoCommand(0.0, q1, speed), q0)
    mid = q0 + 0.5 * (q1 - q0)
    assert est.update(0.0375, mid).force[0] == pytest.approx(0.0, abs=1e-6)
    F = np.zeros((6, 3))
    F[0, 2] = 12.0
    pushed = q1 - efforts_for(q1, F) / cfg.servo_stiffness
    assert est.update(0.2, pushed).force[0] == pytest.approx(12.0, rel=0.03)


def test_a_foot_sliding_against_the_others_slips_whatever_the_body_does():
    feet = MODEL.p_base_foot_stand.copy()
    c, s = math.cos(0.05), math.sin(0.05)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moved = feet @ R.T + np.array([0.01, -0.004, 0.002])  # the body turned and moved
    grounded = np.ones(6, dtype=bool)
    assert np.nanmax(slip_distances(feet, moved, grounded)) < 1e-12
    moved[4, 0] += 0.003
    d = slip_distances(feet, moved, grounded)
    assert d[4] > 0.002 and np.all(d[[0, 1, 2, 3, 5]] < 0.002)
    assert np.isnan(slip_distances(feet, moved, np.array([1, 1, 0, 0, 0, 0], bool))).all()


def test_the_estimator_reports_a_slip_event_once():
    est = ContactEstimator(MODEL)
    feet = MODEL.p_base_foot_stand.copy()
    F = np.zeros((6, 3))
    F[:, 2] = 6.0
    events = []
    for k in range(6):
        feet[4, 0] += 0.003 if 2 <= k <= 3 else 0.0
        q = ik(MODEL, feet).q
        events.append(est.update(0.02 * k, q, efforts_for(q, F)))
    assert [e.slip for e in events] == [(), (), (4,), (), (), ()]
    assert events[3].state[4] == FootContact.SLIP and events[4].state[4] == FootContact.CONTACT
    np.testing.assert_allclose(fk(MODEL, ik(MODEL, feet).q), feet, atol=1e-9)


def test_invalid_settings_are_refused():
    with pytest.raises(GaitError, match='contact_source'):
        ContactConfig(source='magic')
    with pytest.raises(GaitError, match='liftoff_force'):
        ContactConfig(touchdown_force=1.0, liftoff_force=2.0)
