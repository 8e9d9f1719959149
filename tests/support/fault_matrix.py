"""The fault matrix's bookkeeping: what each phase saw on /diagnostics, and when.

Every phase injects one fault at ``start``, ends it at ``end`` and records, from the
``/diagnostics`` statuses received (wall time of arrival in the test process): the delay to
the first status at WARN or worse, the worst level seen, and the delay from ``end`` to the
first OK after which no fault level came back. ``MATRIX`` collects one row per phase; the
suite prints it at the end (``-s``), the numbers of docs/reliability.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time

from diagnostic_msgs.msg import DiagnosticArray

LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
MATRIX: list[str] = []


def _level(status) -> int:
    value = status.level
    return value[0] if isinstance(value, bytes) else int(value)


@dataclass
class DiagLog:
    """Statuses of the named nodes as they arrive: (wall time, name, level, message)."""

    names: tuple[str, ...]
    entries: list[tuple[float, str, int, str]] = field(default_factory=list)

    def subscribe(self, node) -> None:
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 50)

    def _on(self, msg: DiagnosticArray) -> None:
        t = time.monotonic()
        for status in msg.status:
            if status.name in self.names:
                self.entries.append((t, status.name, _level(status), status.message))

    def level(self, name: str) -> int | None:
        """The latest level of ``name``."""
        for _, n, level, _ in reversed(self.entries):
            if n == name:
                return level
        return None

    def since(self, name: str, start: float) -> list[tuple[float, int, str]]:
        """(seconds after ``start``, level, message) of ``name`` from ``start`` on."""
        return [(round(t - start, 2), lv, m[:80]) for t, n, lv, m in self.entries
                if n == name and t >= start]

    def phase(self, name: str, label: str, start: float, end: float, until: float,
              at_least: int = 1) -> dict[str, float | int | str]:
        """Measure one phase of ``name``; the row is added to ``MATRIX``."""
        seen = [(t, lv, m) for t, n, lv, m in self.entries if n == name and start <= t <= until]
        first_bad = next((t for t, lv, _ in seen if lv >= at_least), math.inf)
        worst = max((lv for t, lv, _ in seen if t <= end + 0.5), default=-1)
        message = next((m for t, lv, m in seen if lv == worst), '')
        recovered = math.inf
        for t, lv, _ in seen:
            if t < end:
                continue
            if lv == 0 and math.isinf(recovered):
                recovered = t
            elif lv > 0:
                recovered = math.inf
        row = {'detect_s': first_bad - start, 'worst': worst,
               'recover_s': recovered - end, 'message': message}
        MATRIX.append(f'{label:<34} {name:<26} {LEVELS.get(worst, "-"):<5} '
                      f'detected {row["detect_s"]:.2f} s, OK {row["recover_s"]:.2f} s after '
                      f'the end: {message[:90]}')
        return row
