"""Support polygon, S_M, S_L, NESM (25)-(26) and the limiting angles (29)-(30)."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_kinematics import (
    HexapodModel,
    limiting_angles,
    stability_margin,
    support_polygon,
)

SQUARE = np.array([[0.1, -0.1, 0.0], [0.0, -0.2, 0.0], [-0.1, -0.1, 0.0],
                   [0.1, 0.1, 0.0], [0.0, 0.2, 0.0], [-0.1, 0.1, 0.0]])


def test_polygon_hull_order_and_collinear_points() -> None:
    poly = support_polygon(SQUARE, [True] * 6)
    assert set(poly.legs) == {0, 1, 2, 3, 4, 5}
    v = poly.vertices_2d
    area = 0.5 * sum(v[i, 0] * v[(i + 1) % len(v), 1] - v[(i + 1) % len(v), 0] * v[i, 1]
                     for i in range(len(v)))
    assert area > 0  # counter-clockwise
    feet = SQUARE.copy()
    feet[1] = [0.0, -0.1, 0.0]  # middle foot on the edge 0-2: not a vertex
    assert 1 not in support_polygon(feet, [True] * 6).legs


def test_margins_of_a_rectangle() -> None:
    feet = np.array([[0.2, -0.15, -0.1], [0.0, -0.15, -0.1], [-0.2, -0.15, -0.1],
                     [0.2, 0.15, -0.1], [0.0, 0.15, -0.1], [-0.2, 0.15, -0.1]])
    m = stability_margin(feet, [True] * 6, [0.05, 0.0, 0.0])
    assert m.stable
    assert m.s_m == pytest.approx(0.15)
    assert m.s_l == pytest.approx(0.15)      # 0.2 - 0.05 to the front edge
    # NESM on flat ground: tipping about the side edge at 0.15 m with the CoG 0.1 m up
    assert m.nesm == pytest.approx(math.hypot(0.15, 0.1) - 0.1)


def test_tripod_margin_and_unstable() -> None:
    feet = np.array([[0.23, -0.19, -0.1], [0.0, -0.19, -0.1], [-0.23, -0.19, -0.1],
                     [0.23, 0.19, -0.1], [0.0, 0.19, -0.1], [-0.23, 0.19, -0.1]])
    tripod = [True, False, True, False, True, False]
    m = stability_margin(feet, tripod, [0.0, 0.0, 0.0])
    a, b = feet[0, :2], feet[4, :2]
    expected = abs(a[0] * b[1] - a[1] * b[0]) / np.linalg.norm(a - b)
    assert m.s_m == pytest.approx(expected)
    out = stability_margin(feet, tripod, [0.0, 0.2, 0.0])
    assert not out.stable and out.s_m < 0 and out.nesm == 0.0
    two = stability_margin(feet, [True, False, False, True, False, False], [0.0, 0.0, 0.0])
    assert not two.stable and two.s_m == pytest.approx(-0.23)


def test_nesm_matches_eq_26_on_uneven_ground() -> None:
    rng = np.random.default_rng(3)
    feet = SQUARE * 1.5 + np.c_[np.zeros((6, 2)), rng.uniform(-0.05, 0.05, 6)]
    cog = np.array([0.01, 0.02, 0.12])
    m = stability_margin(feet, [True] * 6, cog)
    poly = support_polygon(feet, [True] * 6)
    up = np.array([0.0, 0.0, 1.0])
    hs = []
    k = len(poly.legs)
    for i in range(k):
        a, b = poly.vertices[i], poly.vertices[(i + 1) % k]
        e = (b - a) / np.linalg.norm(b - a)
        r_vec = (cog - a) - ((cog - a) @ e) * e            # R_i: CoG to the axis
        beta = math.asin(abs(e @ up))                       # axis inclination
        vertical_normal = up - (up @ e) * e                 # in the vertical plane of the axis
        vertical_normal /= np.linalg.norm(vertical_normal)
        alpha = math.acos(np.clip(r_vec @ vertical_normal / np.linalg.norm(r_vec), -1, 1))
        hs.append(np.linalg.norm(r_vec) * (1 - math.cos(alpha)) * math.cos(beta))  # (26)
    assert m.nesm == pytest.approx(min(hs), abs=1e-12)


def test_gravity_direction_changes_the_margin() -> None:
    tilted = np.array([math.sin(0.2), 0.0, -math.cos(0.2)])
    level = stability_margin(SQUARE, [True] * 6, [0.0, 0.0, 0.1])
    slope = stability_margin(SQUARE, [True] * 6, [0.0, 0.0, 0.1], gravity=tilted)
    assert slope.s_m < level.s_m


def test_limiting_angles_reproduce_the_paper(model: HexapodModel) -> None:
    """alpha_max = 23.38 deg, beta_max = 27.75 deg with h_b = 100 mm and the nominal stance."""
    alpha_max, beta_max = limiting_angles(model)
    assert math.degrees(alpha_max) == pytest.approx(23.38, abs=0.005)
    assert math.degrees(beta_max) == pytest.approx(27.75, abs=0.005)
    assert model.standing_height == pytest.approx(0.1)
    assert np.abs(model.p_base_foot_stand[:, 0]).max() == pytest.approx(0.2313)
    assert np.abs(model.p_base_foot_stand[:, 1]).max() == pytest.approx(0.1901)


def test_nominal_stance_margins(model: HexapodModel) -> None:
    six = stability_margin(model.p_base_foot_stand, [True] * 6, [0.0, 0.0, 0.0])
    tripod = stability_margin(model.p_base_foot_stand, [True, False, True, False, True, False],
                              [0.0, 0.0, 0.0])
    assert six.s_m == pytest.approx(0.1901)
    assert tripod.s_m > 0.09


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
       st.lists(st.floats(-0.03, 0.03), min_size=2, max_size=2))
def test_margins_do_not_depend_on_the_frame(yaw: float, dx: float, dy: float,
                                            cog_xy: list[float]) -> None:
    """Turning and shifting feet, CoG and heading together about the vertical changes nothing."""
    feet = np.array([[0.23, -0.19, -0.1], [0.0, -0.2, -0.12], [-0.23, -0.19, -0.09],
                     [0.22, 0.19, -0.1], [0.0, 0.2, -0.1], [-0.23, 0.18, -0.11]])
    cog = np.array([*cog_xy, 0.0])
    mask = [True, False, True, True, True, False]
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shift = np.array([dx, dy, 0.05])
    a = stability_margin(feet, mask, cog)
    b = stability_margin(feet @ rot.T + shift, mask, rot @ cog + shift, heading=rot[:, 0])
    assert a.stable == b.stable
    assert a.s_m == pytest.approx(b.s_m, abs=1e-12)
    assert a.s_l == pytest.approx(b.s_l, abs=1e-12)
    assert a.nesm == pytest.approx(b.nesm, abs=1e-12)
    dists = np.linalg.norm((feet - cog)[np.array(mask)][:, :2], axis=-1)
    assert a.s_m <= dists.min() + 1e-12
