"""Metrics of each experiment kind from its recordings (pure numpy).

Attitude is always the ground truth of the simulator (``sim/ground_truth``, world ->
base_link), roll and pitch relative to gravity, in degrees in the outputs. The CoG is taken
at the body centre (the paper's assumption 4); the support polygon is that of the feet the
simulator reports in contact (normal force above :data:`CONTACT_N`), at their positions from
the measured joint angles and the ground-truth body pose.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myrmex_bringup.experiments.metrics import (
    attitude_from_quats,
    fraction_inside,
    p95_abs_deg,
    settle_time,
    support_series,
)
from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.spec import DEG, STEP_AXES, STEP_COUNT, T_S, step_phase
from myrmex_kinematics.quaternion import quat_to_matrix, quats_to_euler

__all__ = ['CONTACT_N', 'analyse', 'attitude_series', 'rotation_from_quats']

FloatArray = NDArray[np.float64]
FeetFn = Callable[[FloatArray], FloatArray]
CONTACT_N = 1.0  # N, normal force above which a foot counts as on the ground
FRONT_FOOT_X = 0.23  # m, front feet ahead of the body centre in the nominal stance


def rotation_from_quats(quats: FloatArray) -> FloatArray:
    """Rotation matrices (N, 3, 3) of quaternions (N, 4) in (x, y, z, w) order."""
    return quat_to_matrix(np.asarray(quats, dtype=float).reshape(-1, 4))


def attitude_series(rec: Recording, t0: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Ground-truth (t - t0 (N,), roll (N,), pitch (N,)) in seconds and radians."""
    t, gt = rec.series('gt')
    if len(t) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    rp = attitude_from_quats(gt[:, 3:7])
    return t - t0, rp[:, 0], rp[:, 1]


def yaw_series(rec: Recording) -> FloatArray:
    """Ground-truth yaw (N,) rad, unwrapped."""
    _, gt = rec.series('gt')
    return np.unwrap(quats_to_euler(gt[:, 3:7])[:, 2])


def margin_series(rec: Recording, feet_fn: FeetFn) -> tuple[FloatArray, FloatArray]:
    """(t (N,), S_M (N,)) of the CoG projection in the polygon of the contacting feet."""
    t_gt, gt = rec.series('gt')
    t_js, js = rec.series('js')
    t_c, contacts = rec.series('contacts')
    if min(len(t_gt), len(t_js), len(t_c)) == 0:
        return np.zeros(0), np.zeros(0)
    t = t_c
    i_gt = np.clip(np.searchsorted(t_gt, t), 0, len(t_gt) - 1)
    i_js = np.clip(np.searchsorted(t_js, t), 0, len(t_js) - 1)
    q = js[i_js].reshape(-1, 6, 3)
    ok = np.all(np.isfinite(q.reshape(len(q), -1)), axis=1)
    feet_base = np.full((len(t), 6, 3), np.nan)
    if np.any(ok):
        feet_base[ok] = feet_fn(q[ok])
    R = rotation_from_quats(gt[i_gt, 3:7])
    pos = gt[i_gt, 0:3]
    feet_world = np.einsum('nij,nkj->nki', R, feet_base) + pos[:, None, :]
    margins = support_series(feet_world, contacts > CONTACT_N, pos)
    return t, margins


def _walk_window(rec: Recording, t0: float, extent: Sequence[float] | None) -> NDArray[np.bool_]:
    """Per ground-truth sample: inside the walking metrics' window."""
    t, _, _ = attitude_series(rec, t0)
    _, gt = rec.series('gt')
    sel = t >= 0.0
    if extent is not None and len(gt):
        # Over the patch: from the front feet reaching it to the body centre leaving it.
        sel &= (gt[:, 0] >= extent[0] - FRONT_FOOT_X) & (gt[:, 0] <= extent[1])
    return sel


def metric_windows(kind: str, rec: Recording, t0: float,
                   params: Mapping[str, Any]) -> list[tuple[float, float]]:
    """The spans of time (s from ``t0``) the experiment's metrics are computed over."""
    if kind == 'walk':
        t, _, _ = attitude_series(rec, t0)
        sel = _walk_window(rec, t0, params.get('extent'))
        return [(float(t[sel][0]), float(t[sel][-1]))] if np.any(sel) else []
    if kind in ('platform', 'blocks'):
        return [(float(s), float(s) + 1.99) for s in params.get('stops', ())]
    if kind == 'trajectory':
        t_ref, _ = rec.series('ref')
        return [(0.0, float(t_ref[-1]) - t0)] if len(t_ref) else []
    return []


