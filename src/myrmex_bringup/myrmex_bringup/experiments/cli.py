"""``experiments``: run the paper's experiments in the simulator, one command each.

Usage::

    experiments list                 # the experiments and the figures they reproduce
    experiments terrain_a            # one experiment -> output/terrain_a/<stamp>/
    experiments all                  # every experiment
    experiments demo                 # make demo: from flat ground onto terrain A and across
    experiments demo --duration 2    # the same, cut to 2 s of walking
    experiments matrix               # issue 15's cases x methods x 10 runs, resumable
    experiments matrix --backend closed_loop --runs 3 --shard 0/2   # fast, in two halves
    experiments report               # the matrix's table into README.md, a PNG per case

Each experiment starts the graph (the simulator in lockstep mode and the control nodes, each
its own process, through :class:`myrmex_bringup.launcher.Launcher`), drives it with
the experiment's references from an in-process driver node, and writes into a folder of its
own, ``output/<name>/<YYYYmmdd-HHMMSS>/`` (``output/<name>/latest`` points at the last
complete one): the bag (``bag_<run>/``, all topics, by ``myrmex_bag record``), the driver's
recording (``<run>.npz``), the plot (``<name>.png``), the metrics (``metrics.json``) and the
graph's log (``<run>.log``). It prints its progress, each metric beside the paper's value
with a verdict, and the files it wrote. A run that fails or is interrupted says so, leaves
``INCOMPLETE.txt`` in its folder and exits non-zero (1, or 130 for Ctrl-C / SIGTERM).

Without ``--domain-id`` or ``ROS_DOMAIN_ID``, each command holds a free domain ID (a lock
file, as the tests do), so that two experiments at once never hear each other.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import contextlib
from dataclasses import replace
import json
import math
import os
from pathlib import Path
import shutil
import signal
import sys
import time
from types import FrameType
from typing import Any

from myrmex_bringup.experiments.analysis import FRONT_FOOT_X, analyse
from myrmex_bringup.experiments.spec import EXPERIMENTS, WALK_SPEED, Experiment, Run, Setpoint
from myrmex_bringup.experiments.targets import judge, metrics_table

__all__ = ['main', 'run_experiment']

# Lockstep makes the sim wait for every controller tick; pacing it to the wall clock as well
# gives the nodes outside the lockstep (imu_fusion, gait_planner, the driver) time to keep up
# on a loaded machine, so that a tick never sees inputs gone stale for lack of CPU.
SIM_LOCKSTEP = {'lockstep': True, 'real_time': True, 'real_time_factor': 1.0}


LATEST = 'latest'
INCOMPLETE = 'INCOMPLETE.txt'


def _out(text: str) -> None:
    sys.stdout.write(text + '\n')
    sys.stdout.flush()


def new_run_folder(output: Path, name: str) -> Path:
    """A new, empty ``output/<name>/<YYYYmmdd-HHMMSS>[-k]/`` (never one another run uses)."""
    base = output / name
    base.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime('%Y%m%d-%H%M%S')
    for k in range(1000):
        folder = base / (stamp if k == 0 else f'{stamp}-{k}')
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        return folder
    msg = f'no free run folder under {base}'
    raise OSError(msg)


def point_latest(folder: Path) -> None:
    """Make ``<folder's parent>/latest`` point at ``folder`` (replaced atomically)."""
    link = folder.parent / LATEST
    tmp = folder.parent / f'.{LATEST}-{os.getpid()}'
    with contextlib.suppress(FileNotFoundError):
        tmp.unlink()
    tmp.symlink_to(folder.name)
    os.replace(tmp, link)


def _feet_fn() -> Any:
    import myrmex_kinematics as mk

    model = mk.load_model()
    return lambda q: mk.fk(model, q)


def sim_config(run: Run) -> Any:
    """The simulator configuration of ``run``: the ``sim`` node's defaults, the run's scenario
    and its ``sim`` parameters (those the node has; the lockstep ones are added later)."""
    from myrmex_sim.params import SIM_PARAMS, config_from_params

    names = {s.name for s in SIM_PARAMS}
    values = {k: v for k, v in run.sim.items() if k in names}
    return config_from_params(SIM_PARAMS.validated({**values, 'scenario': run.scenario}))


