"""``experiments``: run the paper's experiments in the simulator, one command each.

Usage::

    experiments list                 # the experiments and the figures they reproduce
    experiments terrain_a            # one experiment -> output/terrain_a/<stamp>/
    experiments all                  # every experiment
    experiments demo                 # make demo: terrain A with posture control
    experiments demo --duration 2    # the same, cut to 2 s of walking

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

from myrmex_bringup.experiments.analysis import analyse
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


def run_experiment(exp: Experiment, out: Path, domain_id: int | None, namespace: str,
                   bag: bool, period: float | None, analyse_only: bool = False,
                   truth_attitude: bool = False,
                   max_duration: float | None = None) -> dict[str, Any]:
    """Run every run of ``exp`` into the folder ``out``; return its summary.

    The summary has the metrics, the runs' timing and ``files``: the names of the files and
    folders of ``out`` this call wrote. ``analyse_only`` reads the recordings already in
    ``out``; ``max_duration`` caps each run's sim time after its settle time (s).
    """
    from myrmex_bringup.experiments.nodes.runner import graph_for, run_graph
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
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='at most S s of sim time per run after its settle time (a quick '
                             'look: the metrics then cover only that)')
    return parser.parse_args(argv)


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
