"""Real-time factor of the simulator: the pybullet core alone, and the ``sim`` node process.

The node runs as its own process (the installed ``sim`` executable), headless, free-running,
with every output topic published at its default rate and subscribed to over DDS on
localhost by this process. A second run adds lockstep with an echo controller that answers
every 75 ms tick. A last run puts the node in this process, with a subscriber process, to split
its CPU time into physics, sampling, publishing and the rest. Prints the numbers; asserts
nothing.

    scripts/rosenv python bench/bench_sim.py [seconds]
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import time
from typing import Any

from figures import figure

from myrmex_bringup.env import node_env, reserve_domain

REPO = Path(__file__).resolve().parents[1]
OUT = sys.stdout
def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid``, s (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_core(seconds: float) -> None:
    from myrmex_sim.robot import load_robot_info
    from myrmex_sim.sim import SimConfig, Simulator

    with Simulator(SimConfig(), load_robot_info()) as sim:
        sim.advance(100)
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        s0 = sim.steps
        while time.perf_counter() - t0 < seconds:
            sim.step()
            if sim.due('joint_state_rate'):
                sim.joint_state()
                sim.imu()
                sim.ground_truth()
                sim.contacts()
        wall = time.perf_counter() - t0
        cpu = time.process_time() - cpu0
        steps = sim.steps - s0
        # The floor: pybullet's step alone (servos holding, so exactly what sim.step runs).
        cpu1 = time.process_time()
        for _ in range(steps):
            sim.world.step()
        physics = (time.process_time() - cpu1) / steps
    figure('bench_sim', 'core, CPU per step', cpu / steps * 1e6, 'us', at_most=sim.dt * 1e6,
           source='one 400 Hz step per 2.5 ms')
    OUT.write(f'core (no ROS), flat, 400 Hz physics, all samples at 100 Hz: '
              f'{steps / wall:.0f} steps/s, real-time factor {steps * sim.dt / wall:.1f}x '
              f'(per CPU second used: {steps * sim.dt / cpu:.1f}x); CPU per step '
              f'{cpu / steps * 1e6:.0f} us, of which pybullet stepSimulation '
              f'{physics * 1e6:.0f} us: at most {sim.dt / physics:.1f}x if nothing else cost\n')


def bench_fidelity() -> None:
    import math

    import numpy as np

    from myrmex_sim.imu import GRAVITY
    from myrmex_sim.robot import JOINT_NAMES, load_robot_info
    from myrmex_sim.sim import SimConfig, Simulator
    from myrmex_sim.world import quat_to_matrix

    robot = load_robot_info()
    with Simulator(SimConfig(seed=4), robot) as sim:
        sim.advance(400)
        z, ea, eg = [], [], []
        sim.imu()
        for _ in range(300):
            sim.advance(4)
            gt = sim.ground_truth()
            r = sim.imu()
            z.append(gt.position[2])
            R = quat_to_matrix(gt.orientation)
            ea.append(r.accel - R.T @ np.array([0.0, 0.0, GRAVITY]))
            eg.append(r.gyro - gt.angular)
        heights = np.array(z)
        q_err = np.abs(sim.joint_state().position - robot.q_stand).max()
        OUT.write(f'standing on flat ground (no commands): body height {heights.mean() * 1e3:.2f}'
                  f' mm (start {sim.stand_height * 1e3:.2f} mm), peak-to-peak over 3 s '
                  f'{np.ptp(heights) * 1e3:.3f} mm, max joint error {math.degrees(q_err):.2f} '
                  f'deg\n')
        noise = sim.imu_sensor.noise
        sa = np.sqrt(noise.accel_sigma() ** 2 + noise.accel_lsb ** 2 / 12)
        sg = math.sqrt(noise.gyro_sigma() ** 2 + noise.gyro_lsb ** 2 / 12)
        OUT.write('raw IMU minus ground truth over 3 s: accel std '
                  + ' '.join(f'{v * 1e3:.1f}' for v in np.std(ea, axis=0))
                  + ' mm/s^2 (model ' + ' '.join(f'{v * 1e3:.1f}' for v in sa)
                  + '), gyro std ' + ' '.join(f'{math.degrees(v):.3f}' for v in np.std(eg, axis=0))
                  + f' deg/s (model {math.degrees(sg):.3f})\n')
    with Simulator(SimConfig(noise=False), robot) as sim:
        sim.advance(200)
        lift = robot.q_stand.copy()
        lift[JOINT_NAMES.index('leg2_femur')] -= 0.6
        sim.command_array(lift)
        sim.advance(200)
        j = JOINT_NAMES.index('leg2_tibia')
        lift[j] += 0.4
        sim.command_array(lift)
        peak, reached = 0.0, None
        for k in range(200):
            sim.step()
            q, qd, _ = sim.robot.joint_states()
            peak = max(peak, abs(qd[j]))
            if reached is None and abs(q[j] - lift[j]) < 0.005:
                reached = (k + 1) * sim.dt
        OUT.write(f'0.4 rad tibia step in the air: peak speed {peak:.2f} rad/s (limit '
                  f'{sim.servos.spec.no_load_speed:.2f}), within 0.005 rad after '
                  f'{(reached or math.nan) * 1e3:.0f} ms (ideal '
                  f'{0.4 / sim.servos.spec.no_load_speed * 1e3:.0f} ms)\n')
    with Simulator(SimConfig(scenario='platform6', noise=False), robot) as sim:
        errors = []
        for t, pitch, roll in ((5.0, 20.0, 0.0), (11.0, -20.0, 0.0), (18.0, 0.0, 10.0),
                               (22.0, 0.0, -10.0)):
            sim.advance(round(t / sim.dt) - sim.steps)
            sim.imu()
            sim.advance(4)
            ax, ay, az = sim.imu().accel
            errors.append(max(abs(math.degrees(math.atan2(-ax, math.hypot(ay, az))) - pitch),
                              abs(math.degrees(math.atan2(ay, az)) - roll)))
        OUT.write(f'platform6 (robot holding q_stand): IMU tilt vs script at the four '
                  f'holds, max error {max(errors):.2f} deg\n')


def bench_node(seconds: float, lockstep: bool) -> None:
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState, MagneticField

    from myrmex_sim.robot import load_robot_info

    exe = REPO / 'ros2_ws' / 'install' / 'myrmex_sim' / 'lib' / 'myrmex_sim' / 'sim'
    with reserve_domain() as domain:
        env = node_env(domain)
        # Free run (not paced to the wall clock): the benchmark measures the sim's top speed.
        args = [str(exe), '--ros-args', '-p', 'real_time:=false',
                '-p', f'lockstep:={str(lockstep).lower()}',
                '-p', 'lockstep_period:=0.075', '-p', 'lockstep_timeout:=5.0']
        proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = Node('bench_sim', context=context)
        topics = {'joint_states': JointState, 'imu/data_raw': Imu, 'imu/mag': MagneticField,
                  'sim/ground_truth': Odometry, 'sim/foot_contacts': JointState}
        counts = dict.fromkeys(topics, 0)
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

        for topic, kind in topics.items():
            node.create_subscription(kind, topic, count(topic), qos_profile_sensor_data)
        node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=10))
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            OUT.write('sim node process: waiting for its /clock to reach 1 s\n')
            OUT.flush()
            deadline = time.monotonic() + 60.0
            while clock['ns'] < 1_000_000_000 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)       # start-up and 1 s of warm-up
            if clock['ns'] < 0:
                OUT.write('sim node did not start\n')
                return
            OUT.write(f'sim node process: started, measuring {seconds:.0f} s\n')
            OUT.flush()
            c0, t0 = clock['ns'], time.monotonic()
            cpu0 = _cpu_seconds(proc.pid)
            n0 = dict(counts)
            while time.monotonic() - t0 < seconds:
                executor.spin_once(timeout_sec=0.05)
            wall = time.monotonic() - t0
            cpu = _cpu_seconds(proc.pid) - cpu0
            sim_s = (clock['ns'] - c0) / 1e9
            rates = ', '.join(f'{k} {(counts[k] - n0[k]) / sim_s:.0f} Hz' for k in counts)
            mode = 'lockstep 75 ms with an echo controller' if lockstep else 'free run'
            figure('bench_sim', f'sim node, {mode}: real-time factor', sim_s / wall, 'x',
                   at_least=1.0 if not lockstep else None,
                   source='real time needs >= 1' if not lockstep else '')
            OUT.write(f'sim node process, {mode}: real-time factor {sim_s / wall:.1f}x '
                      f'({sim_s:.1f} s simulated in {wall:.1f} s; per CPU second the sim '
                      f'used: {sim_s / cpu:.1f}x); received per simulated second: {rates}\n')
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


_SUBSCRIBER = """
import sys
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, MagneticField
rclpy.init(domain_id=int(sys.argv[1]))
node = Node('bench_sim_subscriber')
for topic, kind in (('joint_states', JointState), ('imu/data_raw', Imu),
                    ('imu/mag', MagneticField), ('sim/ground_truth', Odometry),
                    ('sim/foot_contacts', JointState)):
    node.create_subscription(kind, topic, lambda _msg: None, qos_profile_sensor_data)
