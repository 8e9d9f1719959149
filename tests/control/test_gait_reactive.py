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
