"""The simulator on real pybullet with the generated Myrmex URDF."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

import myrmex_kinematics as mk
from myrmex_sim.errors import CommandError
from myrmex_sim.imu import GRAVITY
from myrmex_sim.robot import JOINT_NAMES, RobotInfo, load_robot_info
from myrmex_sim.scenarios import ScenarioOptions
from myrmex_sim.servos import HSR5990TG_7V4
from myrmex_sim.sim import SimConfig, Simulator, run
from myrmex_sim.terrain import TABLE2

pytestmark = pytest.mark.integration


@pytest.fixture(scope='module')
def robot() -> RobotInfo:
    return load_robot_info()


def _tilt(accel: np.ndarray) -> tuple[float, float]:
    """(pitch, roll) of base_link from a specific-force reading at rest, rad."""
    ax, ay, az = accel
    return math.atan2(-ax, math.hypot(ay, az)), math.atan2(ay, az)


def test_mass_and_standing_start(robot: RobotInfo) -> None:
    from myrmex_kinematics.model import load_model

    model = load_model()
    with Simulator(SimConfig(noise=False), robot) as sim:
        assert sim.mass == pytest.approx(3.604, abs=1e-3)
        js = sim.joint_state()
        assert js.position == pytest.approx(robot.q_stand, abs=1e-9)
        assert sim.contacts().force.sum() == 0.0       # nothing stepped yet
        foot_radius = 0.006
        assert sim.stand_height == pytest.approx(model.standing_height + foot_radius, abs=5e-4)


def test_settles_on_flat_ground_and_holds_height(robot: RobotInfo) -> None:
    with Simulator(SimConfig(), robot) as sim:
        sim.advance(400)                      # 1 s to settle
        z = []
        for _ in range(1200):                 # then hold for 3 s
            sim.step()
            z.append(sim.ground_truth().position[2])
        heights = np.array(z)
        assert heights.max() - heights.min() < 0.002
        assert abs(heights.mean() - sim.stand_height) < 0.002
        forces = sim.contacts().force
        assert forces.sum() == pytest.approx(sim.mass * GRAVITY, rel=0.02)
        assert np.all(forces > 1.0)           # all six feet carry load
        js = sim.joint_state()
        assert np.abs(js.position - robot.q_stand).max() < math.radians(1.0)


def test_joint_step_is_tracked_within_the_speed_limit(robot: RobotInfo) -> None:
    cfg = SimConfig(noise=False)
    with Simulator(cfg, robot) as sim:
        sim.advance(200)
        lift = robot.q_stand.copy()
        lift[JOINT_NAMES.index('leg2_femur')] -= 0.6         # foot off the ground
        sim.command_array(lift)
        sim.advance(200)
        j = JOINT_NAMES.index('leg2_tibia')
        step = lift.copy()
        step[j] += 0.4
        sim.command_array(step)
        start = sim.joint_state().position[j]
        q, qd = [], []
        for _ in range(160):                   # 0.4 s
            sim.step()
            s = sim.robot.joint_states()
            q.append(s[0][j])
            qd.append(s[1][j])
        q_arr, qd_arr = np.array(q), np.array(qd)
        limit = HSR5990TG_7V4.no_load_speed
        assert np.abs(qd_arr).max() <= limit * 1.1
        travel_time = abs(step[j] - start) / limit
        steps_needed = int(travel_time / sim.dt)
        # not faster than the servo can go, and there within 0.1 s of the ideal time
        assert abs(q_arr[steps_needed // 2] - start) < 0.4 * 0.6
        reached = np.nonzero(np.abs(q_arr - step[j]) < 0.01)[0]
        assert reached.size and reached[0] * sim.dt < travel_time + 0.1


def test_commands_are_validated(robot: RobotInfo) -> None:
    with Simulator(SimConfig(), robot) as sim:
        before = sim.servos.target.copy()
        with pytest.raises(CommandError, match='unknown joint.*leg7_tibia'):
            sim.command(['leg1_thigh', 'leg7_tibia'], [0.0, 0.0])
        with pytest.raises(CommandError, match='non-finite position for leg2_femur'):
            sim.command(['leg2_femur'], [float('nan')])
        with pytest.raises(CommandError, match='2 names but 1 positions'):
            sim.command(['leg2_femur', 'leg2_tibia'], [0.0])
        with pytest.raises(CommandError, match='non-finite velocity for leg2_tibia'):
            sim.command(['leg2_femur', 'leg2_tibia'], [0.0, 0.0], [0.0, math.inf])
        with pytest.raises(CommandError, match='2 names but 1 velocities'):
            sim.command(['leg2_femur', 'leg2_tibia'], [0.0, 0.0], [0.0])
        assert np.array_equal(sim.servos.target, before)
        sim.command(['leg1_thigh'], [10.0])                     # clamped to the limit
        assert sim.servos.target[0] == pytest.approx(robot.q_upper[0])
        assert sim.clamped_commands == 1


def test_raw_imu_statistics_match_the_noise_model(robot: RobotInfo) -> None:
    with Simulator(SimConfig(seed=4), robot) as sim:
        sim.advance(400)
        sim.imu()
        errors_a, errors_g = [], []
        for _ in range(1500):                 # 15 s of 100 Hz samples
            sim.advance(4)
            gt = sim.ground_truth()
            r = sim.imu()
            R = np.array(pb.getMatrixFromQuaternion(gt.orientation.tolist())).reshape(3, 3)
            errors_a.append(r.accel - R.T @ np.array([0.0, 0.0, GRAVITY]))
            errors_g.append(r.gyro - gt.angular)
        ea, eg = np.array(errors_a), np.array(errors_g)
        noise = sim.imu_sensor.noise
        expected_a = np.sqrt(noise.accel_sigma() ** 2 + noise.accel_lsb ** 2 / 12)
        expected_g = math.sqrt(noise.gyro_sigma() ** 2 + noise.gyro_lsb ** 2 / 12)
        assert ea.std(axis=0) == pytest.approx(expected_a, rel=0.15)
        assert eg.std(axis=0) == pytest.approx([expected_g] * 3, rel=0.15)
        assert ea.mean(axis=0) == pytest.approx(sim.imu_sensor.accel_bias, abs=0.004)
        assert eg.mean(axis=0) == pytest.approx(sim.imu_sensor.gyro_bias, abs=0.0015)


@pytest.mark.slow
def test_platform_tilt_shows_in_the_imu_as_scripted(robot: RobotInfo) -> None:
    cfg = SimConfig(scenario='platform6', noise=False)
    with Simulator(cfg, robot) as sim:
        rig = sim.scenario.platform
        assert rig is not None
        checks = {5.0: (20.0, 0.0), 11.0: (-20.0, 0.0), 18.0: (0.0, 10.0), 22.0: (0.0, -10.0)}
        sim.imu()
        for t_check, (pitch_deg, roll_deg) in checks.items():
            sim.advance(round(t_check / sim.dt) - sim.steps)
            sim.imu()
            sim.advance(4)
            reading = sim.imu()
            pitch, roll = _tilt(reading.accel)
            assert math.degrees(pitch) == pytest.approx(pitch_deg, abs=1.0), t_check
            assert math.degrees(roll) == pytest.approx(roll_deg, abs=1.0), t_check
            plate = sim.platform_angles()
            assert math.degrees(plate[0]) == pytest.approx(pitch_deg, abs=0.05)
            assert math.degrees(plate[1]) == pytest.approx(roll_deg, abs=0.05)
            assert np.all(sim.contacts().force > 0.5)           # still on six feet


@pytest.mark.slow
def test_the_gyro_measures_the_rotation_of_the_body(robot: RobotInfo) -> None:
    """Integrated over the platform's roll ramps, the rate readings (noise off) give the
    body's change of attitude from the ground truth: the rate is the rotation between two
    readings, whatever part of it the contact solver made without a velocity."""
    cfg = SimConfig(scenario='platform3', noise=False)
    with Simulator(cfg, robot) as sim:
        sim.advance(round(14.0 / sim.dt))
        sim.imu()
        R0 = np.array(pb.getMatrixFromQuaternion(sim.ground_truth().orientation.tolist()))
        R = R0.reshape(3, 3)
        for _ in range(1000):                 # 10 s of 100 Hz readings: +10, -10 deg, back
            sim.advance(4)
            R = R @ mk.rotation_from_rotvec(sim.imu().gyro * 0.01)
            truth = np.array(pb.getMatrixFromQuaternion(
                sim.ground_truth().orientation.tolist())).reshape(3, 3)
            error = math.degrees(math.acos(np.clip((np.trace(R.T @ truth) - 1.0) / 2, -1, 1)))
            assert error < 0.01, f'{error:.4f} deg off the truth at {sim.t:.2f} s'


def test_three_legs_on_the_platform(robot: RobotInfo) -> None:
    cfg = SimConfig(scenario='platform3', noise=False)
    with Simulator(cfg, robot) as sim:
        sim.advance(400)
        forces = sim.contacts().force
        assert np.all(forces[[0, 2, 4]] > 5.0)
        assert np.all(forces[[1, 3, 5]] == 0.0)
        tips = sim.robot.tip_positions()
        assert np.all(tips[[1, 3, 5], 2] > 0.08)                 # hanging above the plate


def test_blocks_raise_the_feet_on_schedule(robot: RobotInfo) -> None:
    options = ScenarioOptions(block_height=0.02, block_interval=1.0)
    cfg = SimConfig(scenario='blocks', noise=False, options=options)
    with Simulator(cfg, robot) as sim:
        blocks = sim.scenario.blocks
        assert blocks is not None
        sim.advance(round((blocks.first - 0.1) / sim.dt))
        tips_before = sim.robot.tip_positions()[:, 2]
        sim.advance(round(0.9 / sim.dt))                       # d1 done: pad under leg 2
        assert sim.blocks is not None
        assert sim.blocks.heights() == pytest.approx([0, 0.02, 0, 0, 0, 0], abs=1e-4)
        tips = sim.robot.tip_positions()[:, 2]
        assert tips[1] - tips_before[1] == pytest.approx(0.02, abs=0.004)
        assert sim.contacts().force[1] > 1.0


@pytest.mark.parametrize('letter', 'ABCD')
def test_table2_terrains_load_with_their_dimensions(robot: RobotInfo, letter: str) -> None:
    cfg = SimConfig(scenario=f'table2_{letter}', noise=False)
    with Simulator(cfg, robot) as sim:
        row = TABLE2[letter]
        terrain = sim.scenario.terrain
        x0, x1, y0, y1 = terrain.extent or (0, 0, 0, 0)
        c = sim.world.client
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for body in sim.world.terrain_bodies:
            a, b = pb.getAABB(body, -1, physicsClientId=c)
            lo, hi = np.minimum(lo, a), np.maximum(hi, b)
        assert hi[0] - lo[0] == pytest.approx(row.l_a, abs=0.02)
        assert hi[1] - lo[1] == pytest.approx(row.l_b, abs=0.11 if letter == 'D' else 0.02)
        # the collision geometry has the heights of the description
        if letter != 'D':
            s = terrain.block
            nx, ny = round(row.l_a / s), round(row.l_b / s)
            tops = {(int((b.center[0] - x0) // s), int((b.center[1] - y0) // s)): b.top
                    for b in terrain.boxes}
            cells = [(i, j) for i in range(nx) for j in range(ny)]
            starts = [[x0 + (i + 0.5) * s, y0 + (j + 0.5) * s, 1.0] for i, j in cells]
            ends = [[x, y, -0.1] for x, y, _ in starts]
            hits = pb.rayTestBatch(starts, ends, physicsClientId=c)
            z = np.array([h[3][2] for h in hits])
            expected = np.array([tops.get(cell, 0.0) for cell in cells])
            assert z == pytest.approx(expected, abs=1e-4)
        else:
            xs = np.linspace(x0 + 0.01, x1 - 0.01, 40)
            ramp = terrain.info['ramp_length']
            z = np.array([pb.rayTest([x, 0.0, 1.0], [x, 0.0, -0.1], physicsClientId=c)[0][3][2]
                          for x in xs])
            on_ramp = (xs > x0 + 0.05) & (xs < x0 + ramp - 0.05)
            slope = np.polyfit(xs[on_ramp], z[on_ramp], 1)[0]
            assert math.degrees(math.atan(slope)) == pytest.approx(15.0, abs=0.3)
            gap_x = terrain.info['gap_x0'] + terrain.info['gap'] / 2
            hit = pb.rayTest([gap_x, 0.2, 1.0], [gap_x, 0.2, -0.1], physicsClientId=c)[0]
            assert hit[3][2] == pytest.approx(terrain.info['ramp_rise'] - 0.045, abs=1e-3)
            side = terrain.info['roll_x0'] + 0.1
            zl = pb.rayTest([side, 0.3, 1.0], [side, 0.3, -0.1], physicsClientId=c)[0][3][2]
            zc = pb.rayTest([side, 0.0, 1.0], [side, 0.0, -0.1], physicsClientId=c)[0][3][2]
            assert math.degrees(math.atan((zl - zc) / 0.3)) == pytest.approx(15.0, abs=0.5)
        sim.advance(200)                       # the robot stands before the patch
        assert np.all(sim.contacts().force > 1.0)


def test_rough_terrain_matches_its_heightfield(robot: RobotInfo) -> None:
    options = ScenarioOptions(roughness=0.01)
    with Simulator(SimConfig(scenario='rough', noise=False, options=options), robot) as sim:
        hf = sim.scenario.terrain.heightfield
        assert hf is not None
        c = sim.world.client
        rng = np.random.default_rng(0)
        for _ in range(20):
            # on the patch, clear of the robot standing before it
            i = rng.integers(round((0.5 - hf.origin[0]) / hf.cell), hf.heights.shape[1] - 20)
            j = rng.integers(20, hf.heights.shape[0] - 20)
            x = hf.origin[0] + i * hf.cell
            y = hf.origin[1] + j * hf.cell
            hit = pb.rayTest([x, y, 1.0], [x, y, -1.0], physicsClientId=c)[0]
            assert hit[3][2] == pytest.approx(hf.heights[j, i], abs=1e-4)
        sim.advance(200)
        assert np.all(sim.contacts().force > 1.0)


def test_bus_emulation_delays_commands_and_read_back(robot: RobotInfo) -> None:
    cfg = SimConfig(noise=False, bus_emulation=True)
    with Simulator(cfg, robot) as sim:
        sim.advance(200)
        q = robot.q_stand.copy()
        last = len(JOINT_NAMES) - 1                 # leg6_tibia: served last in each pass
        q[last] += 0.05
        frame = sim.bus.frame_time if sim.bus else 0.0
        t_cmd = sim.t
        sim.command_array(q)
        # the servo receives its command only when its frame comes round
        served_at = None
        while sim.t < t_cmd + 0.1:
            sim.step()
            if served_at is None and sim.servos.target[last] == pytest.approx(q[last]):
                served_at = sim.t
        assert served_at is not None
        assert served_at - t_cmd <= 18 * frame + sim.dt
        # read-back is at most one pass old
        js = sim.joint_state()
        true_q = sim.robot.joint_states()[0]
        assert np.abs(js.position - true_q).max() < 0.05


def test_same_seed_same_run(robot: RobotInfo) -> None:
    a = run(400, SimConfig(seed=9), robot)
    b = run(400, SimConfig(seed=9), robot)
    assert len(a.imu) == 100 and len(a.joints) == 100 and len(a.truth) == 100
    assert np.array_equal(np.array([r.accel for r in a.imu]), np.array([r.accel for r in b.imu]))
    assert np.array_equal(np.array([s.position for s in a.truth]),
                          np.array([s.position for s in b.truth]))


def test_body_shift_with_commanded_velocities_keeps_the_feet(robot: RobotInfo) -> None:
    """A closed-chain body shift in 75 ms ticks, as the posture controller sends it."""
    import myrmex_kinematics as mk

    model = mk.load_model()
    with Simulator(SimConfig(noise=False), robot) as sim:
        sim.advance(400)
        feet0 = sim.robot.tip_positions().copy()
        x0 = sim.ground_truth().position[0]
        p_stand = np.asarray(model.p_base_foot_stand)
        q_prev = robot.q_stand.copy()
        for k in range(1, 15):
            shift = 0.04 * min(1.0, k / 13)
            q = np.asarray(mk.ik(model, p_stand - np.array([shift, 0.0, 0.0])).q).reshape(-1)
            sim.command(JOINT_NAMES, q.tolist(), ((q - q_prev) / 0.075).tolist())
            q_prev = q
            sim.advance(30)
        sim.advance(200)
        slip = np.abs(sim.robot.tip_positions() - feet0)[:, :2].max()
        assert sim.ground_truth().position[0] - x0 == pytest.approx(0.04, abs=0.003)
        assert slip < 0.002
