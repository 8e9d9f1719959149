"""Whole-body kinematics: rate laws for every stance subset, paper form, position level, drift."""

from __future__ import annotations

from itertools import combinations
import math

import numpy as np
import pytest

from myrmex_kinematics import (
    HexapodModel,
    ShapeError,
    body_pose_ik,
    fk,
    jacobian,
    paper_joint_rates,
    rotation_from_rpy,
    stance_joint_rates,
    stance_joint_rates_reference,
)
from myrmex_kinematics.drift import FORMS, MOTIONS, STANCES, run_drift

SUBSETS = [c for n in range(3, 7) for c in combinations(range(6), n)]
RNG = np.random.default_rng(58)


@pytest.mark.parametrize('legs', SUBSETS, ids=lambda c: ''.join(str(i + 1) for i in c))
def test_rates_move_every_stance_foot_as_a_fixed_point(
        model: HexapodModel, legs: tuple[int, ...]) -> None:
    mask = np.zeros(6, dtype=bool)
    mask[list(legs)] = True
    q = model.q_stand + RNG.uniform(-0.1, 0.1, (6, 3))
    v, w = RNG.normal(0, 0.02, 3), RNG.normal(0, 0.2, 3)
    qdot = stance_joint_rates(model, q, mask, v, w)
    assert np.array_equal(qdot[~mask], np.zeros((int((~mask).sum()), 3)))
    p_dot = np.einsum('lij,lj->li', jacobian(model, q), qdot)
    expected = -(v + np.cross(w, fk(model, q)))
    assert np.allclose(p_dot[mask], expected[mask], atol=1e-12)
    # compiled kernel == numpy reference, both forms
    for form in ('exact', 'paper'):
        fast = stance_joint_rates(model, q, mask, v, w, form)
        ref = stance_joint_rates_reference(model, q, mask, v, w, form)
        assert np.allclose(fast, ref, atol=1e-10)
    # world-frame check: integrate one small step, the stance feet stay put
    dt = 1e-5
    rot = rotation_from_rpy(*(w * dt))
    q_next = q + qdot * dt
    world = v * dt + fk(model, q_next) @ rot.T
    assert np.allclose(world[mask], fk(model, q)[mask], atol=1e-9)


def test_paper_form_rotates_about_the_hips(model: HexapodModel) -> None:
    q = np.array(model.q_stand)
    w = np.array([0.0, 0.0, 0.2])
    qdot = stance_joint_rates(model, q, np.ones(6, bool), np.zeros(3), w, 'paper')
    p_dot = np.einsum('lij,lj->li', jacobian(model, q), qdot)
    assert np.allclose(p_dot, -np.cross(w, model.p_base_hip), atol=1e-12)


def test_paper_58_level_body_equals_hip_form(model: HexapodModel) -> None:
    """With R_b = I, eq. (58) (sign of (15)) equals the base_link hip form."""
    q = np.array(model.q_stand)
    mask = np.ones(6, bool)
    rates = np.array([0.1, -0.2, 0.3])
    # paper (alpha', beta', phi') -> omega in base_link at level attitude: (beta', -alpha', phi')
    w = np.array([rates[1], -rates[0], rates[2]])
    v = np.array([0.01, 0.02, -0.01])
    a = paper_joint_rates(model, q, mask, v, np.zeros(3), rates)
    b = stance_joint_rates(model, q, mask, v, w, 'paper')
    assert np.allclose(a, b, atol=1e-12)
    printed = paper_joint_rates(model, q, mask, v, np.zeros(3), rates, omega_as_printed=True)
    w_flipped = stance_joint_rates(model, q, mask, v, -w, 'paper')
    assert np.allclose(printed, w_flipped, atol=1e-12)


def test_singular_leg_is_finite(model: HexapodModel) -> None:
    q = np.array(model.q_stand)
    q[0, 2] = 0.0
    qdot = stance_joint_rates(model, q, np.ones(6, bool), [0.01, 0, 0], [0, 0, 0.1])
    assert np.all(np.isfinite(qdot))


def test_argument_checks(model: HexapodModel) -> None:
    with pytest.raises(ShapeError, match=r'stance_mask: expected shape \(6,\)'):
        stance_joint_rates(model, model.q_stand, [True] * 5, np.zeros(3), np.zeros(3))
    with pytest.raises(ShapeError, match=r'v_base: expected shape \(3,\)'):
        stance_joint_rates(model, model.q_stand, [True] * 6, np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match=r"form: expected 'exact' or 'paper', got 'hip'"):
        stance_joint_rates(model, model.q_stand, [True] * 6, np.zeros(3), np.zeros(3),
                           'hip')  # type: ignore[arg-type]


def test_body_pose_ik_keeps_world_feet(model: HexapodModel) -> None:
    feet = np.array(model.p_base_foot_stand)
    mask = np.array([True, False, True, False, True, False])
    rot = rotation_from_rpy(0.1, -0.05, 0.2)
    pos = np.array([0.01, -0.02, 0.015])
    res = body_pose_ik(model, feet, rot, pos, mask, q_swing=model.q_stand)
    assert np.all(res.success)
    world = pos + fk(model, res.q) @ rot.T
    assert np.allclose(world[mask], feet[mask], atol=1e-12)
    assert np.array_equal(res.q[~mask], model.q_stand[~mask])


@pytest.mark.parametrize('stance', list(STANCES))
@pytest.mark.parametrize('motion', MOTIONS)
def test_foot_drift_protocol(model: HexapodModel, stance: str, motion: str) -> None:
    """Forms (b) (the exact law, integrated) and (c) keep every foot within 0.1 mm."""
    results = {f: run_drift(model, motion, STANCES[stance], f) for f in FORMS}
    assert results['exact-rk4'].max_drift < 1e-4
    assert results['position'].max_drift < 1e-4
    assert results['position'].ok
    if motion.startswith('rot'):
        # the hip-centred rotation of (15) slides the feet by centimetres
        assert results['paper-58'].max_drift > 0.02
        assert results['paper-hip'].max_drift > 0.02


def test_drift_arc_length_of_the_hip_form(model: HexapodModel) -> None:
    """The hip form's drift about z equals the arc of the hip-to-foot lever: 10 deg * |p - h|."""
    res = run_drift(model, 'rot z', STANCES['six legs'], 'paper-hip')
    lever = np.linalg.norm((model.p_base_foot_stand - model.p_base_hip)[:, :2], axis=-1)
    arc = 2 * np.sin(math.radians(10) / 2) * lever.max()
    assert res.max_drift == pytest.approx(arc, rel=0.05)
