"""The recorder and player as processes over real DDS: SIGKILL safety, replay timing, options."""

from __future__ import annotations

from collections.abc import Iterator
import os
from pathlib import Path
import random
import signal
import statistics
import subprocess
from typing import Any

from bagdata import serialized
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
import yaml

from myrmex_bag.qos import reliable_profile
from myrmex_bag.writer import BagWriter, StorageOptions
from myrmex_bringup.launcher import find_executable

pytestmark = pytest.mark.integration


@pytest.fixture
def bag_cli(ros_domain: int) -> Iterator[Any]:
    """Start ``myrmex_bag`` (the installed executable) in the test's domain; killed at teardown."""
    procs: list[subprocess.Popen[bytes]] = []
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    exe = str(find_executable('myrmex_bag', 'myrmex_bag', env))

    def start(*args: str) -> subprocess.Popen[bytes]:
        proc = subprocess.Popen([exe, *args], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT)
        procs.append(proc)
        return proc

    start.env = env  # type: ignore[attr-defined]
    start.exe = exe  # type: ignore[attr-defined]
    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)


def output(proc: subprocess.Popen[bytes]) -> str:
    assert proc.stdout is not None
    return proc.stdout.read().decode(errors='replace') if proc.poll() is not None else ''


def stream_positions(path: Path) -> list[float]:
    """position[0] of every JointState the mcap streaming reader decodes before the file ends."""
    decoder = None
    values: list[float] = []
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream).records:
                kind = type(record).__name__
                if kind == 'Schema':
                    schemas[record.id] = record
                elif kind == 'Channel':
                    channels[record.id] = record
                elif kind == 'Message':
                    channel = channels[record.channel_id]
                    if channel.topic != '/joint_states':
                        continue
                    decoder = decoder or DecoderFactory().decoder_for(
                        'cdr', schemas[channel.schema_id])
                    values.append(decoder(record.data).position[0])
        except (McapError, EOFError):
            pass  # the record the kill cut short
    return values


def test_sigkill_leaves_a_readable_bag_and_repair_completes_it(
        rclpy_context: Any, bag_cli: Any, tmp_path: Path) -> None:
    bag = tmp_path / 'killed'
    node = rclpy_context.node('sigkill_talker')
    pub = node.create_publisher(JointState, '/joint_states', 10)
    recorder = bag_cli('record', '/joint_states', '-o', str(bag), '--flush-period', '0.2',
                       '--chunk-size', '4096')
    assert rclpy_context.spin_until(lambda: pub.get_subscription_count() > 0, 30.0), \
        output(recorder)

    def send(first: int, count: int) -> None:
        for i in range(first, first + count):
            pub.publish(JointState(name=['leg1_thigh'], position=[float(i)]))
            rclpy_context.spin_for(0.004)

    send(0, 300)
    rclpy_context.spin_for(0.8)  # several flush periods: all of these are on disk
    send(300, 100)
    recorder.send_signal(signal.SIGKILL)
    recorder.wait(timeout=10)
    assert recorder.returncode == -signal.SIGKILL

    files = sorted(bag.glob('*.mcap'))
    assert [f.name for f in files] == ['killed_0.mcap']
    values = stream_positions(files[0])
    assert len(values) >= 300, 'messages flushed before the kill were lost'
    assert values == [float(i) for i in range(len(values))], 'not the sent prefix'

    info = subprocess.run([bag_cli.exe, 'info', str(bag)], env=bag_cli.env, capture_output=True,
                          text=True, timeout=60, check=False)
    assert info.returncode == 0, info.stderr
    assert f'Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: {len(values)} |' \
        in info.stdout  # counted from the unfinished file's chunks

    repair = subprocess.run([bag_cli.exe, 'repair', str(bag)], env=bag_cli.env,
                            capture_output=True, text=True, timeout=60, check=False)
    assert repair.returncode == 0, repair.stdout + repair.stderr
    assert 'killed_0.mcap: rewritten with' in repair.stdout
    with open(files[0], 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        repaired = [d.position[0] for _, _, _, d in reader.iter_decoded_messages(
            topics=['/joint_states'])]
    assert repaired == values
    doc = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in doc['topics_with_message_count']}
    assert counts == {'/joint_states': len(values)}


