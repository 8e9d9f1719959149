"""Gait and leg-trajectory planner: ``cmd_vel`` -> swing-leg joint targets + body twist.

The planner (:class:`GaitPlanner`) composes the phase windows of the patterns
(:mod:`myrmex_control.gait_pattern`), the contact estimate of every foot
(:mod:`myrmex_control.contact`, fed once per step), the swing (the paper's joint polynomial,
or the reactive state machine of :mod:`myrmex_control.swing`, ``swing_mode``) and the
geometry of footholds (:mod:`myrmex_control.gait_geometry`); settings and messages are in
:mod:`myrmex_control.gait_types`.

Frames and units: REP-103 ``base_link`` (x forward, y left, z up), metres, radians, seconds.
Leg arrays are ``(6, 3)`` in leg order 1..6 (1-3 right front/middle/rear, 4-6 left), joint
columns ``[thigh, femur, tibia]``. Time ``t`` is passed in (the node's clock, sim time in
sim); nothing here reads a clock.

Gait patterns (:data:`PATTERNS`): each leg ``i`` has a phase offset ``o_i``; with the gait
phase ``phi`` (advancing by ``dt / cycle_time``) and duty factor ``beta`` (support fraction
``T_sp / T_c``, the text's definition; eq. (28) of the paper prints ``T_ip / T_c``), leg ``i``
is in swing while ``frac(phi - o_i) < 1 - beta``. Minimum duty factors keep at most one leg
of every adjacent pair (same-side neighbours and the left/right pair of a segment) in the air:

=========  =====================================  ============  =====================
gait       swing order (offsets)                  min. beta     legs in swing at once
=========  =====================================  ============  =====================
tripod     {1, 3, 5} at 0, {2, 4, 6} at 1/2       1/2           3 (exactly, at 1/2)
ripple     3, 4, 2, 6, 1, 5 at k/6 (0, 1/6, ...)  2/3           2 (one per side)
wave       3, 2, 1, 6, 5, 4 at k/6                5/6           1
=========  =====================================  ============  =====================

One planner step, :meth:`GaitPlanner.step` ``(t, cmd, measured_q, measured_effort) ->
(swing, twist)``:

1. The command (``vx, vy`` m/s, ``wz`` rad/s in ``base_link``) is dropped if older than
   ``cmd_timeout``; it is limited to ``max_speed`` / ``max_yaw_rate`` and so that no foot
   travels more than ``stride_length`` during a stance; the published twist follows it with
   the acceleration limits, and when a pattern starts (from standing or after a switch) with
   a linear ramp over the first stance, so that the legs starting their stance at neutral
   travel half a stride, like every later stance.
2. The phase advances; a leg whose swing window opens *lifts off*: its PEP is its measured
   foot (FK of ``measured_q``; the planner's own prediction if there is no measurement),
   its AEP is where the foot must touch down so that, carried back by the expected body
   twist ``xi`` for one stance ``T_sp``, it passes its neutral point (the model's
   ``p_base_foot_stand``) at mid-stance: ``AEP_xy = exp(+xi T_sp / 2) neutral_xy`` (exact
   planar rigid motion, so turning and sideways walking work). Its height
   (``touchdown_reference``): ``lift_off`` (default) gives ``AEP_z = PEP_z -
   touchdown_depth``; ``stance_plane`` puts it ``touchdown_depth`` below the plane fitted by
   least squares through the measured feet on the ground at that tick (every leg not in the
   air, this one at its PEP), evaluated at ``AEP_xy``, so that on a gradient the foot is
   aimed at the slope the other feet stand on, from the encoders alone (with fewer than
   three feet on the ground, or collinear ones, it falls back to ``lift_off``).
   The foot curve and its joint polynomial are :mod:`myrmex_control.trajectory`'s; a swing
   that cannot be solved is shortened towards PEP, then lowered, and if still impossible the
   leg stays in stance (more support is always safe) and the failure is reported.
   ``swing_mode: reactive``: the swing is :mod:`myrmex_control.swing`'s state
   machine on that curve, solved by the IK every tick, on its own clock: it ends at
   contact (early or after searching down), retries when blocked, and a leg that finds no
   ground stays up and is reported (:attr:`GaitStatus.no_ground`); no leg lifts while a
   neighbour is in the air, and a lift-off waits up to ``reactive_wait`` for a leg whose
   window has closed (past ``liftoff_wait`` the body stops meanwhile).
   ``swing_mode: paper`` (default): a lift-off waits for the landing: when legs would lift in
   the tick in which the legs in the air land (the tripod at duty factor 1/2), the phase is
   held while a landing foot is not down yet. A foot is down when the contact estimator has it
   on the ground (``contact_touchdown_force`` in ``contact_ticks`` estimates in a row: a
   foot that bounces as it lands is waited for) or, where the estimator knows nothing,
   when it is measured within ``touchdown_tolerance`` above its AEP (FK of
   ``measured_q``) in this tick and the last. A landing leg whose foot is down lands at
   once; the others keep their targets, the AEP carried back by the twist, as after any
   touchdown. A foot further than
   ``touchdown_window`` from its AEP is not about to land (a hole under it, or moved by the
   posture corrections) and is not waited for. The wait ends when every landing foot is
   down or not waited for, when those that have not touched yet came down less than
   :data:`STALL_DESCENT` in a tick (stuck on something, or resting lightly), or after
   ``liftoff_wait`` (reported). Servos that lag their commands then cannot leave the body
   on two feet of one tripod and one of the other, nor let it drop onto feet that were
   still coming down.
3. Stop: with no fresh non-zero command the twist ramps to zero and the gait continues
   only until every foot is back within ``settle_tolerance`` of its neutral point (a leg
   lifts only if its foot is not there yet), then all six legs stand: the swing set is
   empty and the twist zero. A change of gait, duty factor or cycle time takes effect the
   same way: no new lift-offs and the twist ramps to zero until no leg is in the air; then
   the new pattern starts (phase 0).

What the posture controller must do with the two messages of one tick
---------------------------------------------------------------------

``gait/swing_targets`` (sensor_msgs/JointState): the three joints of every leg in swing,
``position`` (rad) and ``velocity`` (rad/s) of the plan at ``header.stamp + lead_time``,
the tick time being ``header.stamp``: the joint polynomial, and once that time passes the
touchdown, the AEP carried back by the twist (the landed foot, fixed on the ground).
``lead_time`` is 0 by default (the paper: the plan at the tick). The posture controller's
servos take one period to reach a command, so with no lead the feet trail the plan by a
period, and at T_s = 75 ms a swing's last command is the curve up to 75 ms before the
touchdown, millimetres above the ground, where the stance then starts; ``lead_time = T_s``
removes that lag (see ``src/myrmex_control/README.md`` for what it does on terrain). A leg is in
stance iff none of its joints is in the latest message; the message is sent every tick,
empty when all legs stand. For a swing leg, command the given positions (optionally
extrapolated by ``velocity * (t_now - stamp)``). The targets are within the joint limits
(they come from the leg IK).

``gait/body_twist`` (geometry_msgs/TwistStamped, ``base_link``): ``linear.x, linear.y``
(m/s) and ``angular.z`` (rad/s) of the body relative to the ground, sent every tick. Move
every stance foot in ``base_link`` by ``pdot_i = -v - omega x p_i`` (feet fixed on the
ground, the exact form), on top of the posture controller's own attitude and height
corrections.

What it can assume about feet at the transitions:

* lift-off: with no lead, the first target of a swing is the solution of the foot
  position *measured* at lift-off (PEP), with zero velocity and acceleration; the stance
  command of that leg may lag the measurement by the servo delay, so a controller that
  commands stance legs from its own integrator can blend from its last command over the
  first few ticks;
* touchdown: with no lead, the last target (sent in the last tick with ``tau < 1``) is
  within a few micrometres of the AEP with zero velocity (with a lead, the targets of the
  last ``lead_time`` of a swing are the stance after the AEP); from the next tick the leg
  is in stance and its foot is wherever the leg then is: take the current joint angles as
  the stance starting point, do not snap to a nominal position. By default ``AEP_z`` is the
  lift-off height in ``base_link`` (``touchdown_depth`` 0), so on flat ground the foot
  lands on the ground the other feet stand on; on uneven ground it lands where the terrain
  stops it or hangs above a hole, and the stance legs' whole-body motion absorbs the
  difference; while a lift-off waits, the landing legs whose feet are not down yet stay in
  the message, their AEP carried back by the twist, until they are down or the wait ends;
* there is never a tick with fewer stance legs than the pattern allows (three for the
  tripod) and never two adjacent legs in swing.
"""


