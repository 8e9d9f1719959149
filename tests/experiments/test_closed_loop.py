"""The in-process closed loop (real pybullet, the real cores, no ROS) and its CLI."""

from __future__ import annotations

import json

import pytest

from myrmex_bringup.experiments.analysis import analyse
from myrmex_bringup.experiments.closed_loop import (
    _terrain_height,
    link_contact_means,
    main,
    run_closed_loop,
)
from myrmex_bringup.experiments.execute import feet_function, plan_experiment
from myrmex_bringup.experiments.spec import EXPERIMENTS

pytestmark = pytest.mark.integration


def test_flat_walk_keeps_level_and_the_cog_inside():
    plan, params = plan_experiment(EXPERIMENTS['walk_flat'])
    run, duration, schedule = plan[0]
    rec = run_closed_loop(run, duration, schedule)
    m = analyse('walk', {'run': rec}, {'run': run.settle}, params, feet_function())['run']
    # On flat ground the loop is within the paper's walking band, and walks the command
    # (0.06 m/s for 8.3 s less the start-up ramp over the first stance).
    assert m['pitch_p95_deg'] < 0.35 and m['roll_p95_deg'] < 0.55
    assert 0.4 < m['distance_m'] < 0.5
    assert m['cog_inside_fraction'] >= 0.99


def test_truth_touchdown_reads_the_block_tops_and_refuses_other_terrains():
    from myrmex_sim.scenarios import ScenarioOptions, make_scenario

    terrain = make_scenario('table2_A', 0, ScenarioOptions(terrain_start=0.0)).terrain
    height = _terrain_height(terrain)
    for box in terrain.boxes[::37]:
        assert height(box.center[0], box.center[1]) == pytest.approx(box.top)
    assert height(-1.0, 0.0) == 0.0
    with pytest.raises(ValueError, match='axis-aligned boxes'):
        _terrain_height(make_scenario('table2_D').terrain)


def test_cli_prints_one_json_line_and_refuses_unknown_nodes(capsys):
    assert main(['walk_flat', '-p', 'sim:seed:=3']) == 2
    assert 'closed loop: no parameters for sim' in capsys.readouterr().err
    assert main(['walk_flat', '--no-control', '--runs', '2', '-p',
                 'gait_planner:touchdown_reference:=stance_plane']) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x.get('start_delay_s') for x in lines] == [0.0, 0.013, None]
    assert lines[0]['control'] is False and lines[0]['distance_m'] > 0.4
    median, low, high = lines[2]['median_min_max']['distance_m']
    assert low <= median <= high


def test_link_contacts_on_flat_ground_are_the_feet_carrying_the_weight():
    from myrmex_sim.robot import load_robot_info
    from myrmex_sim.sim import SimConfig, Simulator

    with Simulator(SimConfig(scenario='flat'), load_robot_info()) as sim:
        weight = sim.robot.total_mass() * 9.81
        names = sim.robot.link_names
    assert names[0] == 'base_link' and 'leg1_femur' in names
    plan, _ = plan_experiment(EXPERIMENTS['walk_flat'])
    run, _, schedule = plan[0]
    rec = run_closed_loop(run, 3.0, schedule, link_contacts=True)
    means = link_contact_means(rec, run.settle)
    # Walking on flat ground only the tibiae (shank and foot) touch, and on average they
    # carry the weight: the body does not accelerate over a whole gait cycle and more.
    assert means and all(name.endswith('_tibia') for name in means)
    assert sum(means.values()) == pytest.approx(weight, rel=0.05)
