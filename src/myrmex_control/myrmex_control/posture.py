"""Whole-body posture controller: the paper's cycle RPL -> WBK -> LTP -> WTL -> WSL, one pure tick.

The parts: the data (:mod:`myrmex_control.posture_types`), the attitude pieces
(:mod:`myrmex_control.posture_attitude`), the ground under the stance feet
(:mod:`myrmex_control.posture_ground`), load sharing (:mod:`myrmex_control.posture_load`);
this module is the tick that puts them together.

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
    LOAD (``control_mode: adaptive``) stance feet: the admittance of
         :mod:`myrmex_control.posture_load` moves each along gravity towards its share of the
         load measured from the joint efforts (``joint_states`` effort through
         ``myrmex_kinematics.foot_forces``), in ticks whose stance set is the previous
         tick's; the height law regulates the height over the
         plane of the stance feet (:mod:`myrmex_control.posture_ground`), raised where the
         clearances need it.
    WTL / WSL  the command: all 18 joints, positions and velocities.

Attitude law and its stability bound: :mod:`myrmex_control.posture_attitude`; the gains are
``k_pitch``, ``k_roll`` (the paper's) in ``paper`` mode and ``adaptive_k_pitch``,
``adaptive_k_roll`` in ``adaptive`` mode.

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

from dataclasses import replace
import math
from typing import Any

import numpy as np

from myrmex_control import _kin
from myrmex_control.posture_attitude import (
    body_to_euler_rates,
    euler_rates_to_body,
    ground_motion,
    rot_level,
)
from myrmex_control.posture_ground import clearance_height, ground_plane
from myrmex_control.posture_load import (
    admittance_rates,
    centre_of_mass,
    load_shares,
    normal_forces,
)
from myrmex_control.posture_types import (
    JOINT_INDEX,
    BoolArray,
    FloatArray,
    PostureCommand,
    PostureConfig,
    PostureInputs,
    PostureState,
    PostureStatus,
)
from myrmex_kinematics import stability_margin

__all__ = ['PostureCore']

#: Least measured load (N) on the stance feet for load sharing: below it the robot is not
#: standing on them (lifted, or the efforts are not forces).
_MIN_TOTAL_LOAD = 5.0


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
        #: The lowest points of the coxae (6, 3) m in base_link: the links nearest the
        #: terrain after the feet (below the hips by the coxa drop and the link radius).
        self.low_points = np.asarray(model.p_base_hip, dtype=float) + np.array(
            [0.0, 0.0, float(model.coxa_drop) - float(model.link_radius)])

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
                if name in JOINT_INDEX:
                    swing[JOINT_INDEX[name][0]] = True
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

        R_level = rot_level(roll, pitch)
        p_body = self.feet(q_prev)
        n_stance = int(np.count_nonzero(stance))
        feet_level = p_body[stance] @ R_level.T
        height = float(-np.mean(feet_level[:, 2])) if n_stance else math.nan
        adaptive = cfg.control_mode == 'adaptive'
        raised = state.height_raise
        if adaptive and n_stance >= 3:
            # The height over the ground plane of the stance feet, raised so that no link
            # but a foot reaches the terrain (the body over a high foothold, a coxa over a
            # rising slope).
            plane = ground_plane(feet_level)
            if plane is not None:
                height = -float(plane[0])
            need = clearance_height(feet_level, plane, self.low_points @ R_level.T,
                                    cfg.foot_clearance, cfg.hip_clearance)
            raise_to = float(np.clip(min(need, cfg.max_height) - ref_h, 0.0, None))
            step = cfg.max_raise_rate * dt
            raised = float(np.clip(raise_to, raised - step, raised + step))
            ref_h += raised

        # WBK: the stance legs produce the body twist.
        kg = 1.0 / cfg.gain_reference_period
        if cfg.attitude_control:
            k_pitch, k_roll = cfg.attitude_gains()
            droll, dpitch = k_roll * kg * e_roll, k_pitch * kg * e_pitch
            rate = inputs.imu.rate if inputs.imu is not None else None
            if adaptive and cfg.gyro_damping > 0.0 and rate is not None:
                # D term: the tilt rates the gyro measures now, before the angles have moved.
                roll_rate, pitch_rate = body_to_euler_rates(roll, pitch, rate)
                droll -= cfg.gyro_damping * roll_rate
                dpitch -= cfg.gyro_damping * pitch_rate
            droll = float(np.clip(droll, -cfg.max_body_rate, cfg.max_body_rate))
            dpitch = float(np.clip(dpitch, -cfg.max_body_rate, cfg.max_body_rate))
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

        # LOAD: the stance feet move along gravity towards their share of the load.
        force = share = np.full(6, math.nan)
        offset = np.where(stance, state.load_offset, 0.0)
        js = inputs.joint_states
        # Only on a settled support: in the tick a leg lands or lifts the least-norm shares
        # of the union would push the landing feet back up and the lifting ones down.
        settled = bool(np.array_equal(swing, state.swing_mask))
        if adaptive and settled and js is not None and js.effort is not None:
            q_new, offset, force, share = self._share_load(
                q_new, stance, offset, js.q, js.effort, R_level)

        # The corrections of this tick, accumulated for the legs that were already in swing
        # (a leg lifting off now starts from the identity).
        A, b = (state.correction[0].copy(), state.correction[1].copy())
        still_swinging = swing & state.swing_mask
        A[~still_swinging], b[~still_swinging] = np.eye(3), 0.0
        if cfg.swing_correction and frac > 0.0:
            Rt, c = ground_motion(v_corr * frac, w_corr * frac, dt)
            A[still_swinging] = Rt @ A[still_swinging]
            b[still_swinging] = b[still_swinging] @ Rt.T + c

        # LTP: swing legs follow the planner, clamped to the joint limits.
        clamped: list[str] = []
        if gait_ok and inputs.swing_targets is not None:
            for name, value in inputs.swing_targets.targets.items():
                idx = JOINT_INDEX.get(name)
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
                             status, force, share)
        return cmd, PostureState(q_cmd=q_new, swing_mask=swing, correction=(A, b),
                                 load_offset=offset, height_raise=raised)

    def _share_load(self, q: FloatArray, stance: BoolArray, offset: FloatArray,
                    q_meas: FloatArray, effort: FloatArray, R_level: FloatArray,
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """One admittance step of the stance feet of the command ``q`` (6, 3) rad.

        Forces from the measured joint angles ``q_meas`` (6, 3) rad and efforts ``effort``
        (6, 3) N m; ``offset`` (6,) m the stance feet's displacements since touchdown.
        Returns the new command, the new offsets, the measured normal forces (6,) N and the
        desired shares (6,) N (NaN for swing legs).
        """
        cfg = self.config
        force = normal_forces(self.model, q_meas, effort, R_level)
        share = np.full(6, math.nan)
        known = stance & np.isfinite(force)
        total = float(np.sum(np.maximum(force[known], 0.0)))
        if int(np.count_nonzero(known)) < 3 or total < _MIN_TOTAL_LOAD:
            return q, offset, force, share
        p_level = self.feet(q) @ R_level.T
        cog = centre_of_mass(self.model, q) @ R_level.T
        share[known] = load_shares(p_level[known, :2], total, cog[:2])
        rate = admittance_rates(force, share, cfg.load_gain, cfg.load_deadband,
                                cfg.max_load_rate)
        new_offset = np.where(known, np.clip(offset + rate * cfg.period, -cfg.max_load_offset,
                                             cfg.max_load_offset), offset)
        dz = new_offset - offset
        move = known & (dz != 0.0)
        if not move.any():
            return q, offset, force, share
        p_level[move, 2] += dz[move]
        res = _kin.ik(self.model, p_level @ R_level)
        q_ik = np.asarray(res.q, dtype=float).reshape(6, 3)
        ok = move & np.asarray(res.success, dtype=bool) & self._within_limits(q_ik, move)
        out = q.copy()
        out[ok] = q_ik[ok]
        return out, np.where(ok, new_offset, offset), force, share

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
        p = self.feet(q) @ rot_level(roll, pitch).T
        margin = stability_margin(p, stance, np.zeros(3)).s_m
        return float(margin), float(-np.mean(p[stance, 2]))
