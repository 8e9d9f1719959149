"""The planner with reactive swings on the kinematic plant of test_gait (no ROS): the feet
follow their targets down to the ground, and the efforts report the weight shared by the
feet on the ground, so the contact estimator sees every touchdown."""

from __future__ import annotations

import numpy as np
from test_gait import GROUND_Z, Plant

from myrmex_control.gait import GaitConfig, GaitPlanner
from myrmex_kinematics import load_model

MODEL = load_model()


def reactive(**settings) -> GaitPlanner:
    return GaitPlanner(MODEL, GaitConfig(swing_mode='reactive', lead_time=0.0, **settings))


def test_on_flat_ground_the_reactive_walk_is_the_paper_walk():
    plant = Plant(reactive(), efforts=True)
    plant.run(0.0, 9.0, (0.06, 0.0, 0.0))
    swinging = np.array([r['mask'].sum() for r in plant.log])
    assert set(swinging.tolist()) <= {0, 3}
    assert np.mean(swinging == 3) > 0.9
    assert not any(r['messages'] for r in plant.log)
    last = plant.log[-1]
    np.testing.assert_allclose(last['feet'][~last['mask'], 2], GROUND_Z, atol=1e-4)
    assert plant.x > 0.06 * (9.0 - 0.75) - 0.03


def test_a_foot_over_lower_ground_searches_down_and_the_other_tripod_waits():
    plant = Plant(reactive(), bump={0: -0.03}, efforts=True)
    plant.run(0.0, 4.0, (0.06, 0.0, 0.0))
    landed_low = [r for r in plant.log if not r['mask'][0] and r['feet'][0, 2] < GROUND_Z - 0.029]
    assert landed_low  # leg 1 stands 30 mm lower
    assert max(r['held'] for r in plant.log) > 0.0  # the other tripod waited for it
    masks = np.array([r['mask'] for r in plant.log])
    assert not np.any(masks[:, 0] & (masks[:, 1] | masks[:, 3]))  # never with a neighbour
    assert not any(r['messages'] for r in plant.log)


def test_a_leg_that_finds_no_ground_is_reported_and_its_neighbours_stand():
    planner = reactive()
    plant = Plant(planner, bump={0: -0.2}, efforts=True)
    plant.run(0.0, 4.0, (0.06, 0.0, 0.0))
    messages = [m for r in plant.log for m in r['messages']]
    assert any(m.startswith('leg1: no ground within 0.060 m') for m in messages)
    assert planner.no_ground_events >= 1
    masks = np.array([r['mask'] for r in plant.log])
    first = int(np.flatnonzero(masks[:, 0])[0])
    assert masks[first:, 0].all()  # leg 1 stays up
    assert not masks[first:, 1].any() and not masks[first:, 3].any()  # legs 2, 4 stand
    grounded = np.array([r['grounded'].sum() for r in plant.log])
    assert grounded.min() >= 3


def test_the_step_height_grows_with_the_footholds_met():
    planner = reactive()
    plant = Plant(planner, bump={0: 0.02, 2: 0.02, 4: 0.02}, efforts=True)
    assert planner.step_height == planner.config.step_height
    plant.run(0.0, 2.0, (0.06, 0.0, 0.0))
    assert planner.step_height > planner.config.step_height + 0.015
    assert planner.step_height <= planner.config.max_step_height


def test_after_a_stop_a_hanging_foot_is_lowered_until_all_six_carry_load():
    """A stop can leave a foot above its ground (the body moved since it landed): standing,
    the planner lowers it until it touches, so the robot ends on all six feet."""
    from myrmex_control.gait import GaitMode

    planner = reactive()
    plant = Plant(planner, efforts=True)
    plant.run(0.0, 3.0, (0.06, 0.0, 0.0))
    plant.run(3.0, 3.0, None)
    assert planner.mode is GaitMode.STANDING and plant.grounded().all()
    plant.feet[[1, 3, 5], 2] += 0.012  # a hanging tripod
    plant.run(6.0, 2.0, None)
    assert plant.grounded(1e-4).all()
    assert planner.mode is GaitMode.STANDING
    assert planner.reseats >= 3
    np.testing.assert_allclose(plant.feet[:, 2], GROUND_Z, atol=1e-4)


def test_legs_lift_only_while_the_loaded_feet_that_stay_hold_the_centre_of_mass():
    """With a double support (duty factor 0.6), leg 1 is lifted 10 mm off its ground just
    after its tripod landed (a foot slid off a block edge): legs 2, 4 and 6 do not lift
    until it has been lowered and touches again."""
    planner = reactive(duty_factors={'tripod': 0.6, 'ripple': 2 / 3, 'wave': 5 / 6})
    plant = Plant(planner, efforts=True)
    plant.run(0.0, 0.3, (0.06, 0.0, 0.0))
    masks = []
    t = 0.3
    while not plant.log[-1]['mask'][0] or len(masks) == 0:
        plant.run(t, 0.01, (0.06, 0.0, 0.0))
        t += 0.01
        masks.append(plant.log[-1]['mask'])
    while plant.log[-1]['mask'][0]:  # leg 1's first swing
        plant.run(t, 0.01, (0.06, 0.0, 0.0))
        t += 0.01
    plant.feet[0, 2] += 0.01
    start = len(plant.log)
    plant.run(t, 1.0, (0.06, 0.0, 0.0))
    log = plant.log[start:]
    ground = np.array([r['grounded'][0] for r in log])
    lift = np.array([r['mask'][[1, 3, 5]].any() for r in log])
    assert lift.any() and ground[lift].all()  # 2, 4, 6 lift only once leg 1 stands
    assert not ground[0] and planner.reseats >= 1
