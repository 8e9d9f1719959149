"""Terrain descriptions: flat ground, the four terrains of Table 2, a random heightfield, a step.

A terrain is data (:class:`Terrain`: boxes and an optional heightfield, world frame,
metres); :mod:`myrmex_sim.world` turns it into pybullet bodies. The robot starts at the
world origin facing +x, and every terrain patch begins ``start`` metres ahead of it, so
the robot starts on flat, horizontal ground as in the paper (Section VI-B).

Table 2 of the paper gives each experiment's patch size (``l_a`` × ``l_b``), its gradients
(``α_pitch``, ``β_roll``) and the height variation of its square blocks (``δ_hi``). The
figures do not give the exact layouts, so this module builds each from square blocks of
side ``s <= δh / tan(max(α, β))`` (the largest that tiles the patch) whose heights are a
piecewise-planar surface quantised to multiples of ``δh``, so neighbouring blocks differ
by 0 or one ``δh`` step on a gradient and the mean slope is the table's angle.
``l_a`` runs along x (the walking direction), ``l_b`` across (y).

A (two gradients)
    up ``+α`` over the first half of ``l_a`` and down ``−α`` over the second; across,
    a valley rising at ``β`` to both sides, so the legs on both sides are compressed.
B (vertical steps in arbitrary directions)
    tiles of 200 mm × 200 mm, each a plane with gradient ``±α`` along x and ``±β``
    across (whether each 200 mm segment ascends or descends is drawn from the seed, and
    the surface is continuous, staying within two segments' rise), quantised to ``δh``
    steps: the robot climbs and descends ``δh`` steps in every direction.
C (vertical steps with a gradient)
    a staircase of ``δh`` steps up at ``α`` and down again along ``l_a`` with a cross
    slope ``β`` over the whole width.
D (a gradient with a gap)
    a smooth ramp rising at ``α`` over the first 40 % of ``l_a`` onto a plateau; at
    mid-plateau a 120 mm gap that drops ``δh`` (45 mm) under the left half of the width
    (lack of substrate contact); beyond it the left half rises sideways at ``β``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'TABLE2',
    'Box',
    'Heightfield',
    'Table2Row',
    'Terrain',
    'flat_terrain',
    'ROUGH_CORRELATION',
    'rough_terrain',
    'step_terrain',
    'table2_terrain',
]


@dataclass(frozen=True)
class Table2Row:
    """One row of Table 2 (lengths in metres, angles in radians)."""

    l_a: float
    l_b: float
    alpha: float
    beta: float
    dh: float


#: Table 2, "Geometry of the four experiments".
TABLE2: dict[str, Table2Row] = {
    'A': Table2Row(0.800, 1.000, math.radians(15), math.radians(12), 0.015),
    'B': Table2Row(0.800, 1.000, math.radians(15), math.radians(15), 0.020),
    'C': Table2Row(1.600, 0.500, math.radians(12), math.radians(12), 0.015),
    'D': Table2Row(1.100, 0.800, math.radians(15), math.radians(15), 0.045),
}


@dataclass(frozen=True)
class Box:
    """A static box, world frame.

    Attributes:
        center: centre, m, ``(x, y, z)``.
        half_extents: half sizes along the box axes, m.
        rpy: orientation as roll, pitch, yaw (rad, fixed axes x-y-z).
    """

    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def top(self) -> float:
        """Height of the top face of an unrotated box, m."""
        return self.center[2] + self.half_extents[2]


@dataclass(frozen=True)
class Heightfield:
    """A height grid, world frame.

    Attributes:
        heights: heights, m, shape ``(ny, nx)`` (row = y index, column = x index).
        cell: grid spacing, m.
        origin: world ``(x, y)`` of sample ``[0, 0]``, m.
    """

    heights: NDArray[np.float64]
    cell: float
    origin: tuple[float, float]

    def size(self) -> tuple[float, float]:
        """Extent ``(x, y)`` covered by the samples, m."""
        ny, nx = self.heights.shape
        return ((nx - 1) * self.cell, (ny - 1) * self.cell)


@dataclass(frozen=True)
class Terrain:
    """Everything static a scenario puts in the world.

    Attributes:
        name: terrain name.
        boxes: static boxes.
        heightfield: optional height grid.
        ground: add the infinite ground plane at z = 0.
        extent: ``(x_min, x_max, y_min, y_max)`` of the feature patch, m (empty for flat).
        block: block side, m, for block terrains (0 otherwise).
        info: figures the terrain was built from, for documentation and tests.
    """

    name: str
    boxes: tuple[Box, ...] = ()
    heightfield: Heightfield | None = None
    ground: bool = True
    extent: tuple[float, float, float, float] | None = None
    block: float = 0.0
    info: dict[str, float] = field(default_factory=dict)


def flat_terrain() -> Terrain:
    """The ground plane only."""
    return Terrain('flat')


def _blocks(name: str, row: Table2Row, start: float,
            surface: NDArray[np.float64], s: float, info: dict[str, float]) -> Terrain:
    """Square columns of side ``s`` with heights ``surface`` (shape ``(ny, nx)``), m."""
    heights = np.maximum(np.round(surface / row.dh), 0.0) * row.dh
    ny, nx = heights.shape
    boxes = []
    for j in range(ny):
        for i in range(nx):
            h = float(heights[j, i])
            if h <= 0.0:
                continue
            cx = start + (i + 0.5) * s
            cy = -row.l_b / 2 + (j + 0.5) * s
            boxes.append(Box((cx, cy, h / 2), (s / 2, s / 2, h / 2)))
    extent = (start, start + nx * s, -row.l_b / 2, -row.l_b / 2 + ny * s)
    return Terrain(name, tuple(boxes), extent=extent, block=s, info=info)


_TILE_B = 0.2  # m, length of one gradient segment of terrain B


def _zigzag(u: NDArray[np.floating[Any]], segment: float, slope: float,
            rng: np.random.Generator) -> NDArray[np.float64]:
    """A continuous height profile (m) at ``u`` (m, from 0): slope ``±slope`` on each
    ``segment``, up or down drawn from ``rng``, kept within two segments' rise of 0."""
    rise = slope * segment
    n = math.ceil(float(u.max()) / segment - 1e-9) + 1
    knots = [0.0]
    for _ in range(n):
        level = round(knots[-1] / rise)
        up = level <= 0 or (level < 2 and bool(rng.integers(2)))
        knots.append(knots[-1] + (rise if up else -rise))
    profile: NDArray[np.float64] = np.interp(u, np.arange(n + 1) * segment, np.array(knots))
    return profile


