"""Gait phase tables and the planner on a kinematic plant (no ROS)."""

from __future__ import annotations

import math
import re

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_control.errors import GaitError
from myrmex_control.gait import (
    ADJACENT_PAIRS,
    GAITS,
    MIN_DUTY_FACTOR,
    GaitConfig,
    GaitMode,
    GaitPlanner,
    VelocityCommand,
    ground_plane,
    leg_windows,
    swing_mask,
)
from myrmex_kinematics import fk, ik, jacobian, load_model

MODEL = load_model()
GRID = np.arange(7200) / 7200  # phases, includes every k/6 and k/2 boundary exactly


def _no_adjacent(mask):
    return not any(mask[a] and mask[b] for a, b in ADJACENT_PAIRS)


# --- phase tables ---------------------------------------------------------------------------

def test_tripod_at_half_duty_has_exactly_three_legs_in_stance_always():
    for phase in GRID:
        mask = swing_mask('tripod', 0.5, phase)
        assert mask.sum() == 3, phase
        assert set(np.flatnonzero(mask)) in ({0, 2, 4}, {1, 3, 5})


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(GAITS), st.floats(0.0, 1.0), st.floats(-10.0, 10.0))
def test_no_pattern_ever_swings_two_adjacent_legs(gait, extra, phase):
    beta = MIN_DUTY_FACTOR[gait] + extra * (0.95 - MIN_DUTY_FACTOR[gait])
    mask = swing_mask(gait, beta, phase)
    assert _no_adjacent(mask)
    assert (~mask).sum() >= 3


@pytest.mark.parametrize('gait', GAITS)
@pytest.mark.parametrize('extra', [0.0, 0.5, 1.0])
def test_duty_factor_is_each_legs_support_fraction(gait, extra):
    beta = MIN_DUTY_FACTOR[gait] + extra * (0.95 - MIN_DUTY_FACTOR[gait])
    masks = np.array([swing_mask(gait, beta, p) for p in GRID])
    support = 1.0 - masks.mean(axis=0)
    np.testing.assert_allclose(support, beta, atol=2.0 / len(GRID))
    for mask in masks:
        assert _no_adjacent(mask)


def test_ripple_and_wave_swing_counts():
    for phase in GRID:
        ripple = swing_mask('ripple', 2 / 3, phase)
        assert ripple[:3].sum() == 1 and ripple[3:].sum() == 1
        assert swing_mask('wave', 5 / 6, phase).sum() == 1


def test_swing_progress_runs_zero_to_one_inside_each_window():
    _, tau_start = leg_windows('tripod', 0.5, 0.0)
    assert tau_start[0] == 0.0
    _, tau_mid = leg_windows('tripod', 0.5, 0.25)
    assert tau_mid[0] == pytest.approx(0.5)
    inside, tau = leg_windows('wave', 5 / 6, 1 / 6 + 1 / 12)
    assert inside[1] and tau[1] == pytest.approx(0.5)


def test_configuration_errors_name_the_parameter():
    with pytest.raises(GaitError, match=r'wave_duty_factor: 0.7 must be in \[0.8333, 1\)'):
        GaitConfig(duty_factors={'tripod': 0.5, 'ripple': 0.7, 'wave': 0.7})
    with pytest.raises(GaitError, match=r"gait: 'canter' is not one of tripod, ripple, wave"):
        GaitConfig(gait='canter')
    with pytest.raises(GaitError, match=r'cycle_time: must be positive'):
        GaitConfig(cycle_time=0.0)


def test_non_finite_command_is_refused():
    with pytest.raises(GaitError, match=r'cmd_vel: non-finite command'):
        VelocityCommand(0.0, math.nan, 0.0, 0.0)
    with pytest.raises(GaitError, match=r'cmd_vel: non-finite command'):
        VelocityCommand(0.0, 0.0, 0.0, math.inf)


# --- the planner on a kinematic plant ------------------------------------------------------

GROUND_Z = float(MODEL.p_base_foot_stand[0, 2])  # flat ground under the level body, m
WEIGHT = 35.0  # N, about the simulated robot's


def instant(**settings) -> GaitPlanner:
    """A planner for the plant, whose feet are where they are commanded at once (no lead)."""
    return GaitPlanner(MODEL, GaitConfig(lead_time=0.0, **settings))


