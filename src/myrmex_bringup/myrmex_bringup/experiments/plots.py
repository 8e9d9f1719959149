"""PNG plots in the style of the paper's figures (matplotlib, Agg backend)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from myrmex_bringup.experiments.analysis import attitude_series, metric_windows, yaw_series
from myrmex_bringup.experiments.record import Recording
from myrmex_bringup.experiments.spec import STEP_AXES
from myrmex_bringup.experiments.targets import TARGETS

#: Per kind: the metric whose paper band is drawn on the pitch and on the roll panel.
_BANDS = {'walk': ('pitch_p95_deg', 'roll_p95_deg'),
          'platform': ('worst_error_2s_after_stop_deg',) * 2,
          'blocks': ('worst_error_2s_after_stop_deg',) * 2}

__all__ = ['plot_experiment']


def _plt() -> Any:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _attitude_axes(ax_pitch: Any, ax_roll: Any, rec: Recording, t0: float, label: str,
                   style: str = '-') -> None:
    t, roll, pitch = attitude_series(rec, t0)
    ax_pitch.plot(t, np.degrees(pitch), style, lw=1.0, label=label)
    ax_roll.plot(t, np.degrees(roll), style, lw=1.0, label=label)


def _finish(fig: Any, path: Path, title: str) -> None:
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)


def _label_attitude_axes(a1: Any, a2: Any) -> None:
    """Axis labels, grid and legend of the pitch (top) and roll (bottom) panels."""
    a1.set_ylabel(r'$\alpha_{pitch}$ [deg]')
    a2.set_ylabel(r'$\beta_{roll}$ [deg]')
    a2.set_xlabel('time [s]')
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)


def plot_walk(path: Path, title: str, recs: Mapping[str, Recording],
              t0: Mapping[str, float], hook: Any = None) -> None:
    """Fig. 14 (E)/(F) style: pitch and roll with and without posture control."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    styles = {'control': '-', 'no_control': '--'}
    for label, rec in recs.items():
        _attitude_axes(a1, a2, rec, t0[label], label.replace('_', ' '), styles.get(label, '-'))
    _label_attitude_axes(a1, a2)
    if hook is not None:
        hook(fig)
    _finish(fig, path, title)


def plot_reference(path: Path, title: str, rec: Recording, t0: float,
                   hook: Any = None) -> None:
    """Fig. 9 style: reference and measured pitch and roll."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    _attitude_axes(a1, a2, rec, t0, 'measured (ground truth)')
    t_ref, ref = rec.series('ref')
    if len(t_ref):
        a1.plot(t_ref - t0, np.degrees(ref[:, 2]), 'k--', lw=1.0, label='reference')
        a2.plot(t_ref - t0, np.degrees(ref[:, 1]), 'k--', lw=1.0, label='reference')
    _label_attitude_axes(a1, a2)
    if hook is not None:
        hook(fig)
    _finish(fig, path, title)


def plot_disturbance(path: Path, title: str, rec: Recording, t0: float,
                     disturbance: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                     events: Sequence[tuple[float, str]] = (), hook: Any = None) -> None:
    """Figs. 10-11 style: body pitch and roll with the platform's angles and events."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    _attitude_axes(a1, a2, rec, t0, 'body (ground truth)')
    if disturbance is not None:
        td, dp, dr = disturbance
        a1.plot(td - t0, np.degrees(dp), 'r:', lw=1.0, label='platform')
        a2.plot(td - t0, np.degrees(dr), 'r:', lw=1.0, label='platform')
    for t_e, label in events:
        for a in (a1, a2):
            a.axvline(t_e - t0, color='g', lw=0.8)
        a1.text(t_e - t0, a1.get_ylim()[1], label, color='g', fontsize=7, va='top')
    _label_attitude_axes(a1, a2)
    if hook is not None:
        hook(fig)
    _finish(fig, path, title)


def plot_steps(path: Path, title: str, rec: Recording, t0: float) -> None:
    """Figs. 6-7 style: commanded versus achieved body displacement per axis."""
    plt = _plt()
    t_gt, gt = rec.series('gt')
    t_tw, tw = rec.series('twist_ref')
    t, roll, pitch = attitude_series(rec, t0)
    yaw = yaw_series(rec)
    achieved = np.column_stack([gt[:, 0:3] * 1000.0, np.degrees(np.column_stack(
        [roll, pitch, yaw]))])
    achieved = achieved - achieved[0]
    fig, axes = plt.subplots(2, 3, figsize=(10, 5), sharex=True)
    for k, axis in enumerate(STEP_AXES):
        ax = axes[k // 3][k % 3]
        if len(t_tw):
            dt = np.diff(t_tw, append=t_tw[-1])  # each twist holds until the next one
            scale = 1000.0 if k < 3 else np.degrees(1.0)
            commanded = np.concatenate([[0.0], np.cumsum(tw[:, k] * dt)[:-1]]) * scale
            ax.plot(t_tw - t0, commanded, 'k--', lw=1.0, label='commanded')
        ax.plot(t, achieved[:, k], lw=1.0, label='achieved')
        ax.set_title(f'{axis} [{"mm" if k < 3 else "deg"}]', fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel('time [s]')
    _finish(fig, path, title)


def mark_windows_and_bands(fig: Any, kind: str, rec: Recording, t0: float,
                           params: Mapping[str, Any]) -> None:
    """Shade the metrics' window and draw the paper's band on the pitch and roll panels."""
    a1, a2 = fig.axes[:2]
    windows = metric_windows(kind, rec, t0, params)
    for ax in (a1, a2):
        for k, (start, end) in enumerate(windows):
            ax.axvspan(start, end, color='0.5', alpha=0.15, lw=0,
                       label='metric window' if k == 0 else None)
    targets = TARGETS.get(kind, {})
    table = targets.get('control', targets.get('*', {}))
    for ax, name in zip((a1, a2), _BANDS.get(kind, ()), strict=False):
        target = table.get(name)
        if target is not None and target.band is not None:
            low, high = target.band
            ax.axhspan(low, high, color='tab:green', alpha=0.2, lw=0,
                       label=f'paper: {target.paper}')
    for ax in (a1, a2):
        ax.legend(fontsize=7, loc='best')


def plot_experiment(path: Path, kind: str, title: str, recs: Mapping[str, Recording],
                    t0: Mapping[str, float], extra: Mapping[str, Any] | None = None) -> None:
    """Write the experiment's PNG to ``path``; ``extra['params']``: the analysis parameters."""
    extra = extra or {}
    first = next(iter(recs))
    params = extra.get('params', {})
    hook = (lambda fig: mark_windows_and_bands(fig, kind, recs[first], t0[first], params)) \
        if kind != 'steps' else None
    if kind == 'walk':
        plot_walk(path, title, recs, t0, hook)
    elif kind == 'trajectory':
        plot_reference(path, title, recs[first], t0[first], hook)
    elif kind == 'steps':
        plot_steps(path, title, recs[first], t0[first])
    else:
        plot_disturbance(path, title, recs[first], t0[first], extra.get('disturbance'),
                         extra.get('events', ()), hook)
