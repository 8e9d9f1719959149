"""``myrmex_bag``: record, play, info, export, repair and re-run rosbag2-layout MCAP bags.

``record`` and ``play`` run the ``bag_recorder`` / ``bag_player`` rclpy nodes (imported
only then); everything else works on files without ROS. Anything after ``--ros-args`` is
passed to the node (remappings, ``__ns``, ``use_sim_time``, ...).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import sys

from .errors import BagError

__all__ = ['main']


def _param(name: str, value: object) -> list[str]:
    if isinstance(value, str):
        text = "'" + value.replace("'", "''") + "'"
    elif isinstance(value, bool):
        text = 'true' if value else 'false'
    else:
        text = repr(value)
    return ['-p', f'{name}:={text}']


def _split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    argv = list(argv)
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        return argv[:i], argv[i + 1:]
    return argv, []


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='myrmex_bag', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)

    rec = sub.add_parser('record', help='record topics into a new bag')
    rec.add_argument('topics', nargs='*', help='topics to record (default: all)')
    rec.add_argument('-a', '--all', action='store_true', help='record all topics')
    rec.add_argument('-o', '--output', default='', help='bag directory to create')
    rec.add_argument('-e', '--exclude', default='', help='regex of topics not to record')
    rec.add_argument('-b', '--max-bag-size', type=int, default=0,
                     help='split after this many bytes per file')
    rec.add_argument('-d', '--max-bag-duration', type=float, default=0.0,
                     help='split after this many seconds per file')
    rec.add_argument('--compression', choices=('none', 'lz4', 'zstd'), default='zstd')
    rec.add_argument('--chunk-size', type=int, default=256 * 1024)
    rec.add_argument('--flush-period', type=float, default=1.0,
                     help='seconds between chunk flushes (what a crash can lose)')
    rec.add_argument('--include-hidden', action='store_true')
    rec.add_argument('--use-sim-time', action='store_true',
                     help='stamp messages with /clock time')

    play = sub.add_parser('play', help='republish a bag with its original timing')
    play.add_argument('bag')
    play.add_argument('-r', '--rate', type=float, default=1.0)
    play.add_argument('--start-offset', type=float, default=0.0, help='seconds into the bag')
    play.add_argument('-l', '--loop', action='store_true')
    play.add_argument('--topics', nargs='*', default=[], help='topics to play (default: all)')
    play.add_argument('--remap', '-m', nargs='*', default=[], help='from:=to topic remappings')
    play.add_argument('--clock', type=float, default=0.0, nargs='?', const=100.0,
                      help='publish /clock with the bag time at this rate (default 100 Hz)')
    play.add_argument('--delay', type=float, default=0.0, help='seconds to wait before playing')
    play.add_argument('--wait-for-subscribers', type=float, default=0.0,
                      help='wait up to this many seconds for a subscriber on every topic')

    info = sub.add_parser('info', help='print a summary like "ros2 bag info"')
    info.add_argument('bag')

    export = sub.add_parser('export', help='export topics to CSV and pitch/roll to PNG')
    export.add_argument('bag')
    export.add_argument('--topics', nargs='*', default=None, help='topics (default: all)')
    export.add_argument('--csv', metavar='DIR', default='', help='write one CSV per topic here')
    export.add_argument('--plot', metavar='PNG', default='',
                        help='plot pitch and roll over time into this PNG')
    export.add_argument('--plot-topics', nargs='*', default=None,
                        help='orientation topics to plot (default: /imu/data, /sim/ground_truth)')

    repair = sub.add_parser('repair', help='complete the files and metadata of a killed recording')
    repair.add_argument('bag')
    repair.add_argument('--no-backup', action='store_true',
                        help='do not keep the damaged files as *.mcap.damaged')

    return parser


def _record(args: argparse.Namespace, ros: list[str]) -> int:
    from myrmex_bag.nodes import bag_recorder

    params: list[str] = []
    if args.topics and not args.all:
        params += _param('topics', ' '.join(args.topics))
    for name, value in (('output', args.output), ('exclude', args.exclude),
                        ('max_bagfile_size', args.max_bag_size),
                        ('max_bagfile_duration', float(args.max_bag_duration)),
                        ('compression', args.compression), ('chunk_size', args.chunk_size),
                        ('flush_period', float(args.flush_period)),
                        ('include_hidden', args.include_hidden)):
        params += _param(name, value)
    if args.use_sim_time:
        params += _param('use_sim_time', True)
    return bag_recorder.main(['myrmex_bag', '--ros-args', *params, *ros])


def _play(args: argparse.Namespace, ros: list[str]) -> int:
    from myrmex_bag.nodes import bag_player

    params: list[str] = []
    for name, value in (('bag', args.bag), ('rate', float(args.rate)),
                        ('start_offset', float(args.start_offset)), ('loop', args.loop),
                        ('topics', ' '.join(args.topics)), ('remap', ' '.join(args.remap)),
                        ('clock_frequency', float(args.clock or 0.0)),
                        ('delay', float(args.delay)),
                        ('wait_for_subscribers', float(args.wait_for_subscribers))):
        params += _param(name, value)
    return bag_player.main(['myrmex_bag', '--ros-args', *params, *ros])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``myrmex_bag``; returns the exit status."""
    own, ros = _split_ros_args(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(own)
    try:
        if args.command == 'record':
            return _record(args, ros)
        if args.command == 'play':
            return _play(args, ros)
        if args.command == 'info':
            from .info import format_info

            sys.stdout.write(format_info(args.bag))
            return 0
        if args.command == 'export':
            return _export(args)
        if args.command == 'repair':
            return _repair(args)
    except BagError as exc:
        sys.stderr.write(f'myrmex_bag {args.command}: {exc}\n')
        return 2
    return 2


def _export(args: argparse.Namespace) -> int:
    from .export import export_csv, plot_attitude

    if not args.csv and not args.plot:
        sys.stderr.write('myrmex_bag export: give --csv DIR and/or --plot PNG\n')
        return 2
    if args.csv:
        for topic, path in export_csv(args.bag, args.csv, args.topics).items():
            sys.stdout.write(f'{topic} -> {path}\n')
    if args.plot:
        path = plot_attitude(args.bag, args.plot, args.plot_topics)
        sys.stdout.write(f'pitch/roll -> {path}\n')
    return 0


def _repair(args: argparse.Namespace) -> int:
    from .repair import repair_bag

    report = repair_bag(args.bag, keep_damaged=not args.no_backup)
    for name in report.repaired:
        sys.stdout.write(f'{name}: rewritten with {report.recovered[name]} messages '
                         f'(scan stopped at: {report.notes[name] or "end of file"})\n')
    if not report.repaired:
        sys.stdout.write('all files complete\n')
    assert report.metadata is not None
    sys.stdout.write(f'metadata.yaml: {report.metadata.message_count} messages, '
                     f'{len(report.metadata.topics)} topics\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