def _walk_metrics(rec: Recording, t0: float, feet_fn: FeetFn | None,
                  extent: Sequence[float] | None) -> dict[str, float]:
    """Attitude over the samples with the body above the terrain patch (all after t0 if none)."""
    t, roll, pitch = attitude_series(rec, t0)
    _, gt = rec.series('gt')
    sel = _walk_window(rec, t0, extent)
    out = {
        'pitch_p95_deg': p95_abs_deg(pitch[sel]),
        'roll_p95_deg': p95_abs_deg(roll[sel]),
        'pitch_max_deg': float(np.degrees(np.max(np.abs(pitch[sel])))) if np.any(sel)
        else math.nan,
        'roll_max_deg': float(np.degrees(np.max(np.abs(roll[sel])))) if np.any(sel) else math.nan,
        'distance_m': float(np.hypot(*(gt[sel][-1, :2] - gt[sel][0, :2]))) if np.any(sel)
        else math.nan,
    }
    if feet_fn is not None:
        tm, m = margin_series(rec, feet_fn)
        msel = (tm - t0) >= 0.0
        out['cog_inside_fraction'] = fraction_inside(m[msel])
        finite = m[msel][np.isfinite(m[msel])]
        out['min_margin_m'] = float(np.min(finite)) if finite.size else math.nan
    return out


def _steps_metrics(rec: Recording, t0: float) -> dict[str, float]:
    """Achieved and commanded displacement per axis over each outward ramp (mm or deg)."""
    t, gt = rec.series('gt')
    tt = t - t0
    rp = attitude_from_quats(gt[:, 3:7])
    yaw = yaw_series(rec)
    world = np.column_stack([gt[:, 0:3], rp, yaw])
    out: dict[str, float] = {}
    ramp = STEP_COUNT * T_S
    for k, axis in enumerate(STEP_AXES):
        # Start of this axis's outward ramp and the end of it (plus a little settling).
        start = None
        for probe in np.arange(0.0, 200.0, T_S / 4):
            a, s = step_phase(float(probe))
            if a == k and s > 0:
                start = float(probe)
                break
            if a < 0:
                break
        if start is None:
            continue
        i0 = int(np.searchsorted(tt, start))
        i1 = int(np.searchsorted(tt, start + ramp + 0.3))
        if i1 >= len(tt) or i0 >= len(tt):
            continue
        out[f'_start_{axis}'] = start
        if k < 3:
            # Translation in the body's initial heading, mm.
            yaw0 = yaw[i0]
            c, s = math.cos(yaw0), math.sin(yaw0)
            d = world[i1, 0:3] - world[i0, 0:3]
            d_body = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
            out[f'{axis}_mm'] = float(d_body[k] * 1000.0)
        else:
            out[f'{axis}_deg'] = float(np.degrees(world[i1, k] - world[i0, k]))
    # What was actually commanded over the same windows: the published twist, held between
    # publications (the driver is not part of the lockstep, so under load a publication can
    # come late and the ramp as received differs from the schedule's 10 steps).
    t_tw, tw = rec.series('twist_ref')
    if len(t_tw) > 1:
        hold = np.diff(t_tw, append=t_tw[-1])
        for k, axis in enumerate(STEP_AXES):
            key = f'{axis}_mm' if k < 3 else f'{axis}_deg'
            if key not in out:
                continue
            start = out.pop(f'_start_{axis}')
            sel = (t_tw - t0 >= start) & (t_tw - t0 < start + ramp + 0.3)
            total = float(np.sum(tw[sel, k] * hold[sel]))
            out[f'{key}_commanded'] = total * (1000.0 if k < 3 else float(np.degrees(1.0)))
    for key in [k for k in out if k.startswith('_start_')]:
        out.pop(key)
    out['scheduled'] = STEP_COUNT * 1.0
    return out


def _trajectory_metrics(rec: Recording, t0: float) -> dict[str, float]:
    t, roll, pitch = attitude_series(rec, t0)
    t_ref, ref = rec.series('ref')
    if len(t_ref) == 0 or len(t) == 0:
        return {}
    r_roll = np.interp(t + t0, t_ref, ref[:, 1])
    r_pitch = np.interp(t + t0, t_ref, ref[:, 2])
    sel = (t >= 0.0) & (t + t0 <= t_ref[-1])
    e_r, e_p = (roll - r_roll)[sel], (pitch - r_pitch)[sel]
    return {
        'roll_rms_error_deg': float(np.degrees(np.sqrt(np.mean(e_r ** 2)))),
        'pitch_rms_error_deg': float(np.degrees(np.sqrt(np.mean(e_p ** 2)))),
        'roll_max_error_deg': float(np.degrees(np.max(np.abs(e_r)))),
        'pitch_max_error_deg': float(np.degrees(np.max(np.abs(e_p)))),
    }


