"""``experiments``: run the paper's experiments in the simulator, one command each.

Usage::

    experiments list                 # the experiments and the figures they reproduce
    experiments terrain_a            # one experiment -> output/terrain_a/
    experiments all                  # every experiment
    experiments demo                 # make demo: terrain A with posture control

Each experiment starts the graph (the simulator in lockstep mode and the control nodes, each
its own process, through :class:`myrmex_bringup.launcher.Launcher`), drives it with
the experiment's references from an in-process driver node, and writes under
``output/<name>/``: the bag (``bag/``, all topics, by ``myrmex_bag record``), the driver's
recording (``<run>.npz``), the plot (``<name>.png``), the metrics (``metrics.json``) and the
graph's log (``<run>.log``). It prints its progress and one metrics line.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import replace
import json
import math
from pathlib import Path
import shutil
import sys
import time
from typing import Any

from myrmex_bringup.experiments.analysis import analyse
from myrmex_bringup.experiments.spec import EXPERIMENTS, WALK_SPEED, Experiment, Run, Setpoint

__all__ = ['main', 'run_experiment']

# Lockstep makes the sim wait for every controller tick; pacing it to the wall clock as well
# gives the nodes outside the lockstep (imu_fusion, gait_planner, the driver) time to keep up
# on a loaded machine, so that a tick never sees inputs gone stale for lack of CPU.
SIM_LOCKSTEP = {'lockstep': True, 'real_time': True, 'real_time_factor': 1.0}


def _out(text: str) -> None:
    sys.stdout.write(text + '\n')
    sys.stdout.flush()


def _feet_fn() -> Any:
    import myrmex_kinematics as mk

    model = mk.load_model()
    return lambda q: mk.fk(model, q)


def _scenario(run: Run) -> Any:
    from myrmex_sim.scenarios import ScenarioOptions, make_scenario

    options = ScenarioOptions(terrain_start=float(run.sim.get('terrain_start', 0.5)))
    return make_scenario(run.scenario, int(run.sim.get('seed', 0)), options)


def _settled(run: Run, hold: Setpoint) -> Any:
    """The run's schedule preceded by ``run.settle`` seconds of ``hold``."""
    def schedule(t: float) -> Setpoint:
        return hold if t < run.settle else run.schedule(t - run.settle)
    return schedule


def plan_experiment(exp: Experiment) -> tuple[list[tuple[Run, float, Any]], dict[str, Any]]:
    """Per run: (run, duration after settling, schedule); plus the analysis parameters."""
    from myrmex_bringup.experiments import spec

    params: dict[str, Any] = dict(exp.params)
    plan = []
    for spec_run in exp.runs:
        run = spec_run
        duration = run.duration
        schedule = run.schedule
        hold = Setpoint(cmd_vel=(0.0, 0.0, 0.0)) if run.gait else Setpoint(
            swing_targets={}, body_twist=(0.0,) * 6)
        if exp.kind in ('platform', 'blocks'):
            scen = _scenario(run)
            rig = scen.platform if scen.platform is not None else scen.blocks
            duration = rig.duration + 3.0
            if exp.kind == 'platform':
                knots = rig.knots
                # Times at which the platform comes to rest (end of each motion segment).
                stops = [t1 for (t0, *a0), (t1, *a1) in zip(knots, knots[1:], strict=False)
                         if tuple(a0) != tuple(a1)]
                params['stops'] = stops
                params['stop'] = stops[-1]
                params['knots'] = knots
            else:
                events = rig.event_times()
                params['events'] = [(t, f'{e.label} leg{e.leg}') for t, e in events]
                params['stops'] = [t + rig.ramp for t, _ in events]
                params['stop'] = events[-1][0] + rig.ramp
            # The rig's script runs on sim time from 0: no settle shift.
            run = replace(run, duration=duration, settle=0.0)
            if exp.params.get('legs') == 3:
                schedule = spec.held_swing((2, 4, 6), _lifted_angles())
                run = replace(run, schedule=schedule, gait=False)
                hold = schedule(0.0)
        elif exp.kind == 'walk' and run.scenario != 'flat':
            terrain = _scenario(run).terrain
            x_end = terrain.extent[1] if terrain.extent else 1.0
            params['extent'] = terrain.extent
            duration = (x_end + 0.15) / WALK_SPEED
        plan.append((run, duration, _settled(run, hold)))
    return plan, params


