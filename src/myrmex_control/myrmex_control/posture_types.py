"""The posture controller's data: its inputs, settings, state between ticks and output.

Frames and units as in :mod:`myrmex_control.posture`: REP-103 ``base_link``, metres,
radians, seconds, newtons; leg arrays ``(6, 3)`` in leg order 1..6, columns
``[thigh, femur, tibia]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'CONTROL_MODES',
    'INPUT_KEYS',
    'JOINT_NAMES',
    'WBK_FORMS',
    'BodyPoseRef',
    'BodyTwist',
    'ImuAttitude',
    'JointSample',
    'PostureCommand',
    'PostureConfig',
    'PostureInputs',
    'PostureState',
    'PostureStatus',
    'SwingTargets',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

JOINTS = ('thigh', 'femur', 'tibia')
JOINT_NAMES: tuple[str, ...] = tuple(f'leg{i}_{j}' for i in range(1, 7) for j in JOINTS)
JOINT_INDEX = {name: (k // 3, k % 3) for k, name in enumerate(JOINT_NAMES)}
INPUT_KEYS = ('imu', 'joint_states', 'swing_targets', 'body_twist', 'body_pose')
WBK_FORMS = ('paper', 'exact', 'position')
#: ``paper``: the paper's method (attitude and height laws only, height over the mean of the
#: stance feet); ``adaptive``: also load sharing between the stance feet and the body height
#: over the ground plane of the stance feet with clearance (:mod:`myrmex_control.posture`).
CONTROL_MODES = ('paper', 'adaptive')


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class ImuAttitude:
    """Body attitude from ``imu/data``: stamp (s), roll and pitch (rad) of base_link vs gravity.

    ``rate`` is the body's angular velocity (3,) rad/s in base_link (``angular_velocity``), or
    None when the message has none.
    """

    stamp: float
    roll: float
    pitch: float
    rate: FloatArray | None = None


@dataclass(frozen=True)
class JointSample:
    """``joint_states``: stamp (s), positions (6, 3) rad and efforts (6, 3) N m.

    ``effort`` is None when the message does not carry an effort for every joint.
    """

    stamp: float
    q: FloatArray
    effort: FloatArray | None = None


@dataclass(frozen=True)
class SwingTargets:
    """``gait/swing_targets``: stamp (s) and joint name -> target angle (rad) of swing legs."""

    stamp: float
    targets: Mapping[str, float]


@dataclass(frozen=True)
class BodyTwist:
    """``gait/body_twist``: stamp (s), linear (3,) m/s and angular (3,) rad/s in base_link."""

    stamp: float
    linear: FloatArray
    angular: FloatArray


@dataclass(frozen=True)
class BodyPoseRef:
    """``body_pose``: stamp (s), body height (m) above the feet, roll and pitch references (rad).

    A non-finite height means "keep the configured default height".
    """

    stamp: float
    height: float
    roll: float
    pitch: float


@dataclass(frozen=True)
class PostureInputs:
    """The latest sample of every input, or ``None`` for an input never received."""

    imu: ImuAttitude | None = None
    joint_states: JointSample | None = None
    swing_targets: SwingTargets | None = None
    body_twist: BodyTwist | None = None
    body_pose: BodyPoseRef | None = None

    def stamps(self) -> dict[str, float | None]:
        """Header stamp (s) of every input used, keyed by :data:`INPUT_KEYS`."""
        return {k: (None if getattr(self, k) is None else getattr(self, k).stamp)
                for k in INPUT_KEYS}


# --------------------------------------------------------------------------- config, state, output


@dataclass(frozen=True)
class PostureConfig:
    """Controller settings (the node builds this from its parameter table).

    Attributes:
        period: control period T_s (s).
        k_pitch, k_roll: attitude gains, fraction of the error removed per
            ``gain_reference_period`` (the paper's law; ``paper`` mode).
        adaptive_k_pitch, adaptive_k_roll: the same in ``adaptive`` mode.
        gain_reference_period: period (s) the gains refer to (the paper's 0.075 s).
        k_height: height gain, same convention as the attitude gains.
        default_height: body height reference (m) until a ``body_pose`` arrives.
        max_body_rate: limit of the attitude correction rate per axis (rad/s).
        max_body_speed: limit of the norm of the body translation rate (m/s).
        wbk_form: ``paper``, ``exact`` or ``position`` (see the module docstring).
        attitude_control: False disables roll/pitch correction (the "without control" runs).
        height_control: False disables the height correction.
        imu_timeout, joint_states_timeout, gait_timeout, body_pose_timeout: staleness limits (s);
            0 disables the check for that input.
        max_backoff: how many times an infeasible stance step is halved before holding.
        swing_correction: carry the attitude and height corrections into the swing targets.
        control_mode: ``paper`` or ``adaptive`` (:data:`CONTROL_MODES`).
        load_gain: admittance of a stance foot along gravity, m/s per N of
            (desired share - measured normal force) (``adaptive``).
        load_deadband: force error (N) below which a stance foot is not moved.
        max_load_rate: limit of a stance foot's admittance speed (m/s).
        max_load_offset: limit of a stance foot's accumulated admittance offset since its
            touchdown (m).
        foot_clearance: least height (m) of base_link over the highest stance foot along
            gravity (``adaptive``).
        hip_clearance: least height (m) of every coxa's lowest point over the plane of the
            stance feet (``adaptive``).
        max_height: the clearances raise the height reference up to this (m).
        max_raise_rate: the clearances' raise of the height reference changes at most this
            fast (m/s).
        gyro_damping: ``adaptive``: the fraction of the measured roll and pitch rates (from
            the gyro) taken off the commanded correction rates.
    """

    period: float = 0.075
    k_pitch: float = 0.25
    k_roll: float = 0.5
    adaptive_k_pitch: float = 0.75
    adaptive_k_roll: float = 0.9
    gain_reference_period: float = 0.075
    k_height: float = 0.25
    default_height: float = 0.1
    max_body_rate: float = 0.6
    max_body_speed: float = 0.15
    wbk_form: str = 'exact'
    attitude_control: bool = True
    height_control: bool = True
    imu_timeout: float = 0.1
    joint_states_timeout: float = 0.1
    gait_timeout: float = 0.5
    body_pose_timeout: float = 0.0
    max_backoff: int = 4
    swing_correction: bool = True
    control_mode: str = 'paper'
    load_gain: float = 0.005
    load_deadband: float = 3.0
    max_load_rate: float = 0.03
    max_load_offset: float = 0.03
    foot_clearance: float = 0.0
    hip_clearance: float = 0.0
    max_height: float = 0.14
    max_raise_rate: float = 0.02
    gyro_damping: float = 0.0

    def attitude_gains(self) -> tuple[float, float]:
        """``(k_pitch, k_roll)`` of the control mode."""
        if self.control_mode == 'adaptive':
            return self.adaptive_k_pitch, self.adaptive_k_roll
        return self.k_pitch, self.k_roll

    def __post_init__(self) -> None:
        if self.control_mode not in CONTROL_MODES:
            msg = f'control_mode: {self.control_mode!r} is not one of {", ".join(CONTROL_MODES)}'
            raise ValueError(msg)
        if self.wbk_form not in WBK_FORMS:
            msg = f'wbk_form: {self.wbk_form!r} is not one of {", ".join(WBK_FORMS)}'
            raise ValueError(msg)
        if not self.period > 0.0:
            msg = f'period: must be > 0, got {self.period!r}'
            raise ValueError(msg)


def _identity_corrections() -> tuple[FloatArray, FloatArray]:
    return np.broadcast_to(np.eye(3), (6, 3, 3)).copy(), np.zeros((6, 3))


@dataclass(frozen=True)
class PostureState:
    """Core state between ticks.

    Attributes:
        q_cmd: the last joint command (6, 3) rad, or None before the first.
        swing_mask: (6,) legs in swing at the last tick.
        correction: per leg, the map ``p -> A p + b`` (``A`` (6, 3, 3), ``b`` (6, 3) m) of
            base_link points through the attitude and height corrections made since the leg
            lifted off (identity for stance legs).
        load_offset: (6,) m, each stance foot's admittance displacement along gravity since
            its touchdown (up positive; 0 for swing legs).
        height_raise: m, how far the clearances raise the height reference now.
    """

    q_cmd: FloatArray | None = None
    swing_mask: BoolArray = field(default_factory=lambda: np.zeros(6, dtype=bool))
    correction: tuple[FloatArray, FloatArray] = field(default_factory=_identity_corrections)
    load_offset: FloatArray = field(default_factory=lambda: np.zeros(6))
    height_raise: float = 0.0


@dataclass(frozen=True)
class PostureStatus:
    """What happened in a tick, for logs and diagnostics.

    Attributes:
        held: the command repeats the previous one (inputs missing or stale).
        stale: names of the stale or missing inputs.
        unreachable: the stance motion was shortened or refused to stay in the workspace.
        clamped: joint names of swing targets clamped to the joint limits.
        messages: human-readable reasons, one per fault.
    """

    held: bool = False
    stale: tuple[str, ...] = ()
    unreachable: bool = False
    clamped: tuple[str, ...] = ()
    messages: tuple[str, ...] = ()


@dataclass(frozen=True)
class PostureCommand:
    """Output of one tick.

    Attributes:
        stamp: tick time (s), the header stamp of the published joint command.
        q: joint position command (6, 3) rad, or None if nothing can be commanded yet.
        qdot: joint velocity command (6, 3) rad/s.
        stance: (6,) bool, legs in stance this tick.
        margin: stability margin S_M (m) of the CoG projection in the stance support polygon
            (negative outside); NaN if fewer than three legs are in stance.
        roll_error, pitch_error: reference minus measured attitude (rad).
        height: estimated body height above the stance feet along gravity (m).
        input_stamps: header stamps (s) of the inputs used, keyed by :data:`INPUT_KEYS`.
        status: faults of this tick.
        foot_force: (6,) N, measured normal force of each foot along gravity (NaN: unknown
            or not computed: ``paper`` mode, no efforts).
        load_share: (6,) N, each stance foot's desired share of that load (NaN for swing
            legs or when not computed).
    """

    stamp: float
    q: FloatArray | None
    qdot: FloatArray
    stance: BoolArray
    margin: float
    roll_error: float
    pitch_error: float
    height: float
    input_stamps: Mapping[str, float | None]
    status: PostureStatus
    foot_force: FloatArray = field(default_factory=lambda: np.full(6, np.nan))
    load_share: FloatArray = field(default_factory=lambda: np.full(6, np.nan))
