"""Load sharing and the ground under the stance feet (``control_mode: adaptive``).

The plant: the robot's kinematics on a compliant ground, each foot pressing with
``k * penetration``; the body held level (an ideal attitude loop) at the height where the
feet carry its weight; servos that reach every command. The efforts the controller sees
are the joint torques of those foot forces, ``tau = -J^T F``.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control import _kin
from myrmex_control.posture import PostureCore
from myrmex_control.posture_ground import clearance_height, ground_plane
from myrmex_control.posture_load import admittance_rates, centre_of_mass, load_shares
from myrmex_control.posture_types import (
    BodyTwist,
    ImuAttitude,
    JointSample,
    PostureConfig,
    PostureInputs,
    PostureState,
    SwingTargets,
)
import myrmex_kinematics as mk
from myrmex_kinematics.model import load_model

MODEL = load_model()
WEIGHT = MODEL.total_mass * 9.81
#: Ground stiffness under each foot, N/m: a compliant ground (a mat, soft soil) against
#: which the admittance's loop gain per tick is load_gain * period * k = 0.75 < 1.
STIFFNESS = 2000.0


def plant_forces(q: np.ndarray, ground: np.ndarray) -> tuple[np.ndarray, float]:
    """Vertical foot forces (6,) N and body height (m) of the level body on the ground.

    ``ground`` (6,) m is the ground height under each foot; the body's height solves
    ``sum k max(0, ground - (z + p_z)) = weight`` by bisection.
    """
    p_z = _kin.fk(MODEL, q)[:, 2]

    def load(z: float) -> float:
        return float(np.sum(STIFFNESS * np.maximum(0.0, ground - (z + p_z))))

    lo, hi = -1.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if load(mid) > WEIGHT else (lo, mid)
    z = 0.5 * (lo + hi)
    return STIFFNESS * np.maximum(0.0, ground - (z + p_z)), z


def efforts_of(q: np.ndarray, fz: np.ndarray) -> np.ndarray:
    """Joint torques (6, 3) N m that hold the vertical foot forces ``fz`` (6,) N."""
    J = np.asarray(mk.jacobian(MODEL, q))
    F = np.zeros((6, 3))
    F[:, 2] = fz
    return np.asarray(-np.einsum('nji,nj->ni', J, F))


def run_plant(config: PostureConfig, ground: np.ndarray,
              ticks: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Close the loop for ``ticks`` periods; the forces (6,) N and shares (6,) N per tick."""
    core = PostureCore(MODEL, config)
    state = PostureState()
    q = np.asarray(MODEL.q_stand, dtype=float).copy()
    forces, shares = [], []
    for k in range(ticks):
        t = k * config.period
        fz, _ = plant_forces(q, ground)
        inputs = PostureInputs(imu=ImuAttitude(t, 0.0, 0.0),
                               joint_states=JointSample(t, q.copy(), efforts_of(q, fz)),
                               swing_targets=SwingTargets(t, {}),
                               body_twist=BodyTwist(t, np.zeros(3), np.zeros(3)))
        cmd, state = core.tick(t, state, inputs)
        assert cmd.q is not None
        forces.append(fz)
        shares.append(cmd.load_share)
        q = cmd.q.copy()
    return forces, shares


ADAPTIVE = PostureConfig(control_mode='adaptive', load_gain=0.005)


def test_a_foot_above_lower_ground_is_pushed_down_until_it_carries_its_share() -> None:
    """Leg 1's ground is 10 mm below its neighbours': it starts at 0 N and carries its share
    (a sixth of the weight on this symmetric stance) within the dead band in 12 ticks."""
    ground = np.zeros(6) - MODEL.standing_height
    ground[0] -= 0.010
    forces, shares = run_plant(ADAPTIVE, ground, 40)
    assert forces[0][0] == 0.0
    np.testing.assert_allclose(shares[-1], WEIGHT / 6.0, rtol=1e-2)  # the CoM moves a little
    settled = [k for k in range(40)
               if np.all(np.abs(forces[k] - WEIGHT / 6.0) <= ADAPTIVE.load_deadband + 0.1)]
    assert settled and settled[0] <= 12, settled[:3]
    assert all(np.all(np.abs(forces[k] - WEIGHT / 6.0) <= ADAPTIVE.load_deadband + 0.1)
               for k in range(settled[0], 40))


def test_an_overloaded_foot_yields() -> None:
    """Leg 4 stands on ground 10 mm higher: it starts with about twice its share and comes
    down to it within the dead band."""
    ground = np.zeros(6) - MODEL.standing_height
    ground[3] += 0.010
    forces, _ = run_plant(ADAPTIVE, ground, 40)
    assert forces[0][3] > 1.8 * WEIGHT / 6.0
    assert abs(forces[-1][3] - WEIGHT / 6.0) <= ADAPTIVE.load_deadband + 0.1


def test_the_paper_mode_leaves_the_hanging_foot_hanging() -> None:
    ground = np.zeros(6) - MODEL.standing_height
    ground[0] -= 0.010
    forces, shares = run_plant(PostureConfig(control_mode='paper'), ground, 40)
    assert forces[-1][0] == 0.0
    assert np.all(np.isnan(shares[-1]))