class Plant:
    """Feet follow the swing targets down to the flat ground; stance feet stay on it.

    Also integrates the body pose in the world from the twist, and records every tick.
    With ``lag`` (s) a swinging foot follows its target as a first-order lag, like a servo,
    a landed foot stays where it was at the touchdown (the posture controller starts a
    stance from the measured joints), and when no foot touches the ground the body sinks
    until one does; ``slow`` (per leg, s) gives a leg another lag. ``bump`` (per leg, m)
    raises the ground in front of that leg's neutral point (x more than 10 mm ahead), where
    its first swing lands. With ``efforts`` the
    planner also gets joint torques: the body's weight ``WEIGHT`` shared by the feet on the
    ground, through ``tau = -J^T F``.
    """

    def __init__(self, planner: GaitPlanner, slope: float = 0.0, lag: float = 0.0,
                 slow: dict[int, float] | None = None, bump: dict[int, float] | None = None,
                 efforts: bool = False) -> None:
        self.planner = planner
        self.lag = np.full(6, lag)
        for leg, value in (slow or {}).items():
            self.lag[leg] = value
        self.bump = np.zeros(6)
        for leg, height in (bump or {}).items():
            self.bump[leg] = height
        self.efforts = efforts
        self.sink = 0.0  # how far the body has sunk: the ground's rise in base_link, m
        # The ground rises at ``slope`` (dz/dx) ahead; the body climbs with it at constant
        # height, so in base_link the ground is the fixed plane z = GROUND_Z + slope * x.
        self.slope = slope
        self.feet = MODEL.p_base_foot_stand.copy()
        self.feet[:, 2] = self.ground(self.feet)
        self.x = self.y = self.yaw = 0.0
        self.log: list[dict] = []

    def ground(self, p, leg=None):
        z = GROUND_Z + self.sink + self.slope * p[..., 0]
        ahead = p[..., 0] > MODEL.p_base_foot_stand[:, 0] + 0.01 if leg is None else \
            p[..., 0] > MODEL.p_base_foot_stand[leg, 0] + 0.01
        return z + np.where(ahead, self.bump if leg is None else self.bump[leg], 0.0)

    def grounded(self, tol: float = 1e-6):
        return self.feet[:, 2] <= self.ground(self.feet) + tol

    def torques(self):
        q = ik(MODEL, self.feet).q
        on = self.grounded()
        F = np.zeros((6, 3))
        F[on, 2] = WEIGHT / max(int(on.sum()), 1)
        return -np.einsum('lji,lj->li', jacobian(MODEL, q), F)

    def run(self, t0: float, duration: float, cmd=None, dt: float = 0.01,
            stamp_with_tick: bool = True):
        n = round(duration / dt)
        for k in range(n):
            t = t0 + k * dt
            c = None
            if cmd is not None:
                c = VelocityCommand(t if stamp_with_tick else t0, *cmd)
            q = ik(MODEL, self.feet).q
            swing, twist = self.planner.step(t, c, q, self.torques() if self.efforts else None)
            v, w = twist.linear, twist.angular
            below = np.full(6, np.nan)
            for i in range(6):
                if swing.mask[i]:
                    qi = np.where(np.arange(6)[:, None] == i, swing.position, MODEL.q_stand)
                    target = fk(MODEL, qi)[i]
                    lag = self.lag[i]
                    self.feet[i] += (target - self.feet[i]) * (min(1.0, dt / lag) if lag else 1.0)
                    below[i] = self.ground(self.feet[i], i) - self.feet[i, 2]
                    # the ground stops it
                    self.feet[i, 2] = max(self.feet[i, 2], self.ground(self.feet[i], i))
                else:
                    self.feet[i] = self.feet[i] - (v + np.cross(w, self.feet[i])) * dt
                    self.feet[i, 2] -= self.slope * v[0] * dt  # the body climbs
            if self.lag.any():
                self.sink += max(0.0, float(np.min(self.feet[:, 2] - self.ground(self.feet))))
            c_, s_ = math.cos(self.yaw), math.sin(self.yaw)
            self.x += (c_ * v[0] - s_ * v[1]) * dt
            self.y += (s_ * v[0] + c_ * v[1]) * dt
            self.yaw += w[2] * dt
            self.log.append({'t': t, 'mask': swing.mask.copy(), 'mode': self.planner.mode,
                             'grounded': self.grounded(self.planner.config.touchdown_tolerance
                                                       + 1e-6),
                             'held': self.planner.status.liftoff_held, 'sink': self.sink,
                             'twist': np.r_[v[:2], w[2]], 'feet': self.feet.copy(),
                             'vel': swing.velocity.copy(), 'pos': swing.position.copy(),
                             'below': below,
                             'messages': self.planner.status.messages})
        return t0 + n * dt


