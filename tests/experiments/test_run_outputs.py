"""Runs that never lie about their output (issue 18, points 4 and 5), with real processes.

``experiments demo`` and ``myrmex_launch demo`` are started as a user starts them (installed
executables, real DDS, the simulator in lockstep), cut short with ``--duration``. Each run
writes a folder of its own with a ``latest`` link, lists exactly the files it wrote, says
when it failed or was interrupted, and leaves bags that both independent readers decode.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import signal
import subprocess
import time

import pytest

from myrmex_bringup.env import find_executable, node_env
from support.bags import decode_every_message

pytestmark = pytest.mark.integration

FOLDER = re.compile(r'^\[demo\] writing to (\S+)$', re.M)
DOMAIN = re.compile(r'^experiments: ROS_DOMAIN_ID=(\d+) ', re.M)
TRACEBACK_WORDS = ('Traceback', 'pybind11', 'Error:')


def _env(domain: int | None) -> dict[str, str]:
    env = node_env(domain)
    if domain is None:
        env.pop('ROS_DOMAIN_ID')
    return env


def _start(command: list[str], domain: int | None, cwd: Path) -> subprocess.Popen[str]:
    exe = str(find_executable('myrmex_bringup', command[0], _env(domain)))
    return subprocess.Popen([exe, *command[1:]], env=_env(domain), cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _finish(process: subprocess.Popen[str], timeout: float = 300.0) -> str:
    try:
        out, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        out, _ = process.communicate()
        pytest.fail(f'no exit within {timeout} s:\n{out}')
    return out


def _listed(out: str, folder: Path) -> set[str]:
    text = out.split(f'wrote {folder} ', 1)[1]
    return {line.split()[0].rstrip('/') for line in text.splitlines()[1:]
            if line.startswith('  ')}


def test_two_demos_at_once_write_their_own_folders_and_bags_every_reader_decodes(
        tmp_path: Path) -> None:
    runs = [_start(['experiments', 'demo', '--duration', '1.5', '--output', 'output'], None,
                   tmp_path) for _ in range(2)]
    outs = [_finish(p) for p in runs]
    for process, out in zip(runs, outs, strict=True):
        assert process.returncode == 0, out
        assert not any(word in out for word in TRACEBACK_WORDS), out
    folders = [Path(FOLDER.search(out).group(1)) for out in outs]  # type: ignore[union-attr]
    domains = {DOMAIN.search(out).group(1) for out in outs}  # type: ignore[union-attr]
    assert len(set(folders)) == 2 and len(domains) == 2, outs
    latest = tmp_path / 'output' / 'demo' / 'latest'
    assert latest.resolve() in folders
    for folder, out in zip(folders, outs, strict=True):
        assert re.fullmatch(r'\d{8}-\d{6}(-\d+)?', folder.name)
        written = {p.name for p in folder.iterdir()}
        assert _listed(out, folder) == written == {
            'bag_control', 'control.log', 'control.npz', 'metrics.json', 'demo.png'}
        # Each metric beside the paper's value and a verdict (nan: 1.5 s of walking from the
        # start 0.5 m before terrain A do not reach the patch).
        assert re.search(r'pitch_p95_deg +([-\d.e]+|nan) +paper ±0\.35 .*(met|NOT MET)', out), out
        assert 'negative: the CoG was that far outside' in out
        # Progress only when it changes.
        progress = [line for line in out.splitlines() if ' sim ' in line and '/' in line]
        texts = [line.split('wall')[0] for line in progress]
        assert all(a != b for a, b in zip(texts, texts[1:], strict=False)), progress
        by_rosbags, by_mcap = decode_every_message(folder / 'bag_control')
        assert by_rosbags == by_mcap
        for topic in ('/sim/foot_contacts', '/joint_states', '/imu/data', '/clock',
                      '/sim/ground_truth', '/joint_commands'):
            assert by_rosbags[topic] > 0, by_rosbags


def test_a_failed_run_says_so_lists_nothing_and_exits_non_zero(
        tmp_path: Path, ros_domain: int) -> None:
    # The simulator dies while the run waits for the graph: the run fails.
    process = _start(['experiments', 'demo', '--duration', '1', '--output', 'output',
                      '--domain-id', str(ros_domain)], None, tmp_path)
    assert process.stdout is not None
    seen = ''
    while 'waiting for' not in seen:
        line = process.stdout.readline()
        assert line, seen
        seen += line
    folder = Path(FOLDER.search(seen).group(1))  # type: ignore[union-attr]
    started = re.search(r'started sim \(pid (\d+)\)', (folder / 'control.log').read_text())
    assert started, seen
    os.kill(int(started[1]), signal.SIGKILL)
    out = seen + _finish(process)
    assert process.returncode == 1, out
    assert "demo FAILED: node 'sim' exited with signal SIGKILL" in out, out
    assert 'wrote ' not in out
    assert 'failed' in (folder / 'INCOMPLETE.txt').read_text()
    assert not (tmp_path / 'output' / 'demo' / 'latest').exists()


def test_a_period_the_controller_would_refuse_is_refused_before_anything_starts(
        tmp_path: Path) -> None:
    for period, message in (('0.6', 'posture_controller:period:=0.6 refused: period takes a '
                                     'float in [0.001, 0.5], not 0.6'),
                            ('0.0013', 'sim:lockstep_period:=0.0013 refused: lockstep_period: '
                                       '0.0013 s must be a whole number of physics steps')):
        process = _start(['experiments', 'demo', '--period', period, '--output', 'output'],
                         None, tmp_path)
        out = _finish(process, 60.0)
        assert process.returncode == 2, out
        assert f'experiments: --period {period}: {message}' in out
        assert not (tmp_path / 'output').exists()


#: Per stage, the line of output after which Ctrl-C comes: the run folder made (the graph
#: about to start), the graph running (the driver waiting or walking), the run done (the
#: metrics and matplotlib's plot being made).
STAGES = {'start-up': 'writing to', 'graph': 'waiting for', 'plot': ' done: '}


@pytest.mark.parametrize('stage', sorted(STAGES))
def test_ctrl_c_is_one_line_at_any_stage(tmp_path: Path, ros_domain: int, stage: str) -> None:
    # The plot stage comes after the whole walk: there the demo is cut to 1 s of walking.
    command = (['experiments', 'demo', '--duration', '1'] if stage == 'plot'
               else ['myrmex_launch', 'demo'])
    process = _start([*command, '--domain-id', str(ros_domain)], ros_domain, tmp_path)
    assert process.stdout is not None
    seen = ''
    while STAGES[stage] not in seen:
        line = process.stdout.readline()
        assert line, seen
        seen += line
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the foreground group
    out = seen + process.stdout.read()
    assert process.wait(60) == 130, out
    assert not any(word in out for word in TRACEBACK_WORDS), out
    assert 'wrote ' not in out
    interrupted = [line for line in out.splitlines() if 'interrupted' in line]
    assert len(interrupted) == 1, out
    logs = list((tmp_path / 'output' / 'demo').glob('*/control.log'))
    if stage != 'start-up':
        assert (logs[0].parent / 'INCOMPLETE.txt').is_file()
        # Every process the run started has ended.
        pids = [int(p) for p in re.findall(r'\(pid (\d+)\)', logs[0].read_text())]
        assert pids
        for pid in pids:
            assert not Path(f'/proc/{pid}').exists() or \
                'zombie' in Path(f'/proc/{pid}/status').read_text(), pid


#: Seconds from the start: while the command's modules import (numpy, rclpy, pybullet,
#: matplotlib: a traceback before), then while the graph starts (its nodes still importing).
EARLY = (0.4, 0.8, 1.2, 2.0, 3.0)


@pytest.mark.parametrize('command', [['myrmex_launch', '--duration', '30'],
                                     ['experiments', 'demo', '--duration', '1']],
                         ids=['myrmex_launch', 'experiments'])
def test_an_early_ctrl_c_is_one_line_too(tmp_path: Path, ros_domain: int,
                                         command: list[str]) -> None:
    for delay in EARLY:
        process = _start([*command, '--domain-id', str(ros_domain)], ros_domain, tmp_path)
        time.sleep(delay)
        os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the foreground group
        out = _finish(process, 120.0)
        assert process.returncode == 130, (delay, out)
        assert not any(word in out for word in TRACEBACK_WORDS), (delay, out)
        assert len([line for line in out.splitlines() if 'interrupted' in line]) == 1, (
            delay, out)


def test_demo_refuses_the_graphs_flags_instead_of_ignoring_them(tmp_path: Path) -> None:
    exe = str(find_executable('myrmex_bringup', 'myrmex_launch'))
    result = subprocess.run([exe, 'demo', '--hardware', 'real', '--duration', '5'],
                            env=_env(None), cwd=tmp_path, capture_output=True, text=True,
                            timeout=60, check=False)
    assert result.returncode == 2
    assert '--hardware, --duration: not options of the demo' in result.stderr
    assert not (tmp_path / 'output').exists()
