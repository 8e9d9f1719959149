"""Posture core: attitude loop stability, reachability and limits, stale inputs, determinism.

The plant in these tests is kinematic and exact: the stance feet stay where they are in the
world, and the body pose is the rigid transform that best maps the commanded foot positions
(FK of the command) onto them (Kabsch). A delay of ``d`` ticks feeds the controller the
attitude of ``d`` ticks ago, as a slow IMU or servo would.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control import _kin
from myrmex_control.posture import PostureCore
from myrmex_control.posture_attitude import loop_stable, quat_to_roll_pitch, roll_pitch_to_quat
from myrmex_control.posture_params import TABLE, config_from_params
from myrmex_control.posture_types import (
    JOINT_NAMES,
    BodyPoseRef,
    BodyTwist,
    ImuAttitude,
    JointSample,
    PostureConfig,
    PostureInputs,
    PostureState,
    SwingTargets,
)
from myrmex_kinematics.model import load_model
from myrmex_ros_util.params import ParameterConfigError

DEG = math.pi / 180.0
MODEL = load_model()


def rot_rp(roll: float, pitch: float) -> np.ndarray:
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return Ry @ Rx


def kabsch(p_body: np.ndarray, p_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, x with R p_body + x ~= p_world (rows are points)."""
    cb, cw = p_body.mean(0), p_world.mean(0)
    H = (p_body - cb).T @ (p_world - cw)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cw - R @ cb


def rp_of(R: np.ndarray) -> tuple[float, float]:
    return math.atan2(R[2, 1], R[2, 2]), math.asin(-max(-1.0, min(1.0, R[2, 0])))


def inputs_for(t: float, roll: float, pitch: float, q: np.ndarray,
               swing: dict[str, float] | None = None, twist=None, ref=None) -> PostureInputs:
    return PostureInputs(
        imu=ImuAttitude(t, roll, pitch),
        joint_states=JointSample(t, q),
        swing_targets=SwingTargets(t, swing or {}),
        body_twist=BodyTwist(t, np.zeros(3) if twist is None else np.asarray(twist[:3]),
                             np.zeros(3) if twist is None else np.asarray(twist[3:])),
        body_pose=ref,
    )


def run_platform(config: PostureConfig, tilt: tuple[float, float], seconds: float,
                 delay: int = 1) -> tuple[list[float], list[float], PostureCore, list]:
    """Robot standing on a plane tilted by (roll, pitch); body starts parallel to it."""
    core = PostureCore(MODEL, config)
    R0 = rot_rp(*tilt)
    feet_world = (R0 @ MODEL.p_base_foot_stand.T).T  # fixed, body at the origin
    state = PostureState()
    q_meas = MODEL.q_stand.copy()
    history = [rp_of(R0)] * (delay + 1)
    rolls, pitches, cmds = [], [], []
    n = round(seconds / config.period)
    for k in range(n):
        t = k * config.period
        roll, pitch = history[-1 - delay]
        cmd, state = core.tick(t, state, inputs_for(t, roll, pitch, q_meas))
        cmds.append(cmd)
        q_meas = cmd.q
        R, _ = kabsch(_kin.fk(MODEL, cmd.q), feet_world)
        history.append(rp_of(R))
        rolls.append(history[-1][0])
        pitches.append(history[-1][1])
    return rolls, pitches, core, cmds


def test_standing_level_commands_the_stance_unchanged() -> None:
    core = PostureCore(MODEL, PostureConfig())
    cmd, state = core.tick(0.0, PostureState(), inputs_for(0.0, 0.0, 0.0, MODEL.q_stand))
    assert cmd.q is not None
    np.testing.assert_allclose(cmd.q, MODEL.q_stand, atol=1e-9)
    assert cmd.stance.all()
    assert cmd.margin == pytest.approx(0.1901, abs=1e-6)  # the lateral half-width of the stance
    assert cmd.height == pytest.approx(MODEL.standing_height, abs=1e-9)
    assert not cmd.status.held and not cmd.status.unreachable


