"""The issue-15 matrix and its report on synthetic runs (no processes, no physics)."""

from __future__ import annotations

import json
import math
from pathlib import Path
import re

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_bringup.experiments import execute
from myrmex_bringup.experiments.analysis import FRONT_FOOT_X
from myrmex_bringup.experiments.matrix import (
    CASES,
    METHODS,
    PHASE_STEP,
    WALK_DURATION,
    Method,
    RunKey,
    applicable_overrides,
    experiment_for,
    plan_matrix,
    result_path,
    run_matrix,
    walk_extras,
)
from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.report import (
    BEGIN,
    END,
    aggregate,
    load_results,
    replace_between_markers,
    results_table,
    verdict,
    write_report,
)
from myrmex_bringup.experiments.spec import EXPERIMENTS, WALK_SPEED
from myrmex_control.posture_attitude import roll_pitch_to_quat
import myrmex_kinematics as mk

# ------------------------------------------------------------------------------ plan


@settings(deadline=None)
@given(runs=st.integers(1, 12), shards=st.integers(1, 5))
def test_shards_partition_the_matrix_run_index_outermost(runs: int, shards: int) -> None:
    cases, methods = list(CASES), list(METHODS)
    every = plan_matrix(cases, methods, runs)
    assert len(every) == len(set(every)) == runs * len(cases) * len(methods)
    assert [k.index for k in every] == sorted(k.index for k in every)
    parts = [plan_matrix(cases, methods, runs, (i, shards)) for i in range(shards)]
    assert {k for p in parts for k in p} == set(every)
    assert sum(len(p) for p in parts) == len(every)


def test_unknown_cases_methods_and_shards_are_refused() -> None:
    with pytest.raises(ValueError, match="unknown case or method 'moon'"):
        plan_matrix(['moon'], ['default'], 1)
    with pytest.raises(ValueError, match="unknown case or method 'magic'"):
        plan_matrix(['flat'], ['magic'], 1)
    with pytest.raises(ValueError, match='shard 3/3'):
        plan_matrix(['flat'], ['default'], 1, (3, 3))


def test_the_target_table_is_covered() -> None:
    scenarios = {c.scenario for c in CASES.values()}
    assert {'table2_A', 'table2_B', 'table2_C', 'table2_D', 'rough', 'step', 'flat',
            'platform6', 'platform3', 'blocks'} <= scenarios
    assert sorted(c.sim['roughness'] for c in CASES.values() if c.scenario == 'rough') == [
        0.01, 0.02]
    assert {'default', 'paper', 'no_control'} <= set(METHODS)
    assert all(c.checks for c in CASES.values())


@settings(deadline=None, max_examples=20)
@given(index=st.integers(0, 500))
def test_runs_differ_in_seed_and_start_phase(index: int) -> None:
    walk, rig = RunKey('terrain_a', 'default', index), RunKey('blocks', 'default', index)
    assert walk.seed != RunKey('terrain_a', 'default', index + 1).seed
    assert 0.5 <= walk.terrain_start() < 0.5 + 10 * PHASE_STEP   # within one 0.1 m stride
    assert rig.terrain_start() == 0.5
    exp, _ = experiment_for(walk)
    (run,) = exp.runs
    assert run.sim['seed'] == walk.seed and run.duration == WALK_DURATION
    plan, params = execute.plan_experiment(exp)
    assert plan[0][1] == WALK_DURATION
    assert params['extent'][0] == pytest.approx(walk.terrain_start())


def test_a_method_keeps_only_the_parameters_the_nodes_have() -> None:
    method = Method('m', 'test', {'gait_planner': {'cycle_time': 2.0, 'no_such': 1},
                                  'nobody': {'x': 1}})
    kept, missing = applicable_overrides(method)
    assert kept == {'gait_planner': {'cycle_time': 2.0}}
    assert missing == ['gait_planner:no_such', 'nobody:x']
    kept, _ = applicable_overrides(METHODS['no_control'])
    assert kept['posture_controller']['attitude_control'] is False


def test_rig_cases_repeat_their_experiment_with_the_method() -> None:
    exp, _ = experiment_for(RunKey('platform_three', 'no_control', 2))
    assert exp.kind == 'platform' and exp.params == EXPERIMENTS['platform_three'].params
    (run,) = exp.runs
    assert run.scenario == 'platform3'
    assert run.overrides['posture_controller']['attitude_control'] is False


# ------------------------------------------------------------------------------ runs