def _disturbance_metrics(rec: Recording, t0: float, stop: float,
                         stops: Sequence[float]) -> dict[str, Any]:
    """Errors against level references (0 deg): peak, 2 s after the rig comes to rest, and
    the settling time into 1 deg after each rest.

    ``stops`` are the times (s) at which the rig stops moving; the error 2 s later is read
    just before 2 s (the rig may start its next motion at exactly 2 s), and the settling
    time is that from the stop after which the error stays within 1 deg up to then (NaN:
    not within 1 deg at 1.99 s).
    """
    t, roll, pitch = attitude_series(rec, t0)
    err = np.degrees(np.maximum(np.abs(roll), np.abs(pitch)))
    sel = t >= 0.0
    after = (t >= stop + 2.0)
    rests = [s_i for s_i in stops if s_i + 1.99 <= t[-1]]
    at_2s = [float(np.interp(s_i + 1.99, t, err)) for s_i in rests]
    settle = [settle_time(t, err, s_i, 1.0, s_i + 1.99) for s_i in rests]
    return {
        'error_2s_after_each_stop_deg': [round(e, 3) for e in at_2s],
        'worst_error_2s_after_stop_deg': max(at_2s) if at_2s else math.nan,
        'settle_1deg_after_each_stop_s': [round(x, 3) for x in settle],
        'worst_settle_1deg_s': (math.nan if not settle or any(map(math.isnan, settle))
                                else max(settle)),
        'peak_error_deg': float(np.max(err[sel])) if np.any(sel) else math.nan,
        'peak_roll_deg': float(np.degrees(np.max(np.abs(roll[sel])))) if np.any(sel)
        else math.nan,
        'peak_pitch_deg': float(np.degrees(np.max(np.abs(pitch[sel])))) if np.any(sel)
        else math.nan,
        'error_2s_after_stop_deg': float(np.max(err[after])) if np.any(after) else math.nan,
    }


def analyse(kind: str, recordings: Mapping[str, Recording], t0: Mapping[str, float],
            params: Mapping[str, Any], feet_fn: FeetFn | None = None) -> dict[str, Any]:
    """Metrics of one experiment: one dict per run label, plus cross-run ratios.

    Args:
        kind: the experiment kind (see :class:`~myrmex_bringup.experiments.spec.Experiment`).
        recordings: per run label, its recording.
        t0: per run label, the sim time (s) at which its schedule started.
        params: the experiment's parameters (disturbance times, etc.).
        feet_fn: joint angles (N, 6, 3) rad -> foot positions (N, 6, 3) m in base_link.
    """
    out: dict[str, Any] = {}
    for label, rec in recordings.items():
        if kind == 'walk':
            out[label] = _walk_metrics(rec, t0[label], feet_fn, params.get('extent'))
        elif kind == 'steps':
            out[label] = _steps_metrics(rec, t0[label])
        elif kind == 'trajectory':
            out[label] = _trajectory_metrics(rec, t0[label])
        elif kind in ('platform', 'blocks'):
            out[label] = _disturbance_metrics(rec, t0[label], float(params.get('stop', 0.0)),
                                              params.get('stops', ()))
    if kind == 'walk' and 'control' in out and 'no_control' in out:
        c, n = out['control'], out['no_control']
        out['pitch_reduction'] = (n['pitch_p95_deg'] / c['pitch_p95_deg']
                                  if c['pitch_p95_deg'] > 0 else math.inf)
        out['roll_reduction'] = (n['roll_p95_deg'] / c['roll_p95_deg']
                                 if c['roll_p95_deg'] > 0 else math.inf)
    return out


__all__ += ['margin_series', 'metric_windows', 'yaw_series', 'DEG']


WALK_DURATION = 30.0  # s of walking at 0.06 m/s per run (the "distance in 30 s")
FALL_TILT = math.radians(30.0)  # a body tilted further than this has fallen


def walk_extras(t: np.ndarray, gt: np.ndarray, t0: float,
                extent: Sequence[float] | None) -> dict[str, float]:
    """Distance in the first :data:`WALK_DURATION` s, falls, and whether the patch was crossed.

    Args:
        t: ground-truth times (N,), s.
        gt: ground-truth rows (N, 7): position (m) and quaternion (x, y, z, w).
        t0: time the walk started, s.
        extent: the terrain feature's ``(x0, x1, y0, y1)``, m, if any.
    """
    sel = (t >= t0) & (t <= t0 + WALK_DURATION + 1e-9)
    if not np.any(sel):
        return {'distance_30s_m': math.nan, 'fell': math.nan, 'crossed': math.nan}
    pos = gt[sel, 0:3]
    rp = attitude_from_quats(gt[sel, 3:7])
    tilt = float(np.max(np.abs(rp)))
    out = {'distance_30s_m': float(np.hypot(*(pos[-1, :2] - pos[0, :2]))),
           'fell': float(tilt > FALL_TILT),
           'max_tilt_deg': math.degrees(tilt)}
    if extent is not None:
        # Crossed and left: the rear feet (as far behind as the front ones are ahead) past
        # the far edge.
        out['crossed'] = float(np.max(pos[:, 0]) > extent[1] + FRONT_FOOT_X)
    return out