@pytest.mark.parametrize('form', ['exact', 'position', 'paper'])
def test_default_gains_level_the_body_on_a_tilted_plane(form: str) -> None:
    cfg = PostureConfig(wbk_form=form)
    rolls, pitches, _, cmds = run_platform(cfg, (8 * DEG, -10 * DEG), 3.0)
    # The paper's rate law moves the feet by the hip lever arm, not the foot's, so the body
    # turns less than asked per tick and settles more slowly (its drift is measured in
    # myrmex_kinematics); the loop still converges.
    tol = 0.1 * DEG if form == 'paper' else 0.05 * DEG
    assert abs(rolls[-1]) < tol
    assert abs(pitches[-1]) < tol
    assert all(not c.status.unreachable for c in cmds)


def test_error_shrinks_by_the_paper_gain_per_period_without_delay() -> None:
    # At T_s = 75 ms, K_roll = 0.5 and K_pitch = 0.25 remove that fraction of the error per tick.
    rolls, pitches, _, _ = run_platform(PostureConfig(max_body_rate=10.0), (2 * DEG, 2 * DEG),
                                        0.3, delay=0)
    assert rolls[1] / rolls[0] == pytest.approx(0.5, abs=0.02)
    assert pitches[1] / pitches[0] == pytest.approx(0.75, abs=0.02)


def test_same_bandwidth_at_5_ms() -> None:
    slow = run_platform(PostureConfig(period=0.075), (5 * DEG, 5 * DEG), 1.2)
    fast = run_platform(PostureConfig(period=0.005), (5 * DEG, 5 * DEG), 1.2)
    assert abs(fast[0][-1]) < 0.1 * DEG and abs(fast[1][-1]) < 0.2 * DEG
    assert abs(slow[0][-1]) < 0.1 * DEG and abs(slow[1][-1]) < 0.2 * DEG


@pytest.mark.parametrize(('gain', 'delay', 'stable'), [
    (0.25, 1, True), (0.5, 1, True), (0.9, 1, True), (1.2, 1, False),
    (0.5, 2, True), (0.8, 2, False), (1.5, 0, True),
])
def test_stated_stability_range_matches_the_closed_loop(gain: float, delay: int,
                                                        stable: bool) -> None:
    assert loop_stable(gain, 0.075, 0.075, delay) is stable
    cfg = PostureConfig(k_roll=gain, k_pitch=gain, max_body_rate=50.0)
    rolls, _, _, _ = run_platform(cfg, (1 * DEG, 0.0), 6.0, delay=delay)
    if stable:
        assert abs(rolls[-1]) < 0.05 * DEG
    else:
        assert max(abs(r) for r in rolls[-20:]) > 1.0 * DEG


def test_parameter_table_refuses_gains_outside_the_stable_range() -> None:
    values = TABLE.validated()
    assert config_from_params(values) == PostureConfig()
    with pytest.raises(ParameterConfigError, match=r'k_roll: 1.4 x period'):
        TABLE.validated({'k_roll': 1.4})
    with pytest.raises(ParameterConfigError, match=r"wbk_form: 'fast' is not one of"):
        TABLE.validated({'wbk_form': 'fast'})
    # At 5 ms the same gains are far inside the range.
    config_from_params(TABLE.validated({'period': 0.005}))


def test_unreachable_attitude_is_reported_and_not_obeyed() -> None:
    core = PostureCore(MODEL, PostureConfig(max_body_rate=10.0))
    state = PostureState()
    q = MODEL.q_stand.copy()
    ref = BodyPoseRef(0.0, MODEL.standing_height, 60 * DEG, 0.0)
    feet_world = MODEL.p_base_foot_stand.copy()
    seen_unreachable = False
    roll = pitch = 0.0
    for k in range(200):
        t = k * 0.075
        cmd, state = core.tick(t, state, inputs_for(t, roll, pitch, q, ref=ref))
        q = cmd.q
        assert np.all(q >= MODEL.q_lower - 1e-9) and np.all(q <= MODEL.q_upper + 1e-9)
        res = _kin.ik(MODEL, _kin.fk(MODEL, q))
        assert res.success.all()
        seen_unreachable |= cmd.status.unreachable
        R, _ = kabsch(_kin.fk(MODEL, q), feet_world)
        roll, pitch = rp_of(R)
    assert seen_unreachable
    assert any('body reference unreachable' in m for m in cmd.status.messages)
    assert 5 * DEG < roll < 60 * DEG  # it went as far as it could, and no further


