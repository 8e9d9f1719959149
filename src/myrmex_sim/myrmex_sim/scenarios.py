"""Scenarios: the terrain, test rigs and scripts of one simulated experiment.

The vocabulary, with one line each, is :func:`scenario_catalog` (:data:`SCENARIOS` its
names). Every walking scenario puts its feature ``terrain_start`` m (0.5, the paper's
Section VI-B) ahead of the robot, which starts on level ground facing it.

=============  ===========================================================================
name           what it is
=============  ===========================================================================
``flat``       level ground (the default).
``platform6``  the tilting test platform of Section V-B, six legs on it: the platform
               pitches by ±α (20°) and rolls by ±β (10°) on a script (Fig. 10, case B).
``platform3``  the same platform with only legs 1, 3 and 5 on it (Fig. 10, case C): they
               stand on pedestals so the other three feet hang above the plate.
``blocks``     level ground with a pad under every foot that rises and sinks on the
               d1–d7 schedule of Fig. 11.
``table2_A``…  the four terrains of Table 2 (see :mod:`myrmex_sim.terrain`); B's gradient
``table2_D``   directions are drawn from the seed.
``rough``      a 2 m × 1 m random heightfield patch with RMS height ``roughness``, drawn
               from the seed (not in the paper).
``step``       one step up by ``step_height`` and down again ``step_length`` further (the
               paper climbs obstacles up to 100 mm).
=============  ===========================================================================

Angles follow REP-103 in the world frame: ``pitch`` is about world y, ``roll`` about world
x; the robot starts facing +x, so they are its pitch and roll (the paper's α and β).
Everything here is data and pure functions of time, deterministic for a seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
from numpy.typing import NDArray

from myrmex_sim.errors import ScenarioError
from myrmex_sim.terrain import (
    Terrain,
    flat_terrain,
    rough_terrain,
    step_terrain,
    table2_terrain,
)

__all__ = [
    'FIG11_EVENTS',
    'SCENARIOS',
    'BlockEvent',
    'BlockRig',
    'PlatformRig',
    'Scenario',
    'ScenarioOptions',
    'fig10_profile',
    'make_scenario',
    'scenario_catalog',
]

_CATALOG = {
    'flat': 'level ground',
    'platform6': 'tilting platform, +-20 deg pitch then +-10 deg roll, six legs on it '
                 '(Fig. 10 B)',
    'platform3': 'tilting platform, legs 1, 3, 5 on pedestals, the others held up (Fig. 10 C)',
    'blocks': 'a pad under each foot rising and sinking on the d1-d7 schedule (Fig. 11)',
    'table2_A': 'Table 2 A: two gradients, 15 mm block steps, 0.8 x 1.0 m',
    'table2_B': 'Table 2 B: steps in arbitrary directions (from the seed), 20 mm, 0.8 x 1.0 m',
    'table2_C': 'Table 2 C: 15 mm steps on a gradient with a cross slope, 1.6 x 0.5 m',
    'table2_D': 'Table 2 D: a 15 deg ramp, a plateau with a 45 mm gap, a side slope',
    'rough': 'random heightfield, RMS roughness (default 10 mm) from the seed, 2.0 x 1.0 m',
    'step': 'one step up by step_height (default 50 mm), 0.6 m long, then down',
}


def scenario_catalog() -> dict[str, str]:
    """Every scenario name with a one-line description, in presentation order."""
    return dict(_CATALOG)


SCENARIOS = tuple(_CATALOG)


def _smoothstep(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


@dataclass(frozen=True)
class PlatformRig:
    """A plate on a two-axis gimbal whose pitch and roll follow a script.

    Attributes:
        size: plate size ``(x, y, thickness)``, m; the top face is at z = 0 when level and
            the gimbal pivots about the centre of the top face.
        knots: ``(t, pitch, roll)`` knots, s and rad; smoothstep between knots, held after.
        pedestal_legs: legs (1..6) that stand on pedestals fixed to the plate.
        pedestal_height: height of the pedestals above the plate, m.
        pedestal_size: side of the square pedestals, m.
    """

    size: tuple[float, float, float] = (0.7, 0.6, 0.02)
    knots: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)
    pedestal_legs: tuple[int, ...] = ()
    pedestal_height: float = 0.10
    pedestal_size: float = 0.06

    def angles(self, t: float) -> tuple[float, float]:
        """Scripted ``(pitch, roll)`` of the plate at time ``t`` (s), rad."""
        knots = self.knots
        if t <= knots[0][0]:
            return knots[0][1], knots[0][2]
        for (t0, p0, r0), (t1, p1, r1) in zip(knots, knots[1:], strict=False):
            if t < t1:
                u = _smoothstep((t - t0) / (t1 - t0))
                return p0 + (p1 - p0) * u, r0 + (r1 - r0) * u
        return knots[-1][1], knots[-1][2]

    @property
    def duration(self) -> float:
        """Time of the last knot, s."""
        return self.knots[-1][0]


def fig10_profile(pitch: float = math.radians(20.0), roll: float = math.radians(10.0),
                  rate: float = math.radians(10.0), hold: float = 2.0,
                  t0: float = 2.0) -> tuple[tuple[float, float, float], ...]:
    """Knots of the Fig. 10 disturbance: pitch 0 → +α → −α → 0, then roll 0 → +β → −β → 0.

    Args:
        pitch: pitch amplitude α, rad.
        roll: roll amplitude β, rad.
        rate: peak-to-peak slew divided by segment time (mean angular rate), rad/s.
        hold: hold time at each extreme and between the two sequences, s.
        t0: time at which the first motion starts, s.
    """
    knots = [(0.0, 0.0, 0.0), (t0, 0.0, 0.0)]
    t = t0
    for axis, amp in ((0, pitch), (1, roll)):
        for target in (amp, -amp, 0.0):
            last = knots[-1]
            current = last[1 + axis]
            t += max(abs(target - current) / rate, 1e-3)
            knots.append((t, target, 0.0) if axis == 0 else (t, 0.0, target))
            t += hold
            knots.append((t, *knots[-1][1:]))
    return tuple(knots)


@dataclass(frozen=True)
class BlockEvent:
    """Insertion or removal of the pad under one leg.

    Attributes:
        label: ``'d1'`` … ``'d7'``.
        leg: leg number, 1..6.
        insert: ``True`` raises the pad, ``False`` lowers it.
    """

    label: str
    leg: int
    insert: bool


#: The disturbances of Fig. 11, in order.
FIG11_EVENTS = (
    BlockEvent('d1', 2, True),
    BlockEvent('d2', 3, True),
    BlockEvent('d3', 1, True),
    BlockEvent('d4', 4, True),
    BlockEvent('d5', 4, False),
    BlockEvent('d6', 6, True),
    BlockEvent('d7', 6, False),
)


@dataclass(frozen=True)
class BlockRig:
    """A pad under every foot that rises or sinks on a schedule (Fig. 11).

    Attributes:
        height: pad height when inserted, m.
        size: side of the square pads, m.
        first: time of the first event, s.
        interval: time between events, s.
        ramp: time a pad takes to rise or sink, s.
        events: the schedule, applied in order at ``first + k · interval``.
    """

    height: float = 0.03
    size: float = 0.08
    first: float = 4.0
    interval: float = 4.0
    ramp: float = 0.5
    events: tuple[BlockEvent, ...] = FIG11_EVENTS

    def event_times(self) -> list[tuple[float, BlockEvent]]:
        """``(t, event)`` of every event, s."""
        return [(self.first + k * self.interval, e) for k, e in enumerate(self.events)]

    def heights(self, t: float) -> NDArray[np.float64]:
        """Pad heights of legs 1..6 at time ``t`` (s), m, shape ``(6,)``."""
        h = np.zeros(6)
        for t_event, event in self.event_times():
            if t < t_event:
                break
            u = _smoothstep((t - t_event) / self.ramp)
            h[event.leg - 1] = self.height * (u if event.insert else 1.0 - u)
        return h

    @property
    def duration(self) -> float:
        """Time at which the last event has finished, s."""
        return self.first + (len(self.events) - 1) * self.interval + self.ramp


@dataclass(frozen=True)
class ScenarioOptions:
    """Tunable figures of the scenarios (SI units, radians).

    Attributes:
        platform_pitch: Fig. 10 pitch amplitude α, rad.
        platform_roll: Fig. 10 roll amplitude β, rad.
        platform_rate: platform mean angular rate, rad/s.
        platform_hold: hold at each extreme, s.
        pedestal_height: pedestal height of ``platform3``, m.
        block_height: pad height of ``blocks``, m.
        block_interval: time between the d1–d7 events, s.
        roughness: RMS height of ``rough``, m.
        step_height: height of ``step``, m.
        step_length: length of the top of ``step`` along x, m.
        terrain_start: distance from the robot's start to the feature of ``table2_*``,
            ``rough`` and ``step``, m.
    """

    platform_pitch: float = math.radians(20.0)
    platform_roll: float = math.radians(10.0)
    platform_rate: float = math.radians(10.0)
    platform_hold: float = 2.0
    pedestal_height: float = 0.10
    block_height: float = 0.03
    block_interval: float = 4.0
    roughness: float = 0.01
    step_height: float = 0.05
    step_length: float = 0.6
    terrain_start: float = 0.5


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs besides the robot.

    Attributes:
        name: scenario name (one of :data:`SCENARIOS`).
        terrain: static geometry.
        platform: the tilting platform, if any.
        blocks: the per-leg pads, if any.
        duration: time after which the script has finished, s (0 for static scenarios).
        info: figures for documentation.
    """

    name: str
    terrain: Terrain
    platform: PlatformRig | None = None
    blocks: BlockRig | None = None
    duration: float = 0.0
    info: dict[str, float] = field(default_factory=dict)


