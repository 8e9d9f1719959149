"""The gait planner's settings and its inputs and outputs per tick (no ROS)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import enum
import math

import numpy as np
from numpy.typing import NDArray

from .contact import ContactConfig
from .errors import GaitError
from .gait_pattern import GAITS, MIN_DUTY_FACTOR
from .swing import SwingSettings

__all__ = [
    'SWING_MODES',
    'TOUCHDOWN_REFERENCES',
    'BodyTwist',
    'GaitConfig',
    'GaitMode',
    'GaitStatus',
    'SwingTargets',
    'VelocityCommand',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TOUCHDOWN_REFERENCES = ('lift_off', 'stance_plane')
#: How a swing ends: on the predefined curve (the paper) or where the foot meets the ground.
SWING_MODES = ('paper', 'reactive')

_JOINTS = ('thigh', 'femur', 'tibia')


class GaitMode(enum.Enum):
    """What the planner is doing."""

    STANDING = 'standing'    #: all six legs in stance, zero twist
    WALKING = 'walking'      #: the pattern runs with the commanded twist
    STOPPING = 'stopping'    #: no command: twist to zero, re-centre the feet, then stand
    SWITCHING = 'switching'  #: a new pattern is pending: twist to zero, land every leg


@dataclass(frozen=True)
class GaitConfig:
    """Planner settings (the ``gait_planner`` parameters; see ``gait_params.py``).

    Attributes:
        gait: pattern, one of :data:`GAITS`.
        duty_factors: support fraction per gait name.
        cycle_time: T_c, s.
        stride_length: longest foot travel during one stance, m (<= 0.1, the paper's).
        step_height: lift above the PEP-AEP chord at mid-swing, m.
        max_speed: limit of ``|(vx, vy)|``, m/s.
        max_yaw_rate: limit of ``|wz|``, rad/s.
        max_accel: linear acceleration limit of the published twist, m/s^2.
        max_yaw_accel: yaw acceleration limit of the published twist, rad/s^2.
        cmd_timeout: a command older than this is ignored (stop), s.
        settle_tolerance: a foot this close to its neutral point (horizontally) needs no
            re-centring step when stopping, m.
        knots: samples of the swing curve solved by the IK (the paper's n_s).
        touchdown_depth: the AEP lies this far below its reference height, m; 0 by default:
            with stiff position servos a foot aimed below the ground lifts the body when it
            lands (1 mm made it hop at tripod switches on flat ground).
        touchdown_reference: the AEP's reference height, one of
            :data:`TOUCHDOWN_REFERENCES`: ``lift_off`` (the PEP's height) or
            ``stance_plane`` (the plane of the measured feet on the ground at lift-off, at
            ``AEP_xy``).
        touchdown_tolerance: where the contact estimator knows nothing (no efforts and no
            joint commands heard), a landing foot measured this close above its AEP (or
            lower) is down, m.
        liftoff_wait: longest time a lift-off in the tick of a touchdown waits for the
            landing feet, s; then the legs lift anyway and it is reported; 0: no waiting.
        touchdown_window: a landing foot measured further than this from its AEP (above or
            below) is not waited for, m.
        lead_time: the swing targets of a tick are the plan this far ahead of the tick, s
            (past the touchdown: the landed foot carried back by the twist). Set to the
            posture controller's period, in which its servos move to each command, the feet
            follow the plan instead of one period behind it and the last command of a swing
            is its touchdown point; 0 (default): the plan at the tick, as in the paper.
        deadband_speed: commands below this speed count as zero, m/s.
        deadband_yaw: yaw rates below this count as zero, rad/s.
        max_step_dt: longest time step integrated at once (a stalled clock), s.
        swing_mode: one of :data:`SWING_MODES`: ``paper`` (the predefined curve, landing
            when the swing time is over) or ``reactive`` (:mod:`myrmex_control.swing`: the
            swing ends at contact, searches down, retries when blocked).
        swing: settings of the reactive swing.
        contact: settings of the contact estimator.
        max_step_height: the reactive swing's step height grows with the height differences
            of the last ``foothold_memory`` footholds up to this, m.
        foothold_memory: footholds remembered for the step height.
        reactive_wait: in ``reactive`` mode, the longest a lift-off waits for a landing leg
            that is still searching, s.
        liftoff_margin: in ``reactive`` mode, legs lift only while the loaded feet that stay
            down hold the centre of mass this far inside their polygon (or after
            ``reactive_wait``), m.
        swing_on_tracking: in ``reactive`` mode, let an estimate from the tracking error end
            swings; off, the swings are reactive only while every foot's estimate comes
            from the efforts (the paper's swing otherwise).
    """

    gait: str = 'tripod'
    duty_factors: Mapping[str, float] = field(default_factory=lambda: {
        'tripod': 0.5, 'ripple': 2 / 3, 'wave': 5 / 6})
    cycle_time: float = 1.5
    stride_length: float = 0.1
    step_height: float = 0.03
    max_speed: float = 0.06
    max_yaw_rate: float = 0.3
    max_accel: float = 0.3
    max_yaw_accel: float = 1.5
    cmd_timeout: float = 0.5
    settle_tolerance: float = 0.006
    knots: int = 9
    touchdown_depth: float = 0.0
    touchdown_reference: str = 'lift_off'
    touchdown_tolerance: float = 0.0005
    touchdown_window: float = 0.005
    liftoff_wait: float = 0.1
    lead_time: float = 0.0
    deadband_speed: float = 1e-3
    deadband_yaw: float = 1e-3
    max_step_dt: float = 0.1
    swing_mode: str = 'paper'
    swing: SwingSettings = field(default_factory=SwingSettings)
    contact: ContactConfig = field(default_factory=ContactConfig)
    max_step_height: float = 0.06
    foothold_memory: int = 6
    reactive_wait: float = 0.8
    liftoff_margin: float = 0.01
    swing_on_tracking: bool = False

    def __post_init__(self) -> None:
        errors = []
        if self.gait not in GAITS:
            errors.append(f'gait: {self.gait!r} is not one of {", ".join(GAITS)}')
        for name in GAITS:
            beta = self.duty_factors.get(name)
            if beta is None or not MIN_DUTY_FACTOR[name] - 1e-9 <= beta < 1.0:
                errors.append(f'{name}_duty_factor: {beta!r} must be in '
                              f'[{MIN_DUTY_FACTOR[name]:.4g}, 1)')
        positive = ('cycle_time', 'stride_length', 'max_accel', 'max_yaw_accel',
                    'cmd_timeout', 'settle_tolerance', 'max_step_dt')
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                errors.append(f'{name}: must be positive and finite, got {value!r}')
        for name in ('step_height', 'max_speed', 'max_yaw_rate', 'deadband_speed',
                     'deadband_yaw', 'touchdown_depth', 'lead_time', 'max_step_height',
                     'reactive_wait', 'liftoff_wait', 'liftoff_margin', 'touchdown_tolerance',
                     'touchdown_window'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                errors.append(f'{name}: must be non-negative and finite, got {value!r}')
        if self.touchdown_reference not in TOUCHDOWN_REFERENCES:
            errors.append(f'touchdown_reference: {self.touchdown_reference!r} is not one of '
                          f'{", ".join(TOUCHDOWN_REFERENCES)}')
        if self.swing_mode not in SWING_MODES:
            errors.append(f'swing_mode: {self.swing_mode!r} is not one of '
                          f'{", ".join(SWING_MODES)}')
        if self.foothold_memory < 1:
            errors.append(f'foothold_memory: at least 1, got {self.foothold_memory}')
        if self.knots < 3:
            errors.append(f'knots: at least 3, got {self.knots}')
        if errors:
            raise GaitError('invalid gait configuration: ' + '; '.join(errors))

    @property
    def duty_factor(self) -> float:
        """Duty factor of the selected gait."""
        return float(self.duty_factors[self.gait])

    def pattern_key(self) -> tuple[str, float, float]:
        """The settings that define the phase pattern (changed only between swings)."""
        return (self.gait, self.duty_factor, self.cycle_time)


@dataclass(frozen=True)
class VelocityCommand:
    """A ``cmd_vel`` sample.

    Attributes:
        stamp: time it was received, s (same clock as ``t`` of :meth:`GaitPlanner.step`).
        vx, vy: body velocity in base_link, m/s.
        wz: yaw rate, rad/s.
    """

    stamp: float
    vx: float
    vy: float
    wz: float

    def __post_init__(self) -> None:
        values = (self.stamp, self.vx, self.vy, self.wz)
        if not all(math.isfinite(v) for v in values):
            msg = (f'cmd_vel: non-finite command (vx {self.vx!r}, vy {self.vy!r}, '
                   f'wz {self.wz!r})')
            raise GaitError(msg)


@dataclass(frozen=True)
class SwingTargets:
    """Joint targets of the legs in swing at one tick.

    Attributes:
        mask: ``(6,)`` bool, legs in swing.
        position: ``(6, 3)`` rad, targets (meaningful where ``mask``).
        velocity: ``(6, 3)`` rad/s, target velocities (meaningful where ``mask``).
    """

    mask: BoolArray
    position: FloatArray
    velocity: FloatArray

    def joint_names(self) -> list[str]:
        """Names of the swing legs' joints, in leg order."""
        return [f'leg{i + 1}_{j}' for i in range(6) if self.mask[i] for j in _JOINTS]

    def positions(self) -> list[float]:
        """Targets of :meth:`joint_names`, rad."""
        return [float(x) for x in self.position[self.mask].reshape(-1)]

    def velocities(self) -> list[float]:
        """Target velocities of :meth:`joint_names`, rad/s."""
        return [float(x) for x in self.velocity[self.mask].reshape(-1)]


@dataclass(frozen=True)
class BodyTwist:
    """Body motion the stance legs must produce, in base_link.

    Attributes:
        linear: ``(3,)`` m/s (z is always 0).
        angular: ``(3,)`` rad/s (x, y are always 0).
    """

    linear: FloatArray
    angular: FloatArray


@dataclass(frozen=True)
class GaitStatus:
    """What the last step did, for logs and diagnostics.

    Attributes:
        mode: current :class:`GaitMode`.
        phase: gait phase, cycles in ``[0, 1)``.
        swing: ``(6,)`` legs in swing.
        lifted: legs that lifted off in this step.
        landed: legs that touched down in this step.
        limited: the command was limited (speed, yaw rate or stride).
        stale_command: no fresh command.
        liftoff_held: s, how long the pending lift-off has waited for the landing feet to
            be down (0 when none waits).
        messages: human-readable problems of this step (shortened or skipped swings).
        no_ground: legs in the air that searched down to ``search_depth`` and found no
            ground (reactive mode).
        swing_mode: the swing new swings get: ``reactive`` only with ``swing_mode``
            reactive and a contact estimate swings may end on (see ``swing_on_tracking``).
    """

    mode: GaitMode = GaitMode.STANDING
    phase: float = 0.0
    swing: BoolArray = field(default_factory=lambda: np.zeros(6, dtype=bool))
    lifted: tuple[int, ...] = ()
    landed: tuple[int, ...] = ()
    limited: bool = False
    stale_command: bool = True
    liftoff_held: float = 0.0
    messages: tuple[str, ...] = ()
    no_ground: tuple[int, ...] = ()
    swing_mode: str = 'paper'


