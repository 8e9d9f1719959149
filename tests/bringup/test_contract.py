"""The running simulated graph matches the topic table of ``docs/interfaces.md``."""

from __future__ import annotations

from pathlib import Path
import re

import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from myrmex_bringup.graph import build_graph

pytestmark = pytest.mark.integration
CONTRACT = Path(__file__).resolve().parents[2] / 'docs' / 'interfaces.md'
ROW = re.compile(r'^\| `([^`]+)` \| ([a-z_]+/[A-Za-z0-9]+) \| ([^|]+) \|', re.M)


def contract_topics() -> dict[str, tuple[str, set[str]]]:
    """Topic -> (type as pkg/msg/Name, publishing node names) from the contract's table."""
    topics = {}
    for name, kind, publishers in ROW.findall(CONTRACT.read_text()):
        package, message = kind.split('/')
        nodes = {p.strip().strip('`') for p in re.split(r'[,(]', publishers)}
        topics[name] = (f'{package}/msg/{message}', nodes)
    return topics


def test_contract_table_parses() -> None:
    topics = contract_topics()
    assert topics['joint_commands'] == ('sensor_msgs/msg/JointState', {'posture_controller'})
    assert topics['posture/stability_margin'] == ('std_msgs/msg/Float64', {'posture_controller'})
    assert len(topics) >= 17


def test_simulated_graph_publishes_the_contract_topics_with_the_contract_qos(
        launch_nodes, rclpy_context) -> None:
    nodes = build_graph('sim')
    running = {n.name for n in nodes}
    expected = {name: kind for name, (kind, pubs) in contract_topics().items()
                if pubs & running}
    full = {(n if n.startswith('/') else '/' + n): k for n, k in expected.items()}
    launch_nodes(nodes, wait_topics=sorted(full), timeout=90.0)
    probe = rclpy_context.node('contract_probe')
    types = dict(probe.get_topic_names_and_types())
    for topic, kind in sorted(full.items()):
        assert kind in types[topic], f'{topic}: {types[topic]} instead of {kind}'
        infos = [i for i in probe.get_publishers_info_by_topic(topic)
                 if i.node_name in running]
        assert infos, f'{topic}: no publisher among {sorted(running)}'
        for info in infos:
            assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE, (
                f'{topic} from {info.node_name}: {info.qos_profile.reliability}')
            durability = (DurabilityPolicy.TRANSIENT_LOCAL if topic == '/robot_description'
                          else DurabilityPolicy.VOLATILE)
            assert info.qos_profile.durability == durability, (
                f'{topic} from {info.node_name}: {info.qos_profile.durability}')
