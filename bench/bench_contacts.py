"""Foot-contact dropouts and CPU per physics step of the simulator core (no ROS).

Scenarios: standing still, and a tripod swing: legs 1, 3, 5 hold the nominal stance while legs
2, 4, 6 swing 25 mm back to front and front to back in turn along the gait planner's swing
curve (``myrmex_control.trajectory.SwingCurve``, 0.675 s per swing, 30 mm lift), with set-
points every 75 ms and every 12.5 ms, sent with their speeds (as the posture controller does:
each servo moves at the speed that reaches the set-point at the next tick) or without (each
servo moves at full speed and stops: a jerk at every tick). A dropout is a 100 Hz contact
sample in which a stance foot reports at most 1 N; "airborne" counts those with all three swing
feet more than 1 mm above the ground (the others are the swing feet touching down and taking
the load). CPU per step is ``time.process_time`` over the scenario's steps (stepping, commands
and sampling), the best of the repeats; a last line gives it for 4000 steps of standing with
only the 100 Hz contact samples. Prints the numbers; asserts nothing.

    scripts/rosenv python bench/bench_contacts.py [repeats]
"""

from __future__ import annotations

import sys
import time

from figures import figure
import numpy as np
from numpy.typing import NDArray

from myrmex_control.trajectory import SwingCurve
import myrmex_kinematics as mk
from myrmex_sim.robot import JOINT_NAMES, RobotInfo, load_robot_info
from myrmex_sim.sim import SimConfig, Simulator

OUT = sys.stdout
LOADED = 1.0
SWING_LEGS = (1, 3, 5)
STANCE_LEGS = (0, 2, 4)
SWING_TIME = 0.675
STRIDE = 0.025
LIFT = 0.030
SAMPLES = 325
STAND_SAMPLES = 400


def swing_targets(p_stand: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """Foot targets in base_link at ``t`` s into the swing scenario, m, ``(6, 3)``."""
    swing, tau = divmod(t / SWING_TIME, 1.0)
    back = np.array([-STRIDE / 2, 0.0, 0.0])
    if int(swing) % 2:
        back = -back
    p = p_stand.copy()
    for leg in SWING_LEGS:
        curve = SwingCurve(pep=p_stand[leg] + back, aep=p_stand[leg] - back, height=LIFT)
        p[leg] = curve.evaluate(tau)[0]
    return p


def run_scenario(robot: RobotInfo, tick: float | None, speeds: bool,
                 samples: int) -> tuple[int, int, float, str]:
    """Dropout samples (all, airborne), CPU per step (s) and the first dropout of a scenario.

    ``tick`` is the set-point period, s (``None``: standing still); ``speeds``: send the
    set-points with their speeds.
    """
    model = mk.load_model()
    p_stand = np.asarray(model.p_base_foot_stand, dtype=np.float64)
    with Simulator(SimConfig(noise=False), robot) as sim:
        q_prev = np.asarray(mk.ik(model, swing_targets(p_stand, 0.0)).q).reshape(-1)
        if tick is not None:
            sim.command(JOINT_NAMES, q_prev.tolist())
        sim.advance(400)
        every = sim.config.physics_rate // sim.config.contacts_rate
        per_tick = 0 if tick is None else round(tick * sim.config.physics_rate)
        forces = np.zeros((samples, 6))
        heights = np.zeros(samples)
        swing_up = np.zeros(samples, dtype=bool)
        cpu0 = time.process_time()
        for step in range(samples * every):
            if per_tick and step % per_tick == 0:
                t_next = (step + per_tick) * sim.dt
                q = np.asarray(mk.ik(model, swing_targets(p_stand, t_next)).q).reshape(-1)
                rate = ((q - q_prev) / tick).tolist() if speeds else []
                sim.command(JOINT_NAMES, q.tolist(), rate)
                q_prev = q
            sim.step()
            if sim.due('contacts_rate'):
                k = step // every
                forces[k] = sim.contacts().force
                heights[k] = sim.ground_truth().position[2]
                swing_up[k] = bool((sim.robot.foot_bottoms()[list(SWING_LEGS)] > 1e-3).all())
        cpu = (time.process_time() - cpu0) / (samples * every)
    stance = forces[:, list(STANCE_LEGS)]
    low = (stance <= LOADED).any(axis=1)
    drop = np.flatnonzero(low)
    worst = ''
    if drop.size:
        k = int(drop[0])
        before = forces[max(k - 1, 0), list(STANCE_LEGS)]
        after = forces[min(k + 1, samples - 1), list(STANCE_LEGS)]
        dz = abs(heights[k] - heights[max(k - 1, 0)]) * 1e3
        worst = (f'; first at sample {k}: legs 1/3/5 {_fmt(before)} -> {_fmt(stance[k])} -> '
                 f'{_fmt(after)} N, height change {dz:.3f} mm')
    return int(drop.size), int(np.count_nonzero(low & swing_up)), cpu, worst


def step_cpu(robot: RobotInfo, steps: int = 4000) -> float:
    """CPU per step standing still, with the contact samples at their rate, s."""
    with Simulator(SimConfig(noise=False), robot) as sim:
        sim.advance(400)
        cpu0 = time.process_time()
        for _ in range(steps):
            sim.step()
            if sim.due('contacts_rate'):
                sim.contacts()
        return (time.process_time() - cpu0) / steps


def _fmt(f: NDArray[np.float64]) -> str:
    return '/'.join(f'{v:.1f}' for v in f)


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    robot = load_robot_info()
    for name, tick, speeds, samples in (
            ('standing', None, True, STAND_SAMPLES),
            ('swing, 75 ms set-points with speeds', 0.075, True, SAMPLES),
            ('swing, 12.5 ms set-points with speeds', 0.0125, True, SAMPLES),
            ('swing, 75 ms set-points at full speed', 0.075, False, SAMPLES),
            ('swing, 12.5 ms set-points at full speed', 0.0125, False, SAMPLES)):
        runs = [run_scenario(robot, tick, speeds, samples) for _ in range(repeats)]
        drops, airborne, _, worst = runs[0]
        cpu = min(r[2] for r in runs)
        OUT.write(f'{name}: {drops} of {samples} samples with a stance foot <= {LOADED:.0f} N '
                  f'({airborne} airborne); CPU per step {cpu * 1e6:.0f} us '
                  f'(best of {repeats}){worst}\n')
    cpu = min(step_cpu(robot) for _ in range(repeats))
    figure('bench_contacts', 'standing, CPU per step', cpu * 1e6, 'us')
    OUT.write(f'standing, 4000 steps with 100 Hz contact samples: CPU per step '
              f'{cpu * 1e6:.1f} us (best of {repeats})\n')


if __name__ == '__main__':
    main()