def _walk_recording(t0: float, duration: float, speed: float, pitch_deg: float,
                    tilt_at: float | None = None) -> Recording:
    """A body walking straight at ``speed`` on six loaded feet, pitch oscillating."""
    model = mk.load_model()
    rec = Recording()
    q = np.asarray(model.q_stand, dtype=float).reshape(18)
    for t in np.arange(0.0, t0 + duration, 0.05):
        x = speed * max(0.0, t - t0)
        pitch = math.radians(pitch_deg) * math.sin(2 * math.pi * t)
        if tilt_at is not None and t >= tilt_at:
            pitch = math.radians(45.0)
        rec.add('gt', t, [x, 0.0, 0.1, *roll_pitch_to_quat(0.0, pitch)])
        rec.add('js', t, q)
        rec.add('contacts', t, np.full(6, 5.0))
    return rec


def test_walk_extras_distance_fall_and_crossing() -> None:
    rec = _walk_recording(1.0, WALK_DURATION, WALK_SPEED, 0.5)
    t, gt = rec.series('gt')
    out = walk_extras(t, gt, 1.0, (0.5, 1.3, -0.5, 0.5))
    assert out['distance_30s_m'] == pytest.approx(WALK_SPEED * WALK_DURATION, abs=0.01)
    assert out['fell'] == 0.0 and out['crossed'] == 1.0
    assert walk_extras(t, gt, 1.0, (0.5, 1.6, -0.5, 0.5))['crossed'] == 0.0  # 1.8 < 1.6 + 0.23
    fallen = _walk_recording(1.0, 10.0, WALK_SPEED, 0.5, tilt_at=5.0)
    t, gt = fallen.series('gt')
    assert walk_extras(t, gt, 1.0, None)['fell'] == 1.0


def _fake_executor(speeds: dict[str, float]):
    def execute(exp, folder: Path):
        method = exp.runs[0].label
        return _walk_recording(1.0, WALK_DURATION, speeds[method], 0.3), 1.0, {'sim_s': 31.0}
    return execute


def test_results_are_written_once_and_the_matrix_resumes(tmp_path: Path) -> None:
    keys = plan_matrix(['flat'], ['default', 'no_control'], 2)
    execute = _fake_executor({'default': WALK_SPEED, 'no_control': WALK_SPEED / 2})
    lines: list[str] = []
    written = list(run_matrix(keys[:3], tmp_path, 'closed_loop', execute, log=lines.append))
    assert len(written) == 3
    assert written[0] == result_path(tmp_path, keys[0], 'closed_loop')
    assert 'matrix_closed_loop' in str(written[0])
    result = json.loads(written[0].read_text())
    assert result['case'] == 'flat' and result['backend'] == 'closed_loop'
    assert result['metrics']['distance_30s_m'] == pytest.approx(1.8, abs=0.01)
    assert (written[0].parent / 'rec.npz').is_file()
    # resumed: the three done are skipped, the fourth is made
    again = list(run_matrix(keys, tmp_path, 'closed_loop', execute, log=lines.append))
    assert again == [result_path(tmp_path, keys[3], 'closed_loop')]
    assert sum('skipped' in line for line in lines) == 3
    assert len(list(run_matrix(keys[:1], tmp_path, 'closed_loop', execute, force=True,
                               log=lines.append))) == 1


# ------------------------------------------------------------------------------ report


def _result(case: str, method: str, run: int, **metrics: float) -> dict:
    return {'case': case, 'method': method, 'run': run, 'backend': 'graph', 'wall_s': 70.0,
            'metrics': metrics}


