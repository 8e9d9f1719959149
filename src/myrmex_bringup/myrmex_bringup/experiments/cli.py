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
import os
from pathlib import Path
import signal
import sys
import time
from types import FrameType
from typing import Any

from myrmex_bringup.experiments.execute import (
    INCOMPLETE,
    LATEST,
    execute_run,
    new_run_folder,
    plan_experiment,
    point_latest,
    run_experiment,
    say,
    walk_start,
)
from myrmex_bringup.experiments.spec import EXPERIMENTS, Experiment

__all__ = ['main']

def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='experiments', description=__doc__.split('\n\n')[0])
    parser.add_argument('name', nargs='?', default=None,
                        help="experiment name (--list), 'all', 'list', 'matrix' (issue 15's "
                        "cases x methods x runs) or 'report' (the matrix's table into the "
                        'README)')
    parser.add_argument('--list', action='store_true',
                        help='print the experiments and the scenario each runs on, and exit')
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
            say(f'case   {case.name:<15} {case.scenario:<10} {case.title}')
        for method in matrix.METHODS.values():
            say(f'method {method.name:<15} {method.description}')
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
        return rec, walk_start(exp, run, rec), info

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
                                   say):
            done += 1
    except OSError as exc:
        sys.stderr.write(f'experiments: matrix stopped: {exc}\n')
        return 1
    say(f'experiments: matrix: {done} of {len(keys)} runs made in '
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
            say(line)
        return 0
    if args.list or args.name == 'list':
        for exp in EXPERIMENTS.values():
            scenarios = ', '.join(dict.fromkeys(run.scenario for run in exp.runs))
            say(f'{exp.name:<16} {exp.figure:<11} {exp.description} (scenario {scenarios})')
        return 0
    if args.name is None:
        sys.stderr.write('experiments: name an experiment (experiments --list), or all\n')
        return 2
    names = [n for n in EXPERIMENTS if n != 'demo'] if args.name == 'all' else [args.name]
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        from myrmex_bringup.graph import scenario_names

        hint = (f'; {unknown[0]!r} is a simulator scenario (myrmex_launch --scenario '
                f'{unknown[0]})' if unknown[0] in scenario_names() else '')
        sys.stderr.write(f'experiments: unknown experiment {unknown[0]!r}; one of '
                         f'{", ".join(EXPERIMENTS)}, all, list{hint}\n')
        return 2
    if args.duration is not None and args.duration <= 0:
        sys.stderr.write('experiments: --duration must be > 0\n')
        return 2
    if args.period is not None:
        from myrmex_bringup.overrides import check_node_values

        try:  # the controller's period, and the simulator's lockstep period with it
            check_node_values('posture_controller', {'period': args.period})
            check_node_values('sim', {'lockstep_period': args.period},
                              {'lockstep': True, 'lockstep_period': args.period})
        except ValueError as exc:
            sys.stderr.write(f'experiments: --period {args.period}: {exc}\n')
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
            say(f'experiments: ROS_DOMAIN_ID={domain_id} (a free one; set ROS_DOMAIN_ID or '
                 '--domain-id to choose)')
        for name in names:
            code = _run_one(EXPERIMENTS[name], output, domain_id, args)
            if code == 130:
                return code
            status = status or code
    say(f'experiments: {len(names)} run in {time.monotonic() - start:.0f} s'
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
        say(f'[{exp.name}] writing to {folder}')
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
    say(f'wrote {folder} ({output / exp.name / LATEST}):')
    for line in _describe_files(folder, summary['files']):
        say(line)
    return 0


def _incomplete(folder: Path, reason: str) -> None:
    with contextlib.suppress(OSError), contextlib.suppress(KeyboardInterrupt):
        (folder / INCOMPLETE).write_text(f'{reason}\n')


if __name__ == '__main__':
    sys.exit(main())