@pytest.mark.parametrize('beta', [0.5, 0.55])
def test_tripod_walk_keeps_three_stance_legs_and_walks_the_commanded_speed(beta):
    plant = Plant(instant(duty_factors={'tripod': beta, 'ripple': 2 / 3, 'wave': 5 / 6}))
    plant.run(0.0, 9.0, (0.06, 0.0, 0.0))
    swinging = np.array([r['mask'].sum() for r in plant.log])
    assert not any(r['messages'] for r in plant.log)
    if beta == 0.5:
        assert np.all(swinging == 3)
    else:  # both tripods on the ground for (beta - 0.5) of every half cycle
        assert set(swinging.tolist()) == {0, 3}
        assert np.mean(swinging == 0) == pytest.approx(2 * (beta - 0.5), abs=0.02)
    t_sp = beta * 1.5
    assert plant.x == pytest.approx(0.06 * (9.0 - t_sp / 2), abs=0.01)  # minus the start ramp
    assert abs(plant.y) < 1e-9 and abs(plant.yaw) < 1e-9
    # the feet stay within half a stride of their neutral points, from the first step on
    feet = np.array([r['feet'] for r in plant.log])
    offset = np.abs(feet[..., 0] - MODEL.p_base_foot_stand[:, 0])
    stride = 0.06 * t_sp
    assert offset.max() < 0.5 * stride + 1e-3
    assert offset[:150].max() < 0.5 * stride + 1e-3  # the first cycle too
    # every foot lands at its lift-off height (touchdown_depth 0): the last target of a swing,
    # at tau < 1, lies micrometres above the AEP, so a foot may rise that much per step
    steps = 9.0 / 1.5
    assert np.all(feet[-1, :, 2] >= GROUND_Z - 1e-9)
    np.testing.assert_allclose(feet[-1, :, 2], GROUND_Z, atol=1e-5 * steps)


def test_with_a_touchdown_depth_the_ground_stops_every_foot_on_it():
    plant = Plant(instant(touchdown_depth=0.001))
    plant.run(0.0, 9.0, (0.06, 0.0, 0.0))
    stance = ~plant.log[-1]['mask']
    assert stance.sum() == 3
    np.testing.assert_allclose(plant.log[-1]['feet'][stance, 2], GROUND_Z, atol=1e-9)


@pytest.mark.parametrize('efforts', [False, True])
def test_a_lift_off_waits_for_lagging_feet_so_the_body_does_not_drop_onto_them(efforts):
    """Servos lag (first order, 80 ms): at a tripod switch the landing feet are still
    millimetres up. Without the wait the other tripod lifts anyway and the body drops onto
    them, by millimetres at every switch; with it, by less than the touchdown tolerance,
    whether the planner knows the feet from the encoders or by their loads (the efforts)."""
    def walk(wait: float) -> tuple[Plant, float]:
        plant = Plant(instant(swing_mode='paper', liftoff_wait=wait), lag=0.08, efforts=efforts)
        plant.run(0.0, 9.0, (0.06, 0.0, 0.0))
        masks = np.array([r['mask'] for r in plant.log])
        switches = int(np.sum(np.any(masks[1:] & ~masks[:-1], axis=1)))
        return plant, plant.sink / switches

    _, drop = walk(0.0)
    assert drop > 0.0015
    plant, drop = walk(0.15)
    held = np.array([r['held'] for r in plant.log])
    assert drop <= plant.planner.config.touchdown_tolerance
    assert np.array([r['grounded'].sum() for r in plant.log]).min() >= 3
    assert 0.0 < held.max() <= 0.15
    assert plant.planner.liftoff_waits >= 10 and plant.planner.liftoff_timeouts == 0
    assert not any(r['messages'] for r in plant.log)