def test_load_sharing_needs_efforts() -> None:
    """Without efforts the adaptive mode commands what the paper mode does."""
    q = np.asarray(MODEL.q_stand, dtype=float)
    inputs = PostureInputs(imu=ImuAttitude(0.0, 0.0, 0.0), joint_states=JointSample(0.0, q),
                           swing_targets=SwingTargets(0.0, {}),
                           body_twist=BodyTwist(0.0, np.zeros(3), np.zeros(3)))
    cmd_a, _ = PostureCore(MODEL, ADAPTIVE).tick(0.0, PostureState(), inputs)
    cmd_p, _ = PostureCore(MODEL, PostureConfig()).tick(0.0, PostureState(), inputs)
    assert cmd_a.q is not None and cmd_p.q is not None
    np.testing.assert_allclose(cmd_a.q, cmd_p.q, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=6, max_size=6),
       st.floats(-0.03, 0.03), st.floats(-0.03, 0.03))
def test_tripod_shares_are_the_statics(xs: list[float], cx: float, cy: float) -> None:
    """Three feet around the CoG: the shares carry the total with no moment about it."""
    feet = np.array([[0.2 + abs(xs[0]) * 0.1, 0.15 + xs[1] * 0.1],
                     [-0.2 - abs(xs[2]) * 0.1, 0.15 + xs[3] * 0.1],
                     [xs[4] * 0.1, -0.2 - abs(xs[5]) * 0.1]])
    f = load_shares(feet, 30.0, np.array([cx, cy]))
    assert np.all(f >= 0.0)
    assert math.isclose(float(f.sum()), 30.0, rel_tol=1e-9)
    np.testing.assert_allclose(f @ (feet - [cx, cy]), 0.0, atol=1e-9)


def test_shares_are_not_negative_outside_the_polygon() -> None:
    feet = np.array([[0.2, 0.1], [0.2, -0.1], [0.1, 0.0]])
    f = load_shares(feet, 30.0)  # the CoG (origin) is behind all three feet
    assert np.all(f >= 0.0) and math.isclose(float(f.sum()), 30.0)


def test_admittance_dead_band_and_limit() -> None:
    v = admittance_rates(np.array([0.0, 10.0, 5.0, np.nan]), np.array([5.0, 5.0, 5.5, 5.0]),
                         0.01, 1.0, 0.03)
    np.testing.assert_allclose(v, [-0.03, 0.03, 0.0, 0.0])


def test_ground_plane_and_clearances() -> None:
    """A plane rising 10 % along x under four feet; the coxa over the rising side needs the
    body higher, and so does a foot on a high block."""
    feet = np.array([[0.2, 0.15, -0.08], [0.2, -0.15, -0.08], [-0.2, 0.15, -0.12],
                     [-0.2, -0.15, -0.12]])
    plane = ground_plane(feet)
    assert plane is not None
    np.testing.assert_allclose(plane, [-0.1, 0.1, 0.0], atol=1e-12)
    assert ground_plane(feet[:2]) is None
    assert ground_plane(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.001, 0.0]])) is None
    low = np.array([[0.1, 0.05, -0.023]])  # 0.067 over the plane there
    # The least height that keeps the clearance (the controller raises its reference only
    # where this exceeds it).
    assert clearance_height(feet, plane, low, 0.0, 0.05) == pytest.approx(0.1 - 0.017)
    assert clearance_height(feet, plane, low, 0.0, 0.1) == pytest.approx(0.1 + 0.033)
    # base_link is 0.08 over the highest foot; 0.09 needs it 0.01 higher.
    assert clearance_height(feet, plane, low, 0.09, 0.0) == pytest.approx(0.1 + 0.01)
    assert clearance_height(feet, plane, low, 0.0, 0.0) == -math.inf


def test_centre_of_mass_follows_the_legs() -> None:
    """Standing symmetric: the centre of mass is on the body's axis. Legs 1, 3, 5 swung
    forward by 0.2 rad at the thigh move it forward by their mass times their links' mean
    displacement over the total mass."""
    q = np.asarray(MODEL.q_stand, dtype=float).copy()
    c0 = centre_of_mass(MODEL, q)
    np.testing.assert_allclose(c0[:2], 0.0, atol=1e-12)
    legs = [0, 2, 4]
    q1 = q.copy()
    q1[legs, 0] += np.array([1.0, 1.0, -1.0]) * 0.2  # right legs +, left leg 5 - (forward)
    c1 = centre_of_mass(MODEL, q1)
    foot_shift = _kin.fk(MODEL, q1)[legs] - _kin.fk(MODEL, q)[legs]
    assert np.all(foot_shift[:, 0] > 0.0)
    leg_mass = MODEL.coxa_mass + MODEL.femur_mass + MODEL.tibia_mass
    # Every link of a leg moves less than its foot: the shift is positive and below the bound.
    bound = leg_mass * float(foot_shift[:, 0].sum()) / MODEL.total_mass
    assert 0.2 * bound < c1[0] - c0[0] < bound
