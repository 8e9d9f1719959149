"""Experiment metrics, schedules and the CLI's listing (pure, no processes)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_bringup.experiments import cli
from myrmex_bringup.experiments.analysis import analyse, rotation_from_quats
from myrmex_bringup.experiments.metrics import (
    fraction_inside,
    p95_abs_deg,
    settle_time,
    support_series,
)
from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.spec import (
    EXPERIMENTS,
    STEP_COUNT,
    T_S,
    step_phase,
    steps_duration,
    steps_schedule,
)
from myrmex_control.posture_attitude import roll_pitch_to_quat


def test_p95_and_settle_time() -> None:
    values = np.radians(np.r_[np.zeros(96), np.full(4, 10.0)])
    assert p95_abs_deg(values) == pytest.approx(0.0, abs=1e-9)
    assert p95_abs_deg(-np.radians(np.full(10, 2.0))) == pytest.approx(2.0)
    t = np.linspace(0.0, 10.0, 101)
    err = np.where(t < 4.0, 5.0, 0.5)
    assert settle_time(t, err, 1.0, 1.0) == pytest.approx(3.0)
    assert settle_time(t, np.zeros_like(t), 1.0, 1.0) == 0.0
    assert math.isnan(settle_time(t, np.full_like(t, 2.0), 1.0, 1.0))
    # Within a window: a second excursion after it does not count, one inside it does.
    err2 = np.where((t < 4.0) | ((t >= 7.0) & (t < 8.0)), 5.0, 0.5)
    assert settle_time(t, err2, 1.0, 1.0, until=6.0) == pytest.approx(3.0)
    assert math.isnan(settle_time(t, err2, 1.0, 1.0, until=7.5))
    assert settle_time(t, err2, 4.5, 1.0, until=6.5) == 0.0


def test_support_series_signs_and_missing_tripod() -> None:
    feet = np.array([[0.2, -0.2, 0], [0, -0.2, 0], [-0.2, -0.2, 0],
                     [0.2, 0.2, 0], [0, 0.2, 0], [-0.2, 0.2, 0]], dtype=float)
    contact = np.array([[True] * 6, [True, False, True, False, True, False],
                        [True] * 2 + [False] * 4])
    cog = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.1], [0.0, 0.0, 0.1]])
    m = support_series(np.stack([feet] * 3), contact, cog)
    assert m[0] == pytest.approx(0.2)
    assert 0.0 < m[1] < 0.2  # tripod 1-3-5
    assert m[2] == pytest.approx(-0.2)  # two feet: minus the distance to their segment
    assert fraction_inside(m) == pytest.approx(2 / 3)


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-3.0, 3.0))
def test_rotation_from_quats_is_orthonormal_and_matches_rpy(roll: float, pitch: float,
                                                            yaw: float) -> None:
    R = rotation_from_quats(np.array([roll_pitch_to_quat(roll, pitch, yaw)]))[0]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert math.atan2(R[2, 1], R[2, 2]) == pytest.approx(roll, abs=1e-9)
    assert -math.asin(R[2, 0]) == pytest.approx(pitch, abs=1e-9)


def test_steps_schedule_is_the_papers_protocol() -> None:
    # 1 mm per T_s along x for 10 periods, then back; 1 deg per T_s about each axis later.
    sp = steps_schedule(0.5 * T_S)
    assert sp.body_twist[0] == pytest.approx(0.001 / T_S)
    assert sp.swing_targets == {}
    axis, sign = step_phase(STEP_COUNT * T_S + 0.01)
    assert (axis, sign) == (0, 0.0)
    yaw_start = 5 * (2 * STEP_COUNT * T_S + 1.5)
    assert steps_schedule(yaw_start + 0.01).body_twist[5] == pytest.approx(math.radians(1) / T_S)
    assert step_phase(steps_duration() + 0.1)[0] == -1


def test_walk_metrics_and_reduction_from_a_synthetic_recording() -> None:
    recs = {}
    for label, amp in (('control', 0.2), ('no_control', 2.0)):
        rec = Recording()
        for k in range(400):
            t = k * 0.01
            a = math.radians(amp)
            q = roll_pitch_to_quat(a * math.sin(t), a * math.cos(t))
            rec.add('gt', t, [0.06 * t, 0.0, 0.1, *q])
        recs[label] = rec
    out = analyse('walk', recs, {'control': 0.0, 'no_control': 0.0}, {})
    assert out['control']['roll_p95_deg'] == pytest.approx(0.2, rel=0.05)
    assert out['pitch_reduction'] == pytest.approx(10.0, rel=0.05)
    assert out['control']['distance_m'] == pytest.approx(0.06 * 3.99, rel=1e-6)


def test_platform_metrics_settle_time_of_a_first_order_decay() -> None:
    """Pitch decays from 4 deg with tau = 0.3 s after each of two stops (at 1 s and 4 s, the
    next motion 2 s later): it is within 1 deg after tau ln 4 = 0.416 s; a third rest whose
    error stays at 2 deg does not settle."""
    rec = Recording()
    tau, e0 = 0.3, 4.0
    for k in range(901):
        t = k * 0.01
        if t < 1.0:
            e = e0
        elif t < 4.0:
            e = e0 * math.exp(-(t - 1.0) / tau) if t < 3.0 else e0
        elif t < 6.0:
            e = e0 * math.exp(-(t - 4.0) / tau)
        else:
            e = 2.0
        q = roll_pitch_to_quat(0.0, math.radians(e))
        rec.add('gt', t, [0.0, 0.0, 0.1, *q])
    m = analyse('platform', {'six': rec}, {'six': 0.0}, {'stop': 6.0, 'stops': [1.0, 4.0, 6.0]})
    settle = m['six']['settle_1deg_after_each_stop_s']
    assert settle[:2] == pytest.approx([tau * math.log(e0), tau * math.log(e0)], abs=0.011)
    assert math.isnan(settle[2])
    assert math.isnan(m['six']['worst_settle_1deg_s'])
    assert m['six']['error_2s_after_each_stop_deg'][:2] == pytest.approx(
        [e0 * math.exp(-1.99 / tau)] * 2, abs=1e-3)


def test_every_experiment_is_listed(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(['list']) == 0
    text = capsys.readouterr().out
    for name in EXPERIMENTS:
        assert name in text
    assert {'steps', 'trajectory', 'platform_six', 'platform_three', 'blocks', 'terrain_a',
            'terrain_b', 'terrain_c', 'terrain_d', 'demo'} <= set(EXPERIMENTS)
    assert cli.main(['nonsense']) == 2
