"""Whole-body posture controller: the paper's cycle RPL -> WBK -> LTP -> WTL -> WSL, one pure tick.

Frames and units: every vector is REP-103 ``base_link`` (x forward, y left, z up), metres,
radians, seconds. Leg arrays are ``(6, 3)`` in leg order 1..6, columns ``[thigh, femur, tibia]``.
Attitude is roll (about x) and pitch (about y) of ``base_link`` relative to gravity, taken from
the ``imu/data`` orientation (ZYX Euler angles of ``R_world_base``; yaw is ignored).

One control tick (:meth:`PostureCore.tick`) is a pure function of the tick time ``t``, the core
state (the last joint command) and the exact input samples handed in::

    RPL  read: measured joint angles (joint_states), attitude (imu/data), stance set implied by
         gait/swing_targets (a leg is in stance iff none of its joints is in the latest targets).
    WBK  stance legs: body twist = gait/body_twist (translation, yaw) + attitude correction
         (roll, pitch) + height correction, mapped to joint motion by the whole-body kinematics
         (``wbk_form``: ``paper`` and ``exact`` rate laws integrated over one period with one
         RK4 step, or
         ``position``: stance feet held fixed in the world, joint angles from the leg IK).
    LTP  swing legs: joint targets of gait/swing_targets, clamped to the joint limits; with
         ``swing_correction`` the attitude and height corrections made since a leg lifted
         off are applied to its target foot position as well (the planner plans in a body
         frame that moves with the gait twist only), so that a swing ends where the planner
         aimed it relative to the ground, not shifted by the corrections made meanwhile.
    WTL / WSL  the command: all 18 joints, positions and velocities.

Attitude law (Fig. 8 of the paper): a proportional correction of the attitude error per period,
``rate = K * (ref - measured) / T_gain`` with ``T_gain`` = ``gain_reference_period``
(0.075 s, the paper's T_s), so the default K_pitch = 0.25, K_roll = 0.5 remove 25 % and 50 % of
the error per 75 ms exactly as in the paper, and keep the same continuous-time bandwidth
(3.3 and 6.7 rad/s per rad) at any control period. The body attitude integrates the commanded
rate, so with a loop delay of ``d`` periods of length ``T_s`` the discrete loop
``e[k+1] = e[k] - K (T_s / T_gain) e[k-d]`` is stable iff
``K T_s / T_gain < 2 sin(pi / (2 (2 d + 1)))``
(1.0 for d = 1, 0.62 for d = 2); :func:`loop_stable` computes it and the tests check it.

Reachability: a stance step that would put any stance leg outside its joint limits or its
reachable workspace is shortened (halved up to ``max_backoff`` times) and, if no fraction is
feasible, not taken; the reference is then reported unreachable (``status.unreachable``) and the
legs hold. Swing targets are clamped to the joint limits and reported. The command therefore
never leaves the workspace.

Stale inputs: an input whose header stamp is older than its timeout (or missing) makes the tick
hold: imu or joint_states stale -> the last command is repeated unchanged; gait inputs stale ->
zero body twist, the legs last in swing hold their last target. ``body_pose`` has no timeout by
default (a reference holds until replaced; 0 disables the check).

Re-run format (``posture/tick_inputs``, diagnostic_msgs/DiagnosticStatus): ``name`` =
``posture_controller/tick_inputs``, ``message`` = the tick time in integer nanoseconds, and one
KeyValue per input, key in ``imu, joint_states, swing_targets, body_twist, body_pose``, value
the header stamp of the message used in integer nanoseconds (``sec * 10**9 + nanosec``) or
``none`` if no message was used. Feeding those messages, in that state, to :meth:`tick` gives
the same command bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myrmex_control import _kin
from myrmex_kinematics import stability_margin
from myrmex_kinematics.quaternion import quat_from_euler, quat_to_euler

__all__ = [
    'INPUT_KEYS',
    'JOINT_NAMES',
    'BodyPoseRef',
    'BodyTwist',
    'ImuAttitude',
    'JointSample',
    'PostureCommand',
    'PostureConfig',
    'PostureCore',
    'PostureInputs',
    'PostureState',
    'PostureStatus',
    'WBK_FORMS',
    'SwingTargets',
    'euler_rates_to_body',
    'loop_stable',
    'quat_to_roll_pitch',
    'roll_pitch_to_quat',
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

JOINTS = ('thigh', 'femur', 'tibia')
JOINT_NAMES: tuple[str, ...] = tuple(f'leg{i}_{j}' for i in range(1, 7) for j in JOINTS)
_JOINT_INDEX = {name: (k // 3, k % 3) for k, name in enumerate(JOINT_NAMES)}
INPUT_KEYS = ('imu', 'joint_states', 'swing_targets', 'body_twist', 'body_pose')
WBK_FORMS = ('paper', 'exact', 'position')


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class ImuAttitude:
    """Body attitude from ``imu/data``: stamp (s), roll and pitch (rad) of base_link vs gravity."""

    stamp: float
    roll: float
    pitch: float


@dataclass(frozen=True)
class JointSample:
    """Measured joint angles from ``joint_states``: stamp (s), positions (6, 3) rad."""

    stamp: float
    q: FloatArray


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
            ``gain_reference_period``.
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
    """

    period: float = 0.075
    k_pitch: float = 0.25
    k_roll: float = 0.5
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

    def __post_init__(self) -> None:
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
    """

    q_cmd: FloatArray | None = None
    swing_mask: BoolArray = field(default_factory=lambda: np.zeros(6, dtype=bool))
    correction: tuple[FloatArray, FloatArray] = field(default_factory=_identity_corrections)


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


# --------------------------------------------------------------------------- helpers


def quat_to_roll_pitch(x: float, y: float, z: float, w: float) -> tuple[float, float]:
    """Roll and pitch (rad) of the ZYX Euler angles of the rotation quaternion (x, y, z, w)."""
    if x * x + y * y + z * z + w * w == 0.0:
        msg = 'quaternion has zero norm'
        raise ValueError(msg)
    roll, pitch, _ = quat_to_euler((x, y, z, w))
    return roll, pitch


def roll_pitch_to_quat(roll: float, pitch: float, yaw: float = 0.0) -> tuple[float, ...]:
    """Quaternion (x, y, z, w) of R_z(yaw) R_y(pitch) R_x(roll)."""
    return tuple(float(v) for v in quat_from_euler(roll, pitch, yaw))


def _rot_level(roll: float, pitch: float) -> FloatArray:
    """R_y(pitch) R_x(roll): base_link vectors into the gravity-aligned (yaw-free) frame."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def _ground_motion(v: FloatArray, w: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """``(Rt, c)``: a point fixed on the ground at ``p`` (base_link, m) is at ``Rt p + c``
    after the body moves with the constant twist ``v`` (m/s), ``w`` (rad/s) for ``dt`` s,
    the exact solution of ``pdot = -v - w x p``."""
    return _kin.twist_flow(-v, -w, dt)


def euler_rates_to_body(roll: float, pitch: float, droll: float, dpitch: float,
                        dyaw: float = 0.0) -> FloatArray:
    """Body angular velocity (3,) rad/s in base_link from ZYX Euler rates (rad/s)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([droll - dyaw * sp, dpitch * cr + dyaw * sr * cp,
                     -dpitch * sr + dyaw * cr * cp])


