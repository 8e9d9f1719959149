"""Foot contact forces of the simulator core during a tripod swing (real pybullet, no ROS)."""

from __future__ import annotations

import numpy as np
import pytest

from myrmex_sim.imu import GRAVITY
from myrmex_sim.robot import JOINT_NAMES, RobotInfo, load_robot_info
from myrmex_sim.sim import SimConfig, Simulator

pytestmark = pytest.mark.integration

STANCE = [0, 2, 4]
SWING = [1, 3, 5]


@pytest.fixture(scope='module')
def robot() -> RobotInfo:
    return load_robot_info()


@pytest.mark.parametrize('tick', [0.075, 0.0125])
def test_stance_feet_stay_loaded_while_the_other_tripod_swings(robot: RobotInfo,
                                                               tick: float) -> None:
    """Legs 2, 4, 6 swing 25 mm to and fro (30 mm lift, 0.675 s) at full servo speed.

    Each set-point makes the swing servos start and stop at full speed, which jerks the
    body: a single physics step can see a stance foot unloaded. The 100 Hz samples (the
    mean over their period) keep every stance foot above 1 N.
    """
    import myrmex_kinematics as mk

    model = mk.load_model()
    p_stand = np.asarray(model.p_base_foot_stand, dtype=np.float64)

    def q_at(t: float) -> list[float]:
        p = p_stand.copy()
        phase = np.pi * t / 0.675
        p[SWING, 0] -= 0.0125 * np.cos(phase)
        p[SWING, 2] += 0.030 * np.sin(phase) ** 2
        return np.asarray(mk.ik(model, p).q).reshape(-1).tolist()

    with Simulator(SimConfig(noise=False), robot) as sim:
        sim.command(JOINT_NAMES, q_at(0.0))
        sim.advance(400)
        per_tick = round(tick * sim.config.physics_rate)
        forces = []
        for step in range(1300):
            if step % per_tick == 0:
                sim.command(JOINT_NAMES, q_at((step + per_tick) * sim.dt))
            sim.step()
            if sim.due('contacts_rate'):
                forces.append(sim.contacts().force)
        f = np.array(forces)
        assert f.shape == (325, 6)
        dropouts = np.flatnonzero((f[:, STANCE] <= 1.0).any(axis=1))
        assert dropouts.size == 0, f'stance foot <= 1 N in samples {dropouts.tolist()}'
        # The means are impulses per period: over the run they carry the weight.
        assert f.sum(axis=1).mean() == pytest.approx(sim.mass * GRAVITY, rel=0.02)


def test_contact_sample_is_the_mean_of_its_period(robot: RobotInfo) -> None:
    with Simulator(SimConfig(noise=False), robot) as sim:
        sim.advance(400)
        steps = []
        for _ in range(4):
            sim.step()
            steps.append(sim.robot.foot_forces())
        assert sim.due('contacts_rate')
        assert sim.contacts().force == pytest.approx(np.mean(steps, axis=0), abs=1e-9)
        sim.step()                                 # between samples: the last whole period
        assert sim.contacts().force == pytest.approx(np.mean(steps, axis=0), abs=1e-9)
