"""Benchmark of myrmex_kinematics: one whole-body step and batch FK + IK.

Prints numbers only (no pass/fail). Run: ``scripts/rosenv python bench/bench_kinematics.py``.
"""

from __future__ import annotations

from pathlib import Path
import statistics
import subprocess
import sys
import time

from figures import figure
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'myrmex_kinematics'))

import myrmex_kinematics as mk
from myrmex_kinematics.reference import fk_reference, ik_reference
from myrmex_kinematics.reference import jacobian_reference as _jac_ref


def _median_us(fn, repeats: int = 2000, inner: int = 10) -> float:  # type: ignore[no-untyped-def]
    for _ in range(200):
        fn()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter_ns() - t0) / inner / 1000.0)
    return statistics.median(samples)


def _best_s(fn, repeats: int = 5) -> float:  # type: ignore[no-untyped-def]
    fn()
    return min(_timed(fn) for _ in range(repeats))


def _timed(fn) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _startup() -> tuple[float, float]:
    code = ('import time; t0 = time.perf_counter(); import myrmex_kinematics as mk; '
            'm = mk.load_model(); t1 = time.perf_counter(); '
            'mk.stance_joint_rates(m, m.q_stand, [True] * 6, [0.0] * 3, [0.0] * 3); '
            'mk.ik(m, mk.fk(m, m.q_stand)); t2 = time.perf_counter(); '
            'print(t1 - t0, t2 - t1)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, env=None, cwd=str(Path(__file__).resolve().parents[1]
                                                       / 'src' / 'myrmex_kinematics'))
    a, b = (float(x) for x in out.stdout.split())
    return a, b


def _literal_step(model: mk.HexapodModel, q: np.ndarray, mask: np.ndarray, v: np.ndarray,
                  w: np.ndarray) -> np.ndarray:
    """Eq. (22) literally: 18x18 block-diagonal J_b, J_x1 (3k x 6), one dense solve."""
    legs = np.flatnonzero(mask)
    p = fk_reference(model, q)[legs]
    jac = _jac_ref(model, q)[legs]
    k = len(legs)
    j_b = np.zeros((3 * k, 3 * k))
    j_x1 = np.zeros((3 * k, 6))
    for n in range(k):
        j_b[3 * n:3 * n + 3, 3 * n:3 * n + 3] = jac[n]
        j_x1[3 * n:3 * n + 3, :3] = np.eye(3)
        j_x1[3 * n:3 * n + 3, 3:] = -mk.skew(p[n])
    qdot = np.linalg.solve(j_b, -j_x1 @ np.concatenate([v, w]))
    out = np.zeros((6, 3))
    out[legs] = qdot.reshape(k, 3)
    return out


def main() -> int:
    """Run the benchmarks and print the figures."""
    model = mk.load_model()
    q = np.array(model.q_stand) + 0.05
    mask = np.ones(6, dtype=bool)
    v = np.array([0.01, 0.0, 0.005])
    w = np.array([0.0, 0.1, 0.2])
    fast = _median_us(lambda: mk.stance_joint_rates(model, q, mask, v, w, 'exact'))
    ref = _median_us(lambda: mk.stance_joint_rates_reference(model, q, mask, v, w, 'exact'),
                     repeats=500)
    lit = _median_us(lambda: _literal_step(model, q, mask, v, w), repeats=300)
    assert np.allclose(_literal_step(model, q, mask, v, w),
                       mk.stance_joint_rates(model, q, mask, v, w), atol=1e-9)
    out = sys.stdout
    out.write(f'fast path (numba): {mk.fast_path_available()}\n')
    out.write('whole-body step, 6 stance legs (FK + Jacobians + solve), median per call:\n')
    out.write(f'  stance_joint_rates            {fast:8.2f} us\n')
    out.write(f'  vectorised numpy reference    {ref:8.2f} us\n')
    out.write(f'  speed-up                      {ref / fast:8.1f} x\n')
    figure('bench_kinematics', 'stance_joint_rates, median', fast, 'us')
    figure('bench_kinematics', 'stance_joint_rates speed-up over numpy', ref / fast, 'x')
    out.write(f'  eq. (22) literally (18x18)    {lit:8.2f} us  ({lit / fast:.1f} x slower)\n')

    n = 100_000
    rng = np.random.default_rng(0)
    qs = rng.uniform(model.q_lower, model.q_upper, size=(n, 6, 3))
    t_fast = _best_s(lambda: mk.ik(model, mk.fk(model, qs)))
    t_ref = _best_s(lambda: ik_reference(model, fk_reference(model, qs)), repeats=3)
    out.write(f'batch FK + IK, N = {n} configurations ({6 * n} legs), best of 5:\n')
    out.write(f'  fk + ik (compiled)            {6 * n / t_fast / 1e6:8.2f} M legs/s '
              f'({t_fast * 1e3:.1f} ms)\n')
    out.write(f'  fk + ik (numpy reference)     {6 * n / t_ref / 1e6:8.2f} M legs/s '
              f'({t_ref * 1e3:.1f} ms)\n')
    imp, first = _startup()
    out.write('fresh process (compiled code cached):\n')
    out.write(f'  import + load_model           {imp * 1e3:8.1f} ms\n')
    out.write(f'  first calls (numba load)      {first * 1e3:8.1f} ms\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