def test_recorder_closes_the_bag_on_sigint_with_offered_qos_and_hash(
        rclpy_context: Any, bag_cli: Any, tmp_path: Path) -> None:
    from rclpy.qos import DurabilityPolicy

    bag = tmp_path / 'clean'
    node = rclpy_context.node('clean_talker')
    latched = node.create_publisher(String, '/robot_description', QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data='<robot name="myrmex"/>'))
    pub = node.create_publisher(JointState, '/joint_states', 10)
    recorder = bag_cli('record', '--all', '-o', str(bag),
                       '--exclude', '^/(rosout|parameter_events)$')
    assert rclpy_context.spin_until(lambda: pub.get_subscription_count() > 0
                                    and latched.get_subscription_count() > 0, 30.0)
    for i in range(50):
        pub.publish(JointState(name=['leg1_thigh'], position=[float(i)]))
        rclpy_context.spin_for(0.005)
    rclpy_context.spin_for(0.3)
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(timeout=20) == 0, output(recorder)
    (mcap_file,) = bag.glob('*.mcap')
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        got: dict[str, list[Any]] = {}
        for _, channel, _, decoded in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(decoded)
        summary = reader.get_summary()
    assert [d.position[0] for d in got['/joint_states']] == [float(i) for i in range(50)]
    assert [d.data for d in got['/robot_description']] == ['<robot name="myrmex"/>']
    assert set(got) == {'/joint_states', '/robot_description'}
    channels = {c.topic: c for c in summary.channels.values()}
    offered = yaml.safe_load(channels['/robot_description'].metadata['offered_qos_profiles'])
    assert offered[0]['durability'] == 'transient_local'
    assert offered[0]['reliability'] == 'reliable'
    # the hash the publisher announced in the graph is the installed RIHS01
    assert channels['/joint_states'].metadata['topic_type_hash'] == (
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e')


def write_timing_bag(path: Path, count: int = 150) -> list[int]:
    rng = random.Random(7)
    t = 1_750_000_000_000_000_000
    times = []
    with BagWriter(path, StorageOptions(chunk_size=8192)) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [reliable_profile()])
        writer.add_topic('/robot_description', 'std_msgs/msg/String', [reliable_profile()])
        for i in range(count):
            t += rng.randint(3_000_000, 15_000_000)
            writer.write('/joint_states', serialized('/joint_states', i), t)
            times.append(t)
            if i % 10 == 0:
                writer.write('/robot_description', serialized('/robot_description', i), t + 1)
    return times


def test_replay_plays_every_message_in_order_and_paced(rclpy_context: Any, bag_cli: Any,
                                                        tmp_path: Path) -> None:
    # What does not depend on the machine's load: every message, in order, published with
    # increasing stamps, and paced (the player publishes no message before its time, so the
    # replay spans the recording; load can only stretch it). How closely the intervals are
    # kept is a number for bench/bench_bag.py ('replay interval error').
    bag = tmp_path / 'timing'
    recorded = write_timing_bag(bag)
    node = rclpy_context.node('timing_listener')
    received: list[tuple[int, int]] = []
    node.create_subscription(
        JointState, '/joint_states',
        lambda msg, info: received.append((round(msg.position[0] * 100),
                                           info['source_timestamp'])),
        QoSProfile(depth=200))
    # --wait-for-subscribers sees the match on the player's side; the listener's side can
    # match a few hundred ms later under load, and a volatile reader misses what came before.
    player = bag_cli('play', str(bag), '--topics', '/joint_states',
                     '--wait-for-subscribers', '30', '--delay', '1.0')
    assert rclpy_context.spin_until(lambda: player.poll() is not None, 60.0)
    rclpy_context.spin_for(0.2)
    assert player.returncode == 0, output(player)
    assert [i for i, _ in received] == list(range(len(recorded)))
    published = [t for _, t in received]
    assert all(a < b for a, b in zip(published, published[1:], strict=False))
    # Generous: the first message may be late by up to half the recording's span.
    assert published[-1] - published[0] >= 0.5 * (recorded[-1] - recorded[0])