def make_scenario(name: str, seed: int = 0,
                  options: ScenarioOptions | None = None) -> Scenario:
    """Build scenario ``name``; deterministic for ``seed``.

    Raises:
        ScenarioError: unknown name or invalid option.
    """
    opt = options or ScenarioOptions()
    if name == 'flat':
        return Scenario(name, flat_terrain())
    if name in ('platform6', 'platform3'):
        knots = fig10_profile(opt.platform_pitch, opt.platform_roll, opt.platform_rate,
                              opt.platform_hold)
        rig = PlatformRig(knots=knots,
                          pedestal_legs=(1, 3, 5) if name == 'platform3' else (),
                          pedestal_height=opt.pedestal_height)
        return Scenario(name, Terrain('platform', ground=False), platform=rig,
                        duration=rig.duration)
    if name == 'blocks':
        blocks = BlockRig(height=opt.block_height, interval=opt.block_interval)
        return Scenario(name, flat_terrain(), blocks=blocks, duration=blocks.duration)
    if name.startswith('table2_') and name[-1] in 'ABCD' and len(name) == 8:
        return Scenario(name, table2_terrain(name[-1], opt.terrain_start, seed))
    try:
        if name == 'rough':
            return Scenario(name, rough_terrain(opt.roughness, seed, opt.terrain_start))
        if name == 'step':
            return Scenario(name, step_terrain(opt.step_height, opt.terrain_start,
                                               opt.step_length))
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    msg = f'scenario: {name!r} is not one of {", ".join(SCENARIOS)}'
    raise ScenarioError(msg)