@pytest.mark.parametrize('efforts', [False, True])
def test_a_foot_stopped_above_its_touchdown_point_ends_the_wait(efforts):
    """A foot that lands on a 3 mm bump stays above its touchdown point: from the encoders
    alone the lift-off waits one tick, until the foot has stopped coming down; with the
    efforts its load says it is down (twice in a row) and the others' loads end the wait."""
    plant = Plant(instant(swing_mode='paper'), bump={1: 0.003}, efforts=efforts)
    plant.run(0.0, 9.0, (0.06, 0.0, 0.0))
    held = np.array([r['held'] for r in plant.log])
    assert not any(r['messages'] for r in plant.log)
    assert plant.planner.liftoff_timeouts == 0
    assert 0.0 < held.max() <= 0.02 + 1e-9


def test_a_foot_that_keeps_lagging_times_the_wait_out_and_says_so():
    """Leg 2's servo is slow (300 ms): its foot is still coming down, millimetres up, when
    the other tripod should lift. Within ``touchdown_window`` of its AEP it is waited for
    until ``liftoff_wait``; further away it is not about to land, and nothing waits."""
    plant = Plant(instant(swing_mode='paper', liftoff_wait=0.1, touchdown_window=0.05), lag=0.01,
                  slow={1: 0.3})
    plant.run(0.0, 6.0, (0.06, 0.0, 0.0))
    messages = [m for r in plant.log for m in r['messages']]
    assert plant.planner.liftoff_timeouts >= 1
    assert re.fullmatch(r'lift-off of leg1, leg3, leg5 waited 0\.100 s for leg2 '
                        r'\(\d+\.\d mm above, nan N\) to land; lifting anyway', messages[0])
    assert max(r['held'] for r in plant.log) == pytest.approx(0.1)

    plant = Plant(instant(swing_mode='paper', liftoff_wait=0.1, touchdown_window=0.002), lag=0.01,
                  slow={1: 0.3})
    plant.run(0.0, 6.0, (0.06, 0.0, 0.0))
    assert plant.planner.liftoff_timeouts == 0
    assert not any(r['messages'] for r in plant.log)


@pytest.mark.parametrize('reference', ['stance_plane', 'lift_off'])
def test_on_a_gradient_the_swing_aims_at_the_plane_of_the_stance_feet(reference):
    slope = math.tan(math.radians(10.0))
    cfg = GaitConfig(touchdown_reference=reference, lead_time=0.0)
    plant = Plant(GaitPlanner(MODEL, cfg), slope=slope)
    plant.run(0.0, 6.0, (0.06, 0.0, 0.0))
    masks = np.array([r['mask'] for r in plant.log])
    below = np.array([r['below'] for r in plant.log])
    ends = [(k, leg) for leg in range(6)
            for k in np.flatnonzero(masks[:-1, leg] & ~masks[1:, leg])]
    assert len(ends) >= 12
    # How far the last target of each swing lies below the ground (m).
    depth = np.array([below[k, leg] for k, leg in ends])
    if reference == 'stance_plane':
        np.testing.assert_allclose(depth, cfg.touchdown_depth, atol=2e-4)
    else:  # aimed at the lift-off height: the slope stops the foot a stride's rise early
        stride = 0.06 * cfg.duty_factor * cfg.cycle_time
        assert np.median(depth) > cfg.touchdown_depth + 0.9 * slope * stride


def test_ground_plane_fit_and_its_degenerate_cases():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.2, 0.2, (6, 2))
    z = 0.01 - 0.2 * xy[:, 0] + 0.1 * xy[:, 1]
    a, b, c = ground_plane(np.column_stack([xy, z]))
    assert (a, b, c) == pytest.approx((0.01, -0.2, 0.1), abs=1e-12)
    assert ground_plane(np.zeros((2, 3))) is None
    line = np.column_stack([np.linspace(-0.2, 0.2, 4), np.zeros(4), np.zeros(4)])
    assert ground_plane(line) is None


