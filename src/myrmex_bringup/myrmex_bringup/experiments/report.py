"""``experiments report``: the matrix's results table into the README, and a plot per case.

Reads every ``<output>/matrix/<case>/<method>/run<k>/result.json`` (runs of the whole graph)
and ``<output>/matrix_closed_loop/...`` (runs of the in-process closed loop), and per case,
method and backend takes the median and the worst run of each metric (worst: the lowest
distance, CoG fraction and margin, the highest attitude and error): a method run on both
backends has a row for each, the graph's first.
The table replaces what stands between ``<!-- results:begin -->`` and
``<!-- results:end -->`` in the README; each case's PNG (``<output>/matrix/<case>/<case>.png``)
shows the median run of each method in the style of Fig. 14 (the experiments' plot). The
metrics of the latest complete ``make demo`` replace the README's ``<!-- demo:begin -->`` ...
``<!-- demo:end -->`` block.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from myrmex_bringup.experiments.matrix import (
    BACKEND_FOLDERS,
    CASES,
    METHODS,
    Case,
    applicable_overrides,
)
from myrmex_bringup.experiments.targets import metrics_table

__all__ = ['BEGIN', 'END', 'aggregate', 'load_results', 'results_table', 'verdict',
           'write_report']

BEGIN = '<!-- results:begin -->'
END = '<!-- results:end -->'
DEMO_BEGIN = '<!-- demo:begin -->'
DEMO_END = '<!-- demo:end -->'
#: The backends in the order of their rows: the whole graph over DDS, then the in-process loop.
BACKENDS = ('graph', 'closed_loop')

#: Metrics whose worst run is the lowest (the others: the highest).
LOWER_IS_WORSE = frozenset({'distance_30s_m', 'cog_inside_fraction', 'min_margin_m', 'crossed',
                            'distance_m'})


def load_results(output: Path) -> list[dict[str, Any]]:
    """Every run result under ``output``, of both backends, sorted by case, method, backend
    (the graph's first) and run. Each result gets ``folder``, its run folder."""
    out: list[dict[str, Any]] = []
    for backend in BACKENDS:
        for path in sorted((output / BACKEND_FOLDERS[backend]).glob('*/*/run*/result.json')):
            result = json.loads(path.read_text())
            result['folder'] = str(path.parent)
            result.setdefault('backend', backend)
            out.append(result)
    return sorted(out, key=lambda r: (r['case'], r['method'], _backend_rank(r), r['run']))


def _backend_rank(result: Mapping[str, Any]) -> int:
    backend = str(result.get('backend'))
    return BACKENDS.index(backend) if backend in BACKENDS else len(BACKENDS)


def _value(x: Any) -> float:
    return math.nan if x is None else float(x)


Group = tuple[str, str, str]


def aggregate(results: Iterable[Mapping[str, Any]]) -> dict[Group, dict[str, Any]]:
    """Per (case, method, backend): ``runs``, ``backends``, and per metric
    ``(median, worst, count)`` (``count``: runs in which the metric is true, i.e. > 0)."""
    groups: dict[Group, list[Mapping[str, Any]]] = {}
    for r in results:
        groups.setdefault((r['case'], r['method'], str(r.get('backend'))), []).append(r)
    out: dict[Group, dict[str, Any]] = {}
    for key, runs in groups.items():
        stats: dict[str, Any] = {'runs': len(runs),
                                 'backends': sorted({str(r.get('backend')) for r in runs}),
                                 'wall_s': float(np.median([_value(r.get('wall_s'))
                                                            for r in runs])),
                                 'missing': sorted({m.strip() for r in runs for m in str(
                                     r.get('missing_overrides') or '').split(',') if m.strip()})}
        names = sorted({k for r in runs for k, v in r['metrics'].items()
                        if v is None or isinstance(v, (int, float))})
        for name in names:
            v = np.array([_value(r['metrics'].get(name)) for r in runs])
            finite = v[np.isfinite(v)]
            if finite.size == 0:
                stats[name] = (math.nan, math.nan, 0)
                continue
            worst = finite.min() if name in LOWER_IS_WORSE else finite.max()
            # A run without a value (no samples) is the worst run.
            if finite.size < v.size:
                worst = math.nan
            stats[name] = (float(np.median(finite)), float(worst), int(np.sum(finite > 0)))
        out[key] = stats
    return out


def verdict(case: Case, stats: Mapping[str, Any] | None) -> str:
    """``✔`` when every check of the case's target holds, else ``✘`` and what misses."""
    if stats is None:
        return 'not run'
    misses = []
    for metric, stat, op, bound in case.checks:
        median, worst, count = stats.get(metric, (math.nan, math.nan, 0))
        value = {'median': median, 'worst': worst, 'count': float(count)}[stat]
        ok = (value <= bound) if op == '<=' else (value >= bound)
        if not (math.isfinite(value) and ok):
            misses.append(_miss(metric, stat, value))
    return '✔' if not misses else '✘ ' + ', '.join(misses)


def _miss(metric: str, stat: str, value: float) -> str:
    """One missed check, in the table's units: ``distance worst 0.26 m``."""
    if stat == 'count':
        return f'{metric} in {int(value)} runs'
    if metric.endswith('_deg'):
        return f'{metric.removesuffix("_deg")} {stat} {_num(value)}°'
    if metric == 'min_margin_m':
        return f'margin {stat} {_num(value * 1000.0, 0)} mm'
    if metric.endswith('_m'):
        return f'{metric.removesuffix("_m")} {stat} {_num(value)} m'
    if metric == 'cog_inside_fraction':
        return f'CoG inside {stat} {_num(value, 3 if value < 0.999 else 4)}'
    return f'{metric} {stat} {_num(value)}'


def _num(x: float, digits: int = 2) -> str:
    if not math.isfinite(x):
        return 'n/a'
    return f'{x:.{digits}f}'


def _pair(stats: Mapping[str, Any], name: str, scale: float = 1.0, digits: int = 2) -> str:
    if name not in stats:
        return '—'
    median, worst, _ = stats[name]
    return f'{_num(median * scale, digits)} ({_num(worst * scale, digits)})'


def results_table(agg: Mapping[Group, Mapping[str, Any]],
                  cases: Sequence[str] = tuple(CASES),
                  methods: Sequence[str] = tuple(METHODS)) -> str:
    """The Markdown table: one row per case and method, median (worst run) per cell."""
    lines = [
        'Median (worst run) over the runs of each case and method; walking cases command '
        '0.06 m/s for 30 s from flat ground 0.5 m before the feature. Methods: '
        + '; '.join(f'`{m}`: {METHODS[m].description}' for m in methods) + '.',
        '',
        '| case | method | runs | distance in 30 s, m | CoG inside / min margin, mm '
        '| p95 \\|pitch\\| / \\|roll\\|, ° | falls | paper | target | verdict |',
        '|---|---|---|---|---|---|---|---|---|---|',
    ]
    notes: dict[str, int] = {}
    # A method none of whose switches this build has runs as the default does.
    unbuilt = {m for m in methods if METHODS[m].overrides
               and not applicable_overrides(METHODS[m])[0]}
    for name in cases:
        case = CASES[name]
        n = 0
        for method in methods:
            found: list[Mapping[str, Any] | None] = [
                agg[(name, method, b)] for b in BACKENDS if (name, method, b) in agg]
            for stats in found or [None]:
                head = (f'| {case.title} |' if n == 0 else '| |')
                tail = f'| {case.paper} | {case.target} |' if n == 0 else '| | |'
                n += 1
                lines.append(_row(case, method, stats, head, tail, unbuilt, notes))
    for note, mark in notes.items():
        lines.append(f"\n[{mark}] built without {note}: these runs used the nodes' only "
                     "(the paper's) behaviour for them.")
    return '\n'.join(lines)


def _row(case: Case, method: str, stats: Mapping[str, Any] | None, head: str, tail: str,
         unbuilt: set[str], notes: dict[str, int]) -> str:
    """One table row: a method's runs on one backend, or its 'not run' row."""
    if stats is None:
        why = ('not run: this build lacks its switches, so it is the default'
               if method in unbuilt else 'not run')
        return f'{head} {method} | 0 | | | | {tail} {why} |'
    label = method
    if stats['missing']:
        note = ', '.join(stats['missing'])
        mark = notes.setdefault(note, len(notes) + 1)
        label = f'{method} [{mark}]'
    runs = f'{stats["runs"]} ({"/".join(b.replace("_", " ") for b in stats["backends"])})'
    if case.walking:
        distance = _pair(stats, 'distance_30s_m')
        support = (f'{_pair(stats, "cog_inside_fraction", digits=3)} / '
                   f'{_pair(stats, "min_margin_m", 1000.0, 0)}')
        attitude = f'{_pair(stats, "pitch_p95_deg")} / {_pair(stats, "roll_p95_deg")}'
        falls = str(stats.get('fell', (0, 0, 0))[2])
        if 'crossed' in stats and case.name.startswith('step'):
            falls += f'; crossed in {stats["crossed"][2]}'
    else:
        distance = support = '—'
        attitude = 'error 2 s after stops: ' + _pair(stats, 'worst_error_2s_after_stop_deg')
        falls = '—'
    return (f'{head} {label} | {runs} | {distance} | {support} | {attitude} '
            f'| {falls} {tail} {verdict(case, stats)} |')


def replace_between_markers(text: str, table: str, begin: str = BEGIN,
                            end: str = END) -> str:
    """``text`` with what stands between ``begin`` and ``end`` replaced by ``table``.

    Raises:
        ValueError: the markers are missing or out of order.
    """
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        msg = f'report: the README has no {begin} ... {end} block'
        raise ValueError(msg)
    return text[:i + len(begin)] + '\n' + table + '\n' + text[j:]


def demo_block(output: Path) -> str | None:
    """The metrics of the latest complete ``make demo`` as it printed them, in a code block;
    ``None`` if no demo has completed."""
    path = output / 'demo' / 'latest' / 'metrics.json'
    if not path.is_file():
        return None
    summary = json.loads(path.read_text(encoding='utf-8'))
    lines = [f"demo ({summary.get('figure', '')}): each metric, the paper's value, the verdict:",
             *('  ' + line for line in metrics_table('walk', summary.get('metrics', {})))]
    return '\n'.join(['```', '$ make demo', '...', *lines, '```'])


def _median_run(runs: Sequence[Mapping[str, Any]], metric: str) -> Mapping[str, Any]:
    values = [_value(r['metrics'].get(metric)) for r in runs]
    order = np.argsort(np.nan_to_num(values, nan=np.inf))
    return runs[int(order[len(order) // 2])]


def plot_cases(output: Path, results: Sequence[Mapping[str, Any]]) -> list[Path]:
    """One PNG per case with results: the median run of each method (by p95 |pitch| walking,
    by the worst error on a rig; a rig's plot shows the default's), drawn by the experiments'
    own :func:`~myrmex_bringup.experiments.plots.plot_experiment` (metric window, paper band).
    """
    from myrmex_bringup.experiments.execute import plan_experiment
    from myrmex_bringup.experiments.matrix import RunKey, experiment_for
    from myrmex_bringup.experiments.plots import plot_experiment
    from myrmex_bringup.experiments.record import Recording

    written = []
    for name, case in CASES.items():
        recs, t0s = {}, {}
        params: dict[str, Any] = {}
        for method in METHODS:
            runs = [r for r in results if r['case'] == name and r['method'] == method]
            if runs:
                runs = [r for r in runs if r.get('backend') == runs[0].get('backend')]
            path = None
            if runs:
                metric = 'pitch_p95_deg' if case.walking else 'worst_error_2s_after_stop_deg'
                r = _median_run(runs, metric)
                path = Path(r['folder']) / 'rec.npz'
            if path is None or not path.is_file():
                continue
            label = f'{method} (run {r["run"]}, {str(r.get("backend")).replace("_", " ")})'
            recs[label] = Recording.load(path)
            t0s[label] = float(r['t0'])
            if not params:
                params = plan_experiment(experiment_for(RunKey(name, method, r['run']))[0])[1]
            if not case.walking:
                break
        if not recs:
            continue
        out = output / 'matrix' / name / f'{name}.png'
        out.parent.mkdir(parents=True, exist_ok=True)
        plot_experiment(out, case.kind, f'{case.title}: the median run of each method', recs,
                        t0s, {'params': params})
        written.append(out)
    return written


def static_rows(output: Path) -> str:
    """Rows of the static experiments without a matrix case (``steps``, ``trajectory``) from
    their latest ``output/<name>/latest/metrics.json``; empty if neither has run."""
    rows = []
    steps = output / 'steps' / 'latest' / 'metrics.json'
    if steps.is_file():
        m = json.loads(steps.read_text())['metrics'].get('steps', {})
        moved = [abs(float(m[k])) for k in ('x_mm', 'y_mm', 'z_mm') if k in m]
        turned = [abs(float(m[k])) for k in ('roll_deg', 'pitch_deg', 'yaw_deg') if k in m]
        if moved and turned:
            ok = all(abs(v - 10.0) <= 1.0 for v in moved + turned)
            rows.append(f'| steps of 1 mm / 1° per 75 ms (Figs. 6-7): achieved of 10 mm / 10° '
                        f'| {min(moved):.1f}–{max(moved):.1f} mm / '
                        f'{min(turned):.1f}–{max(turned):.1f}° | as commanded '
                        f'| {"✔" if ok else "✘"} within 1 |')
    traj = output / 'trajectory' / 'latest' / 'metrics.json'
    if traj.is_file():
        m = json.loads(traj.read_text())['metrics'].get('trajectory', {})
        if 'pitch_rms_error_deg' in m:
            worst = max(float(m['pitch_rms_error_deg']), float(m['roll_rms_error_deg']))
            rows.append(f'| reference trajectories (Fig. 9): RMS error pitch / roll '
                        f'| {float(m["pitch_rms_error_deg"]):.2f}° / '
                        f'{float(m["roll_rms_error_deg"]):.2f}° | tracked '
                        f'| {"✔" if worst <= 1.0 else "✘"} ≤ 1° |')
    if not rows:
        return ''
    return '\n'.join(['', '| experiment without a matrix case | Myrmex | paper | verdict |',
                      '|---|---|---|---|', *rows])


def write_report(output: Path, readme: Path) -> list[str]:
    """Write the table into ``readme`` and the PNGs; returns what it did, one line each."""
    results = load_results(output)
    agg = aggregate(results)
    table = results_table(agg) + static_rows(output)
    text = readme.read_text(encoding='utf-8')
    new = replace_between_markers(text, table)
    demo = demo_block(output)
    if demo is not None and DEMO_BEGIN in new:
        new = replace_between_markers(new, demo, DEMO_BEGIN, DEMO_END)
    if new != text:
        readme.write_text(new, encoding='utf-8')
    lines = [f'report: {len(results)} runs, {len(agg)} case x method groups -> {readme}']
    lines += [f'report: wrote {p}' for p in plot_cases(output, results)]
    return lines