def loop_stable(gain: float, period: float, gain_reference_period: float,
                delay_ticks: int) -> bool:
    """Whether the attitude loop ``e[k+1] = e[k] - g e[k-d]`` is asymptotically stable.

    ``g = gain * period / gain_reference_period``; ``d = delay_ticks`` >= 0. Decided from the
    roots of the characteristic polynomial ``z^(d+1) - z^d + g``.
    """
    g = gain * period / gain_reference_period
    d = int(delay_ticks)
    coeffs = np.zeros(d + 2)
    coeffs[0] = 1.0
    coeffs[1] = -1.0
    coeffs[-1] += g
    return bool(np.all(np.abs(np.roots(coeffs)) < 1.0 - 1e-12))


# --------------------------------------------------------------------------- the core


class PostureCore:
    """The posture controller's pure core: one :meth:`tick` per control period.

    Args:
        model: a ``myrmex_kinematics`` robot model (``load_model()``).
        config: controller settings.
    """

    def __init__(self, model: Any, config: PostureConfig) -> None:
        self.model = model
        self.config = config
        self.q_lower = np.asarray(model.q_lower, dtype=float)
        self.q_upper = np.asarray(model.q_upper, dtype=float)

    def with_config(self, config: PostureConfig) -> PostureCore:
        """A core with the same model and new settings (runtime parameter changes)."""
        return PostureCore(self.model, config)

    # -- pieces

    def feet(self, q: FloatArray) -> FloatArray:
        """Foot positions (6, 3) m in base_link for joint angles (6, 3) rad."""
        return np.asarray(_kin.fk(self.model, q), dtype=float).reshape(6, 3)

    def _fresh(self, t: float, sample: Any, timeout: float) -> bool:
        if sample is None:
            return False
        return timeout <= 0.0 or (t - sample.stamp) <= timeout

    def _within_limits(self, q: FloatArray, mask: BoolArray) -> BoolArray:
        ok = np.all((q >= self.q_lower - 1e-9) & (q <= self.q_upper + 1e-9), axis=1)
        return np.asarray(ok | ~mask, dtype=bool)

    def _stance_step(self, q: FloatArray, stance: BoolArray, v: FloatArray, w: FloatArray,
                     dt: float) -> tuple[FloatArray, bool]:
        """New joint angles of the stance legs after a body twist (v, w) for dt; feasibility."""
        form = self.config.wbk_form
        if form == 'position':
            p = self.feet(q)
            R = _kin.rotation_from_rotvec(w * dt)
            p_new = (p - v * dt) @ R  # row-wise R^T (p - v dt)
            res = _kin.ik(self.model, p_new)
            q_new = np.asarray(res.q, dtype=float).reshape(6, 3)
            ok = bool(np.all(np.asarray(res.success)[stance]))
            q_out = q.copy()
            q_out[stance] = q_new[stance]
        else:
            # One RK4 step of the rate law over the period (myrmex_kinematics.stance_step):
            # an Euler step would drift the feet by about 0.07 mm per tick at 0.06 m/s.
            q_out = _kin.stance_step(self.model, q, stance, v, w, dt, form)
            if not np.all(np.isfinite(q_out[stance])):
                return q, False
            ok = True
        ok = ok and bool(np.all(self._within_limits(q_out, stance)))
        return q_out, ok

    # -- the tick

    def tick(self, t: float, state: PostureState,
             inputs: PostureInputs) -> tuple[PostureCommand, PostureState]:
        """One control period at tick time ``t`` (s); pure in (t, state, inputs).

        Returns the command for this tick and the state for the next one.
        """
        cfg = self.config
        dt = cfg.period
        stamps = inputs.stamps()
        stale: list[str] = []
        messages: list[str] = []
        imu_ok = self._fresh(t, inputs.imu, cfg.imu_timeout)
        js_ok = self._fresh(t, inputs.joint_states, cfg.joint_states_timeout)
        gait_ok = (self._fresh(t, inputs.swing_targets, cfg.gait_timeout)
                   and self._fresh(t, inputs.body_twist, cfg.gait_timeout))
        for key, ok in (('imu', imu_ok), ('joint_states', js_ok)):
            if not ok:
                stale.append(key)
                what = 'missing' if getattr(inputs, key) is None else 'stale'
                messages.append(f'{key} {what}: holding the last command')
        if not gait_ok:
            stale.extend(k for k in ('swing_targets', 'body_twist')
                         if not self._fresh(t, getattr(inputs, k), cfg.gait_timeout))
            messages.append('gait inputs stale or missing: zero body twist, swing legs hold')

        q_prev = state.q_cmd
        if q_prev is None and inputs.joint_states is not None:
            q_prev = np.array(inputs.joint_states.q, dtype=float).reshape(6, 3)
        zeros = np.zeros((6, 3))

        # RPL: stance set implied by the swing targets.
        if gait_ok and inputs.swing_targets is not None:
            swing = np.zeros(6, dtype=bool)
            for name in inputs.swing_targets.targets:
                if name in _JOINT_INDEX:
                    swing[_JOINT_INDEX[name][0]] = True
        else:
            swing = state.swing_mask.copy()
        stance = ~swing
        # Touchdown: a leg that was in swing and is now in stance starts its stance from where
        # it is (the terrain may have stopped it early), not from its last swing target.
        touchdown = stance & state.swing_mask
        if q_prev is not None and js_ok and inputs.joint_states is not None and touchdown.any():
            q_prev = q_prev.copy()
            q_prev[touchdown] = np.asarray(inputs.joint_states.q, dtype=float).reshape(6, 3)[
                touchdown]

        roll = inputs.imu.roll if inputs.imu is not None else 0.0
        pitch = inputs.imu.pitch if inputs.imu is not None else 0.0
        ref = inputs.body_pose if self._fresh(t, inputs.body_pose, cfg.body_pose_timeout) else None
        if inputs.body_pose is not None and ref is None:
            stale.append('body_pose')
            messages.append('body_pose stale: using the default reference')
        ref_h = (ref.height if ref is not None and math.isfinite(ref.height)
                 else cfg.default_height)
        ref_roll = ref.roll if ref is not None else 0.0
        ref_pitch = ref.pitch if ref is not None else 0.0
        e_roll, e_pitch = ref_roll - roll, ref_pitch - pitch

        if q_prev is None or not imu_ok or not js_ok:
            held_q = None if q_prev is None else q_prev.copy()
            margin, height = (math.nan, math.nan) if held_q is None else self._margin(
                held_q, stance, roll, pitch)
            cmd = PostureCommand(t, held_q, zeros, stance, margin, e_roll, e_pitch, height,
                                 stamps, PostureStatus(True, tuple(stale), False, (),
                                                       tuple(messages)))
            return cmd, replace(state, q_cmd=held_q, swing_mask=swing)

        R_level = _rot_level(roll, pitch)
        p_body = self.feet(q_prev)
        n_stance = int(np.count_nonzero(stance))
        height = float(-np.mean((p_body[stance] @ R_level.T)[:, 2])) if n_stance else math.nan

        # WBK: the stance legs produce the body twist.
        kg = 1.0 / cfg.gain_reference_period
        if cfg.attitude_control:
            droll = float(np.clip(cfg.k_roll * kg * e_roll, -cfg.max_body_rate, cfg.max_body_rate))
            dpitch = float(np.clip(cfg.k_pitch * kg * e_pitch, -cfg.max_body_rate,
                                   cfg.max_body_rate))
        else:
            droll = dpitch = 0.0
        if gait_ok and inputs.body_twist is not None:
            v_gait = np.asarray(inputs.body_twist.linear, dtype=float).reshape(3)
            w_gait = np.asarray(inputs.body_twist.angular, dtype=float).reshape(3)
        else:
            v_gait, w_gait = np.zeros(3), np.zeros(3)
        # The gait's angular velocity is a feed-forward (yaw when walking; any axis in the
        # step experiments); the attitude correction adds to it.
        w_corr = euler_rates_to_body(roll, pitch, droll, dpitch)
        w = w_corr + w_gait
        v = v_gait.copy()
        v_corr = np.zeros(3)
        if cfg.height_control and n_stance >= 3 and math.isfinite(height):
            vz_world = cfg.k_height * kg * (ref_h - height)
            v_corr = R_level.T @ np.array([0.0, 0.0, vz_world])
            v = v + v_corr
        speed = float(np.linalg.norm(v))
        if speed > cfg.max_body_speed:
            v = v * (cfg.max_body_speed / speed)
            v_corr = v_corr * (cfg.max_body_speed / speed)

        q_new = q_prev.copy()
        unreachable = False
        frac = 0.0
        if n_stance >= 1 and (np.any(v != 0.0) or np.any(w != 0.0)):
            frac = 1.0
            for _ in range(cfg.max_backoff + 1):
                cand, ok = self._stance_step(q_prev, stance, v * frac, w * frac, dt)
                if ok:
                    q_new = cand
                    break
                frac *= 0.5
            else:
                frac = 0.0
            if frac < 1.0:
                unreachable = True
                messages.append(
                    f'body reference unreachable: stance step cut to {frac:.3g} of the request '
                    f'(roll error {math.degrees(e_roll):.2f} deg, pitch error '
                    f'{math.degrees(e_pitch):.2f} deg, height {ref_h:.3f} m)')

        # The corrections of this tick, accumulated for the legs that were already in swing
        # (a leg lifting off now starts from the identity).
        A, b = (state.correction[0].copy(), state.correction[1].copy())
        still_swinging = swing & state.swing_mask
        A[~still_swinging], b[~still_swinging] = np.eye(3), 0.0
        if cfg.swing_correction and frac > 0.0:
            Rt, c = _ground_motion(v_corr * frac, w_corr * frac, dt)
            A[still_swinging] = Rt @ A[still_swinging]
            b[still_swinging] = b[still_swinging] @ Rt.T + c

        # LTP: swing legs follow the planner, clamped to the joint limits.
        clamped: list[str] = []
        if gait_ok and inputs.swing_targets is not None:
            for name, value in inputs.swing_targets.targets.items():
                idx = _JOINT_INDEX.get(name)
                if idx is None or not math.isfinite(value):
                    continue
                lo, hi = self.q_lower[idx], self.q_upper[idx]
                v_c = min(max(float(value), lo), hi)
                if v_c != value:
                    clamped.append(name)
                q_new[idx] = v_c
            if cfg.swing_correction and np.any(swing):
                q_new, failed = self._correct_swing(q_new, swing, A, b)
                if failed:
                    messages.append('swing correction out of reach, planner targets kept: '
                                    + ', '.join(f'leg{i + 1}' for i in failed))
        if clamped:
            messages.append('swing targets clamped to joint limits: ' + ', '.join(clamped))

        qdot = (q_new - q_prev) / dt
        margin, height_new = self._margin(q_new, stance, roll, pitch)
        status = PostureStatus(False, tuple(stale), unreachable, tuple(clamped), tuple(messages))
        cmd = PostureCommand(t, q_new, qdot, stance, margin, e_roll, e_pitch, height, stamps,
                             status)
        return cmd, PostureState(q_cmd=q_new, swing_mask=swing, correction=(A, b))

    def _correct_swing(self, q: FloatArray, swing: BoolArray, A: FloatArray,
                       b: FloatArray) -> tuple[FloatArray, list[int]]:
        """Swing legs' joint targets moved through their corrections ``p -> A p + b``.

        Returns the joint angles (6, 3) rad and the legs whose corrected foot position is out
        of reach or of the joint limits (their planner targets are kept).
        """
        p = self.feet(q)
        p_corr = p.copy()
        p_corr[swing] = np.einsum('nij,nj->ni', A[swing], p[swing]) + b[swing]
        res = _kin.ik(self.model, p_corr)
        q_corr = np.asarray(res.q, dtype=float).reshape(6, 3)
        ok = np.asarray(res.success, dtype=bool) & self._within_limits(q_corr, swing)
        out = q.copy()
        use = swing & ok
        out[use] = q_corr[use]
        return out, [int(i) for i in np.flatnonzero(swing & ~ok)]

    def _margin(self, q: FloatArray, stance: BoolArray, roll: float,
                pitch: float) -> tuple[float, float]:
        """Stability margin (m) and body height (m) of joint angles q with this stance set."""
        if int(np.count_nonzero(stance)) == 0:
            return math.nan, math.nan
        p = self.feet(q) @ _rot_level(roll, pitch).T
        margin = stability_margin(p, stance, np.zeros(3)).s_m
        return float(margin), float(-np.mean(p[stance, 2]))