def _scenario(run: Run) -> Any:
    from myrmex_sim.scenarios import make_scenario

    cfg = sim_config(run)
    return make_scenario(run.scenario, cfg.seed, cfg.options)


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
            params['extent'] = terrain.extent
            if not duration:
                # Until the whole robot has left the patch (its rear feet are as far behind
                # the body centre as the front ones are ahead), plus 5 cm.
                x_end = terrain.extent[1] if terrain.extent else 1.0
                duration = (x_end + FRONT_FOOT_X + 0.05) / WALK_SPEED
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


def execute_run(exp: Experiment, run: Run, duration: float, schedule: Any, out: Path,
                domain_id: int | None, namespace: str = '', bag: bool = False,
                period: float | None = None, truth_attitude: bool = False,
                ) -> tuple[Any, dict[str, float]]:
    """Run one run of ``exp`` on the graph (log and bag into ``out``); the recording and its
    timing (wall s, sim s, real-time factor)."""
    from myrmex_bringup.experiments.nodes.runner import graph_for, run_graph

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
    tag = f'[{exp.name}/{run.label}]'
    _out(f'{tag} scenario {run.scenario}, {total:.1f} s of sim time')

    def progress(text: str) -> None:
        _out(f'{tag} {text}')

    with (out / f'{run.label}.log').open('w') as log:
        result = run_graph(nodes, schedule, total, namespace, domain_id, log,
                           progress=progress, truth_imu=truth_attitude)
    _out(f'{tag} done: {result.sim_time:.1f} s sim in {result.wall:.1f} s wall')
    return result.recording, {'wall_s': round(result.wall, 1),
                              'sim_s': round(result.sim_time, 2),
                              'real_time_factor': round(result.sim_time / result.wall, 2)}


def run_experiment(exp: Experiment, out: Path, domain_id: int | None, namespace: str,
                   bag: bool, period: float | None, analyse_only: bool = False,
                   truth_attitude: bool = False,
                   max_duration: float | None = None) -> dict[str, Any]:
    """Run every run of ``exp`` into the folder ``out``; return its summary.

    The summary has the metrics, the runs' timing and ``files``: the names of the files and
    folders of ``out`` this call wrote. ``analyse_only`` reads the recordings already in
    ``out``; ``max_duration`` caps each run's sim time after its settle time (s).
    """
    from myrmex_bringup.experiments.plots import plot_experiment
    from myrmex_bringup.experiments.record import Recording

    plan, params = plan_experiment(exp)
    if max_duration is not None:
        plan = [(run, min(duration, max_duration), schedule)
                for run, duration, schedule in plan]
    recordings: dict[str, Recording] = {}
    t0: dict[str, float] = {}
    runs_info: dict[str, Any] = {}
    for run, duration, schedule in plan:
        if analyse_only:
            rec = Recording.load(out / f'{run.label}.npz')
            recordings[run.label] = rec
            t0[run.label] = _walk_start(exp, run, rec)
            continue
        rec, runs_info[run.label] = execute_run(
            exp, run, duration, schedule, out, domain_id, namespace, bag, period,
            truth_attitude)
        rec.save(out / f'{run.label}.npz')
        recordings[run.label] = rec
        t0[run.label] = _walk_start(exp, run, rec)
    metrics = analyse(exp.kind, recordings, t0, params, _feet_fn())
    if exp.kind == 'walk':
        from myrmex_bringup.experiments.matrix import walk_extras

        for label, rec in recordings.items():
            t, gt = rec.series('gt')
            extras = walk_extras(t, gt, t0[label], params.get('extent'))
            metrics[label].update({k: extras[k] for k in ('crossed', 'fell') if k in extras})
            metrics[label]['walked_m'] = extras['distance_30s_m']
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
    summary = {'experiment': exp.name, 'figure': exp.figure, 'metrics': metrics,
               'runs': runs_info, 'verdicts': judge(exp.kind, metrics)}
    if analyse_only and (out / 'metrics.json').is_file():
        summary['runs'] = json.loads((out / 'metrics.json').read_text()).get('runs', {})
    (out / 'metrics.json').write_text(json.dumps(summary, indent=2, default=_json) + '\n')
    _out(f"{exp.name} ({exp.figure}): each metric, the paper's value, the verdict:")
    for line in metrics_table(exp.kind, metrics):
        _out('  ' + line)
    plot_experiment(out / f'{exp.name}.png', exp.kind, f'{exp.figure}: {exp.description}',
                    recordings, t0, {**extra, 'params': params})
    # The folder is this run's alone: all it holds was written now (but for --analyse-only).
    summary['files'] = (['metrics.json', f'{exp.name}.png'] if analyse_only
                        else sorted(p.name for p in out.iterdir()))
    return summary