def test_swing_targets_set_stance_and_are_clamped() -> None:
    core = PostureCore(MODEL, PostureConfig())
    swing = {'leg2_thigh': 0.1, 'leg2_femur': -0.5, 'leg2_tibia': 3.0,
             'leg4_femur': -0.4}
    cmd, _ = core.tick(0.0, PostureState(), inputs_for(0.0, 0.0, 0.0, MODEL.q_stand, swing))
    assert cmd.stance.tolist() == [True, False, True, False, True, True]
    assert cmd.q[1, 2] == pytest.approx(MODEL.q_upper[1, 2])
    assert cmd.q[1, 0] == pytest.approx(0.1)
    assert cmd.q[3, 1] == pytest.approx(-0.4)
    assert cmd.status.clamped == ('leg2_tibia',)
    assert 'swing targets clamped to joint limits: leg2_tibia' in cmd.status.messages


def test_stale_or_missing_inputs_hold_the_last_command() -> None:
    core = PostureCore(MODEL, PostureConfig())
    first, state = core.tick(0.0, PostureState(), inputs_for(0.0, 0.05, 0.0, MODEL.q_stand))
    stale = inputs_for(0.0, 0.05, 0.0, MODEL.q_stand)
    held, state2 = core.tick(1.0, state, stale)
    assert held.status.held
    assert set(held.status.stale) >= {'imu', 'joint_states'}
    assert any('imu stale: holding the last command' == m for m in held.status.messages)
    np.testing.assert_array_equal(held.q, first.q)
    nothing, _ = core.tick(0.0, PostureState(), PostureInputs())
    assert nothing.q is None and nothing.status.held
    assert 'imu missing: holding the last command' in nothing.status.messages


def test_gait_twist_moves_the_stance_feet_backwards() -> None:
    core = PostureCore(MODEL, PostureConfig(height_control=False))
    twist = (0.06, 0.0, 0.0, 0.0, 0.0, 0.0)
    cmd, _ = core.tick(0.0, PostureState(),
                       inputs_for(0.0, 0.0, 0.0, MODEL.q_stand, twist=twist))
    dp = _kin.fk(MODEL, cmd.q) - MODEL.p_base_foot_stand
    np.testing.assert_allclose(dp[:, 0], -0.06 * 0.075, atol=5e-6)
    np.testing.assert_allclose(dp[:, 1:], 0.0, atol=5e-6)


@settings(max_examples=25, deadline=None)
@given(st.floats(-8, 8), st.floats(-8, 8), st.sampled_from(['exact', 'paper', 'position']))
def test_tick_is_a_pure_function_of_time_state_and_inputs(roll_deg: float, pitch_deg: float,
                                                          form: str) -> None:
    core = PostureCore(MODEL, PostureConfig(wbk_form=form))
    state = PostureState(q_cmd=MODEL.q_stand.copy())
    inp = inputs_for(0.3, roll_deg * DEG, pitch_deg * DEG, MODEL.q_stand,
                     swing={'leg1_femur': -0.6, 'leg1_thigh': 0.0, 'leg1_tibia': 1.4})
    a, sa = core.tick(0.3, state, inp)
    b, sb = core.tick(0.3, state, inp)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(sa.q_cmd, sb.q_cmd)
    np.testing.assert_array_equal(state.q_cmd, MODEL.q_stand)  # the state is not mutated


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-1.5, 1.5))
def test_quaternion_round_trip(roll: float, pitch: float) -> None:
    r, p = quat_to_roll_pitch(*roll_pitch_to_quat(roll, pitch, 0.7))
    assert math.remainder(r - roll, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)  # +-pi alike
    assert p == pytest.approx(pitch, abs=1e-9)


