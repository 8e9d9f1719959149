"""The reactive swing state machine (myrmex_control.swing): early, late, blocked, no ground."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control.swing import (
    SwingPhase,
    SwingSettings,
    adapted_step_height,
    advance,
    start,
)

PEP = np.array([0.16, -0.13, -0.10])
AEP = np.array([0.22, -0.13, -0.10])
DT = 0.02
T_SW = 0.75
CFG = SwingSettings()


def fly(ground, cfg: SwingSettings = CFG, blocked_below: float | None = None,
        block_x: float = math.inf, ticks: int = 200):
    """Run a swing against a kinematic foot: it goes where it is commanded unless the ground
    (``ground(x)``, m) or a riser (x beyond ``block_x`` below ``blocked_below``) stops it;
    contact is the foot on the ground or against the riser. Returns the states."""
    s = start(PEP, AEP, 0.03, T_SW)
    foot = PEP.copy()
    contact = True  # leaves the ground loaded
    states = [s]
    for _ in range(ticks):
        s = advance(s, DT, contact, foot, cfg)
        states.append(s)
        if not s.in_air:
            break
        target = s.foot.copy()
        against = blocked_below is not None and foot[0] <= block_x < target[0] and \
            target[2] < blocked_below
        if against:
            target[0] = min(foot[0], block_x)
        target[2] = max(target[2], ground(target[0]))
        contact = against or target[2] <= ground(target[0]) + 1e-9
        foot = target
    return states


def test_on_flat_ground_the_swing_ends_at_the_aep_when_the_curve_does():
    states = fly(lambda x: AEP[2])
    last = states[-1]
    assert last.phase is SwingPhase.LANDED
    np.testing.assert_allclose(last.foot, AEP, atol=1e-6)
    # landed in the tick after the curve's end: no search below the ground
    assert len(states) - 1 == pytest.approx(T_SW / DT + 1, abs=1)
    assert min(s.foot[2] for s in states) >= AEP[2] - 1e-9


def test_early_touchdown_stops_the_descent_where_the_foot_meets_the_ground():
    block = AEP[2] + 0.02  # a 20 mm block under the second half of the step
    states = fly(lambda x: block if x > 0.19 else AEP[2])
    last = states[-1]
    assert last.phase is SwingPhase.LANDED
    assert last.foot[2] == pytest.approx(block, abs=1e-9)
    assert last.elapsed < T_SW  # before the curve would have ended
    assert all(s.phase is SwingPhase.TRANSFER for s in states[:-1])


def test_late_touchdown_searches_down_and_lands_on_the_lower_ground():
    low = AEP[2] - 0.045  # terrain D's 45 mm
    states = fly(lambda x: low if x > 0.2 else AEP[2])
    phases = [s.phase for s in states]
    assert SwingPhase.SEARCH in phases
    last = states[-1]
    assert last.phase is SwingPhase.LANDED
    assert last.foot[2] == pytest.approx(low, abs=CFG.search_speed * DT + 1e-9)
    # the search takes depth / speed, within a tick or two
    search_ticks = phases.count(SwingPhase.SEARCH)
    assert search_ticks * DT == pytest.approx(0.045 / CFG.search_speed, abs=2 * DT)


def test_no_ground_within_the_search_depth_is_reported_and_the_foot_holds_at_the_bottom():
    states = fly(lambda x: -1.0, ticks=200)
    last = states[-1]
    assert last.phase is SwingPhase.NO_GROUND and last.in_air
    assert last.foot[2] == pytest.approx(AEP[2] - CFG.search_depth)
    assert CFG.search_depth >= 0.045
    again = advance(last, DT, True, last.foot, CFG)
    assert again is last  # NO_GROUND holds until the planner starts a new swing


def test_a_blocked_foot_lifts_higher_and_retries_and_lands_on_the_step():
    top = AEP[2] + 0.04  # a 40 mm riser at x = 0.185, higher than the 30 mm step height
    states = fly(lambda x: top if x > 0.185 else PEP[2], blocked_below=top, block_x=0.185)
    phases = [s.phase for s in states]
    assert SwingPhase.RETRY in phases
    last = states[-1]
    assert last.phase is SwingPhase.LANDED
    assert last.foot[2] == pytest.approx(top, abs=1e-9)
    assert last.foot[0] > 0.185  # on top of the step, not in front of it
    assert 1 <= last.retries <= CFG.max_retries


def test_the_lift_off_load_is_no_touchdown():
    """The foot leaves the ground loaded: contact counts only once it has been in the air."""
    s = start(PEP, AEP, 0.03, T_SW)
    for _ in range(5):
        s = advance(s, DT, True, PEP, CFG)
    assert s.phase is SwingPhase.TRANSFER and not s.airborne


def test_without_a_contact_estimate_the_swing_lands_on_its_aep_as_the_paper_does():
    s = start(PEP, AEP, 0.03, T_SW)
    n = 0
    while s.in_air:
        s = advance(s, DT, None, None, CFG)
        n += 1
    np.testing.assert_allclose(s.foot, AEP)
    assert n == round(T_SW / DT)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 0.06), st.lists(st.floats(-0.06, 0.06), max_size=8))
def test_the_step_height_grows_with_the_terrain_within_its_limits(base, steps):
    h = adapted_step_height(base, np.array(steps), 0.06)
    assert base <= h <= max(0.06, base)
    if steps:
        assert h == pytest.approx(min(base + max(abs(x) for x in steps), max(0.06, base)))


def test_a_search_the_foot_cannot_follow_ends_as_no_ground():
    """A foot that stays where it is (out of reach) while its search target goes down: the
    search gives up SEARCH_SLACK after its depth at its speed instead of holding the gait."""
    from myrmex_control.swing import SEARCH_SLACK

    s = start(PEP, AEP, 0.03, T_SW)
    while s.phase is SwingPhase.TRANSFER:
        s = advance(s, DT, False, s.foot, CFG)
    stuck = s.foot.copy()
    n = 0
    while s.phase is SwingPhase.SEARCH:
        s = advance(s, DT, False, stuck, CFG)
        n += 1
    assert s.phase is SwingPhase.NO_GROUND
    assert n * DT == pytest.approx(CFG.search_depth / CFG.search_speed + SEARCH_SLACK,
                                   abs=2 * DT)


def test_the_reactive_curve_lifts_before_it_moves_forward_and_comes_down_vertically():
    """With a lift fraction the foot is half its height up before it has moved 1 % of the
    step, and the last half of its descent is straight down onto the AEP."""
    from myrmex_control.trajectory import SwingCurve

    h, lift = 0.03, 0.25
    curve = SwingCurve(PEP, AEP, h, lift)
    tau = np.linspace(0.0, 1.0, 2001)
    p, dp, ddp = curve.evaluate(tau)
    step = AEP[0] - PEP[0]
    progress = (p[:, 0] - PEP[0]) / step
    up = p[:, 2] - (PEP[2] + progress * (AEP[2] - PEP[2]))
    assert up[np.argmax(progress > 0.01)] >= 0.5 * h
    np.testing.assert_allclose(p[tau >= 1.0 - lift / 2, 0], AEP[0], atol=1e-12)
    assert up[tau >= 1.0 - lift / 2].max() <= 0.5 * h + 1e-12
    np.testing.assert_allclose(p[[0, -1]], [PEP, AEP], atol=1e-12)
    np.testing.assert_allclose(dp[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(ddp[[0, -1]], 0.0, atol=1e-9)
    # the derivatives are those of the position (finite differences)
    d = tau[1] - tau[0]
    np.testing.assert_allclose(np.gradient(p, d, axis=0)[1:-1], dp[1:-1], atol=2e-4)
    np.testing.assert_allclose(np.gradient(dp, d, axis=0)[2:-2], ddp[2:-2], atol=0.05 * h / d)


def test_a_reactive_swing_on_the_vertical_curve_lands_early_on_a_block_from_above():
    block = AEP[2] + 0.015  # terrain A's 15 mm under the second half of the step
    s = start(PEP, AEP, 0.03, T_SW, lift=0.25)
    foot, contact = PEP.copy(), True
    while s.in_air:
        s = advance(s, DT, contact, foot, CFG)
        target = s.foot.copy()
        ground = block if target[0] > 0.19 else PEP[2]
        # the block's face stops a foot moving forward below its top
        if foot[0] <= 0.19 < target[0] and target[2] < block:
            target[0] = foot[0]
        target[2] = max(target[2], ground)
        contact = target[2] <= ground + 1e-9
        foot = target
    assert s.phase is SwingPhase.LANDED and s.retries == 0  # never against the face
    assert s.foot[2] == pytest.approx(block, abs=1e-9)
    assert s.foot[0] == pytest.approx(AEP[0], abs=1e-3)


def test_a_search_goes_on_down_when_the_foot_rests_above_its_target():
    """The posture corrections shift the foot from the planner's target: a foot measured
    4 mm above the target it cannot reach does not hold the search; the target creeps down
    at least SEARCH_CREEP of the search speed until the foot meets the ground."""
    from myrmex_control.swing import SEARCH_CREEP

    s = start(PEP, AEP, 0.03, T_SW)
    while s.phase is SwingPhase.TRANSFER:
        s = advance(s, DT, False, s.foot, CFG)
    ground = AEP[2] - 0.01
    n = 0
    while s.in_air and n < 200:
        foot = s.foot + np.array([0.0, 0.0, 0.004])  # 4 mm offset from the target
        foot[2] = max(foot[2], ground)
        s = advance(s, DT, bool(foot[2] <= ground + 1e-9), foot, CFG)
        n += 1
    assert s.phase is SwingPhase.LANDED
    assert s.foot[2] == pytest.approx(ground, abs=1e-9)
    assert n * DT <= (0.014 / (SEARCH_CREEP * CFG.search_speed)) + 3 * DT


def test_a_hanging_stance_foot_searches_down_from_where_it_is():
    from myrmex_control.swing import search_from

    hanging = np.array([0.2, -0.19, -0.08])
    ground = -0.1
    s = search_from(hanging)
    assert s.phase is SwingPhase.SEARCH and s.in_air
    foot = hanging.copy()
    for _ in range(100):
        s = advance(s, DT, bool(foot[2] <= ground + 1e-9), foot, CFG)
        if not s.in_air:
            break
        foot = np.array([*hanging[:2], max(float(s.foot[2]), ground)])
    assert s.phase is SwingPhase.LANDED
    assert s.foot[2] == pytest.approx(ground)
    np.testing.assert_allclose(s.foot[:2], hanging[:2])
