"""Real-time factor of the simulator: the pybullet core alone, and the ``sim`` node process.

The node runs as its own process (the installed ``sim`` executable), headless, free-running,
with every sensor topic published at its default rate and subscribed to over DDS on
localhost by this process. A second run adds lockstep with an echo controller that answers
every 75 ms tick. Prints the numbers; asserts nothing.

    scripts/rosenv python bench/bench_sim.py [seconds]
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

REPO = Path(__file__).resolve().parents[1]
OUT = sys.stdout
DOMAINS = range(10, 20)


@contextlib.contextmanager
def _domain() -> Any:
    lock_dir = Path(tempfile.gettempdir()) / f'myrmex-domains-{os.getuid()}'
    lock_dir.mkdir(exist_ok=True)
    for domain in DOMAINS:
        handle = (lock_dir / f'{domain}.lock').open('w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            handle.close()
        return
    raise RuntimeError('no free ROS domain in 10..19')


def bench_core(seconds: float) -> None:
    from myrmex_sim.robot import load_robot_info
    from myrmex_sim.sim import SimConfig, Simulator

    with Simulator(SimConfig(), load_robot_info()) as sim:
        sim.advance(100)
        t0 = time.perf_counter()
        s0 = sim.steps
        while time.perf_counter() - t0 < seconds:
            sim.step()
            if sim.due('joint_state_rate'):
                sim.joint_state()
                sim.imu()
                sim.ground_truth()
                sim.contacts()
        wall = time.perf_counter() - t0
        steps = sim.steps - s0
    OUT.write(f'core (no ROS), flat, 400 Hz physics, all samples at 100 Hz: '
              f'{steps / wall:.0f} steps/s, real-time factor {steps * sim.dt / wall:.1f}x\n')


def bench_node(seconds: float, lockstep: bool) -> None:
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState, MagneticField

    from myrmex_sim.robot import load_robot_info

    exe = REPO / 'ros2_ws' / 'install' / 'myrmex_sim' / 'lib' / 'myrmex_sim' / 'sim'
    with _domain() as domain:
        env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
        args = [str(exe), '--ros-args', '-p', f'lockstep:={str(lockstep).lower()}',
                '-p', 'lockstep_period:=0.075', '-p', 'lockstep_timeout:=5.0']
        proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = Node('bench_sim', context=context)
        counts = {'joint_states': 0, 'imu/data_raw': 0, 'imu/mag': 0}
        clock = {'ns': -1}
        q_stand = [float(v) for v in load_robot_info().q_stand]
        pub = node.create_publisher(JointState, 'joint_commands', QoSProfile(depth=10))

        def count(topic: str) -> Any:
            def cb(_msg: Any) -> None:
                counts[topic] += 1
            return cb

        answered = {'ns': -1}

        def on_clock(msg: Clock) -> None:
            ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            clock['ns'] = ns
            if lockstep and ns % 75_000_000 == 0 and ns > answered['ns']:
                cmd = JointState()
                cmd.header.stamp = msg.clock
                cmd.name = [f'leg{i}_{j}' for i in range(1, 7)
                            for j in ('thigh', 'femur', 'tibia')]
                cmd.position = q_stand
                pub.publish(cmd)
                answered['ns'] = ns

        node.create_subscription(JointState, 'joint_states', count('joint_states'),
                                 qos_profile_sensor_data)
        node.create_subscription(Imu, 'imu/data_raw', count('imu/data_raw'),
                                 qos_profile_sensor_data)
        node.create_subscription(MagneticField, 'imu/mag', count('imu/mag'),
                                 qos_profile_sensor_data)
        node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=10))
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            deadline = time.monotonic() + 60.0
            while clock['ns'] < 1_000_000_000 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)       # start-up and 1 s of warm-up
            if clock['ns'] < 0:
                OUT.write('sim node did not start\n')
                return
            c0, t0 = clock['ns'], time.monotonic()
            n0 = dict(counts)
            while time.monotonic() - t0 < seconds:
                executor.spin_once(timeout_sec=0.05)
            wall = time.monotonic() - t0
            sim_s = (clock['ns'] - c0) / 1e9
            rates = ', '.join(f'{k} {(counts[k] - n0[k]) / sim_s:.0f} Hz' for k in counts)
            mode = 'lockstep 75 ms with an echo controller' if lockstep else 'free run'
            OUT.write(f'sim node process, {mode}: real-time factor {sim_s / wall:.1f}x '
                      f'({sim_s:.1f} s simulated in {wall:.1f} s); received per simulated '
                      f'second: {rates}\n')
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            proc.send_signal(2)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def main() -> int:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    OUT.write(f'machine load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs\n')
    bench_core(min(seconds, 5.0))
    bench_node(seconds, lockstep=False)
    bench_node(seconds, lockstep=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
