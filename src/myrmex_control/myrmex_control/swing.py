"""The reactive swing of one leg: a state machine that ends where the foot meets the ground.

No ROS, no IK: feet in ``base_link`` metres in the planner's swing frame, time in seconds.
One call of :func:`advance` per planner tick, with the foot's contact state from the
estimator (:mod:`myrmex_control.contact`)::

    TRANSFER --contact, descending (tau >= turn)------------------------> LANDED
    TRANSFER --contact, rising (tau < turn), retries left----------------> RETRY
    TRANSFER --contact, rising, no retries left--------------------------> LANDED
    TRANSFER --tau = 1 without contact-----------------------------------> SEARCH
    RETRY    --lifted retry_lift above where it was blocked----------------> TRANSFER (new
                                                                     curve, higher, to AEP)
    SEARCH   --contact----------------------------------------------------> LANDED
    SEARCH   --the foot search_depth below the AEP without contact--------> NO_GROUND
    SEARCH   --search_depth / search_speed + SEARCH_SLACK without contact--> NO_GROUND

TRANSFER follows a curve (:class:`myrmex_control.trajectory.SwingCurve`, by default one
that lifts vertically before it moves forward and comes down vertically onto the AEP) from
PEP to AEP over the swing time; contact counts only once the foot has been seen in the air in
this swing (the foot leaving the ground still carries load). LANDED: the leg is in stance
where it stands (the planner drops it from ``gait/swing_targets``). NO_GROUND: the foot
holds at the bottom of its search and is reported; it is still in the air.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import enum
import math

import numpy as np
from numpy.typing import NDArray

from .trajectory import SwingCurve

__all__ = [
    'SEARCH_CREEP',
    'SEARCH_SLACK',
    'SwingPhase',
    'SwingSettings',
    'SwingState',
    'advance',
    'adapted_step_height',
    'search_from',
    'start',
]

FloatArray = NDArray[np.float64]

#: A search that has not reached its depth this long after its depth at its speed gives up
#: (the leg cannot get the foot there): s.
SEARCH_SLACK = 0.3
#: A search target goes down at least this fraction of ``search_speed``, whatever the
#: measured foot does.
SEARCH_CREEP = 0.25


class SwingPhase(enum.Enum):
    """Where a reactive swing is."""

    TRANSFER = 'transfer'    #: on the curve from PEP to AEP
    RETRY = 'retry'          #: blocked on the way forward: lifting higher
    SEARCH = 'search'        #: past the AEP without contact: going down
    LANDED = 'landed'        #: on the ground; the leg is in stance
    NO_GROUND = 'no_ground'  #: searched down to the depth and found nothing


@dataclass(frozen=True)
class SwingSettings:
    """Settings of the reactive swing (``gait_planner`` parameters).

    Attributes:
        search_depth: how far below the AEP a foot that has not touched keeps searching, m.
        search_speed: descent speed of the search, m/s.
        retry_lift: a blocked foot lifts this far above where it was blocked, m.
        retry_back: and moves this far back, away from the obstacle, m.
        max_retries: retries of a swing before a blocked foot is taken as landed there.
        search_lead: the search target is never further below the measured foot than
            ``search_lead_start`` plus the depth the foot has gone below the AEP, and never
            more than this, m: servos that lag their commands do not drive a foot into the
            ground it has reached before its contact is seen, and near the AEP, where flat
            ground is, the lead is smallest.
        search_lead_start: the lead at the AEP, m.
        turn: swing progress (0..1) from which the curve descends: contact before it is a
            block, after it a touchdown.
        lift: the curve's lift fraction (:func:`myrmex_control.trajectory.vertical_profiles`):
            the foot rises vertically over this fraction of the swing before it moves
            forward and comes down vertically over as much; 0: the paper's curve.
    """

    search_depth: float = 0.06
    search_speed: float = 0.1
    retry_lift: float = 0.025
    retry_back: float = 0.005
    max_retries: int = 2
    search_lead: float = 0.008
    search_lead_start: float = 0.002
    turn: float = 0.5
    lift: float = 0.25


@dataclass(frozen=True)
class SwingState:
    """One reactive swing.

    Attributes:
        phase: the state.
        curve: the curve followed in TRANSFER (PEP to AEP).
        duration: s, time the curve takes.
        elapsed: s, time on the curve.
        foot: ``(3,)`` m, the foot target of this tick.
        velocity: ``(3,)`` m/s, its rate.
        aep: ``(3,)`` m, the touchdown point aimed at (the search goes down from it).
        airborne: the foot has been seen off the ground in this swing.
        retries: retries so far.
        lift_to: m, the height RETRY lifts to.
    """

    phase: SwingPhase
    curve: SwingCurve
    duration: float
    elapsed: float
    foot: FloatArray
    velocity: FloatArray
    aep: FloatArray
    airborne: bool = False
    retries: int = 0
    lift_to: float = math.nan

    @property
    def in_air(self) -> bool:
        """The leg is still in swing (not LANDED)."""
        return self.phase is not SwingPhase.LANDED

    @property
    def tau(self) -> float:
        """Progress on the curve, 0..1."""
        return min(self.elapsed / self.duration, 1.0) if self.duration > 0.0 else 1.0


def start(pep: FloatArray, aep: FloatArray, height: float, duration: float,
          lift: float = 0.0) -> SwingState:
    """A swing leaving ``pep`` for ``aep`` (m) over ``duration`` s with lift ``height`` m on
    the curve of lift fraction ``lift`` (0: the paper's)."""
    curve = SwingCurve(np.asarray(pep, dtype=float).copy(), np.asarray(aep, dtype=float).copy(),
                       height, lift)
    return SwingState(SwingPhase.TRANSFER, curve, duration, 0.0, curve.pep.copy(),
                      np.zeros(3), curve.aep.copy())


def search_from(foot: FloatArray) -> SwingState:
    """A search straight down from ``foot`` (m): a stance foot found carrying nothing (over
    lower ground than it was put down on) is lowered until it touches, as a late swing is."""
    p = np.asarray(foot, dtype=float).copy()
    return SwingState(SwingPhase.SEARCH, SwingCurve(p.copy(), p.copy(), 0.0), 0.0, 0.0,
                      p.copy(), np.zeros(3), p.copy(), airborne=True)


def _on_curve(s: SwingState, elapsed: float) -> SwingState:
    tau = min(elapsed / s.duration, 1.0) if s.duration > 0.0 else 1.0
    p, dp, _ = s.curve.evaluate(np.array([tau]))
    return replace(s, elapsed=elapsed, foot=np.asarray(p[0]), velocity=np.asarray(dp[0])
                   / s.duration)


def _retry(s: SwingState, foot: FloatArray, cfg: SwingSettings) -> SwingState:
    """Blocked at ``foot`` (measured): back off and lift ``retry_lift`` above it."""
    direction = s.aep[:2] - s.curve.pep[:2]
    n = float(np.linalg.norm(direction))
    back = -cfg.retry_back * direction / n if n > 1e-9 else np.zeros(2)
    target = np.array([foot[0] + back[0], foot[1] + back[1], foot[2] + cfg.retry_lift])
    return replace(s, phase=SwingPhase.RETRY, retries=s.retries + 1, lift_to=float(target[2]),
                   foot=np.array([target[0], target[1], max(float(s.foot[2]), float(foot[2]))]),
                   velocity=np.zeros(3))


def advance(s: SwingState, dt: float, contact: bool | None, foot_measured: FloatArray | None,
            cfg: SwingSettings) -> SwingState:
    """The swing one tick of ``dt`` s later, given the foot's contact state (``None``:
    unknown; the swing then ends on its AEP when the curve does, as the paper's) and its
    measured position (``None`` if unknown; then the target stands in for it)."""
    if s.phase in (SwingPhase.LANDED, SwingPhase.NO_GROUND):
        return s
    if contact is None:
        if s.phase is SwingPhase.TRANSFER and s.elapsed + dt < s.duration - 1e-9:
            return _on_curve(s, s.elapsed + dt)
        return replace(s, phase=SwingPhase.LANDED, foot=s.aep.copy(), velocity=np.zeros(3))
    foot = s.foot if foot_measured is None or not np.all(np.isfinite(foot_measured)) \
        else np.asarray(foot_measured, dtype=float)
    if not contact and not s.airborne:
        s = replace(s, airborne=True)
    touching = contact and s.airborne
    if s.phase is SwingPhase.TRANSFER:
        if touching:
            if s.tau < cfg.turn and s.retries < cfg.max_retries:
                return _retry(s, foot, cfg)
            return replace(s, phase=SwingPhase.LANDED, foot=foot.copy(), velocity=np.zeros(3))
        if s.elapsed >= s.duration:
            return replace(s, phase=SwingPhase.SEARCH, foot=s.aep.copy(), velocity=np.zeros(3))
        return _on_curve(s, s.elapsed + dt)
    if s.phase is SwingPhase.RETRY:
        z = float(s.foot[2]) + cfg.search_speed * 2.0 * dt
        if z < s.lift_to:
            return replace(s, foot=np.array([s.foot[0], s.foot[1], z]),
                           velocity=np.array([0.0, 0.0, 2.0 * cfg.search_speed]))
        top = np.array([s.foot[0], s.foot[1], s.lift_to])
        # On to the AEP over what is left of the swing (at least half a swing), on a curve
        # that clears the obstacle by the lift: the AEP is at least at the obstacle's top.
        aep = s.aep.copy()
        height = max(s.curve.height, cfg.retry_lift)
        duration = max(s.duration - s.elapsed, 0.5 * s.duration)
        curve = SwingCurve(top, aep, height, s.curve.lift)
        return replace(s, phase=SwingPhase.TRANSFER, curve=curve, duration=duration,
                       elapsed=0.0, foot=top, velocity=np.zeros(3), airborne=False)
    # SEARCH
    if touching:
        return replace(s, phase=SwingPhase.LANDED, foot=foot.copy(), velocity=np.zeros(3))
    s = replace(s, elapsed=s.elapsed + dt)
    z = float(s.foot[2]) - cfg.search_speed * dt
    if foot_measured is not None and np.all(np.isfinite(foot_measured)):
        depth = float(s.aep[2]) - float(foot[2])  # how far the foot itself has gone
        lead = min(cfg.search_lead, cfg.search_lead_start + max(depth, 0.0))
        # Never further than the lead below the measured foot, but always on down at least
        # SEARCH_CREEP of the speed: the measured foot and the target differ by the posture
        # corrections made since lift-off, so a foot resting lightly above its target would
        # otherwise hold the search where it is until it times out.
        creep = float(s.foot[2]) - SEARCH_CREEP * cfg.search_speed * dt
        z = min(creep, max(z, float(foot[2]) - lead))
    bottom = float(s.aep[2]) - cfg.search_depth
    # A search that has taken SEARCH_SLACK longer than its depth at its speed ends: the foot
    # cannot get down there (out of reach, or held by something the estimate misses).
    overdue = s.elapsed - s.duration > cfg.search_depth / cfg.search_speed + SEARCH_SLACK
    if overdue:
        return replace(s, phase=SwingPhase.NO_GROUND, velocity=np.zeros(3))
    if z <= bottom:
        # Nothing found once the foot itself is down there (not stopped above it by a
        # ground whose contact is still being confirmed).
        reached = foot_measured is None or float(foot[2]) <= bottom + 0.5 * cfg.search_lead
        return replace(s, phase=SwingPhase.NO_GROUND if reached else SwingPhase.SEARCH,
                       foot=np.array([*s.foot[:2], bottom]), velocity=np.zeros(3))
    return replace(s, foot=np.array([*s.foot[:2], z]),
                   velocity=np.array([0.0, 0.0, -cfg.search_speed]))


def adapted_step_height(base: float, foothold_steps: FloatArray, limit: float) -> float:
    """Step height for the terrain met: ``base`` plus the largest height difference between
    recent footholds and their lift-off points (``foothold_steps``, m, any sign), within
    ``[base, limit]`` m."""
    steps = np.asarray(foothold_steps, dtype=float)
    steps = steps[np.isfinite(steps)]
    extra = float(np.max(np.abs(steps))) if steps.size else 0.0
    return float(min(max(base + extra, base), max(limit, base)))