node.create_subscription(Clock, '/clock', lambda _msg: None, QoSProfile(depth=10))
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
"""


def bench_node_breakdown(seconds: float) -> None:
    """Where the node's CPU goes: the node in this process, free-running, every output
    subscribed by a second process; thread CPU time around each part."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from myrmex_sim.nodes.sim_node import SimNode

    acc = {'physics': 0.0, 'samples': 0.0, 'publish': 0.0, 'clock': 0.0, 'publishes': 0.0}

    def timed(func: Any, key: str) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            t0 = time.thread_time()
            try:
                return func(*args, **kwargs)
            finally:
                acc[key] += time.thread_time() - t0
                if key in ('publish', 'clock'):
                    acc['publishes'] += 1
        return wrapper

    with reserve_domain() as domain:
        sub = subprocess.Popen([sys.executable, '-c', _SUBSCRIBER, str(domain)],
                               env=node_env(domain), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = SimNode(context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            sim = node._sim
            sim.world.step = timed(sim.world.step, 'physics')  # type: ignore[method-assign]
            node._publish_samples = timed(node._publish_samples, 'samples')  # type: ignore[method-assign]
            for pub in node.publishers:
                key = 'clock' if pub is node._pub_clock else 'publish'
                pub.publish = timed(pub.publish, key)  # type: ignore[method-assign]
            end = time.monotonic() + 3.0                      # discovery and warm-up
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
            acc.update(dict.fromkeys(acc, 0.0))
            s0, cpu0, t0 = sim.steps, time.process_time(), time.monotonic()
            while time.monotonic() - t0 < seconds:
                executor.spin_once(timeout_sec=0.01)
            cpu = time.process_time() - cpu0
            sim_s = (sim.steps - s0) * sim.dt
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            sub.send_signal(2)
            sub.wait(10)
        ms = {k: acc[k] / sim_s * 1e3 for k in ('physics', 'samples', 'publish', 'clock')}
        rest = cpu / sim_s * 1e3 - ms['physics'] - ms['samples'] - ms['clock']
        published = acc['publish'] + acc['clock']
        OUT.write(f'sim node in-process, free run, CPU per simulated second: '
                  f'{cpu / sim_s * 1e3:.1f} ms ({sim_s / cpu:.1f}x): pybullet step '
                  f'{ms["physics"]:.1f} ms ({acc["physics"] / (sim_s / sim.dt) * 1e6:.0f} us per '
                  f'step), sampling {ms["samples"] - ms["publish"]:.1f} ms, publishing '
                  f'{published / sim_s * 1e3:.1f} ms ({acc["publishes"] / sim_s:.0f} messages, '
                  f'{published / max(acc["publishes"], 1) * 1e6:.1f} us each), executor and '
                  f'stepping loop {rest:.1f} ms\n')


def main() -> int:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    OUT.write(f'machine load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs\n')
    bench_fidelity()
    bench_core(min(seconds, 5.0))
    bench_node(seconds, lockstep=False)
    bench_node(seconds, lockstep=True)
    bench_node_breakdown(seconds)
    return 0


if __name__ == '__main__':
    sys.exit(main())
