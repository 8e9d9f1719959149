"""The ``myrmex_launch`` command: parse the command line, build the graph, run it or the demo.

The process handling is :class:`myrmex_bringup.launcher.Launcher`; this module is only the
command line on top of it and of the experiments (``myrmex_launch demo``).

Usage::

    myrmex_launch                        # the simulated robot (hardware sim)
    myrmex_launch --hardware emulated    # real drivers on emulated serial buses
    myrmex_launch --scenario table2_A --duration 30 posture_controller:k_pitch:=0.3
    myrmex_launch --list-scenarios       # the simulator scenarios and the experiments
    myrmex_launch demo                   # the demo job of 'make demo'

The simulator runs in real time (paced to the wall clock); ``sim:real_time:=false`` lets it
free-run, for benchmarks.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
import signal
import sys
from types import FrameType
from typing import Any

from myrmex_bringup.env import resolve_domain_id
from myrmex_bringup.graph import (
    HARDWARE_CHOICES,
    NodeLaunch,
    build_graph,
    experiment_scenarios,
    graph_summary,
    parse_override,
)
from myrmex_bringup.launcher import (
    JOBS,
    Launcher,
    LaunchError,
    NodeDiedError,
    describe_returncode,
)


def scenario_catalogue() -> str:
    """The scenarios ``--scenario`` takes, and the experiments with the scenario of each."""
    from myrmex_sim.scenarios import scenario_catalog

    experiments = experiment_scenarios()
    catalog = scenario_catalog()
    width = max(len(n) for n in [*experiments, *catalog])
    lines = ['scenarios (--scenario NAME, scenario:=NAME, sim:scenario:=NAME):']
    lines += [f'  {name:<{width}}  {text}' for name, text in catalog.items()]
    lines += ["experiments ('experiments NAME', 'make experiments EXPERIMENT=NAME'; each "
              'starts its own graph):']
    lines += [f'  {name:<{width}}  on {scenario}' for name, scenario in experiments.items()]
    return '\n'.join(lines)


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='myrmex_launch',
        description='Start the Myrmex graph without ros2 launch: each node its own process. '
                    'The simulator runs in real time (sim:real_time:=false: free run).',
        epilog=scenario_catalogue(),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('words', nargs='*', metavar='[graph|demo] node:param:=value',
                        help="the job: 'graph' (default) runs the graph until stopped, 'demo' "
                             'runs the demo of make demo; then parameter overrides, values '
                             'in YAML')
    parser.add_argument('--hardware', default='sim', choices=HARDWARE_CHOICES)
    parser.add_argument('--scenario', default=None,
                        help='simulator scenario (listed below and by --list-scenarios)')
    parser.add_argument('--list-scenarios', action='store_true',
                        help='print the scenarios and the experiments, and exit')
    parser.add_argument('--namespace', default='', help='namespace of every node')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 42)')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this many seconds (default: run until Ctrl-C)')
    parser.add_argument('--record', default=None, metavar='DIR',
                        help='record every topic into a bag at DIR')
    parser.add_argument('--no-control', action='store_true', help='hardware nodes only')
    parser.add_argument('--foxglove', action='store_true',
                        help='also start the Foxglove WebSocket server (ws://127.0.0.1:8765)')
    parser.add_argument('--list', action='store_true', help='print the graph and exit')
    args = parser.parse_args(argv)
    words = list(args.words)
    args.job = words.pop(0) if words and words[0] in JOBS else 'graph'
    args.overrides = words
    return args


def _install_signal_handlers() -> Callable[[], None]:
    def raise_interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, raise_interrupt)

    def restore() -> None:
        signal.signal(signal.SIGTERM, previous)

    return restore


# What ``myrmex_launch demo`` takes; every other option is the graph's and is refused.
_DEMO_OPTIONS = ('namespace', 'domain_id')


def _demo(args: argparse.Namespace, output: Path = Path('output')) -> int:
    """Run the demo experiment (it prints what it wrote); refuse the graph's options."""
    defaults = vars(_parse_args([]))
    given = [name for name, value in vars(args).items()
             if name not in (*_DEMO_OPTIONS, 'job', 'words') and value != defaults.get(name)]
    if given:
        flags = ', '.join('overrides' if n == 'overrides' else '--' + n.replace('_', '-')
                          for n in given)
        sys.stderr.write(f'myrmex_launch demo: {flags}: not options of the demo (the simulated '
                         'robot over terrain A, as make demo runs it; it takes --namespace and '
                         '--domain-id only). Run the graph with them instead: myrmex_launch '
                         '--hardware ... --duration ...\n')
        return 2
    from myrmex_bringup.experiments.cli import main as experiments_main

    return int(experiments_main(
        ['demo', '--output', str(output),
         *(['--namespace', args.namespace] if args.namespace else []),
         *(['--domain-id', str(args.domain_id)] if args.domain_id is not None else [])]) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``myrmex_launch``; returns the process exit code."""
    args = _parse_args(argv)
    if args.list_scenarios:
        sys.stdout.write(scenario_catalogue() + '\n')
        return 0
    if args.job == 'demo':
        try:
            return _demo(args)
        except KeyboardInterrupt:  # while the experiments module loads
            sys.stderr.write('myrmex_launch demo: interrupted\n')
            return 130
    overrides: dict[str, dict[str, Any]] = {}
    try:
        for text in args.overrides:
            node, param, value = parse_override(text)
            overrides.setdefault(node, {})[param] = value
        nodes = build_graph(args.hardware, args.namespace, args.scenario, overrides=overrides,
                            control=not args.no_control, foxglove=args.foxglove,
                            domain_id=resolve_domain_id(args.domain_id))
    except ValueError as exc:
        sys.stderr.write(f'myrmex_launch: {exc}\n')
        return 2
    if args.record:
        # First, so that the bag holds the graph's start-up too.
        namespace = args.namespace.strip('/')
        ros_args = ('--ros-args', '-r', f'__ns:=/{namespace}') if namespace else ()
        nodes.insert(0, NodeLaunch('myrmex_bag', 'myrmex_bag', 'bag_recorder',
                                   arguments=('record', '--all', '-o', args.record, *ros_args),
                                   ros=False))
    if args.list:
        sys.stdout.write(graph_summary(nodes) + '\n')
        return 0
    restore = _install_signal_handlers()
    launcher = Launcher(nodes, args.namespace, args.domain_id)
    launcher.emit('launch', f'ROS_DOMAIN_ID={launcher.domain_id} '
                  f'ROS_AUTOMATIC_DISCOVERY_RANGE={launcher.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]}'
                  f' hardware={args.hardware}')
    status = 0
    try:
        launcher.start()
        launcher.wait(args.duration)
    except KeyboardInterrupt:
        launcher.emit('launch', 'interrupted; stopping the graph')
        status = 130
    except NodeDiedError as exc:
        launcher.emit('launch', f'{exc}; stopping the graph')
        status = 1
    except LaunchError as exc:
        launcher.emit('launch', f'failed to start: {exc}')
        status = 1
    finally:
        codes = launcher.stop()
        restore()
    if codes:
        launcher.emit('launch', 'stopped: ' + ', '.join(
            f'{name} {describe_returncode(code)}' for name, code in codes.items()))
    unclean = unclean_stops(codes)
    if unclean and status == 0:
        launcher.emit('launch', f'did not stop cleanly: {", ".join(unclean)}')
        status = 1
    return status


def unclean_stops(codes: dict[str, int]) -> list[str]:
    """The nodes whose exit code after a stop is a failure: a node stops with 0 (or dies of
    the SIGTERM while still importing); anything else (a crash, the SIGKILL after the stop's
    timeout) fails a run that had gone well."""
    return [name for name, code in codes.items() if code not in (0, -signal.SIGTERM)]


if __name__ == '__main__':
    sys.exit(main())
