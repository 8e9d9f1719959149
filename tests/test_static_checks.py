"""ruff and mypy are part of the test suite, as ament's linters are part of ``colcon test``."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parents[1]


def _run(*command: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', *command], cwd=REPO, capture_output=True,
                          text=True, timeout=600, check=False)


def test_ruff_is_clean() -> None:
    result = _run('ruff', 'check', '--no-cache', 'src', 'tests', 'bench')
    assert result.returncode == 0, result.stdout + result.stderr


def test_mypy_is_clean() -> None:
    # Configuration (strict for the cores, relaxed for rclpy adapters) is in pyproject.toml.
    result = _run('mypy', '--no-incremental', '--cache-dir', '/dev/null')
    assert result.returncode == 0, result.stdout + result.stderr