@pytest.mark.parametrize('gait', ['ripple', 'wave'])
def test_ripple_and_wave_walks_never_lift_adjacent_legs(gait):
    plant = Plant(instant(gait=gait))
    end = plant.run(0.0, 6.0, (0.05, 0.01, 0.0))
    plant.run(end, 4.0, None)
    for rec in plant.log:
        assert _no_adjacent(rec['mask'])
    assert plant.log[-1]['mode'] is GaitMode.STANDING
    assert plant.x > 0.2


def test_stale_cmd_vel_brings_a_six_leg_stance_with_feet_re_centred():
    cfg = GaitConfig(cmd_timeout=0.3, lead_time=0.0)
    plant = Plant(GaitPlanner(MODEL, cfg))
    # one command at t=0, never repeated: it is honoured for cmd_timeout, then dropped
    plant.run(0.0, 6.0, (0.06, 0.0, 0.0), stamp_with_tick=False)
    modes = [r['mode'] for r in plant.log]
    t_stop = next(r['t'] for r in plant.log if r['mode'] is GaitMode.STOPPING)
    assert t_stop == pytest.approx(0.31, abs=0.011)
    standing = [r for r in plant.log if r['mode'] is GaitMode.STANDING]
    assert standing, modes[-1]
    assert standing[0]['t'] - t_stop <= 2.0 * cfg.cycle_time
    for rec in standing:
        assert not rec['mask'].any()
        np.testing.assert_array_equal(rec['twist'], 0.0)
    np.testing.assert_allclose(plant.feet[:, :2], MODEL.p_base_foot_stand[:, :2],
                               atol=cfg.settle_tolerance)


def test_zero_command_from_standing_stays_standing():
    plant = Plant(instant())
    plant.run(0.0, 1.0, (0.0, 0.0, 0.0))
    assert all(r['mode'] is GaitMode.STANDING and not r['mask'].any() for r in plant.log)


def test_turning_on_the_spot_and_sideways_walking():
    plant = Plant(instant())
    end = plant.run(0.0, 6.0, (0.0, 0.0, 0.2))
    assert plant.yaw == pytest.approx(0.2 * 6.0, abs=0.1)
    assert math.hypot(plant.x, plant.y) < 1e-6
    plant.run(end, 6.0, (0.0, -0.04, 0.0))
    assert plant.yaw == pytest.approx(1.2, abs=0.1)
    # walked to the body's right, i.e. (sin yaw, -cos yaw) in the world
    assert plant.x * math.sin(1.2) - plant.y * math.cos(1.2) > 0.15


def test_aep_is_the_exact_planar_motion_of_the_neutral_point():
    planner = GaitPlanner(MODEL)
    t_sp = planner.config.duty_factor * planner.config.cycle_time
    for leg in range(6):
        n = MODEL.p_base_foot_stand[leg]
        aep = planner.aep(leg, [0.0, 0.0, 0.3], -0.1)
        a = 0.3 * t_sp / 2
        expected = np.array([math.cos(a) * n[0] - math.sin(a) * n[1],
                             math.sin(a) * n[0] + math.cos(a) * n[1]])
        np.testing.assert_allclose(aep[:2], expected, atol=1e-12)
        aep = planner.aep(leg, [0.02, -0.04, 0.0], -0.1)
        np.testing.assert_allclose(aep[:2], n[:2] + np.array([0.02, -0.04]) * t_sp / 2,
                                   atol=1e-12)


def test_commands_are_limited_to_speed_yaw_rate_and_stride():
    planner = GaitPlanner(MODEL, GaitConfig(max_speed=0.06, stride_length=0.04))
    t_sp = planner.config.duty_factor * planner.config.cycle_time
    cmd, limited = planner.limit_command(1.0, 0.0, 0.0)
    assert limited
    assert cmd[0] * t_sp == pytest.approx(0.04)
    cmd, limited = planner.limit_command(0.0, 0.0, 5.0)
    assert limited and cmd[2] <= 0.3
    travel = 2 * max(np.linalg.norm(MODEL.p_base_foot_stand[:, :2], axis=1)) * math.sin(
        cmd[2] * t_sp / 2)
    assert travel <= 0.04 + 1e-9
    cmd, limited = planner.limit_command(0.03, 0.0, 0.0)
    assert not limited and cmd[0] == 0.03


