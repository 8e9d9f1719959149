"""Frames: the paper {B} <-> base_link conversion, attitude parameterisations, eq. (56)."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_kinematics import (
    C_BASE_PAPER,
    ShapeError,
    base_from_paper,
    omega_from_paper_euler_rates,
    paper_angles_from_rotation,
    paper_euler_rates,
    paper_from_base,
    rotation_from_paper_angles,
    rotation_from_rotvec,
    rotation_from_rpy,
    rotvec_from_rotation,
    rpy_from_rotation,
    skew,
    twist_flow,
)
from myrmex_kinematics.frames import paper_euler_rate_matrix, paper_rotation, rot_x, rot_y, rot_z

angle = st.floats(-math.pi, math.pi)
tilt = st.floats(-1.5, 1.5)


def test_conversion_matrix() -> None:
    assert np.allclose(C_BASE_PAPER @ C_BASE_PAPER.T, np.eye(3))
    assert np.linalg.det(C_BASE_PAPER) == pytest.approx(1.0)
    # paper y (forward) is base x; paper x (legs 1-3, the right side) is base -y
    assert np.allclose(base_from_paper([0, 1, 0]), [1, 0, 0])
    assert np.allclose(base_from_paper([1, 0, 0]), [0, -1, 0])
    v = np.random.default_rng(1).normal(size=(4, 3))
    assert np.allclose(paper_from_base(base_from_paper(v)), v)
    assert np.allclose(base_from_paper(v), v @ C_BASE_PAPER.T)


@settings(max_examples=100, deadline=None)
@given(angle, tilt, angle)
def test_rpy_is_the_product_of_elementary_rotations(roll: float, pitch: float,
                                                     yaw: float) -> None:
    r = rotation_from_rpy(roll, pitch, yaw)
    assert np.allclose(r, rot_z(yaw) @ rot_y(pitch) @ rot_x(roll))
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    back = rpy_from_rotation(r)
    assert np.allclose(rotation_from_rpy(*back), r, atol=1e-9)
    assert np.allclose(back, (roll, pitch, yaw), atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(angle, tilt, angle)
def test_paper_angles_round_trip(alpha: float, beta: float, phi: float) -> None:
    r = rotation_from_paper_angles(alpha, beta, phi)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.allclose(paper_angles_from_rotation(r), (alpha, beta, phi), atol=1e-9)
    # R_b of eq. (9) with the corrected eq. (55)
    rb = paper_rotation(alpha, beta, phi)
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    cf, sf = math.cos(phi), math.sin(phi)
    eq55 = np.array([
        [cb * cf, cf * sa * sb - ca * sf, sa * sf + ca * cf * sb],
        [cb * sf, ca * cf + sa * sb * sf, ca * sb * sf - sa * cf],   # (2,3) corrected
        [-sb, cb * sa, ca * cb],                                   # (3,3) corrected
    ])
    assert np.allclose(rb, eq55, atol=1e-12)


def test_eq_55_as_printed_is_wrong() -> None:
    alpha, beta, phi = 0.3, 0.2, 0.1
    rb = paper_rotation(alpha, beta, phi)
    printed_23 = math.cos(alpha) * math.sin(beta) * math.sin(phi)
    printed_33 = math.cos(phi) * math.cos(beta)
    assert rb[1, 2] != pytest.approx(printed_23)
    assert rb[2, 2] != pytest.approx(printed_33)


def test_paper_angles_meaning() -> None:
    """alpha = paper pitch (nose up positive), beta = roll, phi = yaw (to first order)."""
    eps = 1e-3
    roll, pitch, yaw = rpy_from_rotation(rotation_from_paper_angles(eps, 0.0, 0.0))
    assert (roll, pitch, yaw) == pytest.approx((0.0, -eps, 0.0), abs=1e-12)
    roll, pitch, yaw = rpy_from_rotation(rotation_from_paper_angles(0.0, eps, 0.0))
    assert (roll, pitch, yaw) == pytest.approx((eps, 0.0, 0.0), abs=1e-12)
    # nose up: the front (base +x) rises
    r = rotation_from_paper_angles(0.2, 0.0, 0.0)
    assert (r @ [1.0, 0.0, 0.0])[2] > 0


@settings(max_examples=50, deadline=None)
@given(angle, tilt, angle, st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_euler_rate_map_56(alpha: float, beta: float, phi: float, rates: list[float]) -> None:
    """(56) against the numerical derivative of R_b: skew(omega) = R' R^T."""
    h = 1e-6
    a = np.array([alpha, beta, phi])
    r = np.array(rates)
    r_plus = rotation_from_paper_angles(*(a + h * r))
    r_minus = rotation_from_paper_angles(*(a - h * r))
    r_dot = (r_plus - r_minus) / (2 * h)
    w_skew = r_dot @ rotation_from_paper_angles(*a).T
    omega = omega_from_paper_euler_rates(a, r)
    assert np.allclose(w_skew, skew(omega), atol=1e-6)
    inv = paper_euler_rates(a, omega)
    assert not inv.singular
    assert inv.cos_beta == pytest.approx(math.cos(beta))
    assert np.allclose(inv.rates, r, atol=1e-6 / max(1e-3, abs(math.cos(beta))))
    assert np.linalg.det(paper_euler_rate_matrix(beta, phi)) == pytest.approx(math.cos(beta))