def _json(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return str(value)


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='experiments', description=__doc__.split('\n\n')[0])
    parser.add_argument('name', help="experiment name, 'all', 'list', 'matrix' (issue 15's "
                        "cases x methods x runs) or 'report' (the matrix's table into the "
                        'README)')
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
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='at most S s of sim time per run after its settle time (a quick '
                             'look: the metrics then cover only that)')
    matrix = parser.add_argument_group('matrix and report')
    matrix.add_argument('--cases', default='all',
                        help='matrix: comma-separated cases (default: all; see --list-cases)')
    matrix.add_argument('--methods', default='all',
                        help='matrix: comma-separated methods (default: all)')
    matrix.add_argument('--runs', type=int, default=10, help='matrix: runs per case and method')
    matrix.add_argument('--shard', default='0/1', metavar='I/N',
                        help='matrix: take every N-th run from the I-th (N parallel processes; '
                             'each holds a free ROS domain, or uses --domain-id + I)')
    matrix.add_argument('--backend', choices=('graph', 'closed_loop'), default='graph',
                        help='matrix: the whole graph over DDS (default) or the in-process '
                             'closed loop (fast, walking cases only, for development)')
    matrix.add_argument('--force', action='store_true',
                        help='matrix: rerun runs that already have a result')
    matrix.add_argument('--list-cases', action='store_true',
                        help='matrix: print the cases and methods and exit')
    matrix.add_argument('--readme', default='README.md',
                        help='report: the README whose results table is rewritten')
    return parser.parse_args(argv)


#: Names besides the experiments that ``experiments`` takes.
COMMANDS = ('all', 'list', 'matrix', 'report')


def _matrix(args: argparse.Namespace) -> int:
    from myrmex_bringup.experiments import matrix

    if args.list_cases:
        for case in matrix.CASES.values():
            _out(f'case   {case.name:<15} {case.scenario:<10} {case.title}')
        for method in matrix.METHODS.values():
            _out(f'method {method.name:<15} {method.description}')
        return 0
    cases = list(matrix.CASES) if args.cases == 'all' else args.cases.split(',')
    methods = list(matrix.METHODS) if args.methods == 'all' else args.methods.split(',')
    try:
        index, count = (int(v) for v in args.shard.split('/'))
        if args.backend == 'closed_loop':
            cases = [c for c in cases if c not in matrix.CASES or matrix.CASES[c].walking]
        keys = matrix.plan_matrix(cases, methods, args.runs, (index, count))
    except ValueError as exc:
        sys.stderr.write(f'experiments: {exc}\n')
        return 2
    if args.backend == 'closed_loop':
        return _run_matrix(args, keys, None)
    if args.domain_id is not None:
        return _run_matrix(args, keys, args.domain_id + index)
    # Each process holds a free domain (lock file), so shards in several shells never share.
    with _domain(args) as domain:
        return _run_matrix(args, keys, domain)


def _run_matrix(args: argparse.Namespace, keys: Sequence[Any], domain: int | None) -> int:
    from myrmex_bringup.experiments import matrix

    def on_graph(exp: Experiment, folder: Path) -> tuple[Any, float, dict[str, Any]]:
        plan, _ = plan_experiment(exp)
        run, duration, schedule = plan[0]
        rec, info = execute_run(exp, run, duration, schedule, folder, domain, args.namespace)
        return rec, _walk_start(exp, run, rec), info

    def on_closed_loop(exp: Experiment, folder: Path) -> tuple[Any, float, dict[str, Any]]:
        from myrmex_bringup.experiments.closed_loop import run_closed_loop

        plan, _ = plan_experiment(exp)
        run, duration, schedule = plan[0]
        return run_closed_loop(run, duration, schedule), run.settle, {}

    execute = on_graph if args.backend == 'graph' else on_closed_loop
    start = time.monotonic()
    done = 0
    try:
        for _ in matrix.run_matrix(keys, Path(args.output), args.backend, execute, args.force,
                                   _out):
            done += 1
    except OSError as exc:
        sys.stderr.write(f'experiments: matrix stopped: {exc}\n')
        return 1
    _out(f'experiments: matrix: {done} of {len(keys)} runs made in '
         f'{time.monotonic() - start:.0f} s')
    return 0


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def _describe_files(folder: Path, files: Sequence[str]) -> list[str]:
    lines = []
    for name in files:
        path = folder / name
        if path.is_dir():
            size = sum(p.stat().st_size for p in path.rglob('*') if p.is_file())
            lines.append(f'  {name}/  (bag, {size / 1e6:.1f} MB; open with myrmex_bag info '
                         f'{path})')
        elif path.is_file():
            lines.append(f'  {name}')
    return lines


