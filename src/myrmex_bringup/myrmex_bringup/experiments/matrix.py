"""The experiment matrix of issue 15: every case × method × run, one result file per run.

A *case* is a terrain or rig (:data:`CASES`), a *method* a set of parameter overrides
(:data:`METHODS`), a *run* ``k`` one variant of the case: simulator seed ``SEED_BASE + k``
(sensor noise and, for ``terrain_b`` and the heightfields, the terrain) and, for walking
cases, a start ``PHASE_STEP · (k mod 10)`` m further from the feature than the paper's
0.5 m, so that ten runs meet the terrain at ten phases of the gait (one stride, 0.1 m, is
one gait cycle). Each walking run commands 0.06 m/s for :data:`WALK_DURATION` s.

Each run writes ``<output>/matrix/<case>/<method>/run<k>/result.json`` (its metrics and what
it ran) and ``rec.npz`` (its recording, for the plots); runs of the in-process closed loop
go to ``<output>/matrix_closed_loop/`` instead. Runs already written are skipped, so
an interrupted matrix resumes where it stopped; ``--shard i/n`` takes every n-th run from
the i-th, so n processes (each with its own ROS domain) share the matrix without overlap.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
import json
import math
import os
from pathlib import Path
import time
from typing import Any

import numpy as np

from myrmex_bringup.experiments.analysis import WALK_DURATION, walk_extras
from myrmex_bringup.experiments.spec import EXPERIMENTS, Experiment, Run, walk

__all__ = [
    'CASES',
    'METHODS',
    'PHASE_STEP',
    'SEED_BASE',
    'WALK_DURATION',
    'Case',
    'Method',
    'RunKey',
    'applicable_overrides',
    'plan_matrix',
    'result_path',
    'run_matrix',
    'walk_extras',
    'BACKEND_FOLDERS',
]

SEED_BASE = 1000
PHASE_STEP = 0.01  # m of extra start distance per run (10 runs span one 0.1 m stride)


@dataclass(frozen=True)
class Method:
    """A way of walking: per node, the parameters that select it.

    Attributes:
        name: short name (a folder and a table column).
        description: one line.
        overrides: node -> parameter -> value; a parameter the node does not have is left
            out (:func:`applicable_overrides`): a node without the switch only knows the
            paper's method.
    """

    name: str
    description: str
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


_PAPER = {'gait_planner': {'swing_mode': 'paper'},
          'posture_controller': {'control_mode': 'paper'}}

#: The methods side by side: the default parameters, the defaults with reactive swings, with
#: adaptive stance, with both, the paper's method, no posture control.
METHODS: dict[str, Method] = {m.name: m for m in (
    Method('default', 'the default parameters'),
    Method('reactive', 'the defaults with the contact-aware swings of gait_planner swing_mode '
           'reactive', {'gait_planner': {'swing_mode': 'reactive'}}),
    Method('adaptive', 'the defaults with the stance load sharing and height over the stance '
           'feet of posture_controller control_mode adaptive',
           {'posture_controller': {'control_mode': 'adaptive'}}),
    Method('contact', 'the defaults with both: reactive swings and adaptive stance (what '
           '`make demo` runs)', {'gait_planner': {'swing_mode': 'reactive'},
                                'posture_controller': {'control_mode': 'adaptive'}}),
    Method('paper', "the paper's method: predefined swings, the paper's posture law", _PAPER),
    Method('no_control', "the paper's swings without attitude control",
           {'gait_planner': _PAPER['gait_planner'],
            'posture_controller': {**_PAPER['posture_controller'],
                                   'attitude_control': False}}),
)}


@dataclass(frozen=True)
class Case:
    """One row group of the results table.

    Attributes:
        name: case name (a folder).
        title: what it is, for the table.
        scenario: simulator scenario.
        kind: ``walk`` (walks for :data:`WALK_DURATION`), ``platform`` or ``blocks`` (the
            rig's script, standing).
        sim: extra ``sim`` parameters (terrain options).
        experiment: for the rigs, the experiment whose run and parameters it repeats.
        paper: the paper's figure for the table.
        target: the issue's target, as text.
        checks: the target as ``(metric, statistic, op, bound)``: statistic ``median``,
            ``worst`` or ``count`` (runs with the metric true), op ``<=`` or ``>=``.
    """

    name: str
    title: str
    scenario: str
    kind: str
    sim: Mapping[str, Any] = field(default_factory=dict)
    experiment: str = ''
    paper: str = ''
    target: str = ''
    checks: tuple[tuple[str, str, str, float], ...] = ()

    @property
    def walking(self) -> bool:
        """Whether the case walks (start phases vary) rather than stands on a rig."""
        return self.kind == 'walk'


Check = tuple[str, str, str, float]
_WALKS: tuple[Check, ...] = (('distance_30s_m', 'worst', '>=', 1.5), ('fell', 'count', '<=', 0))
_INSIDE: tuple[Check, ...] = (('cog_inside_fraction', 'worst', '>=', 0.99),)
_MARGIN: tuple[Check, ...] = (('min_margin_m', 'worst', '>=', 0.0),)
_LEVEL: tuple[Check, ...] = tuple(
    (f'{axis}_p95_deg', stat, '<=', bound)
    for stat, bound in (('median', 1.0), ('worst', 1.5)) for axis in ('pitch', 'roll'))
_RIG: tuple[Check, ...] = (('worst_error_2s_after_stop_deg', 'worst', '<=', 1.0),)
_RIG_TARGET = '<= 1 deg 2 s after each stop'

CASES: dict[str, Case] = {c.name: c for c in (
    *(Case(f'terrain_{t.lower()}', f'terrain {t} (Table 2)', f'table2_{t}', 'walk',
           paper='0.35 / 0.55 deg' if t in 'AB' else 'level (Fig. 14)',
           target='>= 1.5 m, no fall; CoG >= 0.99, margin >= 0'
           + ('; p95 median <= 1.0, worst <= 1.5 deg' if t in 'AB' else ''),
           checks=_WALKS + _INSIDE + _MARGIN + (_LEVEL if t in 'AB' else ()))
      for t in 'ABCD'),
    *(Case(f'rough{mm}', f'heightfield, {mm} mm RMS', 'rough', 'walk', {'roughness': mm / 1000},
           target='>= 1.5 m; CoG >= 0.99', checks=_WALKS[:1] + _INSIDE)
      for mm in (10, 20)),
    Case('step50', '50 mm step up, then down', 'step', 'walk', {'step_height': 0.05},
         paper='climbs 100 mm', target='across; CoG >= 0.99',
         checks=(('crossed', 'worst', '>=', 1.0), *_INSIDE)),
    Case('flat', 'flat ground', 'flat', 'walk', paper='level', target='CoG 1.0; p95 <= 0.3 deg',
         checks=(('cog_inside_fraction', 'worst', '>=', 1.0),
                 ('pitch_p95_deg', 'worst', '<=', 0.3), ('roll_p95_deg', 'worst', '<=', 0.3))),
    Case('platform_six', 'tilting platform, six legs', 'platform6', 'platform',
         experiment='platform_six', paper='~0', target=_RIG_TARGET, checks=_RIG),
    Case('platform_three', 'tilting platform, three legs', 'platform3', 'platform',
         experiment='platform_three', paper='~0', target=_RIG_TARGET, checks=_RIG),
    Case('blocks', 'blocks d1-d7', 'blocks', 'blocks', experiment='blocks', paper='rejected',
         target=_RIG_TARGET, checks=_RIG),
)}


@dataclass(frozen=True)
class RunKey:
    """One run of the matrix."""

    case: str
    method: str
    index: int

    @property
    def seed(self) -> int:
        """The simulator seed of this run."""
        return SEED_BASE + self.index

    def terrain_start(self) -> float:
        """Distance from the start to the terrain feature, m (0.5 plus the phase offset)."""
        return 0.5 + PHASE_STEP * (self.index % 10) if CASES[self.case].walking else 0.5

    def folder(self) -> str:
        """Path of the run's folder below ``matrix/``."""
        return f'{self.case}/{self.method}/run{self.index}'


def applicable_overrides(method: Method,
                         tables: Mapping[str, Any] | None = None
                         ) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """The method's overrides the nodes have, and the ``node:param`` names they lack.

    Args:
        method: the method.
        tables: node -> its ParamTable (default: the control nodes' tables).
    """
    if tables is None:
        from myrmex_control import fusion_params, gait_params, posture_params

        tables = {'gait_planner': gait_params.TABLE, 'posture_controller': posture_params.TABLE,
                  'imu_fusion': fusion_params.TABLE}
    kept: dict[str, dict[str, Any]] = {}
    missing: list[str] = []
    for node, values in method.overrides.items():
        names = {s.name for s in tables[node]} if node in tables else set()
        for name, value in values.items():
            if name in names:
                kept.setdefault(node, {})[name] = value
            else:
                missing.append(f'{node}:{name}')
    return kept, missing


def plan_matrix(cases: Sequence[str], methods: Sequence[str], runs: int,
                shard: tuple[int, int] = (0, 1)) -> list[RunKey]:
    """The runs of the matrix in execution order, run index outermost (a partial matrix has
    every case), then case, then method; only those of ``shard`` ``(i, n)``."""
    unknown = [c for c in cases if c not in CASES] + [m for m in methods if m not in METHODS]
    if unknown:
        msg = (f'matrix: unknown case or method {unknown[0]!r} (cases: {", ".join(CASES)}; '
               f'methods: {", ".join(METHODS)})')
        raise ValueError(msg)
    i, n = shard
    if not 0 <= i < n:
        msg = f'matrix: shard {i}/{n} is not one of 0/{n} .. {n - 1}/{n}'
        raise ValueError(msg)
    keys = [RunKey(c, m, k) for k in range(runs) for c in cases for m in methods]
    return keys[i::n]


#: Folder of each backend's results below the output folder.
BACKEND_FOLDERS = {'graph': 'matrix', 'closed_loop': 'matrix_closed_loop'}


def result_path(output: Path, key: RunKey, backend: str = 'graph') -> Path:
    """Where run ``key``'s ``result.json`` lives (each backend has its own tree)."""
    return output / BACKEND_FOLDERS[backend] / key.folder() / 'result.json'


def experiment_for(key: RunKey) -> tuple[Experiment, dict[str, str]]:
    """The one-run experiment of ``key`` and the method's parameters the nodes lack."""
    case = CASES[key.case]
    overrides, missing = applicable_overrides(METHODS[key.method])
    sim = {**case.sim, 'seed': key.seed, 'terrain_start': key.terrain_start()}
    if case.walking:
        run = Run(key.method, case.scenario, WALK_DURATION, walk(), sim=sim, overrides=overrides)
        exp = Experiment(key.case, 'issue 15', case.title, (run,), 'walk')
    else:
        base = EXPERIMENTS[case.experiment]
        run = replace(base.runs[0], label=key.method, sim={**base.runs[0].sim, **sim},
                      overrides=_merge(base.runs[0].overrides, overrides))
        exp = replace(base, name=key.case, runs=(run,))
    return exp, {'missing_overrides': ', '.join(missing)}


def _merge(a: Mapping[str, Mapping[str, Any]],
           b: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    out = {k: dict(v) for k, v in a.items()}
    for node, values in b.items():
        out.setdefault(node, {}).update(values)
    return out


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    tmp.write_text(text)
    os.replace(tmp, path)


Executor = Callable[[Experiment, Path], tuple[Any, float, dict[str, Any]]]


def run_matrix(keys: Sequence[RunKey], output: Path, backend: str, execute: Executor,
               force: bool = False, log: Callable[[str], None] = print) -> Iterator[Path]:
    """Run every key not yet on disk (all with ``force``); yields each result path written.

    Args:
        keys: the runs (:func:`plan_matrix`).
        output: the output folder (results under ``matrix/``).
        backend: ``graph`` or ``closed_loop``, recorded in each result.
        execute: runs a one-run experiment into a folder; returns (recording, t0 of the
            walk, info such as wall time).
        force: rerun runs that already have a result.
        log: progress lines.
    """
    from myrmex_bringup.experiments.analysis import analyse
    from myrmex_bringup.experiments.execute import feet_function, plan_experiment

    feet = feet_function()
    for n, key in enumerate(keys, 1):
        path = result_path(output, key, backend)
        if path.is_file() and not force:
            log(f'matrix [{n}/{len(keys)}] {key.folder()}: done before, skipped')
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        exp, info = experiment_for(key)
        _, params = plan_experiment(exp)
        log(f'matrix [{n}/{len(keys)}] {key.folder()} ({backend}, seed {key.seed}, start '
            f'{key.terrain_start():.2f} m)')
        start = time.monotonic()
        try:
            rec, t0, run_info = execute(exp, path.parent)
        except RuntimeError as exc:
            # A run that fails (a node died, sim time stuck) leaves no result: the next
            # matrix call makes it again.
            log(f'matrix {key.folder()}: failed, no result: {exc}')
            continue
        wall = time.monotonic() - start
        metrics = analyse(exp.kind, {'run': rec}, {'run': t0}, params, feet)['run']
        if exp.kind == 'walk':
            t, gt = rec.series('gt')
            metrics.update(walk_extras(t, gt, t0, params.get('extent')))
        rec.save(path.parent / 'rec.npz')
        result = {'case': key.case, 'method': key.method, 'run': key.index, 'kind': exp.kind,
                  'backend': backend, 'seed': key.seed, 'terrain_start': key.terrain_start(),
                  't0': t0, 'extent': params.get('extent'),
                  'overrides': _json_safe(exp.runs[0].overrides), **info,
                  'wall_s': round(wall, 1), **run_info, 'metrics': _json_safe(metrics)}
        _write_atomic(path, json.dumps(_json_safe(result), indent=1) + '\n')
        log(f'matrix {key.folder()}: ' + ' '.join(
            f'{k}={v:.3g}' for k, v in metrics.items() if isinstance(v, float)))
        yield path