def _block_side(l_a: float, l_b: float, s_max: float) -> tuple[float, int, int]:
    """Largest square side ``<= s_max`` that tiles ``l_a`` × ``l_b`` exactly, and the counts."""
    n = max(1, math.ceil(l_a / s_max - 1e-9))
    while True:
        s = l_a / n
        m = l_b / s
        if abs(m - round(m)) < 1e-6:
            return s, n, round(m)
        n += 1


def table2_terrain(letter: str, start: float = 0.5, seed: int = 0) -> Terrain:
    """Terrain of Table 2 experiment ``letter`` (``'A'``–``'D'``), ``start`` m ahead of the robot.

    Args:
        letter: experiment.
        start: x of the patch's near edge, m.
        seed: random seed (used by ``'B'`` for its gradient directions).

    Raises:
        ValueError: unknown letter.
    """
    key = letter.upper()
    if key not in TABLE2:
        msg = f'terrain: {letter!r} is not one of A, B, C, D (Table 2)'
        raise ValueError(msg)
    row = TABLE2[key]
    info = {'l_a': row.l_a, 'l_b': row.l_b, 'alpha': row.alpha, 'beta': row.beta, 'dh': row.dh}
    ta, tb = math.tan(row.alpha), math.tan(row.beta)
    if key == 'D':
        return _terrain_d(row, start, info)
    s, nx, ny = _block_side(row.l_a, row.l_b, row.dh / max(ta, tb))
    x = (np.arange(nx) + 0.5) * s
    y = -row.l_b / 2 + (np.arange(ny) + 0.5) * s
    X, Y = np.meshgrid(x, y)
    ramp = np.minimum(X, row.l_a - X)  # up then down along x
    if key == 'A':
        surface = ta * ramp + tb * np.abs(Y)
    elif key == 'B':
        rng = np.random.default_rng(seed)
        surface = (_zigzag(x, _TILE_B, ta, rng)[None, :]
                   + _zigzag(y + row.l_b / 2, _TILE_B, tb, rng)[:, None] + row.dh)
    else:  # 'C'
        surface = ta * ramp + tb * (Y + row.l_b / 2) + row.dh
    info['block'] = s
    return _blocks(f'table2_{key}', row, start, surface, s, info)