def _domain(args: argparse.Namespace) -> contextlib.AbstractContextManager[int | None]:
    """The domain to run on: the one asked for, or a free one held for the whole command."""
    from myrmex_bringup.env import reserve_domain

    if args.domain_id is not None:
        return contextlib.nullcontext(args.domain_id)
    if 'ROS_DOMAIN_ID' in os.environ or args.analyse_only:
        return contextlib.nullcontext(None)
    return reserve_domain()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``experiments``; returns the exit code."""
    args = _parse(argv)
    if args.name == 'matrix':
        return _matrix(args)
    if args.name == 'report':
        from myrmex_bringup.experiments.report import write_report

        try:
            lines = write_report(Path(args.output), Path(args.readme))
        except (ValueError, OSError) as exc:
            sys.stderr.write(f'experiments: {exc}\n')
            return 1
        for line in lines:
            _out(line)
        return 0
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
    if args.duration is not None and args.duration <= 0:
        sys.stderr.write('experiments: --duration must be > 0\n')
        return 2
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return _run_all(args, names)
    except KeyboardInterrupt:
        # Raised before a run folder existed (start-up, imports) or by a handler's exit.
        sys.stderr.write('experiments: interrupted\n')
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_all(args: argparse.Namespace, names: Sequence[str]) -> int:
    start = time.monotonic()
    status = 0
    output = Path(args.output)
    with _domain(args) as domain_id:
        if domain_id is not None and args.domain_id is None:
            _out(f'experiments: ROS_DOMAIN_ID={domain_id} (a free one; set ROS_DOMAIN_ID or '
                 '--domain-id to choose)')
        for name in names:
            code = _run_one(EXPERIMENTS[name], output, domain_id, args)
            if code == 130:
                return code
            status = status or code
    _out(f'experiments: {len(names)} run in {time.monotonic() - start:.0f} s'
         + ('' if status == 0 else '; FAILED: see above'))
    return status


def _run_one(exp: Experiment, output: Path, domain_id: int | None,
             args: argparse.Namespace) -> int:
    if args.analyse_only:
        folder = (output / exp.name / LATEST).resolve()
        if not (folder / 'metrics.json').is_file() and not any(folder.glob('*.npz')):
            sys.stderr.write(f'experiments: {exp.name}: no previous run in {output / exp.name}'
                             f'/{LATEST} to analyse\n')
            return 1
    else:
        folder = new_run_folder(output, exp.name).resolve()
        _out(f'[{exp.name}] writing to {folder}')
    try:
        summary = run_experiment(exp, folder, domain_id, args.namespace, not args.no_bag,
                                 args.period, args.analyse_only, args.truth_attitude,
                                 args.duration)
    except KeyboardInterrupt:
        _incomplete(folder, 'interrupted (Ctrl-C or SIGTERM)')
        sys.stderr.write(f'experiments: {exp.name} interrupted; incomplete output left in '
                         f'{folder}\n')
        return 130
    except (RuntimeError, OSError, ValueError) as exc:
        _incomplete(folder, f'failed: {exc}')
        sys.stderr.write(f'experiments: {exp.name} FAILED: {exc}\n  incomplete output left in '
                         f"{folder} (the graph's log: {folder}/*.log)\n")
        return 1
    if not args.analyse_only:
        point_latest(folder)
    _out(f'wrote {folder} ({output / exp.name / LATEST}):')
    for line in _describe_files(folder, summary['files']):
        _out(line)
    return 0


def _incomplete(folder: Path, reason: str) -> None:
    with contextlib.suppress(OSError), contextlib.suppress(KeyboardInterrupt):
        (folder / INCOMPLETE).write_text(f'{reason}\n')


if __name__ == '__main__':
    sys.exit(main())