def test_median_worst_and_verdict_on_synthetic_results() -> None:
    good = dict(distance_30s_m=1.7, fell=0.0, cog_inside_fraction=1.0, min_margin_m=0.02,
                pitch_p95_deg=0.4, roll_p95_deg=0.5)
    results = [_result('terrain_a', 'default', k, **{**good, 'pitch_p95_deg': 0.4 + 0.1 * k})
               for k in range(5)]
    results += [_result('terrain_a', 'paper', k, **{**good, 'distance_30s_m': 0.3,
                                                    'fell': float(k == 1)})
                for k in range(3)]
    agg = aggregate(results)
    d = agg[('terrain_a', 'default', 'graph')]
    assert d['runs'] == 5
    assert d['pitch_p95_deg'][:2] == pytest.approx((0.6, 0.8))       # median, worst (max)
    assert agg[('terrain_a', 'paper', 'graph')]['distance_30s_m'][1] == pytest.approx(0.3)
    assert agg[('terrain_a', 'paper', 'graph')]['fell'][2] == 1                 # one run fell
    case = CASES['terrain_a']
    assert verdict(case, d) == '✔'
    v = verdict(case, agg[('terrain_a', 'paper', 'graph')])
    assert v.startswith('✘') and 'distance_30s worst 0.30 m' in v and 'fell in 1 runs' in v
    assert verdict(case, None) == 'not run'
    # a worse worst run fails the stricter worst-run bound only
    bad = aggregate(results + [_result('terrain_a', 'default', 9, **{**good,
                                                                   'roll_p95_deg': 1.6})])
    assert verdict(case, bad[('terrain_a', 'default', 'graph')]) == '✘ roll_p95 worst 1.60°'
    # a run without a value counts as the worst run
    nan = aggregate([_result('flat', 'default', 0, cog_inside_fraction=1.0,
                             pitch_p95_deg=math.nan, roll_p95_deg=0.1)])
    assert 'pitch_p95 worst n/a' in verdict(CASES['flat'], nan[('flat', 'default', 'graph')])
    low = aggregate([_result('flat', 'default', 0, cog_inside_fraction=0.9951,
                             pitch_p95_deg=0.1, roll_p95_deg=0.1)])
    assert verdict(CASES['flat'], low[('flat', 'default', 'graph')]) == '✘ CoG inside worst 0.995'


def test_table_has_a_row_per_case_and_method_and_no_timestamps() -> None:
    results = [_result('blocks', 'default', 0, worst_error_2s_after_stop_deg=0.2),
               _result('blocks', 'default', 1, worst_error_2s_after_stop_deg=0.4)]
    results[0]['missing_overrides'] = 'gait_planner:swing_mode'
    table = results_table(aggregate(results))
    rows = [line for line in table.splitlines() if line.startswith('| ') and '---' not in line]
    assert len(rows) == 1 + len(CASES) * len(METHODS)
    blocks = next(r for r in rows if r.startswith('| blocks d1-d7 | default'))
    assert '| default [1] |' in blocks
    assert '0.30 (0.40)' in blocks and blocks.endswith('| ✔ |')
    assert '[1] built without gait_planner:swing_mode' in table
    assert sum('not run' in r for r in rows) == len(CASES) * len(METHODS) - 1
    # every row has the header's ten cells (escaped pipes inside a cell do not count)
    assert {len(re.findall(r'(?<!\\)\|', r)) for r in rows} == {11}
    assert '2026' not in table and 'UTC' not in table


def test_report_rewrites_only_the_marked_block(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match='no <!-- results:begin -->'):
        replace_between_markers('# README\n', 'x')
    readme = tmp_path / 'README.md'
    readme.write_text(f'# Title\n\nbefore\n\n{BEGIN}\nold table\n{END}\n\nafter\n')
    keys = plan_matrix(['flat'], ['default'], 2)
    list(run_matrix(keys, tmp_path, 'graph', _fake_executor({'default': WALK_SPEED}),
                    log=lambda s: None))
    assert len(load_results(tmp_path)) == 2
    lines = write_report(tmp_path, readme)
    text = readme.read_text()
    assert 'old table' not in text and text.startswith('# Title\n\nbefore\n\n')
    assert text.endswith(f'{END}\n\nafter\n')
    row = next(x for x in text.splitlines() if x.startswith('| flat ground | default'))
    assert '| 2 (graph) | 1.80 (1.80) |' in row
    assert (tmp_path / 'matrix' / 'flat' / 'flat.png').is_file()
    assert any('flat.png' in line for line in lines)
    write_report(tmp_path, readme)                       # idempotent: same results, same text
    assert readme.read_text() == text


def test_a_method_run_on_both_backends_has_a_row_for_each_graph_first(tmp_path: Path) -> None:
    keys = plan_matrix(['flat'], ['default', 'paper'], 1)
    list(run_matrix(keys, tmp_path, 'closed_loop', _fake_executor(
        {'default': WALK_SPEED / 2, 'paper': WALK_SPEED / 2}), log=lambda s: None))
    list(run_matrix(keys[:1], tmp_path, 'graph', _fake_executor({'default': WALK_SPEED}),
                    log=lambda s: None))
    results = load_results(tmp_path)
    assert [(r['method'], r['backend']) for r in results] == [
        ('default', 'graph'), ('default', 'closed_loop'), ('paper', 'closed_loop')]
    table = results_table(aggregate(results), cases=['flat'], methods=['default', 'paper'])
    rows = [x for x in table.splitlines() if x.startswith('| ') and '---' not in x][1:]
    assert rows[0].startswith('| flat ground | default | 1 (graph) | 1.80 (1.80) |')
    assert rows[1].startswith('| | default | 1 (closed loop) | 0.90 (0.90) |')
    assert rows[2].startswith('| | paper | 1 (closed loop) |')