def test_euler_rate_singularity_is_reported() -> None:
    res = paper_euler_rates([0.1, math.pi / 2, 0.3], [0.1, 0.2, 0.3])
    assert res.singular
    assert np.array_equal(res.rates, np.zeros(3))
    assert abs(res.cos_beta) < 1e-9


def test_skew() -> None:
    a, b = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.1, 2.0])
    assert np.allclose(skew(a) @ b, np.cross(a, b))


def _expm_series(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a 30-term Taylor series."""
    k = max(0, int(math.ceil(math.log2(max(np.abs(A).sum(axis=1).max(), 1e-300)))) + 1)
    B = A / 2.0 ** k
    out, term = np.eye(A.shape[0]), np.eye(A.shape[0])
    for n in range(1, 30):
        term = term @ B / n
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
       st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       st.floats(-0.5, 0.5), st.sampled_from([1.0, 1e-6, 1e-11]))
def test_twist_flow_is_the_se3_exponential(v: list[float], w: list[float], t: float,
                                           scale: float) -> None:
    """Against expm of the 4x4 twist matrix [[skew(w), v], [0, 0]] t, small angles too."""
    v_, w_ = np.array(v), np.array(w) * scale
    R, c = twist_flow(v_, w_, t)
    xi = np.zeros((4, 4))
    xi[:3, :3] = skew(w_)
    xi[:3, 3] = v_
    T = _expm_series(xi * t)
    np.testing.assert_allclose(R, T[:3, :3], atol=1e-12)
    np.testing.assert_allclose(c, T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rotation_from_rotvec(w_ * t), T[:3, :3], atol=1e-12)


def test_twist_flow_takes_one_twist() -> None:
    msg = r'twist_flow takes one twist, got v \(2, 3\) and w \(3,\)'
    with pytest.raises(ShapeError, match=msg):
        twist_flow(np.zeros((2, 3)), np.zeros(3), 0.1)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(0.0, 3.1))
def test_rotvec_from_rotation_inverts_rodrigues(axis: list[float], theta: float) -> None:
    a = np.asarray(axis)
    if np.linalg.norm(a) < 1e-3:
        a = np.array([1.0, 0.0, 0.0])
    w = a / np.linalg.norm(a) * theta
    np.testing.assert_allclose(rotvec_from_rotation(rotation_from_rotvec(w)), w, atol=1e-9)
    small = 1e-7 * a
    np.testing.assert_allclose(rotvec_from_rotation(rotation_from_rotvec(small)), small,
                               atol=1e-15)
    with pytest.raises(ShapeError, match=r'R: expected shape \(3, 3\)'):
        rotvec_from_rotation(np.eye(4))
