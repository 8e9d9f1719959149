"""The launcher starts the real graph: every node in the ROS graph, DDS on loopback only."""

from __future__ import annotations

import contextlib
from dataclasses import replace
import io
import os
from pathlib import Path
import re
import signal
import subprocess
import time

import pytest

from myrmex_bringup.env import find_executable, node_env, reserve_domain
from myrmex_bringup.graph import build_graph
from myrmex_bringup.launcher import Launcher, NodeDiedError
from support.sniffer import RtpsSniffer, is_rtps_frame

pytestmark = pytest.mark.integration


def _udp_frame(payload: bytes) -> bytes:
    ethernet = b'\x00' * 12 + b'\x08\x00'
    ipv4 = bytes([0x45, 0, 0, 0, 0, 0, 0, 0, 64, 17, 0, 0]) + bytes(8)
    udp = bytes(8)
    return ethernet + ipv4 + udp + payload


def test_sniffer_recognises_rtps_frames() -> None:
    assert is_rtps_frame(_udp_frame(b'RTPS\x02\x03\x01\x0f'))
    assert not is_rtps_frame(_udp_frame(b'HTTP/1.1'))
    assert not is_rtps_frame(b'\x00' * 10)


def test_simulated_graph_runs_with_every_node_in_the_graph_and_no_dds_off_loopback(
        launch_nodes, rclpy_context) -> None:
    with RtpsSniffer() as sniffer:
        graph = launch_nodes(build_graph('sim'), wait_topics=[
            '/clock', 'joint_states', 'imu/data_raw', 'imu/data', 'joint_commands',
            'gait/body_twist', 'robot_description'], timeout=60.0)
        rclpy_context.spin_for(3.0)
        graph.check()
    assert sniffer.interfaces, 'no external interface to watch'
    assert sniffer.rtps == 0, f'{sniffer.rtps} RTPS packets left on {sniffer.interfaces}'


GLOBAL_TOPICS = {'/clock', '/diagnostics', '/rosout', '/parameter_events'}


def test_namespaced_graph_puts_every_node_and_topic_under_the_namespace(
        launch_nodes, rclpy_context) -> None:
    nodes = build_graph('sim')
    launch_nodes(nodes, namespace='robot1', wait_topics=[
        '/robot1/joint_states', '/robot1/imu/data_raw', '/robot1/imu/data',
        '/robot1/joint_commands', '/robot1/robot_description', '/clock'], timeout=60.0)
    rclpy_context.spin_for(1.0)
    probe = rclpy_context.node('namespace_probe')
    ours = {f'/robot1/{n.name}' for n in nodes}
    seen = {f'{ns.rstrip("/")}/{name}' for name, ns in probe.get_node_names_and_namespaces()}
    assert ours <= seen
    harness = {n.get_fully_qualified_name() for n in rclpy_context.nodes}
    assert not {n for n in seen - ours - harness if not n.startswith('/robot1/')}
    outside = {t for t, _ in probe.get_topic_names_and_types()
               if not t.startswith('/robot1/') and t not in GLOBAL_TOPICS}
    assert not outside, f'topics outside the namespace: {sorted(outside)}'


def test_a_node_that_dies_is_named_with_its_exit(launch_nodes) -> None:
    graph = launch_nodes(build_graph('sim', control=False), timeout=60.0)
    os.kill(graph.launcher.pids['sim'], signal.SIGKILL)
    deadline = time.monotonic() + 10
    with pytest.raises(NodeDiedError, match=r"node 'sim' exited with signal SIGKILL"):
        while time.monotonic() < deadline:
            graph.launcher.check()
            time.sleep(0.05)