def test_gait_switch_at_runtime_lands_every_leg_before_the_new_pattern():
    planner = instant()
    plant = Plant(planner)
    end = plant.run(0.0, 2.0, (0.05, 0.0, 0.0))  # phase 1/3: legs 1, 3, 5 in the air
    planner.configure(GaitConfig(gait='wave', lead_time=0.0))
    end = plant.run(end, 8.0, (0.05, 0.0, 0.0))
    modes = [r['mode'] for r in plant.log]
    assert GaitMode.SWITCHING in modes
    assert planner.active_config.gait == 'wave'
    after = [r for r in plant.log if r['t'] > 5.0]
    assert all(r['mask'].sum() <= 1 for r in after)
    assert any(r['mask'].any() for r in after)
    for rec in plant.log:
        assert _no_adjacent(rec['mask'])


def test_swing_targets_are_continuous_from_lift_off_to_touchdown():
    plant = Plant(instant())
    plant.run(0.0, 4.0, (0.06, 0.0, 0.1))
    pos = np.array([r['pos'] for r in plant.log])
    vel = np.array([r['vel'] for r in plant.log])
    masks = np.array([r['mask'] for r in plant.log])
    for leg in range(6):
        both = masks[1:, leg] & masks[:-1, leg]
        dq = np.abs(np.diff(pos[:, leg], axis=0))[both]
        dv = np.abs(np.diff(vel[:, leg], axis=0))[both]
        assert dq.max() < 0.05  # rad per 10 ms: no jumps
        assert dv.max() < 0.5   # rad/s per 10 ms: no velocity jumps
        starts = np.flatnonzero(masks[1:, leg] & ~masks[:-1, leg]) + 1
        for k in starts:  # first target of a swing: at the measured foot, nearly at rest
            assert np.max(np.abs(vel[k, leg])) < 0.05


def test_time_going_backwards_restarts_from_standing():
    planner = instant()
    plant = Plant(planner)
    plant.run(0.0, 1.0, (0.06, 0.0, 0.0))
    planner.step(0.5, None, None)
    assert planner.mode is GaitMode.STANDING


def test_measured_q_shape_is_checked():
    with pytest.raises(GaitError, match=r'measured_q: expected shape \(6, 3\)'):
        GaitPlanner(MODEL).step(0.0, None, np.zeros(18))


def test_lead_time_targets_are_the_plan_ahead_and_after_touchdown_the_ground():
    """With ``lead_time`` L the target of tick t is the lead-0 plan of tick t + L; past the
    touchdown it is the landed foot carried back by the twist (fixed on the ground)."""
    lead, dt = 0.075, 0.005
    steps = round(lead / dt)
    ahead = GaitPlanner(MODEL, GaitConfig(lead_time=lead, swing_mode='paper'))
    plain = GaitPlanner(MODEL, GaitConfig(lead_time=0.0, swing_mode='paper'))
    out_ahead, out_plain, pred = [], [], []
    for k in range(round(4.0 / dt)):
        t = k * dt
        cmd = VelocityCommand(t, 0.05, 0.0, 0.1)
        out_ahead.append(ahead.step(t, cmd, None)[0])
        out_plain.append(plain.step(t, cmd, None)[0])
        pred.append(plain.predicted_feet)
    within = after = 0
    for k in range(round(2.0 / dt), len(out_plain) - steps):
        a, p = out_ahead[k], out_plain[k + steps]
        for leg in np.flatnonzero(a.mask):
            p_foot = fk(MODEL, np.where(np.arange(6)[:, None] == leg, a.position,
                                        MODEL.q_stand))[leg]
            if p.mask[leg]:
                np.testing.assert_allclose(a.position[leg], p.position[leg], atol=1e-9)
                within += 1
            else:  # landed by t + L in the plain plan: where its foot is predicted then
                np.testing.assert_allclose(p_foot, pred[k + steps][leg], atol=5e-4)
                after += 1
    assert within > 500 and after > 100


def test_lead_time_is_validated():
    with pytest.raises(GaitError, match=r'lead_time: must be non-negative'):
        GaitConfig(lead_time=-0.01)


def test_the_dataclass_defaults_are_the_parameter_defaults():
    """GaitConfig() (what a planner built in code gets) is the node's default configuration:
    one default for every setting, swing_mode included."""
    from myrmex_control import gait_params

    assert gait_params.config_from_params(gait_params.TABLE.validated(None)) == GaitConfig()
