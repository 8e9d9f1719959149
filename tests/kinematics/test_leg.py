"""Leg FK, Jacobian, determinant and IK: paper, DH, finite differences, golden cases."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_kinematics import (
    BRANCHES,
    HexapodModel,
    ShapeError,
    base_from_paper,
    fk,
    foot_forces,
    foot_rotation,
    ik,
    ik_all_branches,
    ik_nearest,
    jacobian,
    jacobian_determinant,
)
from myrmex_kinematics.frames import C_BASE_PAPER
from myrmex_kinematics.paper import (
    det_60,
    dh_chain,
    fk_41_43,
    jacobian_44_53,
    q_43_from_q,
    q_dh_from_q,
    rotation_31_40,
)
from myrmex_kinematics.reference import (
    fk_reference,
    ik_reference,
    jacobian_reference,
)

RNG = np.random.default_rng(20231004)


def _random_q(model: HexapodModel, n: int) -> np.ndarray:
    return RNG.uniform(model.q_lower, model.q_upper, size=(n, 6, 3))


def test_fast_path_matches_reference(model: HexapodModel) -> None:
    q = RNG.uniform(-3, 3, size=(500, 6, 3))
    assert np.allclose(fk(model, q), fk_reference(model, q), atol=1e-14)
    assert np.allclose(jacobian(model, q), jacobian_reference(model, q), atol=1e-14)
    p = fk(model, _random_q(model, 500)) + RNG.normal(0, 0.02, size=(500, 6, 3))
    for thigh, knee in BRANCHES:
        a = ik(model, p, thigh=thigh, knee=knee)
        b = ik_reference(model, p, thigh=thigh, knee=knee)
        assert np.allclose(a.q, b.q, atol=1e-12)
        assert np.array_equal(a.reason, b.reason)


def test_batch_shapes(model: HexapodModel) -> None:
    q = np.zeros((2, 5, 6, 3))
    assert fk(model, q).shape == (2, 5, 6, 3)
    assert jacobian(model, q).shape == (2, 5, 6, 3, 3)
    assert ik(model, fk(model, q)).q.shape == (2, 5, 6, 3)
    assert ik(model, fk(model, q)).success.shape == (2, 5, 6)
    assert fk(model, model.q_stand).shape == (6, 3)
    with pytest.raises(ShapeError, match=r'q: expected shape \(\.\.\., 6, 3\), got \(18,\)'):
        fk(model, np.zeros(18))
    with pytest.raises(ShapeError, match=r'p_base_foot: expected shape'):
        ik(model, np.zeros((6, 2)))


def test_golden_cases(model: HexapodModel) -> None:
    """Foot positions worked out by hand from the leg drawing and Table 4 (not from code).

    Leg 2 (right middle) points along -y of base_link with its hip at (0, -65, 45) mm; the
    femur joint is 24.9 mm out and 60 mm down from the hip.
    """
    cases = [
        # q (deg)             foot of leg 2 in base_link (mm)
        ((0, 0, 0), (0.0, -65 - 24.9 - 101 - 151, 45 - 60)),            # stretched, level
        ((0, 0, 90), (0.0, -65 - 24.9 - 101, 45 - 60 - 151)),           # tibia straight down
        ((0, -90, 90), (0.0, -65 - 24.9 - 151, 45 - 60 + 101)),         # femur up, tibia out
        ((90, 0, 0), (24.9 + 101 + 151, -65, 45 - 60)),                 # thigh swung forward
        ((0, 30, 0), (0.0, -65 - 24.9 - 252 * math.cos(math.radians(30)),
                      -15 - 252 * math.sin(math.radians(30)))),        # whole leg 30 deg down
    ]
    for q_deg, foot_mm in cases:
        q = np.zeros((6, 3))
        q[1] = np.radians(q_deg)
        assert np.allclose(fk(model, q)[1], np.array(foot_mm) / 1000, atol=1e-12), q_deg
    # Leg 1 (right front) stretched: along hip_yaw = 61.25 - 90 = -28.75 deg from x.
    p = fk(model, np.zeros((6, 3)))[0]
    yaw = math.radians(-28.75)
    hip = np.array([0.1099608 * math.sin(math.radians(61.25)),
                    -0.1099608 * math.cos(math.radians(61.25)), 0.045])
    expected = hip + np.array([0.2769 * math.cos(yaw), 0.2769 * math.sin(yaw), -0.060])
    assert np.allclose(p, expected, atol=1e-6)


def test_eq_41_43_and_dh_chain_of_table4(model: HexapodModel) -> None:
    """FK, (41)-(43) and the standard-DH product of Table 4 all give one foot position."""
    q = RNG.uniform(-math.pi, math.pi, size=(20, 6, 3))
    p = fk(model, q)
    p_paper = fk_41_43(model, q_43_from_q(model, q))
    assert np.allclose(base_from_paper(p_paper), p, atol=1e-14)
    q_dh = q_dh_from_q(model, q)
    rot = foot_rotation(model, q)
    rot_paper = rotation_31_40(model, q_dh)
    for n in range(q.shape[0]):
        for i in range(6):
            chain = dh_chain(model, i, q_dh[n, i])
            t_foot = chain[-1]
            assert np.allclose(C_BASE_PAPER @ t_foot[:3, 3], p[n, i], atol=1e-14)
            assert np.allclose(C_BASE_PAPER @ t_foot[:3, :3], rot[n, i], atol=1e-14)
            assert np.allclose(t_foot[:3, :3], rot_paper[n, i], atol=1e-14)   # (31)-(40)
            # the DH hip frame sits at Table 5's P_b
            assert np.allclose(C_BASE_PAPER @ chain[0][:3, 3], model.p_base_hip[i])


def test_eq_43_sign_differs_from_dh_on_legs_1_to_3(model: HexapodModel) -> None:
    """(43) fed with the DH angles puts the foot on the wrong side of the hip (erratum)."""
    q = np.zeros((6, 3))
    q[:, 1] = 0.5  # femur down in the library convention
    q_dh = q_dh_from_q(model, q)
    z_43_with_dh_angles = fk_41_43(model, q_dh)[:, 2]
    z_true = fk(model, q)[:, 2]
    assert np.all(z_true < model.hip_height + model.coxa_drop)
    assert np.allclose(z_43_with_dh_angles - (model.hip_height + model.coxa_drop),
                       -(z_true - (model.hip_height + model.coxa_drop)))


def test_jacobian_against_finite_differences(model: HexapodModel) -> None:
    q = RNG.uniform(-math.pi, math.pi, size=(50, 6, 3))
    jac = jacobian(model, q)
    h = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        fd = (fk(model, q + dq) - fk(model, q - dq)) / (2 * h)
        assert np.allclose(jac[..., :, j], fd, atol=1e-9)


def test_paper_jacobian_44_53_is_the_derivative_of_41_43(model: HexapodModel) -> None:
    q43 = RNG.uniform(-math.pi, math.pi, size=(50, 6, 3))
    jac = jacobian_44_53(model, q43)
    h = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        fd = (fk_41_43(model, q43 + dq) - fk_41_43(model, q43 - dq)) / (2 * h)
        assert np.allclose(jac[..., :, j], fd, atol=1e-9)


def test_determinant_closed_form_and_eq_60(model: HexapodModel) -> None:
    """det J = a1 a2 sin(q_tibia) r; (60) equals it up to the factor sin(gamma_3i)."""
    q = RNG.uniform(-math.pi, math.pi, size=(200, 6, 3))
    numeric = np.linalg.det(jacobian(model, q))
    assert np.allclose(jacobian_determinant(model, q), numeric, atol=1e-15)
    q43 = q_43_from_q(model, q)
    paper_numeric = np.linalg.det(jacobian_44_53(model, q43))
    assert np.allclose(paper_numeric, numeric, atol=1e-15)
    sg = np.sin(model.gamma3)
    assert np.allclose(det_60(model, q43) * sg, paper_numeric, atol=1e-15)
    # legs 4-6: (60) has the wrong sign
    assert not np.allclose(det_60(model, q43)[..., 3:], paper_numeric[..., 3:])


def test_singular_configurations(model: HexapodModel) -> None:
    q = np.array(model.q_stand)
    q[0, 2] = 0.0          # tibia straight: sin q_tibia = 0
    q[1, 2] = math.pi      # folded
    # foot on the thigh axis: r = a3 + a2 c2 + a1 c12 = 0
    c2 = 0.5
    q2 = math.acos(c2)
    c12 = -(model.coxa_length + model.femur_length * c2) / model.tibia_length
    q[2] = [0.0, q2, math.acos(c12) - q2]
    det = np.linalg.det(jacobian(model, q))
    assert np.allclose(det[:3], 0.0, atol=1e-15)
    assert np.all(np.abs(det[3:]) > 1e-5)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=18, max_size=18),
       st.lists(st.floats(-30.0, 30.0), min_size=18, max_size=18))
def test_foot_forces_invert_the_virtual_work_of_a_foot_force(
        model: HexapodModel, us: list[float], fs: list[float]) -> None:
    """The torque holding a foot force F is -d(F . p_foot)/dq (finite differences of fk)."""
    q = model.q_lower + np.reshape(us, (6, 3)) * (model.q_upper - model.q_lower)
    F = np.reshape(fs, (6, 3))
    h = 1e-6
    tau = np.empty((6, 3))
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        work = np.sum(F * (fk(model, q + dq) - fk(model, q - dq)), axis=-1) / (2 * h)
        tau[:, j] = -work
    got = foot_forces(model, q, tau)
    regular = np.abs(jacobian_determinant(model, q)) > 1e-4
    assert np.allclose(got[regular], F[regular], atol=1e-4)
    assert np.all(np.isfinite(got) | ~regular[:, None])


def test_foot_forces_golden_and_unknown(model: HexapodModel) -> None:
    """Femur level, tibia vertical: an upward force F_z on the foot needs F_z times the femur
    length on the femur motor (foot-down positive) and nothing on the thigh or tibia."""
    q = np.tile([0.0, 0.0, math.pi / 2], (6, 1))
    tau = np.tile([0.0, 12.0 * model.femur_length, 0.0], (6, 1))
    assert np.allclose(foot_forces(model, q, tau), np.tile([0.0, 0.0, 12.0], (6, 1)),
                       atol=1e-9)
    q_bad = q.copy()
    q_bad[1, 2] = 0.0  # stretched: singular
    tau_bad = tau.copy()
    tau_bad[4, 0] = math.nan
    got = foot_forces(model, q_bad, tau_bad)
    assert np.isnan(got[[1, 4]]).all()
    assert np.isfinite(got[[0, 2, 3, 5]]).all()
    with pytest.raises(ShapeError, match=r'effort: expected shape \(6, 3\) like q'):
        foot_forces(model, q, np.zeros((2, 6, 3)))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=18, max_size=18),
       st.integers(0, 5))
def test_ik_round_trip_over_the_workspace(
        model: HexapodModel, fractions: list[float], leg: int) -> None:
    """Any joint-limit-respecting pose: IK of its feet succeeds and FK gives the feet back."""
    u = np.array(fractions).reshape(6, 3)
    q = model.q_lower + u * (model.q_upper - model.q_lower)
    # keep away from the knee singularity, where the two branches meet
    q[:, 2] = np.where(np.abs(q[:, 2]) < 1e-3, 1e-3, q[:, 2])
    p = fk(model, q)
    res = ik_nearest(model, p, q)
    assert np.allclose(fk(model, res.q)[res.success], p[res.success], atol=1e-9)
    dist = np.hypot(*(p[:, :2] - model.p_base_hip[:, :2]).T)
    ok = dist > 1e-6
    assert np.all(res.success[ok])
    assert np.allclose(res.q[ok], q[ok], atol=1e-6)
    assert not np.isnan(res.q).any()
    del leg


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-0.5, 0.5), min_size=18, max_size=18))
def test_ik_never_nan_and_reasons(model: HexapodModel, xs: list[float]) -> None:
    p = np.array(xs).reshape(6, 3)
    res = ik(model, p)
    assert not np.isnan(res.q).any()
    assert np.all((res.q >= model.q_lower - 1e-12) & (res.q <= model.q_upper + 1e-12))
    assert set(res.reason.tolist()) <= {'', 'unreachable', 'joint_limit', 'singular'}
    assert np.array_equal(res.success, res.reason == '')
    good = res.success
    assert np.allclose(fk(model, res.q)[good], p[good], atol=1e-9)


def test_all_branches(model: HexapodModel) -> None:
    q = np.array(model.q_stand)
    p = fk(model, q)
    allb = ik_all_branches(model, p)
    assert allb.q.shape == (6, 4, 3)
    unclipped = [ik_reference(model, p, thigh=t, knee=k) for t, k in BRANCHES]
    # branch 0 is the stance; the knee-mirrored branch reaches the same feet in its limits
    assert np.allclose(allb.q[:, 0], q, atol=1e-12)
    assert np.all(allb.success[:, 0])
    for b, (thigh, knee) in enumerate(BRANCHES):
        q_raw = unclipped[b].q
        del q_raw
        res = ik(model, p, thigh=thigh, knee=knee)
        assert np.array_equal(res.reason, allb.reason[:, b])
        assert (res.q[:, 2] >= -1e-12).all() if knee > 0 else True
    # Without limits every branch reaches the foot: check the unclipped maths directly.
    wide = type(model)(**{**model.__dict__, 'q_lower': np.full((6, 3), -4.0),
                          'q_upper': np.full((6, 3), 4.0)})
    for thigh, knee in BRANCHES:
        res = ik(wide, p, thigh=thigh, knee=knee)
        assert np.all(res.success)
        assert np.allclose(fk(wide, res.q), p, atol=1e-12)
        assert np.all(np.sign(res.q[:, 2]) == knee)


def test_failure_reasons(model: HexapodModel) -> None:
    p = np.array(model.p_base_foot_stand)
    p[0] = model.p_base_hip[0] + [1.0, 0.0, 0.0]                       # far away
    p[1] = model.p_base_hip[1] + [0.0, 0.0, -0.2]                      # on the thigh axis
    p[2] = model.p_base_hip[2] + [0.15, -0.05, -0.1]                  # behind: thigh limit
    yaw = model.hip_yaw[3]
    femur_joint = [model.coxa_length * math.cos(yaw), model.coxa_length * math.sin(yaw),
                   model.coxa_drop]
    p[3] = model.p_base_hip[3] + femur_joint                           # too close
    res = ik(model, p)
    assert res.reason.tolist()[:4] == ['unreachable', 'singular', 'joint_limit', 'unreachable']
    assert res.success.tolist() == [False, False, False, False, True, True]
    # unreachable far target: the leg is stretched towards it
    assert res.q[0, 2] == pytest.approx(0.0)
    assert not np.isnan(res.q).any()


def test_ik_nearest_batch_prefers_the_reference_branch(model: HexapodModel) -> None:
    wide = type(model)(**{**model.__dict__, 'q_lower': np.full((6, 3), -4.0),
                          'q_upper': np.full((6, 3), 4.0)})
    q = np.broadcast_to(np.array(model.q_stand), (4, 6, 3)).copy()
    q[1, :, 2] *= -1  # mirrored knee: same feet, other branch
    q[1, :, 1] = ik(wide, fk(wide, q[1]), knee=-1).q[:, 1]
    p = fk(wide, q)
    res = ik_nearest(wide, p, q)
    assert res.q.shape == (4, 6, 3) and res.success.shape == (4, 6)
    assert np.allclose(res.q, q, atol=1e-9)
    assert np.all(res.success)