def _launch(*args: str, domain: int, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """Run myrmex_launch; on a timeout, kill it and every node it started."""
    command = [str(find_executable('myrmex_bringup', 'myrmex_launch')), *args]
    process = subprocess.Popen(command, env=node_env(domain), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        for pid in [process.pid, *_children(process.pid)]:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
        stdout, stderr = process.communicate()
        pytest.fail(f'myrmex_launch did not stop in {timeout} s\n{stdout}\n{stderr}')
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def _children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (the launcher puts each node in its own group)."""
    children = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            with contextlib.suppress(OSError), open(f'/proc/{entry}/stat') as stat:
                if int(stat.read().rsplit(')', 1)[1].split()[1]) == pid:
                    children.append(int(entry))
    return children


def test_launcher_command_runs_for_a_duration_and_stops_cleanly(ros_domain: int) -> None:
    result = _launch('--no-control', '--duration', '10', domain=ros_domain)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f'ROS_DOMAIN_ID={ros_domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in result.stdout
    assert '[sim   ]' in result.stdout
    assert 'stopped: sim code 0' in result.stdout
    assert 'real time (x1 the wall clock)' in result.stdout


def test_a_free_running_sim_says_so_at_start(ros_domain: int) -> None:
    result = _launch('--no-control', '--duration', '10', 'sim:real_time:=false',
                     domain=ros_domain)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'free run (as fast as the CPU allows, not paced to the wall clock' in result.stdout


def test_scenarios_and_experiments_are_listed_and_checked_before_anything_starts(
        ros_domain: int) -> None:
    from myrmex_bringup.experiments.spec import EXPERIMENTS
    from myrmex_sim.scenarios import SCENARIOS

    listed = _launch('--list-scenarios', domain=ros_domain)
    assert listed.returncode == 0
    assert all(f'  {name} ' in listed.stdout for name in [*SCENARIOS, *EXPERIMENTS])
    helped = _launch('--help', domain=ros_domain)
    assert all(f'  {name} ' in helped.stdout for name in [*SCENARIOS, *EXPERIMENTS])
    refused = _launch('--scenario', 'terrain_a', domain=ros_domain)
    assert refused.returncode == 2
    assert "'terrain_a' is an experiment (run it with 'experiments terrain_a')" in refused.stderr
    assert 'started' not in refused.stdout


def test_the_graph_stops_and_names_the_node_when_a_node_rejects_its_parameters(
        ros_domain: int) -> None:
    # build_graph refuses such an override before anything starts; a node handed one anyway
    # (a NodeLaunch made by hand) still refuses it, and its death stops the graph.
    nodes = [replace(n, parameters={**n.parameters, 'physics_rate': -5.0})
             if n.name == 'sim' else n for n in build_graph('sim')]
    log = io.StringIO()
    with Launcher(nodes, domain_id=ros_domain, output=log) as launcher, \
            pytest.raises(NodeDiedError, match=r"node 'sim' exited with code 1"):
        launcher.wait(60.0)
    assert 'physics_rate' in log.getvalue()


def test_launcher_command_stops_the_graph_and_fails_when_a_node_dies(ros_domain: int) -> None:
    command = [str(find_executable('myrmex_bringup', 'myrmex_launch')), '--hardware',
               'emulated', '--no-control']
    launcher = subprocess.Popen(command, env=node_env(ros_domain), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        assert launcher.stdout is not None
        for line in launcher.stdout:
            match = re.search(r'started imu_driver \(pid (\d+)\)', line)
            if match:
                os.kill(int(match[1]), signal.SIGKILL)
                break
        output, _ = launcher.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(launcher.pid, signal.SIGKILL)
        launcher.wait()
    assert launcher.returncode == 1, output
    assert "node 'imu_driver' exited with signal SIGKILL; stopping the graph" in output
    stopped = output.rsplit('stopped: ', 1)[1]
    assert 'imu_emulator code 0' in stopped and 'imu_driver signal SIGKILL' in stopped


def test_launcher_refuses_an_override_value_its_node_would_refuse_before_anything_starts(
        ros_domain: int) -> None:
    for args in (('--list',), ('--duration', '30')):
        result = _launch(*args, '--scenario', 'step', 'sim:step_height:=5.0',
                         domain=ros_domain)
        assert result.returncode == 2
        lines = [x for x in result.stderr.splitlines() if not x.startswith('pybullet build')]
        assert lines == ['myrmex_launch: sim:step_height:=5.0 refused: step_height takes a '
                         'float in [0.001, 0.2], not 5.0']
        assert result.stdout == ''


def test_launcher_refuses_overrides_for_nodes_outside_the_graph(ros_domain: int) -> None:
    result = _launch('--hardware', 'real', 'sim:seed:=1', domain=ros_domain)
    assert result.returncode == 2
    assert "parameter overrides for nodes not in the 'real' graph: sim" in result.stderr


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie waiting for its new parent counts as gone)."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


# The nodes get SIGTERM from the kernel when the launcher dies and stop as on Ctrl-C: rclpy
# shuts down in well under a second; 15 s leaves room for a loaded machine.
ORPHAN_LIMIT = 15.0


def test_no_node_outlives_a_sigkilled_launcher(ros_domain: int) -> None:
    command = [str(find_executable('myrmex_bringup', 'myrmex_launch')), '--hardware',
               'emulated', '--no-control']
    launcher = subprocess.Popen(command, env=node_env(ros_domain), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
    pids: dict[str, int] = {}
    try:
        assert launcher.stdout is not None
        for line in launcher.stdout:
            match = re.search(r'started (\w+) \(pid (\d+)\)', line)
            if match:
                pids[match[1]] = int(match[2])
            if len(pids) == 4:
                break
        assert set(pids) == {'servo_emulator', 'imu_emulator', 'servo_bridge', 'imu_driver'}
        time.sleep(1.0)
        assert all(_alive(pid) for pid in pids.values())
        launcher.kill()
        launcher.wait()
        deadline = time.monotonic() + ORPHAN_LIMIT
        while any(_alive(pid) for pid in pids.values()) and time.monotonic() < deadline:
            time.sleep(0.1)
        survivors = {name: pid for name, pid in pids.items() if _alive(pid)}
        assert not survivors, f'outlived the launcher by {ORPHAN_LIMIT} s: {survivors}'
    finally:
        for pid in [launcher.pid, *pids.values()]:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        launcher.wait()


def test_two_emulated_graphs_of_one_user_on_two_domains_use_two_links(
        ros_domain: int) -> None:
    with reserve_domain() as other:
        emulators = [[n for n in build_graph('emulated', 'r1', domain_id=d) if not n.ros]
                     for d in (ros_domain, other)]
        with Launcher(emulators[0], 'r1', ros_domain, output=io.StringIO()), \
                Launcher(emulators[1], 'r1', other, output=io.StringIO()):
            links = [[Path(n.ready_path or '') for n in graph] for graph in emulators]
            targets = [os.readlink(link) for graph in links for link in graph]
            assert all(link.exists() for graph in links for link in graph)
            assert len(set(targets)) == 4, targets  # four ptys, none shared


def test_a_crash_or_a_sigkill_while_stopping_is_an_unclean_stop() -> None:
    from myrmex_bringup.launch_command import unclean_stops

    codes = {'sim': 0, 'gait_planner': -signal.SIGTERM, 'bag_recorder': -signal.SIGSEGV,
             'posture_controller': -signal.SIGKILL, 'imu_fusion': 1}
    assert unclean_stops(codes) == ['bag_recorder', 'posture_controller', 'imu_fusion']
    assert unclean_stops({'sim': 0}) == []
