"""The figures a benchmark reports, each against its target, and the summary of ``make bench``.

A benchmark calls :func:`figure` for each number that matters; with ``MYRMEX_FIGURES`` set
(``make bench`` sets it) the figure is appended to that file as one ``#figure {json}``
line, and nothing is printed (the benchmark's own report has the number).
``python bench/figures.py FILE`` reads the lines back and prints one table: figure, value,
target, verdict. A target is a bound (``<=`` or ``>=``) where the project states one (a test, an
issue, a README), none otherwise.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import sys

__all__ = ['figure', 'summary']

PREFIX = '#figure '


def figure(bench: str, name: str, value: float, unit: str, at_most: float | None = None,
           at_least: float | None = None, source: str = '') -> None:
    """Record one figure of ``bench`` with its bound (``at_most`` / ``at_least``, if any)."""
    path = os.environ.get('MYRMEX_FIGURES')
    if not path:
        return
    with open(path, 'a', encoding='utf-8') as stream:
        stream.write(PREFIX + json.dumps({
            'bench': bench, 'name': name, 'value': value, 'unit': unit, 'at_most': at_most,
            'at_least': at_least, 'source': source}) + '\n')


def _verdict(row: dict[str, object]) -> str:
    value = row['value']
    high, low = row.get('at_most'), row.get('at_least')
    if high is None and low is None:
        return '-'
    if not isinstance(value, int | float) or not math.isfinite(value):
        return 'FAIL'
    ok = (high is None or value <= high) and (low is None or value >= low)  # type: ignore[operator]
    return 'met' if ok else 'NOT MET'


def _target(row: dict[str, object]) -> str:
    parts = []
    if row.get('at_least') is not None:
        parts.append(f'>= {row["at_least"]:g}')
    if row.get('at_most') is not None:
        parts.append(f'<= {row["at_most"]:g}')
    return ' and '.join(parts) or '-'


def summary(lines: list[str]) -> list[str]:
    """The table of every ``#figure`` line in ``lines``."""
    rows = [json.loads(line[len(PREFIX):]) for line in lines if line.startswith(PREFIX)]
    if not rows:
        return ['no figures reported']
    width = max(len(f'{r["bench"]}: {r["name"]}') for r in rows)
    out = [f'{"figure":<{width}}  {"value":>10}  {"unit":<6} {"target":<14} verdict  source']
    for r in rows:
        value = r['value']
        text = f'{value:.4g}' if isinstance(value, float) else str(value)
        out.append(f'{r["bench"] + ": " + r["name"]:<{width}}  {text:>10}  {r["unit"]:<6} '
                   f'{_target(r):<14} {_verdict(r):<8} {r.get("source", "")}'.rstrip())
    met = sum(_verdict(r) == 'met' for r in rows)
    judged = sum(_verdict(r) != '-' for r in rows)
    out.append(f'{met} of {judged} figures with a target meet it; {len(rows) - judged} have none')
    return out


if __name__ == '__main__':
    text = Path(sys.argv[1]).read_text().splitlines()
    sys.stdout.write('\n== summary: every figure against its target\n')
    sys.stdout.write('\n'.join(summary(text)) + '\n')
