"""Bag tools: write, read and repair throughput (files only), and replay timing over DDS.

Writes 20 000 JointState messages of 18 joints (the robot's joint_states) with each
compression, reads them back with our reader and with mcap's, repairs a cut copy, then
plays a 2 s bag with irregular 3-15 ms intervals through ``myrmex_bag play`` to a local
subscriber and prints the inter-message interval error at rate 1.

Run: ``scripts/rosenv python bench/bench_bag.py`` (DDS in a domain reserved as the tests do).
"""

from __future__ import annotations

import os
from pathlib import Path
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
for pkg in ('myrmex_kinematics', 'myrmex_control'):
    sys.path.insert(0, str(REPO / 'src' / pkg))

from figures import figure  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from myrmex_bag.qos import reliable_profile  # noqa: E402
from myrmex_bag.reader import BagReader  # noqa: E402
from myrmex_bag.repair import repair_bag  # noqa: E402
from myrmex_bag.writer import BagWriter, StorageOptions  # noqa: E402
from myrmex_bringup.env import node_env, reserve_domain  # noqa: E402

OUT = sys.stdout
N = 20_000
JOINTS = [f'leg{i}_{j}' for i in range(1, 7) for j in ('thigh', 'femur', 'tibia')]


def payloads() -> list[bytes]:
    out = []
    for i in range(N):
        msg = JointState(name=JOINTS, position=[0.001 * i + k for k in range(18)],
                         velocity=[0.1] * 18, effort=[0.0] * 18)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 5_000_000, 10**9)
        out.append(bytes(serialize_message(msg)))
    return out


def bench_files(root: Path) -> None:
    data = payloads()
    OUT.write(f'{N} JointState messages of {len(data[0])} bytes (18 joints)\n')
    for compression in ('none', 'lz4', 'zstd'):
        bag = root / f'bag_{compression}'
        start = time.perf_counter()
        with BagWriter(bag, StorageOptions(compression=compression)) as writer:
            writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [reliable_profile()])
            for i, payload in enumerate(data):
                writer.write('/joint_states', payload, 10**18 + i * 5_000_000)
        write_s = time.perf_counter() - start
        size = sum(p.stat().st_size for p in bag.glob('*.mcap'))
        start = time.perf_counter()
        count = sum(1 for _ in BagReader(bag).messages())
        read_s = time.perf_counter() - start
        start = time.perf_counter()
        with open(bag / f'{bag.name}_0.mcap', 'rb') as stream:
            mcap_count = sum(1 for _ in make_reader(stream).iter_messages())
        mcap_s = time.perf_counter() - start
        assert count == mcap_count == N
        OUT.write(f'  {compression:5s}: write {N / write_s:9.0f} msg/s, '
                  f'file {size / 1e6:6.2f} MB, '
                  f'read (ours) {N / read_s:9.0f} msg/s, read (mcap) {N / mcap_s:9.0f} msg/s\n')
    cut = root / 'cut'
    shutil.copytree(root / 'bag_zstd', cut)
    path = cut / 'bag_zstd_0.mcap'
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    start = time.perf_counter()
    report = repair_bag(cut)
    OUT.write(f'  repair of a file cut in half: {time.perf_counter() - start:.3f} s, '
              f'{report.recovered[path.name]} of {N} messages recovered\n')


def bench_replay(root: Path, domain: int) -> None:
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

    env = node_env(domain)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    rng = random.Random(1)
    bag = root / 'timing'
    recorded = []
    t = 10**18
    with BagWriter(bag) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [reliable_profile()])
        payload = bytes(serialize_message(JointState(name=JOINTS, position=[0.0] * 18)))
        while t < 10**18 + 2 * 10**9:
            t += rng.randint(3_000_000, 15_000_000)
            writer.write('/joint_states', payload, t)
            recorded.append(t)
    rclpy.init()
    node = Node('bench_bag_listener')
    received: list[int] = []
    node.create_subscription(JointState, '/joint_states',
                             lambda _m, info: received.append(info['received_timestamp']),
                             QoSProfile(depth=500))
    from myrmex_bringup.launcher import find_executable

    player = subprocess.Popen([str(find_executable('myrmex_bag', 'myrmex_bag', env)), 'play',
                               str(bag), '--wait-for-subscribers', '30'], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while player.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        if player.poll() is None:
            player.kill()
        player.wait()
        node.destroy_node()
        rclpy.try_shutdown()
    errors = sorted(abs((b - a) - (d - c)) / 1e6 for a, b, c, d in
                    zip(received, received[1:], recorded, recorded[1:], strict=False))
    p90 = errors[int(0.9 * len(errors))]
    figure('bench_bag', 'replay interval error, median', statistics.median(errors), 'ms',
           at_most=1.0, source='the player paces to 1 ms')
    OUT.write(f'replay at rate 1: {len(received)}/{len(recorded)} messages, interval error '
              f'median {statistics.median(errors):.3f} ms, p90 {p90:.3f} ms, '
              f'max {errors[-1]:.3f} ms\n')


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        bench_files(Path(tmp))
        with reserve_domain() as domain:
            bench_replay(Path(tmp), domain)
    return 0


if __name__ == '__main__':
    sys.exit(main())
