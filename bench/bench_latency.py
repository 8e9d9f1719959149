"""Latency of the control path against a plain two-hop rclpy relay, both measured in one run.

Path under test (each its own process, started by the project's Launcher)::

    probe --imu/data_raw--> imu_fusion --imu/data--> posture_controller --joint_commands--> probe

with ``posture_controller`` at a 200 Hz control rate (``period: 0.005``, ``tick_source: imu``:
one tick per IMU sample). The floor is the same topology with plain relays (two processes
that republish what they receive: Imu -> Imu -> JointState) fed at the same time by the same
probe. Latency = arrival of the output at the probe minus the header stamp of the
``imu/data_raw`` sample that caused it (the stamp is the probe's clock at publication); a
``joint_commands`` message is tied to its IMU sample through ``posture/tick_inputs``.
Missed ticks are IMU samples for which no ``joint_commands`` arrived.

    scripts/rosenv python bench/bench_latency.py [--seconds 60] [--rate 200] [--domain-id 57]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import subprocess
import sys
import time

from figures import figure
import numpy as np

HERE = Path(__file__).resolve()


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def relay_main(src: str, dst: str, out_type: str) -> int:
    """A plain relay process: republish each message of ``src`` on ``dst``, keeping the stamp."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState

    rclpy.init()
    node = rclpy.create_node(f'relay_{dst.replace("/", "_")}')
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if out_type == 'imu':
        pub = node.create_publisher(Imu, dst, reliable)

        def cb(msg: Imu) -> None:
            pub.publish(msg)
    else:
        pub = node.create_publisher(JointState, dst, reliable)
        names = [f'leg{i}_{j}' for i in range(1, 7) for j in ('thigh', 'femur', 'tibia')]

        def cb(msg: Imu) -> None:
            out = JointState()
            out.header.stamp = msg.header.stamp
            out.name = names
            out.position = [0.0] * 18
            out.velocity = [0.0] * 18
            pub.publish(out)
    node.create_subscription(Imu, src, cb, qos_profile_sensor_data)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def bench(seconds: float, rate: float, domain_id: int) -> int:
    from diagnostic_msgs.msg import DiagnosticStatus
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState, MagneticField

    from myrmex_bringup.env import node_env
    from myrmex_bringup.graph import build_graph
    from myrmex_bringup.launcher import Launcher
    from myrmex_kinematics import JOINT_NAMES, load_model

    period = 1.0 / rate
    nodes = [n for n in build_graph('none', overrides={
        'posture_controller': {'period': period, 'tick_source': 'imu'}})
        if n.name in ('imu_fusion', 'posture_controller')]
    log_path = Path('output') / 'bench_latency.log'
    log_path.parent.mkdir(exist_ok=True)
    env = node_env(domain_id)
    relays = []
    with log_path.open('w') as log:
        launcher = Launcher(nodes, '', domain_id, output=log)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain_id)
        executor = SingleThreadedExecutor(context=context)
        try:
            launcher.start()
            for src, dst, kind in (('relay/in', 'relay/mid', 'imu'),
                                   ('relay/mid', 'relay/out', 'joint')):
                relays.append(subprocess.Popen(
                    [sys.executable, str(HERE), '--relay', src, dst, kind], env=env,
                    stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
            node = rclpy.create_node('latency_probe', context=context)
            executor.add_node(node)
            reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            pub_raw = node.create_publisher(Imu, 'imu/data_raw', reliable)
            pub_mag = node.create_publisher(MagneticField, 'imu/mag', reliable)
            pub_js = node.create_publisher(JointState, 'joint_states', reliable)
            pub_relay = node.create_publisher(Imu, 'relay/in', reliable)
            q_stand = [float(x) for x in load_model().q_stand.reshape(18)]
            sent: list[int] = []
            arrivals_cmd: dict[int, int] = {}
            tick_imu: dict[int, int] = {}
            arrivals_relay: dict[int, int] = {}
            state = {'measuring': False}
            clock = node.get_clock()

            def on_cmd(msg: JointState) -> None:
                arrivals_cmd[_ns(msg.header.stamp)] = clock.now().nanoseconds

            def on_tick(msg: DiagnosticStatus) -> None:
                for kv in msg.values:
                    if kv.key == 'imu' and kv.value != 'none':
                        tick_imu[int(msg.message)] = int(kv.value)

            def on_relay(msg: JointState) -> None:
                arrivals_relay[_ns(msg.header.stamp)] = clock.now().nanoseconds

            # The probe keeps everything delivered to it (5 s at 200 Hz), so that a missed tick
            # is one the graph lost, not one the probe dropped while it was descheduled.
            collect = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            node.create_subscription(JointState, 'joint_commands', on_cmd, collect)
            node.create_subscription(DiagnosticStatus, 'posture/tick_inputs', on_tick, collect)
            node.create_subscription(JointState, 'relay/out', on_relay, collect)

            def on_timer() -> None:
                now = clock.now()
                stamp = now.to_msg()
                imu = Imu()
                imu.header.stamp = stamp
                imu.header.frame_id = 'imu_link'
                imu.orientation_covariance[0] = -1.0
                imu.linear_acceleration.z = 9.81
                mag = MagneticField()
                mag.header.stamp = stamp
                mag.magnetic_field.x = 2.0e-5
                mag.magnetic_field.z = -4.0e-5
                js = JointState()
                js.header.stamp = stamp
                js.name = list(JOINT_NAMES)
                js.position = q_stand
                pub_js.publish(js)
                pub_mag.publish(mag)
                pub_raw.publish(imu)
                pub_relay.publish(imu)
                if state['measuring']:
                    sent.append(now.nanoseconds)

            node.create_timer(period, on_timer)
            # Warm up until both paths deliver, then measure.
            sys.stdout.write('bench_latency: graph started; waiting for joint_commands and '
                             'the relay to deliver\n')
            sys.stdout.flush()
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and (len(arrivals_cmd) < 50
                                                   or len(arrivals_relay) < 50):
                executor.spin_once(timeout_sec=0.01)
            if len(arrivals_cmd) < 50 or len(arrivals_relay) < 50:
                sys.stderr.write(f'bench_latency: no traffic (commands {len(arrivals_cmd)}, '
                                 f'relay {len(arrivals_relay)}); see {log_path}\n')
                return 1
            arrivals_cmd.clear()
            arrivals_relay.clear()
            state['measuring'] = True
            start = time.monotonic()
            end = start + seconds
            shown = 0
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
                launcher.check()
                elapsed = int(time.monotonic() - start)
                if elapsed >= shown + 10:
                    shown = elapsed - elapsed % 10
                    sys.stdout.write(f'bench_latency: measuring, {shown}/{seconds:.0f} s, '
                                     f'{len(sent)} samples sent\n')
                    sys.stdout.flush()
            state['measuring'] = False
            t_drain = time.monotonic() + 0.5
            while time.monotonic() < t_drain:
                executor.spin_once(timeout_sec=0.01)
        finally:
            for p in relays:
                p.terminate()
            for p in relays:
                try:
                    p.wait(5.0)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            launcher.stop()
            executor.shutdown()
            rclpy.try_shutdown(context=context)

    sent_set = set(sent)
    lat_cmd = []
    for tick_ns, arrival in arrivals_cmd.items():
        imu_ns = tick_imu.get(tick_ns)
        if imu_ns in sent_set:
            lat_cmd.append(arrival - imu_ns)
    lat_relay = [arr - s for s, arr in arrivals_relay.items() if s in sent_set]
    caused = {tick_imu.get(t) for t in arrivals_cmd} & sent_set
    missed = len(sent_set - caused)
    relay_missed = len(sent_set - set(arrivals_relay))
    a = np.asarray(lat_cmd) / 1e6
    b = np.asarray(lat_relay) / 1e6
    out = sys.stdout
    out.write(f'bench_latency: {len(sent)} IMU samples at {rate:.0f} Hz over {seconds:.0f} s '
              f'(domain {domain_id})\n')
    out.write(f'  control path imu/data_raw -> imu_fusion -> posture_controller -> '
              f'joint_commands: median {np.median(a):.3f} ms, p99 {np.percentile(a, 99):.3f} ms, '
              f'missed ticks {missed}\n')
    out.write(f'  two-hop rclpy relay floor: median {np.median(b):.3f} ms, '
              f'p99 {np.percentile(b, 99):.3f} ms, lost {relay_missed}\n')
    out.write(f'  ratio: median {np.median(a) / np.median(b):.2f}x, '
              f'p99 {np.percentile(a, 99) / np.percentile(b, 99):.2f}x (target <= 1.5x)\n')
    name = 'bench_latency'
    figure(name, 'control path median', float(np.median(a)), 'ms')
    figure(name, 'control path / relay floor, median', float(np.median(a) / np.median(b)), 'x',
           at_most=1.5, source='this benchmark (issue 12)')
    figure(name, 'control path / relay floor, p99',
           float(np.percentile(a, 99) / np.percentile(b, 99)), 'x', at_most=1.5,
           source='this benchmark (issue 12)')
    figure(name, 'missed ticks', missed, 'ticks', at_most=0, source='one command per sample')
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--rate', type=float, default=200.0)
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: one reserved as the tests do)')
    parser.add_argument('--relay', nargs=3, metavar=('SRC', 'DST', 'TYPE'), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.relay:
        return relay_main(*args.relay)
    if args.domain_id is not None:
        return bench(args.seconds, args.rate, args.domain_id)
    from myrmex_bringup.env import reserve_domain

    with reserve_domain() as domain:
        return bench(args.seconds, args.rate, domain)


if __name__ == '__main__':
    sys.exit(main())