# ------------------------------------------------------------------------------ demo


def test_demo_starts_on_flat_ground_before_terrain_a_like_the_launcher() -> None:
    from myrmex_bringup.graph import build_graph
    from myrmex_sim.params import SIM_PARAMS, config_from_params
    from myrmex_sim.scenarios import make_scenario

    exp = EXPERIMENTS['demo']
    plan, params = execute.plan_experiment(exp)
    run, duration, _ = plan[0]
    assert run.scenario == 'table2_A' and 'terrain_start' not in run.sim
    x0, x1, _, _ = params['extent']
    assert x0 == pytest.approx(0.5)                   # the paper's start, flat ground
    # the walk lasts until the whole robot has left the patch
    assert duration * WALK_SPEED >= x1 + FRONT_FOOT_X
    # myrmex_launch --scenario table2_A builds the same world
    (sim,) = [n for n in build_graph('sim', '', 'table2_A') if n.name == 'sim']
    cfg = config_from_params(SIM_PARAMS.validated(
        {k: v for k, v in sim.parameters.items() if k in {s.name for s in SIM_PARAMS}}))
    launched = make_scenario(cfg.scenario, cfg.seed, cfg.options).terrain
    assert launched.boxes == execute._scenario(run).terrain.boxes
    assert all(b.center[0] - b.half_extents[0] >= 0.5 - 1e-9 for b in launched.boxes)


def test_static_experiments_get_their_rows_when_they_have_run(tmp_path: Path) -> None:
    from myrmex_bringup.experiments.report import static_rows

    assert static_rows(tmp_path) == ''
    (tmp_path / 'steps' / 'latest').mkdir(parents=True)  # the latest complete run's folder
    metrics = {'x_mm': 9.8, 'y_mm': 10.1, 'z_mm': 10.0, 'roll_deg': 9.9, 'pitch_deg': 10.0,
               'yaw_deg': 10.2}
    (tmp_path / 'steps' / 'latest' / 'metrics.json').write_text(
        json.dumps({'metrics': {'steps': metrics}}))
    rows = static_rows(tmp_path)
    assert '9.8–10.1 mm / 9.9–10.2°' in rows and '✔' in rows


def test_the_demo_block_comes_from_the_latest_complete_demo(tmp_path: Path) -> None:
    from myrmex_bringup.experiments.report import DEMO_BEGIN, DEMO_END, write_report

    readme = tmp_path / 'README.md'
    readme.write_text(f'intro\n{DEMO_BEGIN}\nold\n{DEMO_END}\n<!-- results:begin -->\n'
                      '<!-- results:end -->\n')
    write_report(tmp_path, readme)
    assert 'old' in readme.read_text()  # no demo has completed: the block is left alone
    (tmp_path / 'demo' / 'latest').mkdir(parents=True)
    (tmp_path / 'demo' / 'latest' / 'metrics.json').write_text(json.dumps(
        {'figure': 'Fig. 14(A)', 'metrics': {'control': {'pitch_p95_deg': 0.5,
                                                         'roll_p95_deg': 0.25}}}))
    write_report(tmp_path, readme)
    text = readme.read_text()
    block = text[text.index(DEMO_BEGIN):text.index(DEMO_END)]
    assert 'old' not in block and 'pitch_p95_deg' in block and '0.5' in block
    assert 'NOT MET' in block  # 0.5 deg is outside the paper's 0.35 deg


def test_a_failed_run_leaves_no_result_and_the_matrix_goes_on(tmp_path: Path) -> None:
    keys = plan_matrix(['flat'], ['default'], 2)
    good = _fake_executor({'default': WALK_SPEED})
    calls: list[int] = []

    def flaky(exp, folder: Path):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError('sim time stuck at 3.00 s for 30 s')
        return good(exp, folder)

    lines: list[str] = []
    written = list(run_matrix(keys, tmp_path, 'graph', flaky, log=lines.append))
    assert written == [result_path(tmp_path, keys[1])]
    assert any('failed, no result: sim time stuck' in line for line in lines)
    assert not result_path(tmp_path, keys[0]).exists()
