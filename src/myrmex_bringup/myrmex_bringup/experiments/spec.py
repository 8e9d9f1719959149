"""The paper's experiments as data: scenario, parameters, reference schedule, duration.

Times are seconds of sim time from the driver's first tick; angles radians; lengths metres.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import math
from typing import Any

__all__ = ['EXPERIMENTS', 'Experiment', 'Run', 'Setpoint']

DEG = math.pi / 180.0
T_S = 0.075  # the paper's control period (s)
WALK_SPEED = 0.06  # m/s (Section VI-B)


@dataclass(frozen=True)
class Setpoint:
    """What the driver publishes at one instant (``None``: nothing on that topic).

    Attributes:
        cmd_vel: (vx m/s, vy m/s, wz rad/s) for the gait planner.
        body_pose: (height m, roll rad, pitch rad) reference of the posture controller.
        swing_targets: joint name -> angle (rad) of the legs held in swing (replaces the planner).
        body_twist: (vx, vy, vz m/s, wx, wy, wz rad/s) in base_link (replaces the planner).
    """

    cmd_vel: tuple[float, float, float] | None = None
    body_pose: tuple[float, float, float] | None = None
    swing_targets: Mapping[str, float] | None = None
    body_twist: tuple[float, float, float, float, float, float] | None = None


Schedule = Callable[[float], Setpoint]


@dataclass(frozen=True)
class Run:
    """One run of the graph within an experiment.

    Attributes:
        label: short name of the run (``control``, ``no_control``, ...).
        scenario: simulator scenario.
        duration: sim seconds to run after the settle time.
        schedule: the references over time.
        settle: sim seconds standing still before ``schedule`` starts (t = 0 after it).
        sim: extra parameters of the ``sim`` node.
        overrides: per node name, parameter overrides.
        gait: start the gait planner (False: the driver publishes the planner's topics).
    """

    label: str
    scenario: str
    duration: float
    schedule: Schedule
    settle: float = 1.0
    sim: Mapping[str, Any] = field(default_factory=dict)
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    gait: bool = True


@dataclass(frozen=True)
class Experiment:
    """One experiment command (``experiments <name>``).

    Attributes:
        name: command name and output folder.
        figure: the paper's figure it reproduces.
        description: one line.
        runs: the runs, in order.
        kind: which metrics and plot apply (``steps``, ``trajectory``, ``platform``,
            ``blocks``, ``walk``).
        params: experiment-specific numbers the metrics need (e.g. when a disturbance stops).
    """

    name: str
    figure: str
    description: str
    runs: tuple[Run, ...]
    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- schedules

STEP_AXES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
STEP_COUNT = 10
STEP_HOLD = 0.75  # s between the outward and the return ramp, and after it


def step_phase(t: float) -> tuple[int, float]:
    """For the step experiments: (axis index 0..5 or -1 when done, signed rate factor)."""
    ramp = STEP_COUNT * T_S
    block = 2 * ramp + 2 * STEP_HOLD
    k = int(t // block)
    if t < 0 or k >= len(STEP_AXES):
        return -1, 0.0
    tau = t - k * block
    if tau < ramp:
        return k, 1.0
    if ramp + STEP_HOLD <= tau < 2 * ramp + STEP_HOLD:
        return k, -1.0
    return k, 0.0


def steps_schedule(t: float) -> Setpoint:
    """Figs. 6-7: 1 mm or 1 deg per T_s along/about each axis, 10 steps out, 10 back."""
    axis, sign = step_phase(t)
    twist = [0.0] * 6
    if axis >= 0 and sign != 0.0:
        rate = (0.001 / T_S) if axis < 3 else (1.0 * DEG / T_S)
        twist[axis] = sign * rate
    return Setpoint(swing_targets={}, body_twist=tuple(twist))  # type: ignore[arg-type]


def steps_duration() -> float:
    """Sim seconds the step experiment needs."""
    return len(STEP_AXES) * (2 * STEP_COUNT * T_S + 2 * STEP_HOLD)


def trajectory_reference(t: float) -> tuple[float, float]:
    """Fig. 9: (roll, pitch) reference (rad): steps and ramps of a few degrees, then a sine."""
    pitch = 0.0
    roll = 0.0
    if 1.0 <= t < 4.0:
        pitch = 6 * DEG
    elif 4.0 <= t < 7.0:
        pitch = -6 * DEG
    elif 7.0 <= t < 10.0:
        roll = 6 * DEG
    elif 10.0 <= t < 13.0:
        roll = -6 * DEG
    elif 13.0 <= t < 21.0:
        pitch = 5 * DEG * math.sin(2 * math.pi * (t - 13.0) / 4.0)
        roll = 5 * DEG * math.sin(2 * math.pi * (t - 13.0) / 8.0)
    return roll, pitch


def still(gait: bool = False) -> Schedule:
    """Keep the robot standing on six legs, references level.

    With ``gait`` the planner is told to stand (zero cmd_vel); without, the driver publishes
    the planner's topics itself (no swing legs, zero body twist).
    """
    def schedule(t: float) -> Setpoint:
        if gait:
            return Setpoint(cmd_vel=(0.0, 0.0, 0.0))
        return Setpoint(swing_targets={}, body_twist=(0.0,) * 6)
    return schedule


def walk(speed: float = WALK_SPEED, start: float = 0.0) -> Schedule:
    """Walk forward at ``speed`` (m/s) from ``start`` (s), references level."""
    def schedule(t: float) -> Setpoint:
        return Setpoint(cmd_vel=(speed if t >= start else 0.0, 0.0, 0.0))
    return schedule


def held_swing(legs: tuple[int, ...], angles: Mapping[str, float]) -> Schedule:
    """Keep ``legs`` (1..6) in swing at the given joint angles, no body motion."""
    targets = {name: value for name, value in angles.items()
               if int(name[3]) in legs}

    def schedule(t: float) -> Setpoint:
        return Setpoint(swing_targets=targets, body_twist=(0.0,) * 6)
    return schedule


def _trajectory(t: float) -> Setpoint:
    roll, pitch = trajectory_reference(t)
    return Setpoint(body_pose=(math.nan, roll, pitch), swing_targets={},
                    body_twist=(0.0,) * 6)


NO_CONTROL = {'posture_controller': {'attitude_control': False}}


def _walk_runs(scenario: str, duration: float) -> tuple[Run, ...]:
    return (Run('control', scenario, duration, walk()),
            Run('no_control', scenario, duration, walk(), overrides=NO_CONTROL))


EXPERIMENTS: dict[str, Experiment] = {}


def _register(exp: Experiment) -> None:
    EXPERIMENTS[exp.name] = exp


_register(Experiment(
    'steps', 'Figs. 6-7', '1 mm / 1 deg per 75 ms along and about each axis, six stance legs',
    (Run('steps', 'flat', steps_duration(), steps_schedule, gait=False,
         overrides={'posture_controller': {'attitude_control': False,
                                           'height_control': False}}),),
    'steps'))
_register(Experiment(
    'trajectory', 'Fig. 9', 'pitch and roll reference trajectories, six stance legs',
    (Run('trajectory', 'flat', 22.0, _trajectory, gait=False),), 'trajectory'))
_register(Experiment(
    'platform_six', 'Fig. 10(a)', 'tilting platform +-20 deg alpha / +-10 deg beta, six legs',
    (Run('platform_six', 'platform6', 0.0, still(), gait=False),), 'platform', {'legs': 6}))
_register(Experiment(
    'platform_three', 'Fig. 10(b)', 'tilting platform, three stance legs (1, 3, 5)',
    (Run('platform_three', 'platform3', 0.0, still(), gait=False),), 'platform',
    {'legs': 3}))
_register(Experiment(
    'blocks', 'Fig. 11', 'blocks d1-d7 inserted and removed under single legs',
    (Run('blocks', 'blocks', 0.0, still(), gait=False),), 'blocks'))
for _t in 'abcd':
    _register(Experiment(
        f'terrain_{_t}', 'Fig. 14', f'walking at 0.06 m/s over terrain {_t.upper()} of Table 2, '
        'with and without posture control', _walk_runs(f'table2_{_t.upper()}', 0.0), 'walk'))
_register(Experiment(
    'walk_flat', 'Sec. VI-A', 'walking 0.5 m on flat ground at 0.06 m/s with posture control',
    (Run('control', 'flat', 0.5 / WALK_SPEED, walk()),), 'walk'))
_register(Experiment(
    'demo', 'Fig. 14(A)', 'from flat ground 0.5 m before terrain A onto it and across it, '
    'with posture control (make demo)',
    (Run('control', 'table2_A', 0.0, walk(),
         overrides={'gait_planner': {'swing_mode': 'reactive'},
                    'posture_controller': {'control_mode': 'adaptive'}}),), 'walk'))