def _terrain_d(row: Table2Row, start: float, info: dict[str, float]) -> Terrain:
    ta = math.tan(row.alpha)
    ramp_len = 0.4 * row.l_a
    rise = ramp_len * ta
    thickness = 0.02
    boxes: list[Box] = []
    # Ramp: a slab whose top face rises at alpha from z = 0 at x = start to `rise`.
    slope_len = math.hypot(ramp_len, rise)
    cx = start + ramp_len / 2 + thickness / 2 * math.sin(row.alpha)
    cz = rise / 2 - thickness / 2 * math.cos(row.alpha)
    boxes.append(Box((cx, 0.0, cz), (slope_len / 2, row.l_b / 2, thickness / 2),
                     (0.0, -row.alpha, 0.0)))
    # Plateau of height `rise`, with a gap at mid-course under the left half (y > 0).
    plateau0 = start + ramp_len
    end = start + row.l_a
    gap = 0.12
    gap_x0 = plateau0 + (end - plateau0) / 2 - gap / 2
    gap_x1 = gap_x0 + gap
    depth = row.dh
    for x0, x1 in ((plateau0, gap_x0), (gap_x1, end)):
        boxes.append(Box(((x0 + x1) / 2, 0.0, rise / 2), ((x1 - x0) / 2, row.l_b / 2,
                                                            rise / 2)))
    boxes.append(Box(((gap_x0 + gap_x1) / 2, -row.l_b / 4, rise / 2),
                     (gap / 2, row.l_b / 4, rise / 2)))
    low = rise - depth
    boxes.append(Box(((gap_x0 + gap_x1) / 2, row.l_b / 4, low / 2),
                     (gap / 2, row.l_b / 4, low / 2)))
    # Side gradient after the gap: a slab rolled by beta about the centre line; its top is
    # level with the plateau at y = 0 and rises at beta to the left (it stays inside the
    # plateau on the right).
    x0 = gap_x1 + 0.1
    half_w = row.l_b / 2 / math.cos(row.beta)
    boxes.append(Box(((x0 + end) / 2, 0.0, rise - thickness / 2 / math.cos(row.beta)),
                     ((end - x0) / 2, half_w, thickness / 2), (row.beta, 0.0, 0.0)))
    info.update({'ramp_length': ramp_len, 'ramp_rise': rise, 'gap': gap, 'gap_depth': depth,
                 'gap_x0': gap_x0, 'roll_x0': x0})
    extent = (start, end, -row.l_b / 2, row.l_b / 2)
    return Terrain('table2_D', tuple(boxes), extent=extent, info=info)


#: Horizontal correlation of :func:`rough_terrain`: standard deviation of the Gaussian that
#: smooths its white noise, m (the heights' autocorrelation is ``exp(-r² / (4 σ²))``).
ROUGH_CORRELATION = 0.05


def _smoothstep(u: NDArray[np.float64]) -> NDArray[np.float64]:
    u = np.clip(u, 0.0, 1.0)
    out: NDArray[np.float64] = u * u * (3.0 - 2.0 * u)
    return out


