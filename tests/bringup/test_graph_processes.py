"""The launcher starts the real graph: every node in the ROS graph, DDS on loopback only."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time

import pytest

from myrmex_bringup.env import find_executable, node_env
from myrmex_bringup.graph import build_graph
from myrmex_bringup.launcher import NodeDiedError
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
    result = _launch('--no-control', '--duration', '4', domain=ros_domain)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f'ROS_DOMAIN_ID={ros_domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in result.stdout
    assert '[sim   ]' in result.stdout
    assert 'stopped: sim code 0' in result.stdout


def test_launcher_stops_the_graph_and_fails_when_a_node_rejects_its_parameters(
        ros_domain: int) -> None:
    result = _launch('--duration', '30', 'sim:physics_rate:=-5.0', domain=ros_domain)
    assert result.returncode == 1, result.stdout + result.stderr
    assert 'physics_rate' in result.stdout
    assert "node 'sim' exited with code" in result.stdout


def test_launcher_refuses_overrides_for_nodes_outside_the_graph(ros_domain: int) -> None:
    result = _launch('--hardware', 'real', 'sim:seed:=1', domain=ros_domain)
    assert result.returncode == 2
    assert "parameter overrides for nodes not in the 'real' graph: sim" in result.stderr
