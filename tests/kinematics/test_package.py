"""Package hygiene: cheap import, no ROS, compiled-code cache outside the source tree."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

import myrmex_kinematics

SRC = Path(myrmex_kinematics.__file__).resolve().parents[1]


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, cwd=str(SRC))
    return out.stdout.strip()


def test_import_loads_neither_ros_nor_numba() -> None:
    code = ('import sys, myrmex_kinematics as mk; mk.load_model(); '
            'print(sorted(m for m in ("rclpy", "numba") if m in sys.modules))')
    assert _run(code) == '[]'


def test_numba_cache_is_outside_the_source_tree() -> None:
    code = ('import myrmex_kinematics as mk; m = mk.load_model(); mk.fk(m, m.q_stand); '
            'from myrmex_kinematics import _fast; print(_fast.numba.config.CACHE_DIR)')
    cache_dir = Path(_run(code)).resolve()
    assert SRC not in cache_dir.parents
    repo = SRC.parents[1]
    assert repo not in cache_dir.parents
    assert not list(SRC.rglob('*.nbi')) and not list(SRC.rglob('*.nbc'))


def test_pure_numpy_fallback_gives_the_same_results() -> None:
    code = ('import os; os.environ["MYRMEX_KINEMATICS_NO_JIT"] = "1"; '
            'import numpy as np, myrmex_kinematics as mk; m = mk.load_model(); '
            'q = m.q_stand + 0.1; '
            'r = mk.stance_joint_rates(m, q, [True] * 6, [0.01, 0, 0], [0, 0.1, 0.2]); '
            'print(mk.fast_path_available(), float(r.sum()))')
    flag, total = _run(code).split()
    assert flag == 'False'
    import numpy as np

    m = myrmex_kinematics.load_model()
    r = myrmex_kinematics.stance_joint_rates(m, m.q_stand + 0.1, [True] * 6, [0.01, 0, 0],
                                             [0, 0.1, 0.2])
    assert abs(float(total) - float(np.sum(r))) < 1e-9


def test_warm_up_loads_the_kernels(model: myrmex_kinematics.HexapodModel) -> None:
    assert myrmex_kinematics.warm_up(model) is True
    assert myrmex_kinematics.fast_path_available()