from __future__ import annotations

from collections import deque
from dataclasses import replace
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import swing as reactive
from .contact import ContactEstimate, ContactEstimator, FootContact, ServoCommand
from .errors import GaitError
from .gait_geometry import JointSwing, foot_joint_target, ground_plane, planar_flow, solve_swing
from .gait_pattern import (
    ADJACENT_PAIRS,
    GAITS,
    MIN_DUTY_FACTOR,
    PATTERNS,
    leg_windows,
    neighbours,
    swing_mask,
)
from .gait_types import (
    SWING_MODES,
    TOUCHDOWN_REFERENCES,
    BodyTwist,
    GaitConfig,
    GaitMode,
    GaitStatus,
    SwingTargets,
    VelocityCommand,
)
from .posture_load import centre_of_mass
from .trajectory import SwingCurve

if TYPE_CHECKING:
    from myrmex_kinematics import HexapodModel

__all__ = [
    'ADJACENT_PAIRS',
    'GAITS',
    'MIN_DUTY_FACTOR',
    'PATTERNS',
    'HANG_TICKS',
    'STALL_DESCENT',
    'SWING_MODES',
    'TOUCHDOWN_REFERENCES',
    'BodyTwist',
    'GaitConfig',
    'GaitMode',
    'GaitPlanner',
    'GaitStatus',
    'ServoCommand',
    'SwingTargets',
    'VelocityCommand',
    'ground_plane',
    'leg_windows',
    'swing_mask',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: A landing foot that came down less than this in a tick of a lift-off's wait has stopped
#: (stuck above the ground, or resting on it lightly): the wait ends, m.
STALL_DESCENT = 0.0001
#: A stance foot in the air by the contact estimator for this many planner ticks in a row
#: hangs (reactive mode): a landing foot bouncing is in the air for one or two.
HANG_TICKS = 5

_Swing = JointSwing
_planar_flow = planar_flow


class GaitPlanner:
    """The gait and leg-trajectory planner; one :meth:`step` per control tick."""

    def __init__(self, model: HexapodModel, config: GaitConfig | None = None) -> None:
        """Create a planner standing on the model's nominal stance.

        Args:
            model: the robot (``myrmex_kinematics.load_model()``).
            config: settings (defaults if ``None``).
        """
        self.model = model
        self.config = config or GaitConfig()
        self._active = self.config
        self.neutral: FloatArray = np.array(model.p_base_foot_stand, dtype=float)
        self.mode = GaitMode.STANDING
        self.phase = 0.0
        self._t_prev: float | None = None
        self._swings: list[_Swing | reactive.SwingState | None] = [None] * 6
        self._window_used = np.zeros(6, dtype=bool)
        self._recentred = np.zeros(6, dtype=int)
        self._pattern_start: float | None = None
        self._held = 0.0
        self._z_wait = np.full(6, math.nan)  # feet heights at the last tick of a wait, m
        self._down_prev = np.zeros(6, dtype=bool)  # swing feet down at the last tick
        self._ever_down = np.zeros(6, dtype=bool)  # landing feet down at a tick of the wait
        #: Lift-offs that waited for a landing, and those of them that gave up waiting.
        self.liftoff_waits = 0
        self.liftoff_timeouts = 0
        self._p_pred = self.neutral.copy()
        self._q_last: FloatArray | None = None
        self._reacting = False  # this tick's swings are reactive
        #: The contact estimator, fed once per step; its last estimate is :attr:`contacts`.
        self.estimator = ContactEstimator(model, self.config.contact)
        self._command_stamp: float | None = None
        self._footholds: deque[float] = deque(maxlen=self.config.foothold_memory)
        #: Reactive swings that searched down to the depth without finding ground.
        self.no_ground_events = 0
        #: Stance feet found carrying nothing and lowered until they touched (reactive).
        self.reseats = 0
        self._reseat_wanted = np.zeros(6, dtype=bool)
        self._air_ticks = np.zeros(6, dtype=int)  # ticks in the air while in stance
        self._unsupported = 0.0  # s, lift-offs refused for want of support
        self._twist = np.zeros(3)  # vx, vy, wz actually published
        self._limit_cache: tuple[tuple[float, float, float, GaitConfig], FloatArray,
                                 bool] | None = None
        self.status = GaitStatus()

    # -- configuration

    def configure(self, config: GaitConfig) -> None:
        """Use new settings; a new gait, duty factor or cycle time waits until no leg swings.

        Everything else (limits, step height, timeouts) applies from the next step.
        """
        self.config = config
        self.estimator.config = config.contact
        if self._footholds.maxlen != config.foothold_memory:
            self._footholds = deque(self._footholds, maxlen=config.foothold_memory)
        if self.mode is GaitMode.STANDING or config.pattern_key() == self._active.pattern_key():
            self._active = config
        else:
            old = self._active
            self._active = replace(config, gait=old.gait, duty_factors=old.duty_factors,
                                   cycle_time=old.cycle_time)

    @property
    def active_config(self) -> GaitConfig:
        """The settings the running pattern uses (differs from ``config`` while switching)."""
        return self._active

    @property
    def in_swing(self) -> BoolArray:
        """``(6,)`` legs currently in swing."""
        return np.array([s is not None for s in self._swings])

    @property
    def contacts(self) -> ContactEstimate:
        """The contact estimate of the last step."""
        return self.estimator.last

    @property
    def step_height(self) -> float:
        """The step height the next swing gets, m: ``step_height``, or in ``reactive`` mode
        that plus the largest height difference of the recent footholds
        (:func:`myrmex_control.swing.adapted_step_height`)."""
        cfg = self._active
        if cfg.swing_mode != 'reactive':
            return cfg.step_height
        return reactive.adapted_step_height(cfg.step_height, np.array(self._footholds),
                                            cfg.max_step_height)

    @property
    def predicted_feet(self) -> FloatArray:
        """``(6, 3)`` m, the planner's estimate of the feet in base_link (stance legs; a
        swing leg keeps its lift-off point until it lands on its AEP)."""
        return self._p_pred.copy()

    # -- the step

    def limit_command(self, vx: float, vy: float, wz: float) -> tuple[FloatArray, bool]:
        """The command ``(vx, vy, wz)`` within the speed, yaw-rate and stride limits.

        Returns ``(array([vx, vy, wz]), limited)``.
        """
        cfg = self._active
        cmd = np.array([vx, vy, wz], dtype=float)
        limited = False
        speed = math.hypot(cmd[0], cmd[1])
        if speed > cfg.max_speed:
            cmd[:2] *= cfg.max_speed / speed
            limited = True
        if abs(cmd[2]) > cfg.max_yaw_rate:
            cmd[2] = math.copysign(cfg.max_yaw_rate, cmd[2])
            limited = True
        t_sp = cfg.duty_factor * cfg.cycle_time
        start = self.neutral[:, :2]
        for _ in range(8):  # travel is sub-linear in the yaw rate: rescale until within
            end = _planar_flow(start, -cmd[:2], -cmd[2], t_sp)
            travel = float(np.max(np.linalg.norm(end - start, axis=1)))
            if travel <= cfg.stride_length * (1.0 + 1e-9):
                break
            cmd *= cfg.stride_length / travel
            limited = True
        return cmd, limited

    def step(self, t: float, cmd: VelocityCommand | None, measured_q: ArrayLike | None,
             measured_effort: ArrayLike | None = None,
             command: ServoCommand | None = None) -> tuple[SwingTargets, BodyTwist]:
        """Advance to time ``t`` and return this tick's swing targets and body twist.

        Args:
            t: tick time, s (monotonic; a step back in time restarts from standing).
            cmd: the latest ``cmd_vel`` (with its receive time) or ``None``.
            measured_q: ``(6, 3)`` rad measured joint angles, or ``None`` if unknown;
                legs with a non-finite entry count as unknown.
            measured_effort: ``(6, 3)`` N m measured joint torques (same time as
                ``measured_q``), or ``None``; non-finite entries count as unknown.
            command: the latest joint command sent to the servos (``joint_commands``), the
                contact estimator's reference for its ``tracking`` source, or ``None``.

        Raises:
            GaitError: ``measured_q`` or ``measured_effort`` has the wrong shape.
        """
        cfg_new = self.config
        q_meas = None
        tau_meas = None
        for name, value in (('measured_q', measured_q), ('measured_effort', measured_effort)):
            if value is not None and np.shape(value) != (6, 3):
                msg = f'{name}: expected shape (6, 3), got {np.shape(value)}'
                raise GaitError(msg)
        if measured_q is not None:
            q_meas = np.asarray(measured_q, dtype=float)
            if measured_effort is not None:
                tau_meas = np.asarray(measured_effort, dtype=float)
        if self._t_prev is None or t < self._t_prev:
            if self._t_prev is not None:
                self._reset()
            dt = 0.0
        else:
            dt = min(t - self._t_prev, self._active.max_step_dt)
        self._t_prev = t
        if command is not None and command.stamp != self._command_stamp:
            self._command_stamp = command.stamp
            self.estimator.command(command, q_meas)
        estimate = self.estimator.update(t, q_meas, tau_meas)
        self._count_hanging(estimate)
        self._q_last = q_meas

        # 1. the command
        stale = cmd is None or t - cmd.stamp > self._active.cmd_timeout or t < cmd.stamp - 1.0
        target = np.zeros(3)
        limited = False
        if not stale:
            assert cmd is not None
            key = (cmd.vx, cmd.vy, cmd.wz, self._active)
            if self._limit_cache is None or self._limit_cache[0] != key:
                self._limit_cache = (key, *self.limit_command(cmd.vx, cmd.vy, cmd.wz))
            target, limited = self._limit_cache[1].copy(), self._limit_cache[2]
        moving = (math.hypot(target[0], target[1]) > self._active.deadband_speed
                  or abs(target[2]) > self._active.deadband_yaw)
        pending = cfg_new.pattern_key() != self._active.pattern_key()

        # 2. mode transitions
        if self.mode is GaitMode.STANDING:
            if pending:
                self._active = cfg_new
                pending = False
            if moving:
                self.mode = GaitMode.WALKING
                self.phase = 0.0
                self._window_used[:] = False
                self._recentred[:] = 0
                self._pattern_start = t
            elif self._reacts(estimate) and self._hanging(estimate).any():
                self.mode = GaitMode.STOPPING  # stand on all six: lower the hanging feet
        elif pending:
            self.mode = GaitMode.SWITCHING
        elif moving:
            self.mode = GaitMode.WALKING
            self._recentred[:] = 0
        else:
            self.mode = GaitMode.STOPPING
        expected = target if self.mode is GaitMode.WALKING else np.zeros(3)

        # 3. the published twist follows the expected one within the acceleration limits
        cfg = self._active
        if dt > 0.0:
            accel, yaw_accel = cfg.max_accel, cfg.max_yaw_accel
            t_sp = cfg.duty_factor * cfg.cycle_time
            if self._pattern_start is not None and t - self._pattern_start < t_sp:
                # Start-up: the legs that do not swing first start their stance at neutral,
                # not at their AEP; a linear ramp over that first stance makes them travel
                # half a stride, so their first PEP is the steady-state one.
                accel = min(accel, math.hypot(expected[0], expected[1]) / t_sp)
                yaw_accel = min(yaw_accel, abs(float(expected[2])) / t_sp)
            goal = expected
            if self.status.swing_mode == 'reactive' and self._held > cfg.liftoff_wait:
                # A lift-off waiting longer than the paper mode would (a leg searching for
                # the ground): the body stops, so that the stance legs are not stretched.
                goal = np.zeros(3)
            dv = goal[:2] - self._twist[:2]
            n = float(np.linalg.norm(dv))
            if n > accel * dt:
                dv *= accel * dt / n
            self._twist[:2] += dv
            dw = float(np.clip(goal[2] - self._twist[2], -yaw_accel * dt, yaw_accel * dt))
            self._twist[2] += dw
        if self.mode is GaitMode.STANDING:
            self._twist[:] = 0.0

        # stance feet move with the (previous tick's) twist; swing feet are on their curves
        if dt > 0.0:
            self._p_pred[:, :2] = _planar_flow(self._p_pred[:, :2], -self._twist[:2],
                                               -self._twist[2], dt)

        # 4. phase and swing windows
        messages: list[str] = []
        lifted: list[int] = []
        landed: list[int] = []
        position = np.zeros((6, 3))
        velocity = np.zeros((6, 3))
        held = self._held
        if self.mode is not GaitMode.STANDING:
            phase = (self.phase + dt / cfg.cycle_time) % 1.0
            window, taus = leg_windows(cfg.gait, cfg.duty_factor, phase)
            p_meas = self._measured_feet(q_meas)
            react = self._reacting = self._reacts(estimate)
            if react:
                wanted = self._reseat_wanted.copy()
                if self.mode is GaitMode.STOPPING and self._settled().all():
                    wanted[:] = True  # stopped: stand on all six
                self._reseat(wanted & self._hanging(estimate), p_meas, messages)
            self._reseat_wanted[:] = False
            # Reactive swings run on their own clock, whatever the phase does.
            advanced = np.array([isinstance(sw, reactive.SwingState) for sw in self._swings])
            for leg in np.flatnonzero(advanced).tolist():
                if self._react_leg(leg, dt, estimate, p_meas, position, velocity, messages):
                    landed.append(leg)
            if react:
                holding = self._hold_reactive(window, dt, messages, estimate, p_meas, q_meas)
                down = np.zeros(6, dtype=bool)
            else:
                holding, down = self._hold_liftoff(window, p_meas, estimate, dt, messages)
            if holding:
                window, taus = leg_windows(cfg.gait, cfg.duty_factor, self.phase)
            else:
                self.phase = phase
            t_sw = (1.0 - cfg.duty_factor) * cfg.cycle_time
            blocked = False
            # Feet on the ground this tick: legs not in the air (landing or about to lift).
            grounded = np.array([self._swings[j] is None or not window[j] for j in range(6)])
            for i in range(6):
                if advanced[i]:
                    sw = self._swings[i]
                    if not (window[i] and isinstance(sw, reactive.SwingState)
                            and sw.phase is reactive.SwingPhase.NO_GROUND
                            and not self._window_used[i]):
                        if not window[i]:
                            self._window_used[i] = False
                        continue
                    self._swings[i] = None  # no ground last time: a new swing from here
                if not react and (not window[i] or down[i]):
                    if not window[i]:
                        self._window_used[i] = False
                    if self._swings[i] is not None:
                        self._land_paper(i, self._held if holding else held)
                        landed.append(i)
                    continue
                if not window[i]:
                    self._window_used[i] = False
                    continue
                if (self._swings[i] is None and not self._window_used[i] and react
                        and self._unsupported < 2.0 * cfg.reactive_wait
                        and self._support_margin([*lifted, i], estimate, p_meas, q_meas) < 0.0):
                    blocked = True
                    continue  # its lift would leave the centre of mass unsupported: not yet
                if self._swings[i] is None and not self._window_used[i]:
                    self._window_used[i] = True
                    if self._may_lift(i):
                        pep = p_meas[i] if p_meas is not None and np.all(
                            np.isfinite(p_meas[i])) else self._p_pred[i]
                        if self.mode is GaitMode.STOPPING:
                            self._recentred[i] += 1
                        swing, note = self._plan(i, pep, expected,
                                                 self._ground(p_meas, grounded))
                        if note:
                            messages.append(note)
                        if swing is not None and react:
                            self._swings[i] = reactive.start(
                                swing.curve.pep, swing.curve.aep, swing.curve.height, t_sw,
                                cfg.swing.lift)
                            position[i], velocity[i] = swing.spline.evaluate(0.0)[:2]
                            lifted.append(i)
                            continue
                        if swing is not None:
                            self._swings[i] = swing
                            lifted.append(i)
                current = self._swings[i]
                if isinstance(current, JointSwing):
                    position[i], velocity[i] = self._target(i, current, float(taus[i]), t_sw,
                                                            self._held if holding else 0.0)

            # How long lift-offs have been refused for want of support: past twice
            # reactive_wait they go ahead (a support the estimate never sees loaded must not
            # keep the robot standing for ever).
            self._unsupported = self._unsupported + dt if blocked and not lifted else 0.0
            if (self.mode in (GaitMode.STOPPING, GaitMode.SWITCHING)
                    and not self.in_swing.any()):
                if self.mode is GaitMode.SWITCHING:
                    self._active = self.config
                    self.phase = 0.0
                    self._window_used[:] = False
                    self._pattern_start = t
                    self.mode = GaitMode.WALKING if moving else GaitMode.STOPPING
                if self.mode is GaitMode.STOPPING and self._settled().all() and np.allclose(
                        self._twist, 0.0, atol=1e-9):
                    self.mode = GaitMode.STANDING
                    self._twist[:] = 0.0

        if self.mode is GaitMode.STANDING or self._held == held:  # not held in this step
            self._held = 0.0
        mask = self.in_swing
        self.status = GaitStatus(mode=self.mode, phase=self.phase, swing=mask,
                                 lifted=tuple(lifted), landed=tuple(landed), limited=limited,
                                 stale_command=stale, liftoff_held=self._held,
                                 messages=tuple(messages), swing_mode=(
                                     'reactive' if self._reacts(estimate) else 'paper'),
                                 no_ground=tuple(
                                     i for i, sw in enumerate(self._swings)
                                     if isinstance(sw, reactive.SwingState)
                                     and sw.phase is reactive.SwingPhase.NO_GROUND))
        twist = BodyTwist(linear=np.array([self._twist[0], self._twist[1], 0.0]),
                          angular=np.array([0.0, 0.0, self._twist[2]]))
        return SwingTargets(mask, position, velocity), twist

    # -- helpers

    def _reset(self) -> None:
        self.mode = GaitMode.STANDING
        self.phase = 0.0
        self._held = 0.0
        self._swings = [None] * 6
        self._window_used[:] = False
        self._twist[:] = 0.0
        self._active = self.config

    def _settled(self) -> BoolArray:
        # A foot that could not be re-centred in two tries (IK) is left where it is.
        d = np.linalg.norm(self._p_pred[:, :2] - self.neutral[:, :2], axis=1)
        return np.asarray((d <= self._active.settle_tolerance) | (self._recentred >= 2))

    def _land_paper(self, leg: int, since: float) -> None:
        """A paper swing lands at its AEP (carried back by the twist for ``since`` s if it
        landed while a lift-off waited)."""
        swing = self._swings[leg]
        assert swing is not None
        self._p_pred[leg] = swing.curve.aep
        if since > 0.0:
            self._p_pred[leg, :2] = _planar_flow(swing.curve.aep[:2], -self._twist[:2],
                                                 -self._twist[2], since)
        self._swings[leg] = None

    def _react_leg(self, leg: int, dt: float, estimate: ContactEstimate,
                   p_meas: FloatArray | None, position: FloatArray, velocity: FloatArray,
                   messages: list[str]) -> bool:
        """Advance the reactive swing of ``leg`` by one tick; writes its joint targets into
        ``position`` / ``velocity`` while it is in the air; returns whether it landed."""
        sw = self._swings[leg]
        assert isinstance(sw, reactive.SwingState)
        allowed = ('effort', 'tracking') if self._active.swing_on_tracking else ('effort',)
        contact = (None if estimate.state[leg] == int(FootContact.UNKNOWN)
                   or estimate.source[leg] not in allowed else bool(estimate.on_ground[leg]))
        foot = None if p_meas is None else p_meas[leg]
        before = sw.phase
        sw = reactive.advance(sw, dt, contact, foot, self._active.swing)
        if sw.phase is reactive.SwingPhase.LANDED:
            self._p_pred[leg] = sw.foot
            self._footholds.append(float(sw.foot[2] - sw.curve.pep[2]) if sw.retries == 0
                                   else float(sw.foot[2] - sw.aep[2]))
            self._swings[leg] = None
            return True
        self._swings[leg] = sw
        if sw.phase is reactive.SwingPhase.NO_GROUND and before is not sw.phase:
            self.no_ground_events += 1
            messages.append(f'leg{leg + 1}: no ground within {self._active.swing.search_depth:.3f}'
                            ' m below its touchdown point; the leg stays up and its '
                            'neighbours stand')
        if sw.phase is reactive.SwingPhase.RETRY and before is not sw.phase:
            messages.append(f'leg{leg + 1}: blocked on its way forward; lifting '
                            f'{self._active.swing.retry_lift:.3f} m higher (retry {sw.retries})')
        solved = foot_joint_target(self.model, leg, sw.foot, sw.velocity)
        if solved is None:
            solved = foot_joint_target(self.model, leg, sw.foot, np.zeros(3))
        if solved is not None:
            position[leg], velocity[leg] = solved
        else:  # out of reach: stay where the leg is measured
            q = self._q_last[leg] if self._q_last is not None else self.model.q_stand[leg]
            position[leg], velocity[leg] = q, np.zeros(3)
        return False

    def _reacts(self, estimate: ContactEstimate) -> bool:
        """Whether new swings are reactive: ``swing_mode`` reactive and every foot's contact
        estimate from a source swings may end on (the efforts; the tracking error too with
        ``swing_on_tracking``); otherwise the paper's swing and lift-off wait."""
        cfg = self._active
        if cfg.swing_mode != 'reactive':
            return False
        allowed = ('effort', 'tracking') if cfg.swing_on_tracking else ('effort',)
        return all(source in allowed for source in estimate.source)

    def _reseat(self, legs: BoolArray, p_meas: FloatArray | None,
                messages: list[str]) -> None:
        """Reactive mode: stance feet ``legs`` that the estimator has in the air (put down on
        ground that has gone from under them, or left above a lower block when the load
        moved to the others) search straight down until they touch
        (:func:`reactive.search_from`); meanwhile they count as in the air, so their
        neighbours do not lift. Done where their support is wanted: before a lift-off the
        loaded feet cannot hold, and on stopping."""
        if p_meas is None:
            return
        for i in range(6):
            if legs[i] and self._swings[i] is None and np.all(np.isfinite(p_meas[i])):
                self._swings[i] = reactive.search_from(p_meas[i])
                self.reseats += 1
                messages.append(f'leg{i + 1}: stance foot carries nothing; searching down')

    def _count_hanging(self, estimate: ContactEstimate) -> None:
        """Count the ticks each stance foot has been in the air by the estimator (from a
        source swings may end on)."""
        allowed = ('effort', 'tracking') if self._active.swing_on_tracking else ('effort',)
        air = np.array([self._swings[i] is None and estimate.source[i] in allowed
                        and estimate.state[i] == int(FootContact.AIR) for i in range(6)])
        self._air_ticks = np.where(air, self._air_ticks + 1, 0)

    def _hanging(self, estimate: ContactEstimate) -> BoolArray:
        """``(6,)`` legs in stance whose foot has been in the air for :data:`HANG_TICKS`
        ticks: not a landing foot bouncing, one left above its ground."""
        return np.asarray((self._air_ticks >= HANG_TICKS)
                          & np.array([sw is None for sw in self._swings]))

    def _support_margin(self, lifting: list[int], estimate: ContactEstimate,
                        p_meas: FloatArray | None, q_meas: FloatArray | None) -> float:
        """Stability margin (m) of the feet that stay on the ground and carry load if
        ``lifting`` lift now, for the centre of mass of the measured legs (base_link, the
        body held level: gravity along -z); +inf where it cannot be told."""
        if p_meas is None or q_meas is None or not np.all(np.isfinite(q_meas)):
            return math.inf
        stay = ~self.in_swing & np.asarray(estimate.on_ground, dtype=bool)
        stay[lifting] = False
        com = centre_of_mass(self.model, q_meas)
        from myrmex_kinematics import stability_margin

        return float(stability_margin(p_meas, stay, com).s_m)

    def _hold_reactive(self, window: BoolArray, dt: float, messages: list[str],
                       estimate: ContactEstimate | None = None,
                       p_meas: FloatArray | None = None,
                       q_meas: FloatArray | None = None) -> bool:
        """Reactive mode: whether the phase must stay where it is because legs would lift
        while a leg whose window has closed is still in the air (searching for the ground,
        or having found none), or while the loaded feet that would stay down do not hold
        the centre of mass ``liftoff_margin`` inside their polygon; at most
        ``reactive_wait``."""
        cfg = self._active
        in_air = self.in_swing
        late = np.flatnonzero(in_air & ~window)
        lifting = [i for i in range(6) if window[i] and not in_air[i]
                   and not self._window_used[i] and self._may_lift(i, wait=True)]
        if dt <= 0.0 or not lifting or (in_air & window).any():
            return False
        margin = (math.inf if estimate is None
                  else self._support_margin(lifting, estimate, p_meas, q_meas))
        if not late.size and margin >= cfg.liftoff_margin:
            return False
        if estimate is not None and margin < cfg.liftoff_margin:
            # the feet that would stay but carry nothing are lowered from the next tick
            self._reseat_wanted[:] = True
            self._reseat_wanted[lifting] = False
        if self._held + dt > cfg.reactive_wait + 1e-9:
            self.liftoff_timeouts += 1
            why = (f'{", ".join(f"leg{j + 1}" for j in late)} to land' if late.size else
                   f'the support (margin {1000 * margin:.0f} mm)')
            messages.append(f'lift-off of {", ".join(f"leg{i + 1}" for i in lifting)} waited '
                            f'{self._held:.3f} s for {why}; lifting those whose neighbours '
                            'stand')
            return False
        if self._held == 0.0:
            self.liftoff_waits += 1
        self._held += dt
        return True

    def _hold_liftoff(self, window: BoolArray, p_meas: FloatArray | None,
                      estimate: ContactEstimate, dt: float,
                      messages: list[str]) -> tuple[bool, BoolArray]:
        """Whether the phase must stay where it is: legs would lift off (``window`` is the
        new phase's) in the tick in which every leg in the air lands, and a landing foot is
        still on its way down; adds to ``self._held`` when it holds. Also returns the
        ``(6,)`` landing legs that are down already while it holds: they land now.

        ``p_meas`` are the measured feet. A foot is down when the contact estimator has it
        on the ground (its hysteresis: ``contact_touchdown_ticks`` estimates in a row, so a
        foot that bounces as it lands is waited for); where the estimator knows nothing
        (no efforts, no joint commands heard), when it is measured within
        ``touchdown_tolerance`` above its AEP in this tick and the last.
        """
        cfg = self._active
        none = np.zeros(6, dtype=bool)
        in_air = self.in_swing
        if cfg.liftoff_wait <= 0.0 or p_meas is None or not in_air.any():
            self._down_prev = none
            return False, none
        # (6,) m, height of each foot in the air above its AEP (NaN for the others)
        above = p_meas[:, 2] - np.array([s.curve.aep[2] if s is not None else math.nan
                                         for s in self._swings])
        loads = estimate.force
        known = estimate.state != int(FootContact.UNKNOWN)
        with np.errstate(invalid='ignore'):
            near = above <= cfg.touchdown_tolerance
        down_before, self._down_prev = self._down_prev, in_air & near
        down_now = in_air & np.where(known, estimate.on_ground, near)
        down_twice = np.where(known, down_now, down_now & down_before)
        landing = np.flatnonzero(in_air & ~window)
        lifting = [i for i in range(6) if window[i] and not in_air[i]
                   and not self._window_used[i] and self._may_lift(i)]
        if (dt <= 0.0 or not lifting or not landing.size or (in_air & window).any()
                or not np.all(np.isfinite(above[landing]))):
            return False, none
        if self._held == 0.0:
            self._ever_down[:] = False
        self._ever_down |= down_now
        down = down_twice[landing]
        # A foot further than that from its AEP is not about to land (a hole under it, or
        # the posture corrections moved it): nothing to wait for.
        far = np.abs(above[landing]) > cfg.touchdown_window
        if bool(np.all(down | far)):
            return False, none
        z_prev, self._z_wait = self._z_wait, p_meas[:, 2].copy()
        descent = z_prev[landing] - p_meas[landing, 2]
        stopped = (descent < STALL_DESCENT) & ~self._ever_down[landing]
        if self._held > 0.0 and bool(np.all(stopped | down | far)):
            return False, none  # the feet not down stopped coming down before touching
        if self._held + dt > cfg.liftoff_wait + 1e-9:
            self.liftoff_timeouts += 1
            late = ', '.join(f'leg{j + 1} ({1000 * above[j]:.1f} mm above, {loads[j]:.1f} N)'
                             for j, d in zip(landing, down | far, strict=True) if not d)
            messages.append(f'lift-off of {", ".join(f"leg{i + 1}" for i in lifting)} waited '
                            f'{self._held:.3f} s for {late} to land; lifting anyway')
            return False, none
        if self._held == 0.0:
            self.liftoff_waits += 1
        self._held += dt
        early = none.copy()
        early[landing[down]] = True
        return True, early

    def _may_lift(self, leg: int, wait: bool = False) -> bool:
        """Whether ``leg`` may lift now; in ``reactive`` mode not while a neighbour is in
        the air (unless ``wait``: the lift-off is only being weighed)."""
        if (not wait and self._reacting
                and any(self._swings[j] is not None for j in neighbours(leg))):
            return False
        if self.mode is GaitMode.WALKING:
            return True
        if self.mode is GaitMode.STOPPING:
            return not bool(self._settled()[leg])
        return False

    def _measured_feet(self, q_meas: FloatArray | None) -> FloatArray | None:
        if q_meas is None:
            return None
        from myrmex_kinematics import fk

        q = np.where(np.isfinite(q_meas), q_meas, self.model.q_stand)
        p = np.asarray(fk(self.model, q))
        p[~np.all(np.isfinite(q_meas), axis=1)] = np.nan
        return p

    def _ground(self, p_meas: FloatArray | None,
                grounded: BoolArray) -> tuple[float, float, float] | None:
        if self._active.touchdown_reference != 'stance_plane' or p_meas is None:
            return None
        ok = grounded & np.all(np.isfinite(p_meas), axis=1)
        return ground_plane(p_meas[ok])

    def aep(self, leg: int, expected: ArrayLike, z: float) -> FloatArray:
        """Touchdown point ``(3,)`` m of ``leg`` for an expected twist ``(vx, vy, wz)``."""
        cfg = self._active
        e = np.asarray(expected, dtype=float)
        t_sp = cfg.duty_factor * cfg.cycle_time
        xy = _planar_flow(self.neutral[leg, :2][None, :], e[:2], float(e[2]), 0.5 * t_sp)[0]
        return np.array([xy[0], xy[1], z])

    def _plan(self, leg: int, pep: FloatArray, expected: FloatArray,
              plane: tuple[float, float, float] | None = None) -> tuple[_Swing | None, str]:
        """Plan the swing of ``leg`` from ``pep`` to ``touchdown_depth`` below the ground
        ``plane`` (``z = a + b x + c y`` in base_link; the lift-off height if ``None``);
        shortened or lowered if unsolvable."""
        cfg = self._active
        aep = self.aep(leg, expected, float(pep[2]))
        if plane is not None:
            aep[2] = plane[0] + plane[1] * aep[0] + plane[2] * aep[1]
        aep[2] -= cfg.touchdown_depth
        attempts = [(f, 1.0) for f in (1.0, 0.5, 0.25, 0.0)] + [(0.0, 0.5), (0.0, 0.25)]
        for fraction, lift in attempts:
            target = pep + fraction * (aep - pep)
            swing = self._solve(leg, SwingCurve(pep.copy(), target, self.step_height * lift))
            if swing is not None:
                note = '' if fraction == 1.0 and lift == 1.0 else (
                    f'leg{leg + 1}: swing shortened to {fraction:.0%} of the step and '
                    f'{lift:.0%} of the step height (IK)')
                return swing, note
        return None, f'leg{leg + 1}: no reachable swing from PEP {np.round(pep, 4).tolist()}; ' \
                     'the leg stays in stance'

    def _target(self, leg: int, swing: _Swing, tau: float, t_sw: float,
                held: float = 0.0) -> tuple[FloatArray, FloatArray]:
        """Joint position (3,) rad and velocity (3,) rad/s the plan has ``lead_time`` ahead.

        Within the swing it is the joint polynomial; past the touchdown it is the stance that
        follows, the AEP carried back by the current twist (a ground-fixed foot), so that the
        command of a foot that has landed moves with the ground instead of holding it.
        ``held`` (s) is how long the phase has been held at ``tau`` (a lift-off waiting).
        """
        ahead = tau + (self._active.lead_time + held) / t_sw
        if ahead <= 1.0:
            q, qd, _ = swing.spline.evaluate(ahead)
            return q, qd / t_sw
        v = np.array([self._twist[0], self._twist[1], 0.0])
        wz = float(self._twist[2])
        aep = swing.curve.aep
        p = np.array([*_planar_flow(aep[:2], -v[:2], -wz, (ahead - 1.0) * t_sw), aep[2]])
        pd = -v - np.cross(np.array([0.0, 0.0, wz]), p)
        solved = foot_joint_target(self.model, leg, p, pd)
        if solved is not None:
            return solved
        q_end, _, _ = swing.spline.evaluate(1.0)  # out of reach: hold the AEP
        return q_end, np.zeros(3)

    def _solve(self, leg: int, curve: SwingCurve) -> _Swing | None:
        return solve_swing(self.model, leg, curve, self._active.knots)
