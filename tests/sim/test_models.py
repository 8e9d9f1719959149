"""Pure models of myrmex_sim: servo, IMU noise, bus timing, lockstep gate, scripts, terrain."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_ros_util.params import ParameterConfigError
from myrmex_sim.bus import BusSchedule, hmi_frame_time
from myrmex_sim.errors import ScenarioError
from myrmex_sim.imu import GRAVITY, ImuNoise, ImuSensor
from myrmex_sim.lockstep import LockstepGate
from myrmex_sim.params import SIM_PARAMS, config_from_params
from myrmex_sim.scenarios import (
    FIG11_EVENTS,
    SCENARIOS,
    BlockRig,
    make_scenario,
    scenario_catalog,
)
from myrmex_sim.servos import HSR5990TG_6V0, HSR5990TG_7V4, ServoBank, servo_spec
from myrmex_sim.terrain import TABLE2, rough_terrain, table2_terrain

# ----------------------------------------------------------------------------- servos


def test_datasheet_figures() -> None:
    assert HSR5990TG_7V4.no_load_speed == pytest.approx(math.radians(60) / 0.14)
    assert HSR5990TG_7V4.stall_torque == pytest.approx(2.942, abs=1e-3)
    assert HSR5990TG_6V0.no_load_speed == pytest.approx(6.16, abs=0.01)
    assert HSR5990TG_6V0.stall_torque == pytest.approx(2.354, abs=1e-3)
    with pytest.raises(ValueError, match=r"servo_voltage: '5.0' is not one of 6.0, 7.4"):
        servo_spec('5.0')


def test_servo_model_matches_kinematics_model() -> None:
    from myrmex_kinematics.model import load_model

    model = load_model()
    assert model.max_joint_speed == pytest.approx(HSR5990TG_7V4.no_load_speed, rel=1e-3)
    assert model.max_joint_effort == pytest.approx(HSR5990TG_7V4.stall_torque, rel=1e-3)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       st.floats(1e-4, 0.02))
def test_servo_setpoint_never_exceeds_no_load_speed(targets: list[float], dt: float) -> None:
    bank = ServoBank(HSR5990TG_7V4, np.zeros(3), np.full(3, -2.0), np.full(3, 2.0))
    bank.command(np.arange(3), np.array(targets))
    previous = bank.setpoint.copy()
    for _ in range(50):
        sp = bank.update(dt).copy()
        assert np.all(np.abs(sp - previous) <= HSR5990TG_7V4.no_load_speed * dt + 1e-12)
        previous = sp
    expected = np.clip(targets, -2.0, 2.0)
    reached = np.abs(expected) <= HSR5990TG_7V4.no_load_speed * dt * 50
    assert np.allclose(sp[reached], expected[reached])


def test_servo_clamps_to_limits_and_counts() -> None:
    bank = ServoBank(HSR5990TG_7V4, np.zeros(2), np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert bank.command(np.array([0, 1]), np.array([1.5, 0.5])) == 1
    assert bank.target.tolist() == [1.0, 0.5]
    q = bank.quantise(np.array([math.radians(0.04), math.radians(0.06)]))
    assert q.tolist() == pytest.approx([0.0, math.radians(0.1)])


# -------------------------------------------------------------------------------- IMU


def test_imu_noise_figures_from_datasheets() -> None:
    n = ImuNoise()
    sigma = n.accel_sigma() / GRAVITY * 1e3  # mg
    assert sigma[:2] == pytest.approx([2.05, 2.05], abs=0.01)
    assert sigma[2] == pytest.approx(3.04, abs=0.01)
    assert math.degrees(n.gyro_sigma()) == pytest.approx(0.03 * math.sqrt(1.57 * 42), rel=1e-9)
    assert n.accel_lsb == pytest.approx(3.9e-3 * GRAVITY)
    assert math.degrees(n.gyro_lsb) == pytest.approx(1 / 14.375)
    assert n.mag_lsb == pytest.approx(0.92e-7)


def test_imu_statistics_match_configuration() -> None:
    noise = ImuNoise(gyro_bias_std=0.01, accel_bias_std=0.05)
    sensor = ImuSensor(noise, np.random.default_rng(3))
    truth_f = np.array([0.3, -0.2, 9.7])
    truth_w = np.array([0.01, -0.02, 0.03])
    field = np.array([2e-5, 0.0, -4e-5])
    r = [sensor.read(k / 100, truth_f, truth_w, field) for k in range(6000)]
    accel = np.array([x.accel for x in r]) - truth_f
    gyro = np.array([x.gyro for x in r]) - truth_w
    expected_a = np.sqrt(noise.accel_sigma() ** 2 + noise.accel_lsb ** 2 / 12)
    expected_g = math.sqrt(noise.gyro_sigma() ** 2 + noise.gyro_lsb ** 2 / 12)
    assert accel.std(axis=0) == pytest.approx(expected_a, rel=0.08)
    assert gyro.std(axis=0) == pytest.approx([expected_g] * 3, rel=0.08)
    assert accel.mean(axis=0) == pytest.approx(sensor.accel_bias, abs=3 * noise.accel_lsb / 77)
    assert gyro.mean(axis=0) == pytest.approx(sensor.gyro_bias, abs=2e-4)
    # quantised to the LSB
    steps = np.array([x.accel for x in r]) / noise.accel_lsb
    assert np.allclose(steps, np.round(steps))
    # magnetometer: a new conversion at 75 Hz, held in between
    fresh = [x.mag_fresh for x in r[:100]]
    assert sum(fresh) == 75


def test_imu_ideal_when_disabled() -> None:
    sensor = ImuSensor(ImuNoise(enabled=False), np.random.default_rng(0))
    r = sensor.read(0.0, np.array([0.0, 0.0, 9.8]), np.zeros(3), np.array([1e-5, 0, 0]))
    assert r.accel.tolist() == [0.0, 0.0, 9.8]
    assert r.mag.tolist() == [1e-5, 0.0, 0.0]


def test_imu_deterministic_for_seed() -> None:
    a = ImuSensor(ImuNoise(), np.random.default_rng(7)).read(0.0, np.zeros(3), np.zeros(3),
                                                             np.zeros(3))
    b = ImuSensor(ImuNoise(), np.random.default_rng(7)).read(0.0, np.zeros(3), np.zeros(3),
                                                             np.zeros(3))
    assert np.array_equal(a.accel, b.accel) and np.array_equal(a.gyro, b.gyro)


# -------------------------------------------------------------------------------- bus


def test_hmi_bus_pass_is_the_papers_72_ms() -> None:
    assert hmi_frame_time() == pytest.approx(4.0104e-3, rel=1e-4)
    bus = BusSchedule(18)
    assert bus.cycle_time == pytest.approx(0.0722, abs=1e-4)
    served: list[int] = []
    t = 0.0
    while t < bus.cycle_time + 1e-9:
        t += 0.0025
        served += bus.advance(t)
    assert served[:18] == list(range(18))
    with pytest.raises(ValueError, match='bus: need n_servos > 0'):
        BusSchedule(0)


# ---------------------------------------------------------------------------- lockstep


def test_lockstep_waits_for_command_of_each_tick() -> None:
    gate = LockstepGate(75_000_000, timeout=1.0)
    assert not gate.may_pass(0, wall=10.0)          # t = 0 is a stop
    gate.note_command(0)
    assert gate.may_pass(0, wall=10.1)
    assert gate.may_pass(2_500_000, wall=10.1)      # between stops
    assert not gate.may_pass(75_000_000, wall=10.2)
    gate.note_command(74_999_999)                   # stale command: still waiting
    assert not gate.may_pass(75_000_000, wall=10.3)
    gate.note_command(80_000_000)
    assert gate.may_pass(75_000_000, wall=10.4)
    assert gate.timeouts == 0


def test_lockstep_timeout_is_counted_and_continues() -> None:
    gate = LockstepGate(5_000_000, timeout=0.5)
    assert not gate.may_pass(5_000_000, wall=1.0)
    assert not gate.may_pass(5_000_000, wall=1.4)
    assert gate.may_pass(5_000_000, wall=1.5)
    assert gate.timeouts == 1
    assert gate.may_pass(5_000_000, wall=1.6)       # already passed
    with pytest.raises(ValueError, match='lockstep: need period > 0'):
        LockstepGate(0, 1.0)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 40), st.lists(st.integers(0, 400), min_size=1, max_size=30))
def test_lockstep_never_passes_an_uncommanded_stop(period: int, stamps: list[int]) -> None:
    gate = LockstepGate(period, timeout=1e9)
    for s in stamps:
        gate.note_command(s)
    latest = max(stamps)
    for t in range(0, 400):
        ok = gate.may_pass(t, wall=0.0)
        if t % period == 0:
            assert ok == (latest >= t)


# ----------------------------------------------------------------------- scenarios


def test_fig10_script_reaches_the_papers_amplitudes() -> None:
    rig = make_scenario('platform6').platform
    assert rig is not None
    pitches = [rig.angles(t)[0] for t in np.arange(0, rig.duration, 0.05)]
    rolls = [rig.angles(t)[1] for t in np.arange(0, rig.duration, 0.05)]
    assert max(pitches) == pytest.approx(math.radians(20))
    assert min(pitches) == pytest.approx(math.radians(-20))
    assert max(rolls) == pytest.approx(math.radians(10))
    assert min(rolls) == pytest.approx(math.radians(-10))
    assert rig.pedestal_legs == ()
    three = make_scenario('platform3').platform
    assert three is not None and three.pedestal_legs == (1, 3, 5)


def test_fig11_schedule() -> None:
    assert [(e.label, e.leg, e.insert) for e in FIG11_EVENTS] == [
        ('d1', 2, True), ('d2', 3, True), ('d3', 1, True), ('d4', 4, True),
        ('d5', 4, False), ('d6', 6, True), ('d7', 6, False)]
    rig = BlockRig(height=0.03, first=1.0, interval=2.0, ramp=0.5)
    assert rig.heights(0.9).tolist() == [0.0] * 6
    assert rig.heights(1.5).tolist() == pytest.approx([0, 0.03, 0, 0, 0, 0])
    h = rig.heights(7.5)           # after d4 (t = 7): legs 1, 2, 3, 4 up
    assert h.tolist() == pytest.approx([0.03, 0.03, 0.03, 0.03, 0, 0])
    h = rig.heights(9.5)           # after d5: leg 4 down again
    assert h.tolist() == pytest.approx([0.03, 0.03, 0.03, 0.0, 0, 0])
    assert rig.heights(rig.duration + 1).tolist() == pytest.approx([0.03] * 3 + [0] * 3)


def test_unknown_scenario_is_refused() -> None:
    with pytest.raises(ScenarioError, match=r"scenario: 'moon' is not one of flat, "):
        make_scenario('moon')
    assert SCENARIOS == tuple(scenario_catalog())


# -------------------------------------------------------------------------- terrain


@pytest.mark.parametrize('letter', 'ABC')
def test_block_terrains_have_table2_dimensions(letter: str) -> None:
    row = TABLE2[letter]
    t = table2_terrain(letter, start=0.5)
    x0, x1, y0, y1 = t.extent or (0, 0, 0, 0)
    assert (x1 - x0, y1 - y0) == pytest.approx((row.l_a, row.l_b))
    assert t.block <= row.dh / math.tan(max(row.alpha, row.beta)) + 1e-12
    # rebuild the height grid from the boxes
    s = t.block
    nx, ny = round(row.l_a / s), round(row.l_b / s)
    grid = np.zeros((ny, nx))
    for b in t.boxes:
        i = int((b.center[0] - x0) // s)
        j = int((b.center[1] - y0) // s)
        grid[j, i] = b.top
        assert b.half_extents[0] == pytest.approx(s / 2) == b.half_extents[1]
    assert np.allclose(grid / row.dh, np.round(grid / row.dh))      # multiples of δh
    # every step between neighbouring blocks is one δh
    assert np.abs(np.diff(grid, axis=1)).max() == pytest.approx(row.dh)
    assert np.abs(np.diff(grid, axis=0)).max() == pytest.approx(row.dh)
    if letter == 'B':  # each 200 mm segment ascends or descends at alpha along x, beta across
        per = round(0.2 / s)
        u = np.arange(per) * s
        slope_x = np.mean([abs(np.polyfit(u, grid[j, k * per:(k + 1) * per], 1)[0])
                           for j in range(ny) for k in range(nx // per)])
        slope_y = np.mean([abs(np.polyfit(u, grid[k * per:(k + 1) * per, i], 1)[0])
                           for i in range(nx) for k in range(ny // per)])
        assert math.degrees(math.atan(slope_x)) == pytest.approx(math.degrees(row.alpha), abs=1.5)
        assert math.degrees(math.atan(slope_y)) == pytest.approx(math.degrees(row.beta), abs=1.5)
        assert np.any(np.diff(grid, axis=1) > 0) and np.any(np.diff(grid, axis=1) < 0)
        assert np.any(np.diff(grid, axis=0) > 0) and np.any(np.diff(grid, axis=0) < 0)
        return
    # mean gradient along x over the rising half is alpha
    half = nx // 2
    slope_x = (grid[:, half - 1] - grid[:, 0]).mean() / ((half - 1) * s)
    assert math.degrees(math.atan(slope_x)) == pytest.approx(math.degrees(row.alpha), abs=1.5)


def test_terrain_d_has_ramp_gap_and_side_slope() -> None:
    row = TABLE2['D']
    t = table2_terrain('D', start=0.5)
    assert t.info['gap_depth'] == pytest.approx(0.045)
    assert t.info['ramp_rise'] == pytest.approx(0.4 * row.l_a * math.tan(row.alpha))
    x0, x1, y0, y1 = t.extent or (0, 0, 0, 0)
    assert (x1 - x0, y1 - y0) == pytest.approx((1.1, 0.8))
    with pytest.raises(ValueError, match="terrain: 'E' is not one of A, B, C, D"):
        table2_terrain('E')


def test_rough_terrain_is_deterministic_for_its_seed() -> None:
    a = rough_terrain(0.01, seed=1)
    b = rough_terrain(0.01, seed=1)
    c = rough_terrain(0.01, seed=2)
    assert a.heightfield is not None and b.heightfield is not None
    assert c.heightfield is not None
    assert np.array_equal(a.heightfield.heights, b.heightfield.heights)
    assert not np.array_equal(a.heightfield.heights, c.heightfield.heights)
    with pytest.raises(ValueError, match='rough terrain: need roughness >= 0'):
        rough_terrain(-1.0, seed=0)


# ------------------------------------------------------------------------ parameters


def test_parameter_defaults_are_valid() -> None:
    cfg = config_from_params(SIM_PARAMS.validated())
    assert cfg.physics_rate >= 240
    assert cfg.check() == []


@pytest.mark.parametrize(('overrides', 'message'), [
    ({'joint_state_rate': 300}, r'joint_state_rate: 300 Hz must divide physics_rate'),
    ({'imu_rate': 150}, r'imu_rate: 150 Hz must divide physics_rate \(400 Hz\)'),
    ({'physics_rate': 250}, r'joint_state_rate: 100 Hz must divide physics_rate \(250 Hz\)'),
    ({'physics_rate': 240}, r'physics_rate: 240 Hz must divide 1e9'),
    ({'physics_rate': 100}, r'physics_rate: 100 is outside \[240'),
    ({'lockstep': True, 'lockstep_period': 0.0751},
     r'lockstep_period: 0.0751 s must be a whole number of physics steps'),
    ({'scenario': 'moon'}, r"scenario: 'moon' is not one of flat"),
])
def test_invalid_parameters_are_refused(overrides: dict[str, object], message: str) -> None:
    with pytest.raises(ParameterConfigError, match=message):
        SIM_PARAMS.validated(overrides)


def test_commanded_velocity_sets_the_servo_speed() -> None:
    bank = ServoBank(HSR5990TG_7V4, np.zeros(3), np.full(3, -2.0), np.full(3, 2.0))
    bank.command(np.arange(3), np.array([1.0, 1.0, 1.0]), np.array([0.5, -2.0, 0.0]))
    for _ in range(100):
        bank.update(0.001)
    # 0.5 rad/s, |-2| rad/s, and 0 = full speed (7.48 rad/s), for 0.1 s
    assert bank.setpoint == pytest.approx([0.05, 0.2, HSR5990TG_7V4.no_load_speed * 0.1])
    bank.command(np.array([0]), np.array([0.0]), np.array([100.0]))   # capped at no-load
    assert bank.speed[0] == pytest.approx(HSR5990TG_7V4.no_load_speed)