def test_play_selection_remap_offset_rate_and_clock(rclpy_context: Any, bag_cli: Any,
                                                    tmp_path: Path) -> None:
    bag = tmp_path / 'options'
    recorded = write_timing_bag(bag)
    node = rclpy_context.node('options_listener')
    got: dict[str, list[Any]] = {'renamed': [], 'original': [], 'clock': [], 'desc': []}
    node.create_subscription(JointState, '/robot1/joint_states', got['renamed'].append,
                             QoSProfile(depth=200))
    node.create_subscription(JointState, '/joint_states', got['original'].append,
                             QoSProfile(depth=200))
    node.create_subscription(String, '/robot_description', got['desc'].append,
                             QoSProfile(depth=200))
    node.create_subscription(Clock, '/clock', got['clock'].append, QoSProfile(depth=500))
    offset_s = 0.5
    start = recorded[0] + int(offset_s * 1e9)
    expected = [i for i, t in enumerate(recorded) if t >= start]
    player = bag_cli('play', str(bag), '--topics', '/joint_states',
                     '--remap', '/joint_states:=joint_states', '--start-offset', str(offset_s),
                     '--rate', '2', '--clock', '200', '--wait-for-subscribers', '30',
                     '--ros-args', '-r', '__ns:=/robot1')
    assert rclpy_context.spin_until(lambda: player.poll() is not None, 60.0)
    rclpy_context.spin_for(0.2)
    assert player.returncode == 0, output(player)
    assert got['original'] == [] and got['desc'] == []
    assert [round(m.position[0] * 100) for m in got['renamed']] == expected
    clock_ns = [m.clock.sec * 10**9 + m.clock.nanosec for m in got['clock']]
    assert len(clock_ns) > 50
    assert clock_ns == sorted(clock_ns)
    assert start <= clock_ns[0] < start + 20_000_000
    assert clock_ns[-1] <= recorded[-1]
    # at rate 2 the 200 Hz clock advances 10 ms of bag time per tick
    steps = [b - a for a, b in zip(clock_ns, clock_ns[1:], strict=False)]
    assert statistics.median(steps) == pytest.approx(10_000_000, abs=10)


def test_play_refuses_an_unknown_topic(bag_cli: Any, tmp_path: Path) -> None:
    bag = tmp_path / 'bad'
    write_timing_bag(bag, count=5)
    proc = bag_cli('play', str(bag), '--topics', '/nope')
    assert proc.wait(timeout=30) == 1
    assert 'no topic /nope' in output(proc)


def test_cli_info_export(bag_cli: Any, tmp_path: Path) -> None:
    bag = tmp_path / 'inspect'
    write_timing_bag(bag, count=20)
    info = subprocess.run([bag_cli.exe, 'info', str(bag)], env=bag_cli.env, capture_output=True,
                          text=True, timeout=60, check=True)
    assert 'Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: 20 |' in info.stdout
    export = subprocess.run([bag_cli.exe, 'export', str(bag), '--csv', str(tmp_path / 'csv'),
                             '--topics', '/joint_states'], env=bag_cli.env,
                            capture_output=True, text=True, timeout=60, check=False)
    assert export.returncode == 0, export.stderr
    lines = (tmp_path / 'csv' / 'joint_states.csv').read_text().splitlines()
    assert len(lines) == 21
    header = lines[0].split(',')
    assert header[:3] == ['log_time_s', 'stamp_s', 'header.stamp.sec']
    assert 'position[17]' in header and 'name[0]' in header


def test_play_loops_until_stopped(rclpy_context: Any, bag_cli: Any, tmp_path: Path) -> None:
    bag = tmp_path / 'loop'
    recorded = write_timing_bag(bag, count=20)
    node = rclpy_context.node('loop_listener')
    got: list[Any] = []
    node.create_subscription(JointState, '/joint_states', got.append, QoSProfile(depth=500))
    player = bag_cli('play', str(bag), '--topics', '/joint_states', '--loop', '--rate', '4',
                     '--wait-for-subscribers', '30')
    assert rclpy_context.spin_until(lambda: len(got) >= 3 * len(recorded), 60.0), len(got)
    assert player.poll() is None  # still playing
    player.send_signal(signal.SIGINT)
    assert player.wait(timeout=20) == 0
    first = [round(m.position[0] * 100) for m in got[:3 * len(recorded)]]
    assert first == list(range(len(recorded))) * 3