def test_joint_names_match_the_model() -> None:
    assert tuple(MODEL.joint_names) == JOINT_NAMES


def test_touchdown_starts_the_stance_from_the_measured_angles() -> None:
    core = PostureCore(MODEL, PostureConfig(height_control=False))
    swing = {'leg1_thigh': 0.1, 'leg1_femur': -0.7, 'leg1_tibia': 1.6}
    _, state = core.tick(0.0, PostureState(), inputs_for(0.0, 0.0, 0.0, MODEL.q_stand, swing))
    assert state.swing_mask.tolist() == [True] + [False] * 5
    measured = MODEL.q_stand.copy()
    measured[0] = [0.1, -0.6, 1.55]  # the foot met the ground before its last target
    cmd, state = core.tick(0.075, state, inputs_for(0.075, 0.0, 0.0, measured))
    assert cmd.stance.all()
    np.testing.assert_allclose(cmd.q[0], measured[0], atol=1e-9)


@pytest.mark.parametrize('correct', [True, False])
def test_swing_targets_follow_the_ground_through_the_corrections(correct: bool) -> None:
    """Legs 2, 4, 6 hold one planner target while the stance tripod pitches and rolls the body.

    With ``swing_correction`` the swing feet keep their place relative to the stance feet (the
    ground), as if the body had moved with the gait twist only; without, they keep their place
    in base_link and move with the body.
    """
    core = PostureCore(MODEL, PostureConfig(swing_correction=correct))
    p_plan = MODEL.p_base_foot_stand.copy()
    p_plan[[1, 3, 5], 2] += 0.03
    q_plan = _kin.ik(MODEL, p_plan).q
    swing = {f'leg{i}_{j}': float(q_plan[i - 1, k]) for i in (2, 4, 6)
             for k, j in enumerate(('thigh', 'femur', 'tibia'))}
    state = PostureState()
    q = MODEL.q_stand.copy()
    p0 = None
    for k in range(8):
        t = k * 0.075
        cmd, state = core.tick(t, state, inputs_for(t, math.radians(2.0), math.radians(-3.0), q,
                                                    swing))
        q = cmd.q
        if p0 is None:  # lift-off tick: the planner's target as sent
            np.testing.assert_allclose(_kin.fk(MODEL, q)[[1, 3, 5]], p_plan[[1, 3, 5]],
                                       atol=1e-9)
            p0 = _kin.fk(MODEL, q)
    p = _kin.fk(MODEL, q)
    R, x = kabsch(p[[0, 2, 4]], p0[[0, 2, 4]])  # body motion, seen from the stance feet
    assert math.degrees(math.acos((np.trace(R) - 1) / 2)) > 2.0  # the body did turn
    swing_in_ground = p[[1, 3, 5]] @ R.T + x
    if correct:
        np.testing.assert_allclose(swing_in_ground, p0[[1, 3, 5]], atol=1e-6)
    else:
        np.testing.assert_allclose(p[[1, 3, 5]], p_plan[[1, 3, 5]], atol=1e-9)
        assert np.max(np.abs(swing_in_ground - p0[[1, 3, 5]])) > 5e-3


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3),
       st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3), st.floats(0.001, 0.3))
def test_ground_motion_solves_the_foot_rate_law(v: list[float], w: list[float],
                                                dt: float) -> None:
    """``Rt p + c`` against RK4 of ``pdot = -v - w x p`` in fine steps."""
    from myrmex_control.posture_attitude import ground_motion

    v_, w_ = np.array(v), np.array(w)
    p0 = np.array([0.2, -0.15, -0.1])
    Rt, c = ground_motion(v_, w_, dt)

    def f(p: np.ndarray) -> np.ndarray:
        return -v_ - np.cross(w_, p)

    p, n = p0.copy(), 400
    h = dt / n
    for _ in range(n):
        k1 = f(p)
        k2 = f(p + h / 2 * k1)
        k3 = f(p + h / 2 * k2)
        k4 = f(p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(Rt @ p0 + c, p, atol=1e-10)
    np.testing.assert_allclose(Rt @ Rt.T, np.eye(3), atol=1e-12)