def _lifted_angles(lift: float = 0.06, tuck: float = 0.0) -> dict[str, float]:
    """Joint angles of every leg with its foot ``lift`` m above and ``tuck`` m inside its stance.

    The legs held in swing on the three-leg platform hang clear of the tilting plate (the
    pedestals give 60 mm; at 20 deg the plate rises about 80 mm under the front feet).
    """
    import numpy as np

    from myrmex_control.posture import JOINT_NAMES
    import myrmex_kinematics as mk

    model = mk.load_model()
    feet = np.array(model.p_base_foot_stand, dtype=float)
    feet[:, 2] += lift
    feet[:, :2] -= tuck * feet[:, :2] / np.linalg.norm(feet[:, :2], axis=1, keepdims=True)
    res = mk.ik(model, feet)
    q = np.where(np.asarray(res.success)[:, None], res.q, model.q_stand).reshape(18)
    return {name: float(v) for name, v in zip(JOINT_NAMES, q, strict=True)}


def _walk_start(exp: Experiment, run: Run, rec: Any) -> float:
    """Sim time (s) the run's schedule starts after its settle time (0 for the rigs).

    The driver records when its schedule started (``start``); recordings from before it
    did start at their first ground-truth sample.
    """
    if exp.kind in ('platform', 'blocks'):
        return 0.0
    for name in ('start', 'gt'):
        t, _ = rec.series(name)
        if len(t):
            return float(t[0]) + run.settle
    return 0.0


def run_experiment(exp: Experiment, output: Path, domain_id: int | None, namespace: str,
                   bag: bool, period: float | None, analyse_only: bool = False,
                   truth_attitude: bool = False) -> dict[str, Any]:
    """Run every run of ``exp``, write its outputs, and return its metrics."""
    from myrmex_bringup.experiments.nodes.runner import graph_for, run_graph
    from myrmex_bringup.experiments.plots import plot_experiment
    from myrmex_bringup.experiments.record import Recording

    out = output / exp.name
    out.mkdir(parents=True, exist_ok=True)
    plan, params = plan_experiment(exp)
    recordings: dict[str, Recording] = {}
    t0: dict[str, float] = {}
    runs_info: dict[str, Any] = {}
    for run, duration, schedule in plan:
        if analyse_only:
            rec = Recording.load(out / f'{run.label}.npz')
            recordings[run.label] = rec
            t0[run.label] = _walk_start(exp, run, rec)
            continue
        overrides = {k: dict(v) for k, v in run.overrides.items()}
        if period is not None:
            overrides.setdefault('posture_controller', {})['period'] = period
        ctl_period = float(overrides.get('posture_controller', {}).get('period', 0.075))
        sim = {**SIM_LOCKSTEP, 'lockstep_period': ctl_period, **run.sim}
        bag_dir = out / f'bag_{run.label}' if bag else None
        if bag_dir is not None and bag_dir.exists():
            shutil.rmtree(bag_dir)
        nodes = graph_for(run.scenario, sim, overrides, run.gait, namespace, bag_dir,
                          truth_attitude)
        total = run.settle + duration
        _out(f'[{exp.name}/{run.label}] scenario {run.scenario}, {total:.1f} s of sim time')
        tag = f'[{exp.name}/{run.label}]'

        def progress(text: str, tag: str = tag) -> None:
            _out(f'{tag} {text}')

        with (out / f'{run.label}.log').open('w') as log:
            result = run_graph(nodes, schedule, total, namespace, domain_id, log,
                               progress=progress, truth_imu=truth_attitude)
        rec = result.recording
        rec.save(out / f'{run.label}.npz')
        recordings[run.label] = rec
        t0[run.label] = _walk_start(exp, run, rec)
        runs_info[run.label] = {'wall_s': round(result.wall, 1),
                                'sim_s': round(result.sim_time, 2),
                                'real_time_factor': round(result.sim_time / result.wall, 2)}
        _out(f'[{exp.name}/{run.label}] done: {result.sim_time:.1f} s sim in '
             f'{result.wall:.1f} s wall')
    metrics = analyse(exp.kind, recordings, t0, params, _feet_fn())
    extra: dict[str, Any] = {}
    if exp.kind == 'platform':
        import numpy as np

        from myrmex_sim.scenarios import PlatformRig

        rig = PlatformRig(knots=params['knots'])
        td = np.arange(0.0, params['stop'] + 3.0, 0.05)
        ang = np.array([rig.angles(float(t)) for t in td])
        extra['disturbance'] = (td, ang[:, 0], ang[:, 1])
    if exp.kind == 'blocks':
        extra['events'] = params.get('events', ())
    plot_experiment(out / f'{exp.name}.png', exp.kind, f'{exp.figure}: {exp.description}',
                    recordings, t0, extra)
    summary = {'experiment': exp.name, 'figure': exp.figure, 'metrics': metrics,
               'runs': runs_info}
    if analyse_only and (out / 'metrics.json').is_file():
        summary['runs'] = json.loads((out / 'metrics.json').read_text()).get('runs', {})
    (out / 'metrics.json').write_text(json.dumps(summary, indent=2, default=_json) + '\n')
    _out(f'{exp.name}: ' + _metrics_line(metrics))
    return summary


