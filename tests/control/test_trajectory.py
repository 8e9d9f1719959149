"""Swing curves and their joint polynomials: continuity, end conditions, IK tracking."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control.gait import GaitConfig, GaitPlanner
from myrmex_control.trajectory import JointSpline, SwingCurve, lift_profile, progress_profile
from myrmex_kinematics import fk, load_model

MODEL = load_model()


def _numeric_derivative(f, x, h=1e-5):
    return (f(x + h) - f(x - h)) / (2.0 * h)


@pytest.mark.parametrize('profile', [progress_profile, lift_profile])
def test_profiles_have_zero_velocity_and_acceleration_at_both_ends(profile):
    for end in (0.0, 1.0):
        _, d, dd = profile(end)
        assert abs(float(d)) < 1e-12 and abs(float(dd)) < 1e-12
    taus = np.linspace(0.01, 0.99, 99)
    v, d, dd = profile(taus)
    np.testing.assert_allclose(d, _numeric_derivative(lambda x: profile(x)[0], taus), atol=1e-6)
    np.testing.assert_allclose(dd, _numeric_derivative(lambda x: profile(x)[1], taus),
                               atol=1e-5)


def test_progress_is_monotonic_and_lift_peaks_at_mid_swing():
    taus = np.linspace(0.0, 1.0, 1001)
    s = progress_profile(taus)[0]
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) >= 0.0)
    b = lift_profile(taus)[0]
    assert b[500] == pytest.approx(1.0) and b.max() == pytest.approx(1.0)


points = st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.02, 0.02))


@settings(max_examples=50, deadline=None)
@given(points, points, st.floats(0.0, 0.06))
def test_swing_curve_goes_pep_to_aep_at_rest_and_lifts_first(dp0, dp1, height):
    pep = np.array([0.23, -0.19, -0.1]) + dp0
    aep = np.array([0.23, -0.19, -0.1]) + dp1
    curve = SwingCurve(pep, aep, height)
    p, dp, ddp = curve.evaluate(np.array([0.0, 1.0]))
    np.testing.assert_allclose(p[0], pep, atol=1e-15)
    np.testing.assert_allclose(p[1], aep, atol=1e-15)
    np.testing.assert_allclose(dp, 0.0, atol=1e-15)
    np.testing.assert_allclose(ddp, 0.0, atol=1e-15)
    mid = curve.evaluate(0.5)[0]
    assert mid[2] == pytest.approx(0.5 * (pep[2] + aep[2]) + height)
    # near lift-off the foot rises faster than it advances (no scuffing)
    if height > 0.005:
        early, _, _ = curve.evaluate(0.05)
        assert early[2] - pep[2] > np.linalg.norm((early - pep)[:2])
    # analytic derivatives are the derivatives of the position (continuity of v and a)
    taus = np.linspace(0.02, 0.98, 49)
    p, dp, ddp = curve.evaluate(taus)
    np.testing.assert_allclose(dp, _numeric_derivative(lambda x: curve.evaluate(x)[0], taus),
                               atol=1e-6)
    np.testing.assert_allclose(ddp, _numeric_derivative(lambda x: curve.evaluate(x)[1], taus),
                               atol=1e-5)


def test_joint_spline_interpolates_knots_and_is_c2():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.05, 0.2, 7))
    q, qd, qdd = rng.normal(size=(7, 3)), rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    spline = JointSpline(t, q, qd, qdd)
    for k in range(7):
        x, dx, ddx = spline.evaluate(t[k])
        np.testing.assert_allclose(x, q[k], atol=1e-12)
        np.testing.assert_allclose(dx, qd[k], atol=1e-9)
        np.testing.assert_allclose(ddx, qdd[k], atol=1e-7)
    for k in range(1, 6):  # left and right limits agree at inner knots
        left = spline.evaluate(t[k] - 1e-10)
        right = spline.evaluate(t[k] + 1e-10)
        for a, b in zip(left, right, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-3, atol=1e-4)


def test_joint_spline_rejects_bad_knots():
    with pytest.raises(ValueError, match=r'knot times must be \(n >= 2,\) increasing'):
        JointSpline([0.0, 0.0], np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))


@pytest.mark.parametrize('leg', range(6))
def test_planned_joint_swing_tracks_the_foot_curve_and_ends_at_rest(leg):
    planner = GaitPlanner(MODEL, GaitConfig(step_height=0.04))
    pep = MODEL.p_base_foot_stand[leg] + np.array([-0.03, 0.01, 0.0])
    swing, note = planner._plan(leg, pep, np.array([0.06, 0.0, 0.1]))
    assert swing is not None and note == ''
    q0, qd0, qdd0 = swing.spline.evaluate(0.0)
    q1, qd1, qdd1 = swing.spline.evaluate(1.0)
    for x in (qd0, qdd0, qd1, qdd1):
        np.testing.assert_allclose(x, 0.0, atol=1e-9)
    # the joint polynomial reproduces the Cartesian curve between its knots
    taus = np.linspace(0.0, 1.0, 201)
    q_all = np.broadcast_to(MODEL.q_stand, (201, 6, 3)).copy()
    q_all[:, leg] = np.array([swing.spline.evaluate(x)[0] for x in taus])
    feet = fk(MODEL, q_all)[:, leg]
    curve = swing.curve.evaluate(taus)[0]
    assert np.max(np.linalg.norm(feet - curve, axis=1)) < 5e-4
    # joint trajectory continuous in velocity and acceleration (no jumps between samples)
    qd = np.array([swing.spline.evaluate(x)[1] for x in taus])
    qdd = np.array([swing.spline.evaluate(x)[2] for x in taus])
    assert np.max(np.abs(np.diff(qd, axis=0))) < 0.1
    assert np.max(np.abs(np.diff(qdd, axis=0))) < 1.5
    np.testing.assert_allclose(q0, swing.spline.evaluate(0.0)[0])
    np.testing.assert_allclose(fk(MODEL, np.where(np.arange(6)[:, None] == leg, q0,
                                                  MODEL.q_stand))[leg], pep, atol=1e-9)
