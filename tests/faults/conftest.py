"""Print the fault matrix (one row per phase) at the end of the session."""

from __future__ import annotations

from support.fault_matrix import MATRIX


def pytest_terminal_summary(terminalreporter) -> None:  # type: ignore[no-untyped-def]
    if MATRIX:
        terminalreporter.section('fault matrix')
        for row in MATRIX:
            terminalreporter.write_line(row)
