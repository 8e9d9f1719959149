"""Contact estimation per foot from proprioception: a normal force, a state and its events.

No ROS here. Two sources of the vertical ground reaction on each foot (N, ``base_link`` z):

* ``effort``: the joint torques the servos report (the simulator; Dynamixel present load;
  the HMI current read-back), through the leg statics ``F = -J^-T tau``
  (:func:`myrmex_kinematics.foot_forces`).
* ``tracking``: the position every servo reports, against where the servo itself is driving
  it. A position servo (the HMI "set speed" command) moves its set-point towards the command
  at the commanded speed (:func:`servo_setpoint`); pushed by the ground, the output lags that
  set-point, and the lag ``e = q_setpoint - q_measured`` read as the torque of a joint
  spring ``tau = k e`` (:func:`tracking_effort`) maps through the same statics to a foot
  force. ``k`` (``servo_stiffness``) is a property of the servo and its loop.

``auto`` uses the efforts of a leg where all three are finite and the tracking error
otherwise.

The state of each foot (:class:`FootContact`) has hysteresis in force and in time: a foot in
the air touches down when its force reaches ``touchdown_force`` in ``touchdown_ticks``
estimates in a row; a foot on the ground lifts off when its force stays below
``liftoff_force`` for ``liftoff_ticks`` estimates. A foot on the ground slips when it moves
against the other feet on the ground (:func:`slip_distances`): the distances between feet
that stand on rigid ground do not change, whatever the body does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import GaitError

if TYPE_CHECKING:
    from myrmex_kinematics import HexapodModel

__all__ = [
    'CONTACT_SOURCES',
    'ContactConfig',
    'ContactEstimate',
    'ContactEstimator',
    'FootContact',
    'ServoCommand',
    'normal_forces',
    'servo_setpoint',
    'slip_distances',
    'tracking_effort',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

CONTACT_SOURCES = ('effort', 'tracking', 'auto')


class FootContact(enum.IntEnum):
    """Contact state of one foot; the value is the code published in ``gait/foot_contacts``."""

    UNKNOWN = -1  #: no usable measurement for this leg
    AIR = 0       #: not touching the ground
    CONTACT = 1   #: on the ground
    SLIP = 2      #: on the ground and sliding against the other feet on the ground


@dataclass(frozen=True)
class ContactConfig:
    """Settings of the estimator (``gait_planner`` parameters ``contact_*``).

    Attributes:
        source: one of :data:`CONTACT_SOURCES`.
        touchdown_force: a foot in the air carrying at least this is touching down, N.
        liftoff_force: a foot on the ground carrying less than this is lifting off, N.
        touchdown_ticks: estimates in a row at or above ``touchdown_force`` for a touchdown.
        liftoff_ticks: estimates in a row below ``liftoff_force`` for a lift-off.
        servo_stiffness: joint stiffness of the position servos for the tracking source,
            N m/rad.
        tracking_deadband: joint errors within this are read as none (the encoder's
            resolution), rad.
        no_load_speed: the servos' speed for a command with speed 0, rad/s.
        slip_distance: a foot on the ground whose median distance to the other feet on the
            ground changes by more than this in one estimate slips, m.
    """

    source: str = 'auto'
    touchdown_force: float = 1.0
    liftoff_force: float = 0.5
    touchdown_ticks: int = 2
    liftoff_ticks: int = 2
    servo_stiffness: float = 100.0
    tracking_deadband: float = 0.0
    no_load_speed: float = 7.48  # rad/s: 60° in 0.14 s (HSR-5990TG at 7.4 V), as the parameter
    slip_distance: float = 0.002

    def __post_init__(self) -> None:
        errors = []
        if self.source not in CONTACT_SOURCES:
            errors.append(f'contact_source: {self.source!r} is not one of '
                          f'{", ".join(CONTACT_SOURCES)}')
        if not 0.0 <= self.liftoff_force <= self.touchdown_force < math.inf:
            errors.append(f'contact forces: need 0 <= liftoff_force ({self.liftoff_force!r}) '
                          f'<= touchdown_force ({self.touchdown_force!r})')
        if self.touchdown_ticks < 1 or self.liftoff_ticks < 1:
            errors.append('contact ticks: at least 1')
        for name in ('servo_stiffness', 'no_load_speed', 'slip_distance'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                errors.append(f'{name}: must be positive and finite, got {value!r}')
        if not (math.isfinite(self.tracking_deadband) and self.tracking_deadband >= 0.0):
            errors.append(f'tracking_deadband: must be non-negative, got '
                          f'{self.tracking_deadband!r}')
        if errors:
            raise GaitError('invalid contact configuration: ' + '; '.join(errors))


@dataclass(frozen=True)
class ServoCommand:
    """The joint command last sent to the servos (``joint_commands``).

    Attributes:
        stamp: when it was sent, s.
        position: ``(6, 3)`` rad.
        speed: ``(6, 3)`` rad/s, the speed each servo moves at (magnitude; 0: full speed).
    """

    stamp: float
    position: FloatArray
    speed: FloatArray


@dataclass(frozen=True)
class ContactEstimate:
    """The contact estimate of one tick.

    Attributes:
        state: ``(6,)`` :class:`FootContact` codes (int).
        force: ``(6,)`` estimated vertical ground reaction, N (NaN where unknown).
        source: ``(6,)`` the source used per leg (``'effort'``, ``'tracking'`` or ``''``).
        touchdown: legs that touched down at this tick.
        liftoff: legs that lifted off at this tick.
        slip: legs that started slipping at this tick.
    """

    state: NDArray[np.int64]
    force: FloatArray
    source: tuple[str, ...]
    touchdown: tuple[int, ...] = ()
    liftoff: tuple[int, ...] = ()
    slip: tuple[int, ...] = ()

    @property
    def on_ground(self) -> BoolArray:
        """``(6,)`` feet in contact (slipping or not)."""
        return np.asarray(self.state >= FootContact.CONTACT)


def normal_forces(model: HexapodModel, q: ArrayLike, effort: ArrayLike) -> FloatArray:
    """Vertical ground reaction ``(6,)`` N on each foot from joint torques ``(6, 3)`` N m."""
    from myrmex_kinematics import foot_forces

    return np.asarray(foot_forces(model, q, effort), dtype=float)[..., 2]


def servo_setpoint(start: ArrayLike, target: ArrayLike, speed: ArrayLike, elapsed: float,
                   no_load_speed: float) -> FloatArray:
    """Where a slewing servo's set-point is ``elapsed`` s after it got ``target``.

    The set-point moves from ``start`` towards ``target`` (rad, same shape) at ``speed``
    (rad/s; 0 means and faster is capped at ``no_load_speed``), and stops there.
    """
    s = np.abs(np.asarray(speed, dtype=float))
    s = np.where(s > 0.0, np.minimum(s, no_load_speed), no_load_speed)
    a = np.asarray(start, dtype=float)
    step = s * max(elapsed, 0.0)
    return np.asarray(a + np.clip(np.asarray(target, dtype=float) - a, -step, step))


def tracking_effort(q_measured: ArrayLike, q_setpoint: ArrayLike, stiffness: float,
                    deadband: float) -> FloatArray:
    """Joint torques ``(..., 3)`` N m read from the servos' position error.

    ``tau = k (q_setpoint - q_measured)``, errors within ``deadband`` (rad) read as 0 and
    the rest shrunk by it (an encoder's resolution is no force).
    """
    e = np.asarray(q_setpoint, dtype=float) - np.asarray(q_measured, dtype=float)
    e = np.sign(e) * np.maximum(np.abs(e) - deadband, 0.0)
    return np.asarray(stiffness * e)


def _rigid_fit(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares rotation R and translation t with ``b ~ a R^T + t`` (Kabsch)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, cb - ca @ R.T


def slip_distances(p_prev: ArrayLike, p_now: ArrayLike, grounded: ArrayLike) -> FloatArray:
    """How far each grounded foot moved against the other grounded feet, m, ``(6,)``.

    Feet on rigid ground move in ``base_link`` only by the body's own rigid motion. For each
    foot ``i`` on the ground in both samples (``grounded``), the rigid motion that best maps
    the *other* grounded feet from ``p_prev`` to ``p_now`` is fitted (least squares), and
    the distance of foot ``i`` from where that motion puts it is its slip: one sliding foot
    does not make the others slip. NaN for feet not grounded or with fewer than three others.
    """
    a = np.asarray(p_prev, dtype=float)
    b = np.asarray(p_now, dtype=float)
    g = np.asarray(grounded, dtype=bool) & np.all(np.isfinite(a), axis=1) & \
        np.all(np.isfinite(b), axis=1)
    out = np.full(len(a), math.nan)
    for i in np.flatnonzero(g):
        others = g.copy()
        others[i] = False
        if others.sum() >= 3:
            R, t = _rigid_fit(a[others], b[others])
            out[i] = float(np.linalg.norm(a[i] @ R.T + t - b[i]))
    return out


def _debounce(state: BoolArray, count: NDArray[np.int64], force: FloatArray,
              cfg: ContactConfig) -> tuple[BoolArray, NDArray[np.int64]]:
    """One step of the force and time hysteresis: returns the new on-ground flags and
    the counts of consecutive estimates that argue for a change."""
    with np.errstate(invalid='ignore'):
        wants = np.where(state, force < cfg.liftoff_force, force >= cfg.touchdown_force)
    wants &= np.isfinite(force)
    count = np.where(wants, count + 1, 0)
    needed = np.where(state, cfg.liftoff_ticks, cfg.touchdown_ticks)
    flip = count >= needed
    return np.asarray(state ^ flip), np.asarray(np.where(flip, 0, count))


@dataclass
class ContactEstimator:
    """Per-foot contact states, fed once per tick (:meth:`update`).

    Args:
        model: the robot.
        config: settings.
    """

    model: HexapodModel
    config: ContactConfig = field(default_factory=ContactConfig)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self, on_ground: ArrayLike | None = None) -> None:
        """Forget the history; feet start on the ground (standing) unless told otherwise."""
        self._ground = (np.ones(6, dtype=bool) if on_ground is None
                        else np.asarray(on_ground, dtype=bool).copy())
        self._count = np.zeros(6, dtype=np.int64)
        self._slipping = np.zeros(6, dtype=bool)
        self._feet_prev: FloatArray | None = None
        self._command: ServoCommand | None = None
        self._setpoint: FloatArray | None = None  # set-point when the command came, rad
        self.last = ContactEstimate(np.full(6, int(FootContact.UNKNOWN)),
                                    np.full(6, math.nan), ('',) * 6)

    def command(self, cmd: ServoCommand, q_measured: ArrayLike | None = None) -> None:
        """A new joint command went to the servos (the tracking source's reference).

        The servo set-point at its stamp is where the previous command had taken it (the
        measured joints for the first command, or the command itself if none).
        """
        cfg = self.config
        if self._command is not None and self._setpoint is not None:
            start = servo_setpoint(self._setpoint, self._command.position, self._command.speed,
                                   cmd.stamp - self._command.stamp, cfg.no_load_speed)
        elif q_measured is not None and np.all(np.isfinite(q_measured)):
            start = np.asarray(q_measured, dtype=float).copy()
        else:
            start = np.asarray(cmd.position, dtype=float).copy()
        self._setpoint = start
        self._command = cmd

    def setpoint(self, t: float) -> FloatArray | None:
        """The modelled servo set-points ``(6, 3)`` rad at ``t``, or ``None`` (no command)."""
        if self._command is None or self._setpoint is None:
            return None
        return servo_setpoint(self._setpoint, self._command.position, self._command.speed,
                              t - self._command.stamp, self.config.no_load_speed)

    def forces(self, t: float, q: FloatArray,
               effort: FloatArray | None) -> tuple[FloatArray, tuple[str, ...]]:
        """Vertical force per foot ``(6,)`` N and the source used per leg, at ``t``."""
        cfg = self.config
        have_effort = (np.zeros(6, dtype=bool) if effort is None
                       else np.all(np.isfinite(effort), axis=1))
        use_effort = have_effort if cfg.source != 'tracking' else np.zeros(6, dtype=bool)
        if cfg.source == 'effort':
            use_track = np.zeros(6, dtype=bool)
        else:
            use_track = ~use_effort
        force = np.full(6, math.nan)
        if use_effort.any():
            assert effort is not None
            force[use_effort] = normal_forces(self.model, q, np.where(
                np.isfinite(effort), effort, 0.0))[use_effort]
        sp = self.setpoint(t) if use_track.any() else None
        if sp is None:
            use_track[:] = False
        else:
            tau = tracking_effort(q, sp, cfg.servo_stiffness, cfg.tracking_deadband)
            force[use_track] = normal_forces(self.model, q, tau)[use_track]
        known = np.isfinite(force)
        source = tuple('effort' if use_effort[i] and known[i] else
                       'tracking' if use_track[i] and known[i] else '' for i in range(6))
        return force, source

    def update(self, t: float, q_measured: ArrayLike | None,
               effort: ArrayLike | None = None) -> ContactEstimate:
        """The estimate at ``t`` from the measured joints ``(6, 3)`` rad and, if known, the
        joint torques ``(6, 3)`` N m; legs without a usable measurement are UNKNOWN and
        keep their state."""
        from myrmex_kinematics import fk

        if q_measured is None:
            self.last = ContactEstimate(np.full(6, int(FootContact.UNKNOWN)),
                                        np.full(6, math.nan), ('',) * 6)
            return self.last
        q = np.asarray(q_measured, dtype=float)
        q_ok = np.all(np.isfinite(q), axis=1)
        q_safe = np.where(q_ok[:, None], q, self.model.q_stand)
        tau = None if effort is None else np.where(q_ok[:, None],
                                                   np.asarray(effort, dtype=float), math.nan)
        force, source = self.forces(t, q_safe, tau)
        force[~q_ok] = math.nan
        before = self._ground.copy()
        self._ground, self._count = _debounce(self._ground, self._count, force, self.config)
        feet = np.asarray(fk(self.model, q_safe), dtype=float)
        feet[~q_ok] = math.nan
        slipping = np.zeros(6, dtype=bool)
        if self._feet_prev is not None:
            with np.errstate(invalid='ignore'):
                slipping = slip_distances(self._feet_prev, feet, before & self._ground) \
                    > self.config.slip_distance
        self._feet_prev = feet
        started = slipping & ~self._slipping
        self._slipping = slipping
        state = np.where(self._ground, int(FootContact.CONTACT), int(FootContact.AIR))
        state[slipping] = int(FootContact.SLIP)
        state[~np.isfinite(force)] = int(FootContact.UNKNOWN)
        self.last = ContactEstimate(
            state=np.asarray(state, dtype=np.int64), force=force, source=source,
            touchdown=tuple(int(i) for i in np.flatnonzero(self._ground & ~before)),
            liftoff=tuple(int(i) for i in np.flatnonzero(before & ~self._ground)),
            slip=tuple(int(i) for i in np.flatnonzero(started)))
        return self.last

    @property
    def on_ground(self) -> BoolArray:
        """``(6,)`` the feet the hysteresis has on the ground (unknown legs keep theirs)."""
        return self._ground.copy()