def _json(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return str(value)


def _metrics_line(metrics: Mapping[str, Any]) -> str:
    parts = []
    for key, value in metrics.items():
        if isinstance(value, Mapping):
            inner = ' '.join(f'{k}={_fmt(v)}' for k, v in value.items())
            parts.append(f'[{key}] {inner}')
        else:
            parts.append(f'{key}={_fmt(value)}')
    return '  '.join(parts)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.3g}'
    return str(value)


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='experiments', description=__doc__.split('\n\n')[0])
    parser.add_argument('name', help="experiment name, 'all' or 'list'")
    parser.add_argument('--output', default='output', help='output folder (default: output)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 42)')
    parser.add_argument('--namespace', default='', help='namespace of every node')
    parser.add_argument('--no-bag', action='store_true', help='do not record a bag')
    parser.add_argument('--truth-attitude', action='store_true',
                        help="diagnostic: the posture controller reads the simulator's true "
                             'attitude instead of imu/data')
    parser.add_argument('--analyse-only', action='store_true',
                        help='recompute metrics and plot from the recordings of a previous run')
    parser.add_argument('--period', type=float, default=None,
                        help='posture controller period in s (default: its parameter file)')
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``experiments``; returns the exit code."""
    args = _parse(argv)
    if args.name == 'list':
        for exp in EXPERIMENTS.values():
            _out(f'{exp.name:<16} {exp.figure:<11} {exp.description}')
        return 0
    names = [n for n in EXPERIMENTS if n != 'demo'] if args.name == 'all' else [args.name]
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        sys.stderr.write(f'experiments: unknown experiment {unknown[0]!r}; one of '
                         f'{", ".join(EXPERIMENTS)}, all, list\n')
        return 2
    start = time.monotonic()
    status = 0
    for name in names:
        try:
            run_experiment(EXPERIMENTS[name], Path(args.output), args.domain_id,
                           args.namespace, not args.no_bag, args.period, args.analyse_only,
                           args.truth_attitude)
        except (RuntimeError, OSError) as exc:
            sys.stderr.write(f'experiments: {name} failed: {exc}\n')
            status = 1
    _out(f'experiments: {len(names)} run in {time.monotonic() - start:.0f} s')
    return status


if __name__ == '__main__':
    sys.exit(main())
