"""In-memory recording of an experiment run: named series of stamped rows, saved as ``.npz``."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ['Recording']


class Recording:
    """Named series of ``(t, row)`` samples; :meth:`series` gives ``(t (N,), rows (N, k))``."""

    def __init__(self) -> None:
        self._t: dict[str, list[float]] = {}
        self._rows: dict[str, list[NDArray[np.float64]]] = {}

    def add(self, name: str, t: float, row: Sequence[float] | NDArray[np.float64]) -> None:
        """Append one sample of series ``name`` at time ``t`` (s)."""
        self._t.setdefault(name, []).append(float(t))
        self._rows.setdefault(name, []).append(np.asarray(row, dtype=float).reshape(-1))

    def count(self, name: str) -> int:
        """Number of samples of series ``name``."""
        return len(self._t.get(name, []))

    def series(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Times (N,) and rows (N, k) of series ``name``, sorted by time; empty if absent."""
        if name not in self._t:
            return np.zeros(0), np.zeros((0, 0))
        t = np.asarray(self._t[name])
        rows = np.vstack(self._rows[name])
        order = np.argsort(t, kind='stable')
        return t[order], rows[order]

    def names(self) -> list[str]:
        """Names of the recorded series."""
        return sorted(self._t)

    def save(self, path: Path) -> None:
        """Write every series as ``<name>_t`` and ``<name>`` arrays of one ``.npz`` file."""
        arrays: dict[str, NDArray[np.float64]] = {}
        for name in self.names():
            t, rows = self.series(name)
            arrays[f'{name}_t'] = t
            arrays[name] = rows
        np.savez_compressed(path, **arrays)  # type: ignore[arg-type]

    @classmethod
    def load(cls, path: Path) -> Recording:
        """Read a file written by :meth:`save`."""
        rec = cls()
        with np.load(path) as data:
            for key in data.files:
                if key.endswith('_t'):
                    name = key[:-2]
                    for t, row in zip(data[key], data[name], strict=True):
                        rec.add(name, float(t), row)
        return rec
