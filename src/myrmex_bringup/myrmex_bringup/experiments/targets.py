"""The paper's value of each metric, the bound a run is judged by, and what the number means.

A metric line reads ``name  value  paper ...  verdict  meaning``: the verdict is ``met`` or
``NOT MET`` against the bound (none where the paper gives no number), and the meaning says
how to read values that look wrong at first sight (a negative margin, a fraction below 1).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from typing import Any

__all__ = ['TARGETS', 'Target', 'judge', 'metrics_table']


@dataclass(frozen=True)
class Target:
    """What the paper says of one metric.

    Attributes:
        paper: the paper's value or words.
        low: smallest value that meets the bound (None: no lower bound).
        high: largest value that meets the bound (None: no upper bound).
        band: (low, high) of the paper's band to draw on the plot, in the metric's unit.
        meaning: how to read the number.
    """

    paper: str
    low: float | None = None
    high: float | None = None
    band: tuple[float, float] | None = None
    meaning: str = ''

    def verdict(self, value: Any) -> str:
        """``met``, ``NOT MET``, or ``''`` when there is no bound or no number."""
        if (self.low is None and self.high is None) or not isinstance(value, int | float):
            return ''
        if not math.isfinite(value):
            return 'NOT MET'
        ok = (self.low is None or value >= self.low) and (self.high is None or value <= self.high)
        return 'met' if ok else 'NOT MET'


_WALK_CONTROL = {
    'pitch_p95_deg': Target('±0.35 (Fig. 14, with control)', high=0.35, band=(-0.35, 0.35),
                            meaning='95th percentile of |pitch| over the patch (shaded)'),
    'roll_p95_deg': Target('±0.55 (Fig. 14, with control)', high=0.55, band=(-0.55, 0.55),
                           meaning='95th percentile of |roll| over the patch (shaded)'),
    'pitch_max_deg': Target('—', meaning='largest |pitch| over the patch'),
    'roll_max_deg': Target('—', meaning='largest |roll| over the patch'),
    'distance_m': Target('the whole patch', meaning='distance walked over the patch'),
    'cog_inside_fraction': Target(
        '1 (statically stable)', low=1.0,
        meaning='share of samples with the CoG over the loaded feet (> 1 N); the rest: '
                'CoG outside their polygon or fewer than 3 feet loaded (tripod changes)'),
    'min_margin_m': Target(
        '> 0', low=0.0,
        meaning='smallest stability margin; negative: the CoG was that far outside the '
                'support polygon (from the loaded feet, when fewer than 3)'),
}
_WALK_CROSS = {
    'pitch_reduction': Target('≥ 5× smaller with control', low=5.0,
                              meaning='p95 pitch without control / with control'),
    'roll_reduction': Target('≥ 5× smaller with control', low=5.0,
                             meaning='p95 roll without control / with control'),
}
_RIG = {
    'worst_error_2s_after_stop_deg': Target(
        '~0 (Figs. 10-11: back to level)', high=1.0, band=(-1.0, 1.0),
        meaning='largest attitude error 2 s after the rig comes to rest (windows shaded)'),
    'error_2s_after_stop_deg': Target('~0', high=1.0,
                                      meaning='largest error from 2 s after the last stop on'),
    'worst_settle_1deg_s': Target('—', meaning='longest time to get back within 1° '
                                  'after a stop (NaN: not within 1° at 2 s)'),
    'peak_error_deg': Target('"small oscillation"', meaning='largest error while the rig moves'),
}
_STEPS = {f'{axis}_{unit}': Target(f'10 {unit} (as commanded)', low=9.0, high=11.0,
                                   meaning=f'achieved over 10 steps of 1 {unit}')
          for axis, unit in (('x', 'mm'), ('y', 'mm'), ('z', 'mm'),
                             ('roll', 'deg'), ('pitch', 'deg'), ('yaw', 'deg'))}
_TRAJECTORY = {
    'roll_rms_error_deg': Target('"satisfactory" (Fig. 9)', meaning='RMS of roll - reference'),
    'pitch_rms_error_deg': Target('"satisfactory" (Fig. 9)',
                                  meaning='RMS of pitch - reference'),
}

#: Per experiment kind, per run label (``*``: every run; ``''``: the cross-run metrics).
TARGETS: dict[str, dict[str, dict[str, Target]]] = {
    'walk': {'control': _WALK_CONTROL, '': _WALK_CROSS},
    'platform': {'*': _RIG},
    'blocks': {'*': _RIG},
    'steps': {'*': _STEPS},
    'trajectory': {'*': _TRAJECTORY},
}


def _targets_for(kind: str, label: str) -> Mapping[str, Target]:
    table = TARGETS.get(kind, {})
    return table.get(label, table.get('*', {}))


def judge(kind: str, metrics: Mapping[str, Any]) -> dict[str, Any]:
    """Per run label (``''`` for cross-run values), per metric: value, paper, verdict."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        label, values = (key, value) if isinstance(value, Mapping) else ('', {key: value})
        targets = _targets_for(kind, label)
        rows = out.setdefault(label, {})
        for name, v in values.items():
            target = targets.get(name)
            rows[name] = {'value': v, 'paper': target.paper if target else '',
                          'verdict': target.verdict(v) if target else '',
                          'meaning': target.meaning if target else ''}
    return out


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.3g}'
    if isinstance(value, list):
        return '[' + ', '.join(_fmt(v) for v in value) + ']'
    return str(value)


def metrics_table(kind: str, metrics: Mapping[str, Any]) -> list[str]:
    """Lines: one per metric, its value beside the paper's, the verdict and its meaning."""
    lines = []
    for label, rows in judge(kind, metrics).items():
        lines.append(f'[{label or "across runs"}]')
        width = max(len(n) for n in rows)
        for name, row in rows.items():
            verdict = row['verdict'] or '-'
            paper = row['paper'] or '-'
            lines.append(f'  {name:<{width}}  {_fmt(row["value"]):>8}  paper {paper:<30} '
                         f'{verdict:<7}  {row["meaning"]}'.rstrip())
    return lines