def rough_terrain(roughness: float, seed: int, start: float = 0.5, length: float = 2.0,
                  width: float = 1.0, cell: float = 0.02,
                  correlation: float = ROUGH_CORRELATION) -> Terrain:
    """A random heightfield patch with RMS height ``roughness`` (m), deterministic for ``seed``.

    White noise smoothed by a Gaussian of standard deviation ``correlation`` (m). The patch
    is ``[start, start + length]`` × ``[-width / 2, width / 2]`` (x ahead of the robot's
    start, y across); its heights fade in from 0 over its first and last ``3 · correlation``
    and its sides, and are zero mean with RMS ``roughness`` inside that border, so the robot
    stands and starts on level ground ``start`` m before the patch; the grid reaches 0.6 m
    behind the start and 0.4 m beyond the patch, level there.

    Args:
        roughness: RMS height over the patch, m (0 gives a flat heightfield).
        seed: random seed.
        start: x of the patch's near edge, m.
        length: patch length along x, m.
        width: patch width along y, m.
        cell: grid spacing, m.
        correlation: horizontal correlation (smoothing sigma), m.

    Raises:
        ValueError: negative roughness, or a patch smaller than three cells.
    """
    if (roughness < 0.0 or cell <= 0.0 or correlation <= 0.0
            or min(length, width) <= 6 * correlation + 3 * cell):
        msg = (f'rough terrain: need roughness >= 0, correlation > 0 and a patch wider '
               f'than its faded border, got roughness {roughness}, correlation {correlation}, '
               f'{length} x {width} m, cell {cell}')
        raise ValueError(msg)
    x0, x1 = -0.6, start + length + 0.4
    half_w = width / 2 + 0.3
    nx = int(math.ceil((x1 - x0) / cell)) + 1
    ny = 2 * int(math.ceil(half_w / cell)) + 1
    xs = x0 + np.arange(nx) * cell
    ys = (np.arange(ny) - (ny - 1) / 2) * cell
    rng = np.random.default_rng(seed)
    white = rng.normal(0.0, 1.0, (ny, nx))
    sigma = correlation / cell
    radius = int(math.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    k /= k.sum()
    pad = np.pad(white, radius, mode='wrap')
    smooth = np.apply_along_axis(lambda r: np.convolve(r, k, mode='valid'), 1, pad)
    smooth = np.apply_along_axis(lambda c: np.convolve(c, k, mode='valid'), 0, smooth)
    X, Y = np.meshgrid(xs, ys)
    fade = 3 * correlation
    window = (_smoothstep((X - start) / fade) * _smoothstep((start + length - X) / fade)
              * _smoothstep((width / 2 - np.abs(Y)) / fade))
    full = window >= 1.0
    field = smooth - float(np.mean(smooth[full]))
    rms = float(np.sqrt(np.mean(field[full] ** 2)))
    heights = field * window * (roughness / rms if rms > 0 else 0.0)
    hf = Heightfield(heights, cell, (x0, float(ys[0])))
    return Terrain('rough', heightfield=hf, ground=False,
                   extent=(start, start + length, -width / 2, width / 2),
                   info={'roughness': roughness, 'correlation': correlation, 'cell': cell,
                         'seed': float(seed)})


def step_terrain(height: float, start: float = 0.5, length: float = 0.6,
                 width: float = 1.0) -> Terrain:
    """One step up by ``height`` (m) at ``start`` and down again ``length`` m further.

    A box ``length`` × ``width`` (x × y, centred across) on the ground plane.

    Raises:
        ValueError: a height or size that is not positive.
    """
    if height <= 0.0 or length <= 0.0 or width <= 0.0:
        msg = f'step terrain: need height, length and width > 0, got {height}, {length}, {width}'
        raise ValueError(msg)
    box = Box((start + length / 2, 0.0, height / 2), (length / 2, width / 2, height / 2))
    return Terrain('step', (box,), extent=(start, start + length, -width / 2, width / 2),
                   info={'height': height, 'length': length, 'width': width})
