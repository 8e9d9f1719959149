"""The simulator core: world, servos, IMU, bus timing and scenario scripts, no ROS.

:class:`Simulator` advances the physics in fixed steps and produces the samples a robot
would: joint read-backs, IMU readings, foot contact forces, and ground truth. Time is kept
as an integer count of steps (and nanoseconds), so publish instants and lockstep
boundaries are exact. :func:`run` is the headless entry point for smoke tests.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from myrmex_kinematics.frames import rotvec_from_rotation
from myrmex_sim.bus import BusSchedule, hmi_frame_time
from myrmex_sim.errors import CommandError
from myrmex_sim.imu import GRAVITY, ImuNoise, ImuReading, ImuSensor
from myrmex_sim.robot import JOINT_NAMES, N_LEGS, RobotInfo
from myrmex_sim.scenarios import Scenario, ScenarioOptions, make_scenario
from myrmex_sim.servos import ServoBank, servo_spec
from myrmex_sim.world import BaseState, BlockBody, PlatformBody, RobotBody, World

__all__ = [
    'MAG_FIELD_WORLD',
    'NS_PER_S',
    'ContactSample',
    'GroundTruth',
    'JointSample',
    'RunLog',
    'SimConfig',
    'Simulator',
    'run',
]

#: Earth's field, world frame x east, y north, z up, T: the strength and inclination of São
#: Paulo's (IGRF, approximate: 17.7 µT horizontal, 14.3 µT up) with its declination (-21.5°)
#: taken out, so that magnetic north is the world's y, as ``imu_fusion``'s default
#: ``declination`` (0) assumes. A real robot sets its site's declination on imu_fusion.
MAG_FIELD_WORLD = (0.0, 17.7e-6, 14.3e-6)
NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class SimConfig:
    """Configuration of one simulation run.

    Attributes:
        physics_rate: physics steps per second, Hz; must divide 1e9 and be a multiple of
            every output rate.
        joint_state_rate: joint read-back rate, Hz.
        imu_rate: IMU sample rate, Hz.
        ground_truth_rate: ground-truth rate, Hz.
        contacts_rate: foot-contact rate, Hz.
        scenario: scenario name (:data:`myrmex_sim.scenarios.SCENARIOS`).
        seed: random seed of noise, biases and random terrain.
        gui: open the pybullet window.
        noise: sensor noise, bias and quantisation on (``False``: ideal sensors).
        bus_emulation: emulate the HMI bus round-robin (72 ms per pass).
        bus_baud: bus speed for the emulation, baud.
        servo_voltage: ``'6.0'`` or ``'7.4'`` (selects the datasheet limits).
        servo_gain: position-error gain of the servo loop, 1/s.
        solver_iterations: constraint solver iterations per step.
        imu: IMU figures (its ``rate`` and ``enabled`` are set from the fields above).
        mag_field: Earth's field, world frame (x east, y north, z up), T.
        options: scenario options.
        urdf_path: robot URDF ('' = the kinematics package's default).
    """

    physics_rate: int = 400
    joint_state_rate: int = 100
    imu_rate: int = 100
    ground_truth_rate: int = 100
    contacts_rate: int = 100
    scenario: str = 'flat'
    seed: int = 0
    gui: bool = False
    noise: bool = True
    bus_emulation: bool = False
    bus_baud: int = 19200
    servo_voltage: str = '7.4'
    servo_gain: float = 100.0
    solver_iterations: int = 10
    imu: ImuNoise = field(default_factory=ImuNoise)
    mag_field: tuple[float, float, float] = MAG_FIELD_WORLD
    options: ScenarioOptions = field(default_factory=ScenarioOptions)
    urdf_path: str = ''

    def rates(self) -> dict[str, int]:
        """Output rates by name, Hz."""
        return {'joint_state_rate': self.joint_state_rate, 'imu_rate': self.imu_rate,
                'ground_truth_rate': self.ground_truth_rate,
                'contacts_rate': self.contacts_rate}

    def check(self) -> list[str]:
        """Reasons this configuration is invalid (empty if valid)."""
        errors = []
        if self.physics_rate <= 0 or NS_PER_S % self.physics_rate:
            errors.append(f'physics_rate: {self.physics_rate} Hz must divide 1e9 '
                          '(whole nanoseconds per step)')
            return errors
        for name, rate in self.rates().items():
            if rate <= 0 or self.physics_rate % rate:
                errors.append(f'{name}: {rate} Hz must divide physics_rate '
                              f'({self.physics_rate} Hz)')
        return errors


@dataclass(frozen=True)
class JointSample:
    """Joint read-back, in :data:`JOINT_NAMES` order.

    Attributes:
        stamp_ns: simulated time, ns.
        position: rad, ``(18,)``.
        velocity: rad/s, ``(18,)``.
        effort: motor torque, N·m, ``(18,)``.
    """

    stamp_ns: int
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


@dataclass(frozen=True)
class GroundTruth:
    """True pose and twist of base_link.

    Attributes:
        stamp_ns: simulated time, ns.
        position: base_link origin in world, m, ``(3,)``.
        orientation: world <- base_link quaternion ``(x, y, z, w)``.
        linear: velocity of the base_link origin in base_link axes, m/s, ``(3,)``.
        angular: angular velocity in base_link axes, rad/s, ``(3,)``.
    """

    stamp_ns: int
    position: NDArray[np.float64]
    orientation: NDArray[np.float64]
    linear: NDArray[np.float64]
    angular: NDArray[np.float64]


@dataclass(frozen=True)
class ContactSample:
    """Foot contact forces.

    Attributes:
        stamp_ns: simulated time, ns.
        force: total normal force on each foot, legs 1..6, N, ``(6,)``: the mean over the
            last whole sample period (1/``contacts_rate``) up to ``stamp_ns``.
    """

    stamp_ns: int
    force: NDArray[np.float64]


@dataclass
class RunLog:
    """Samples collected by :func:`run`."""

    joints: list[JointSample] = field(default_factory=list)
    imu: list[ImuReading] = field(default_factory=list)
    truth: list[GroundTruth] = field(default_factory=list)
    contacts: list[ContactSample] = field(default_factory=list)


class Simulator:
    """One simulated robot in one scenario.

    Args:
        config: run configuration (checked; see :meth:`SimConfig.check`).
        robot: robot description from ``myrmex_kinematics``.

    Raises:
        ValueError: invalid configuration (message names the field).
        ModelError: the URDF cannot be used.
        ScenarioError: unknown scenario.
    """

    def __init__(self, config: SimConfig, robot: RobotInfo) -> None:
        errors = config.check()
        if errors:
            raise ValueError('invalid simulator configuration: ' + '; '.join(errors))
        self.config = config
        self.robot_info = robot
        self.scenario: Scenario = make_scenario(config.scenario, config.seed, config.options)
        self.step_ns = NS_PER_S // config.physics_rate
        self.dt = self.step_ns / NS_PER_S
        self.steps = 0
        self._every = {name: config.physics_rate // rate for name, rate in config.rates().items()}
        self._foot_every = self._every['contacts_rate']
        self._foot_sum = [0.0] * N_LEGS
        self._foot_mean = np.zeros(N_LEGS)
        self._rng = np.random.default_rng(config.seed)
        spec = servo_spec(config.servo_voltage)
        self.servos = ServoBank(spec, robot.q_stand, robot.q_lower, robot.q_upper)
        imu_noise = dataclasses.replace(config.imu, rate=float(config.imu_rate),
                                        enabled=config.noise)
        self.imu_sensor = ImuSensor(imu_noise, self._rng)
        self.mag_field_world = np.asarray(config.mag_field, dtype=np.float64)
        self._name_index = {n: k for k, n in enumerate(JOINT_NAMES)}
        self.world = World(config.physics_rate, config.gui, config.solver_iterations)
        try:
            self._build()
        except Exception:
            self.world.close()
            raise
        self.bus: BusSchedule | None = None
        self._pending = self.servos.target.copy()
        self._pending_speed = np.zeros(3 * N_LEGS)
        self._readback = self._q_true.copy()
        self._readback_prev = self._q_true.copy()
        self._readback_t = np.zeros(3 * N_LEGS)
        self._readback_t_prev = np.full(3 * N_LEGS, -1.0)
        if config.bus_emulation:
            self.bus = BusSchedule(3 * N_LEGS, hmi_frame_time(config.bus_baud))
        self._base_step = -1
        base = self._base()
        self._imu_v_prev = base.linear.copy()
        self._imu_R_prev = base.R.copy()
        self._imu_t_prev = 0.0
        self.clamped_commands = 0

    # ----------------------------------------------------------------- construction
    def _build(self) -> None:
        cfg = self.config
        urdf = Path(cfg.urdf_path) if cfg.urdf_path else self.robot_info.urdf_path
        world = self.world
        world.add_terrain(self.scenario.terrain)
        self.robot: RobotBody = world.load_robot(urdf)
        spec = self.servos.spec
        self.robot.configure_servos(spec.stall_torque, spec.no_load_speed, cfg.servo_gain,
                                    self.dt)
        q = self.robot_info.q_stand
        lift = np.array([0.0, 0.0, 1.0])
        self.robot.reset(q, lift)
        bottoms = self.robot.foot_bottoms()
        tips = self.robot.tip_positions()
        clearance = 1e-4
        self.platform: PlatformBody | None = None
        self.blocks: BlockBody | None = None
        if self.scenario.platform is not None:
            rig = self.scenario.platform
            legs = [leg - 1 for leg in rig.pedestal_legs]
            self.platform = world.add_platform(rig, tips[legs, :2] if legs else None)
        if self.scenario.blocks is not None:
            self.blocks = world.add_blocks(self.scenario.blocks, tips[:, :2])
        self._rigs = self.platform is not None or self.blocks is not None
        self._drive_rigs(0)
        # The support under each foot (rays from below the lifted robot); stand on the
        # highest: every foot at or above its support, the highest-supported one on it.
        ground = world.ground_heights(tips[:, :2], below=lift[2] - 0.5)
        z = lift[2] + float(np.max(ground - bottoms)) + clearance
        self.robot.reset(q, np.array([0.0, 0.0, z]))
        self.stand_height = z
        self.mass = self.robot.total_mass()
        self._q_true = q.copy()

    def close(self) -> None:
        """Release the physics client."""
        self.world.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---------------------------------------------------------------------- time
    @property
    def t_ns(self) -> int:
        """Simulated time, ns."""
        return self.steps * self.step_ns

    @property
    def t(self) -> float:
        """Simulated time, s."""
        return self.t_ns / NS_PER_S

    def due(self, output: str) -> bool:
        """Whether ``output`` (a key of :meth:`SimConfig.rates`) is due at the current step."""
        return self.steps % self._every[output] == 0

    # ------------------------------------------------------------------ commands
    def command(self, names: Sequence[str], positions: Sequence[float],
                velocities: Sequence[float] = ()) -> None:
        """Set servo targets by joint name (rad); refuses the whole message on any fault.

        Targets outside the joint limits are clamped (counted in ``clamped_commands``).
        ``velocities`` (rad/s, optional, one per name) set the speed each servo moves at,
        as the HMI "set speed" command does: the magnitude is used, 0 means full speed.

        Raises:
            CommandError: length mismatch, unknown joint or non-finite value; nothing moves.
        """
        if len(names) != len(positions):
            msg = (f'joint_commands: {len(names)} names but {len(positions)} positions')
            raise CommandError(msg)
        if len(velocities) not in (0, len(names)):
            msg = (f'joint_commands: {len(names)} names but {len(velocities)} velocities')
            raise CommandError(msg)
        unknown = [n for n in names if n not in self._name_index]
        if unknown:
            msg = f'joint_commands: unknown joint(s) {", ".join(unknown)}'
            raise CommandError(msg)
        q = np.asarray(positions, dtype=np.float64)
        bad = [n for n, v in zip(names, q, strict=True) if not math.isfinite(v)]
        if bad:
            msg = f'joint_commands: non-finite position for {", ".join(bad)}'
            raise CommandError(msg)
        v = np.asarray(velocities, dtype=np.float64) if len(velocities) else None
        if v is not None:
            bad = [n for n, x in zip(names, v, strict=True) if not math.isfinite(x)]
            if bad:
                msg = f'joint_commands: non-finite velocity for {", ".join(bad)}'
                raise CommandError(msg)
        idx = np.fromiter((self._name_index[n] for n in names), np.intp, len(names))
        if self.bus is not None:
            self._pending[idx] = np.clip(q, self.servos.q_lower[idx], self.servos.q_upper[idx])
            self._pending_speed[idx] = 0.0 if v is None else v
            self.clamped_commands += int(np.count_nonzero(self._pending[idx] != q))
        else:
            self.clamped_commands += self.servos.command(idx, q, v)

    def command_array(self, q: NDArray[np.float64]) -> None:
        """Set all 18 targets (rad), ``(18,)`` or ``(6, 3)`` in leg order."""
        self.command(JOINT_NAMES, np.asarray(q, dtype=np.float64).reshape(-1).tolist())

    # ---------------------------------------------------------------------- step
    def _drive_rigs(self, steps: int) -> None:
        t = steps * self.step_ns / NS_PER_S
        if self.platform is not None:
            self.platform.drive(t, self.dt)
        if self.blocks is not None:
            self.blocks.drive(t, self.dt)

    def _serve_bus(self) -> None:
        """Frames that end now: each servo takes its pending command and reports its position."""
        assert self.bus is not None
        frames = self.bus.advance(self.t)
        if not frames:
            return
        q = self.robot.joint_positions()
        for j in frames:
            self.servos.command(np.array([j]), self._pending[j:j + 1],
                                self._pending_speed[j:j + 1])
            self._readback_prev[j] = self._readback[j]
            self._readback_t_prev[j] = self._readback_t[j]
            self._readback[j] = q[j]
            self._readback_t[j] = self.t

    def step(self) -> None:
        """Advance one physics step.

        The motors get new set-points only while a servo moves: holding servos keep theirs,
        and the engine applies the servo law to the current joint state at every step.
        """
        if self.bus is not None:
            self._serve_bus()
        servos = self.servos
        if not servos.holding:
            servos.update(self.dt)
            self.robot.drive(servos.setpoint, servos.rate)
        if self._rigs:
            self._drive_rigs(self.steps)
        self.world.step()
        self.robot.add_foot_forces(self._foot_sum)
        self.steps += 1
        if self.steps % self._foot_every == 0:
            self._foot_mean = np.array(self._foot_sum) / self._foot_every
            self._foot_sum = [0.0] * N_LEGS

    def advance(self, n: int) -> None:
        """Advance ``n`` physics steps."""
        for _ in range(n):
            self.step()

    # ------------------------------------------------------------------- samples
    def joint_state(self) -> JointSample:
        """Joint read-back now: what the servo bus reports (quantised when noise is on)."""
        q, qd, tau = self.robot.joint_states()
        if self.bus is not None:
            q = self._readback.copy()
            dt = self._readback_t - self._readback_t_prev
            valid = self._readback_t_prev >= 0.0
            qd = np.where(valid, (self._readback - self._readback_prev)
                          / np.where(valid, dt, 1.0), 0.0)
        if self.config.noise:
            q = self.servos.quantise(q)
        return JointSample(self.t_ns, q, qd, tau)

    def _base(self) -> BaseState:
        """Base state at the current step (read once per step)."""
        if self._base_step != self.steps:
            self._base_cache = self.robot.base_state()
            self._base_step = self.steps
        return self._base_cache

    def ground_truth(self) -> GroundTruth:
        """True base_link pose (world) and twist (base_link axes)."""
        b = self._base()
        linear, angular = np.array([b.linear, b.angular]) @ b.R
        return GroundTruth(self.t_ns, b.position, b.orientation, linear, angular)

    def imu(self) -> ImuReading:
        """IMU reading now; acceleration and rate are the means over the time since the last
        reading.

        The rate is the rotation of the body between the two readings over their interval,
        not pybullet's base angular velocity: the contact solver also corrects positions
        without velocities, and on three legs on the tilted platform it turned the body by
        +3.7 deg in 2 s while the angular velocity integrated to -4.1 deg. A rate gyro
        measures the rotation that happened.
        """
        b = self._base()
        t = self.t
        if t > self._imu_t_prev:
            dt = t - self._imu_t_prev
            accel = (b.linear - self._imu_v_prev) / dt
            angular = rotvec_from_rotation(self._imu_R_prev.T @ b.R) / dt
        else:
            accel = np.zeros(3)
            angular = b.angular @ b.R
        self._imu_v_prev = b.linear.copy()
        self._imu_R_prev = b.R.copy()
        self._imu_t_prev = t
        # One product turns the world vectors into imu_link axes (rows: v @ R = R^T v).
        world = np.array([accel, self.mag_field_world])
        world[0, 2] += GRAVITY
        specific, field = world @ b.R
        return self.imu_sensor.read(t, specific, angular, field)

    def contacts(self) -> ContactSample:
        """Normal force on each foot, the mean over the last whole sample period.

        The sample periods are the intervals of 1/``contacts_rate`` between the publish
        instants; a reading between two instants gives the last whole period's (zeros before
        the first). A force sensor integrates over its sample period, as the accelerometer's
        reading is the mean acceleration since the last one. The force of the last physics
        step alone aliases impulsive events: when servos jerk the body, one stance foot can
        carry nothing in one step and twice its share in the next, with the body still. The
        mean is the contact impulse of the period over its length, so the six forces sum to
        the weight plus the mass times the mean vertical acceleration.
        """
        return ContactSample(self.t_ns, self._foot_mean.copy())

    def platform_angles(self) -> tuple[float, float]:
        """Actual ``(pitch, roll)`` of the tilting platform, rad (zeros without one)."""
        return self.platform.angles() if self.platform is not None else (0.0, 0.0)


def run(steps: int, config: SimConfig | None = None, robot: RobotInfo | None = None,
        controller: Callable[[Simulator], None] | None = None) -> RunLog:
    """Run headless for ``steps`` physics steps and collect every sample at its rate.

    Args:
        steps: physics steps.
        config: configuration (default: flat ground, 400 Hz).
        robot: robot (default: :func:`myrmex_sim.robot.load_robot_info`).
        controller: called before every step with the simulator (may command it).

    Raises:
        ModelError: no robot model.
    """
    from myrmex_sim.robot import load_robot_info

    cfg = config or SimConfig()
    info = robot or load_robot_info(cfg.urdf_path or None)
    log = RunLog()
    with Simulator(cfg, info) as sim:
        for _ in range(steps):
            if controller is not None:
                controller(sim)
            sim.step()
            if sim.due('joint_state_rate'):
                log.joints.append(sim.joint_state())
            if sim.due('imu_rate'):
                log.imu.append(sim.imu())
            if sim.due('ground_truth_rate'):
                log.truth.append(sim.ground_truth())
            if sim.due('contacts_rate'):
                log.contacts.append(sim.contacts())
    return log

