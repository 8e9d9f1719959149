"""``make bench``: progress on every long wait, and a closing table of figures and targets.

Runs ``bench/bench_latency.py`` (its graph as real processes over DDS) for a short
measurement and reads its output as ``make bench`` does; no assertion on the numbers.
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'bench'))

from figures import figure, summary  # noqa: E402

pytestmark = pytest.mark.integration


def test_summary_table_judges_each_figure(tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    figures = tmp_path / 'figures'
    monkeypatch.setenv('MYRMEX_FIGURES', str(figures))
    figure('bench_x', 'ratio', 1.2, 'x', at_most=1.5, source='issue')
    figure('bench_x', 'rate', 0.8, 'x', at_least=1.0)
    figure('bench_x', 'time', 3.0, 'us')
    table = summary(figures.read_text().splitlines())
    assert 'met' in table[1] and '<= 1.5' in table[1]
    assert 'NOT MET' in table[2] and '>= 1' in table[2]
    assert table[3].split()[-1] == '-'
    assert table[-1] == '1 of 2 figures with a target meet it; 1 have none'


def test_bench_latency_reports_progress_and_its_figures(tmp_path: Path) -> None:
    figures = tmp_path / 'figures'
    run = subprocess.run([sys.executable, str(REPO / 'bench' / 'bench_latency.py'),
                          '--seconds', '12'], capture_output=True, text=True, timeout=300,
                         check=False, cwd=tmp_path,
                         env={**os.environ, 'MYRMEX_FIGURES': str(figures)})
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert any('waiting for joint_commands' in line for line in lines), run.stdout
    assert any('measuring, 10/12 s' in line for line in lines), run.stdout
    table = summary(figures.read_text().splitlines())
    assert any('bench_latency: control path / relay floor, median' in row and '<= 1.5' in row
               for row in table), table
