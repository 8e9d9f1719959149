"""Foot-drift experiment: how far each whole-body formulation lets the stance feet slide.

Protocol (the paper's Figs. 6-7): from the nominal stance, move the body 10 deg about each
base_link axis in 1 deg steps, or 10 mm along each axis in 1 mm steps, one step per
T_s = 75 ms, with six stance legs and with the tripod of legs 1, 3, 5. The joint angles are
advanced by each formulation; the drift of a stance foot is the distance between where the
legs put it in the world (true body pose composed with FK) and where it started.

Formulations:
    paper-58-printed  eq. (58) exactly as printed, Omega_leg of (17) included (its sign
               contradicts (15), so the body turns the wrong way relative to the feet);
    paper-58   eq. (58) with the sign of (15) (Euler rates through (56),
               lambda_i = R_b P_bi), joint rates held over each T_s (zero-order hold, as
               on the robot);
    paper-hip  the rotation term about the hips but with consistent base_link frames
               (``stance_joint_rates(form='paper')``), zero-order hold;
    exact-zoh  the exact rate law (rotation about the feet), zero-order hold;
    exact-rk4  the exact rate law integrated with RK4 over each T_s
               (:func:`~myrmex_kinematics.wholebody.stance_step`);
    position   :func:`~myrmex_kinematics.wholebody.body_pose_ik` at each step.

Run ``python -m myrmex_kinematics.drift`` to print the table (Markdown, mm).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from .frames import rot_x, rot_y, rot_z
from .leg import fk
from .model import HexapodModel, load_model
from .wholebody import Form, body_pose_ik, paper_joint_rates, stance_joint_rates, stance_step

__all__ = ['FORMS', 'MOTIONS', 'DriftResult', 'drift_table', 'format_table', 'run_drift']

FloatArray = NDArray[np.float64]
T_S = 0.075
STEPS = 10
ROT_STEP = math.radians(1.0)
TRANS_STEP = 0.001
FORMS = ('paper-58-printed', 'paper-58', 'paper-hip', 'exact-zoh', 'exact-rk4', 'position')
MOTIONS = ('rot x', 'rot y', 'rot z', 'trans x', 'trans y', 'trans z')
STANCES: dict[str, tuple[bool, ...]] = {
    'six legs': (True,) * 6,
    'tripod 1-3-5': (True, False, True, False, True, False),
}


@dataclass(frozen=True)
class DriftResult:
    """Largest stance-foot drift (m) over the 10 steps, and whether every IK call succeeded."""

    max_drift: float
    ok: bool


def _body_path(motion: str) -> tuple[FloatArray, FloatArray, Callable[[float], FloatArray],
                                     Callable[[float], FloatArray], FloatArray]:
    """(v_base, w_base, R(t), p(t), paper angle-rate vector) of a constant-twist motion."""
    axis = 'xyz'.index(motion[-1])
    e = np.zeros(3)
    e[axis] = 1.0
    if motion.startswith('rot'):
        w = e * ROT_STEP / T_S
        rot = (rot_x, rot_y, rot_z)[axis]
        # paper angles: about x_base -> beta, about y_base -> -alpha, about z -> phi
        paper_rates = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])[axis]
        rate = ROT_STEP / T_S
        return (np.zeros(3), w, lambda t: rot(rate * t), lambda t: np.zeros(3),
                paper_rates * rate)
    v = e * TRANS_STEP / T_S
    return v, np.zeros(3), lambda t: np.eye(3), lambda t: v * t, np.zeros(3)


def run_drift(model: HexapodModel, motion: str, stance: tuple[bool, ...],
              form: str) -> DriftResult:
    """Run one case of the protocol; see the module docstring."""
    if form not in FORMS:
        msg = f'form: expected one of {", ".join(FORMS)}, got {form!r}'
        raise ValueError(msg)
    mask = np.array(stance, dtype=bool)
    v_base, w_base, rot_t, pos_t, paper_rates = _body_path(motion)
    q = np.array(model.q_stand, dtype=np.float64)
    feet_world = fk(model, q)  # body starts at the world origin, level
    ok = True
    worst = 0.0
    for k in range(STEPS):
        t0 = k * T_S
        if form == 'position':
            res = body_pose_ik(model, feet_world, rot_t(t0 + T_S), pos_t(t0 + T_S), mask, q)
            ok = ok and bool(np.all(res.success))
            q = res.q
        elif form == 'exact-rk4':
            q = stance_step(model, q, mask, v_base, w_base, T_S)
        elif form.startswith('paper-58'):
            angle = k * paper_rates * T_S
            v_world = rot_t(t0) @ v_base
            q = q + T_S * paper_joint_rates(model, q, mask, v_world, angle, paper_rates,
                                            omega_as_printed=form == 'paper-58-printed')
        else:
            law: Form = 'exact' if form == 'exact-zoh' else 'paper'
            q = q + T_S * stance_joint_rates(model, q, mask, v_base, w_base, law)
        t1 = t0 + T_S
        world = pos_t(t1) + fk(model, q) @ rot_t(t1).T
        drift = np.linalg.norm(world - feet_world, axis=-1)[mask]
        worst = max(worst, float(drift.max()))
    return DriftResult(worst, ok)


def drift_table(model: HexapodModel) -> dict[tuple[str, str, str], DriftResult]:
    """Every (stance, motion, form) case of the protocol."""
    return {(s, m, f): run_drift(model, m, stance, f)
            for s, stance in STANCES.items() for m in MOTIONS for f in FORMS}


def format_table(table: dict[tuple[str, str, str], DriftResult]) -> str:
    """Markdown table of the largest foot drift in mm."""
    lines = ['| stance | motion | ' + ' | '.join(FORMS) + ' |',
             '|---|---|' + '---:|' * len(FORMS)]
    for s in STANCES:
        for m in MOTIONS:
            cells = []
            for f in FORMS:
                r = table[(s, m, f)]
                mm = r.max_drift * 1e3
                text = f'{mm:.3f}' if mm >= 1e-3 else f'{mm:.1e}'
                cells.append(text + ('' if r.ok else ' (IK failed)'))
            lines.append(f'| {s} | {m} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def main() -> int:
    """Print the foot-drift table of the packaged model."""
    import sys

    sys.stdout.write(format_table(drift_table(load_model())) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
