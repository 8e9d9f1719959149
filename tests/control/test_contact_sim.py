"""Contact estimation and the reactive swing in pybullet (in-process closed loop).

The simulator, the gait planner and the posture core run in one loop
(:func:`myrmex_bringup.experiments.closed_loop.run_closed_loop`); the planner is wrapped to
record, at every tick, its contact estimate and the swing of leg 1, against the simulator's
true foot contact forces (the ``contacts`` series, 10 ms means).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from myrmex_bringup.experiments.closed_loop import run_closed_loop
from myrmex_bringup.experiments.spec import Run, Setpoint
from myrmex_control import gait as gait_module
from myrmex_control.contact import FootContact
from myrmex_kinematics import fk, load_model

MODEL = load_model()
SETTLE = 1.0
TICK = 0.02  # the planner's period in the loop, s


def _walk(monkeypatch, duration: float, planner: dict[str, Any] | None = None,
          boxes: tuple = ()) -> tuple[dict[str, np.ndarray], Any]:
    """Walk at 0.06 m/s on the ground plane plus ``boxes`` (myrmex_sim.terrain.Box)."""
    from myrmex_sim.scenarios import Scenario
    import myrmex_sim.sim as sim_module
    from myrmex_sim.terrain import Terrain

    monkeypatch.setattr(sim_module, 'make_scenario',
                        lambda name, seed=0, options=None: Scenario(name, Terrain('test', boxes)))
    log: dict[str, list] = {'t': [], 'state': [], 'force': [], 'mask': [], 'foot1': [],
                            'phase1': [], 'landed': [], 'no_ground': []}
    step = gait_module.GaitPlanner.step

    def recording_step(self, t, cmd, q, effort=None, command=None):
        out = step(self, t, cmd, q, effort, command)
        log['t'].append(t)
        log['state'].append(self.contacts.state.copy())
        log['force'].append(self.contacts.force.copy())
        log['mask'].append(out[0].mask.copy())
        log['foot1'].append(np.full(3, np.nan) if q is None else fk(MODEL, q)[0])
        log['phase1'].append(getattr(self._swings[0], 'phase', None))
        log['landed'].append(self.status.landed)
        log['no_ground'].append(self.status.no_ground)
        return out

    monkeypatch.setattr(gait_module.GaitPlanner, 'step', recording_step)
    run = Run(label='test', scenario='flat', duration=duration, schedule=lambda t: Setpoint(),
              settle=SETTLE, overrides={'gait_planner': {'swing_mode': 'reactive',
                                                         **dict(planner or {})}})
    rec = run_closed_loop(run, duration, lambda t: Setpoint(
        cmd_vel=(0.06, 0.0, 0.0) if t >= SETTLE else (0.0, 0.0, 0.0)))
    out = {k: v if k in ('phase1', 'landed', 'no_ground') else np.array(v)
           for k, v in log.items()}
    return out, rec


def _truth_at(rec, times: np.ndarray) -> np.ndarray:
    """The simulator's normal force on each foot (N) at the planner's ticks."""
    t, force = rec.series('contacts')
    k = np.clip(np.searchsorted(t, times + 1e-9, side='right') - 1, 0, len(t) - 1)
    return force[k]


def _events(on: np.ndarray, air: np.ndarray, quiet: int = 5):
    """Ticks of true touchdowns (loaded after ``quiet`` ticks at 0) and lift-offs."""
    down, up = [], []
    for leg in range(6):
        for k in range(quiet, len(on) - quiet):
            if on[k, leg] and air[k - quiet:k, leg].all():
                down.append((leg, k))
            if air[k, leg] and on[k - 3:k, leg].all() and air[k:k + quiet, leg].all():
                up.append((leg, k))
    return down, up


def _delays(events, state: np.ndarray, target: bool, window: int = 25) -> list[int]:
    """Ticks from each true event until the estimator has the foot ``target`` (on the
    ground or not); ``window`` if not within it."""
    on = state >= int(FootContact.CONTACT)
    out = []
    for leg, k in events:
        if k + window > len(on):
            continue
        later = np.flatnonzero(on[k:k + window, leg] == target)
        out.append(int(later[0]) if later.size else window)
    return out


def _false_touchdowns(state: np.ndarray, air: np.ndarray, margin: int = 3) -> int:
    """Touchdowns the estimator reports while the foot truly is in the air around it."""
    on = state >= int(FootContact.CONTACT)
    n = 0
    for leg in range(6):
        for k in np.flatnonzero(on[1:, leg] & ~on[:-1, leg]) + 1:
            if air[max(0, k - margin):k + margin + 1, leg].all():
                n += 1
    return n


def test_the_effort_estimator_sees_every_touchdown_within_two_ticks_and_no_false_one(
        monkeypatch):
    """Flat walk, 6 s: 90 % of the touchdowns are reported within 2 planner ticks (40 ms)
    and every one within 3 (the reactive swing's vertical descent meets the ground at up to
    0.3 m/s instead of the paper curve's near rest), 90 % of the lift-offs within 3, and
    none while the foot is in the air (the swing's accelerations and the leg's own weight
    stay below the 1 N threshold). A foot counts as loaded from 2 N of
    true contact force: the estimate reads the leg's own weight, 0.8 N, below it."""
    log, rec = _walk(monkeypatch, 6.0, {'contact_source': 'effort'})
    truth = _truth_at(rec, log['t'])
    on, air = truth > 2.0, truth < 0.05
    down, up = _events(on, air)
    assert len(down) >= 12 and len(up) >= 5
    td = _delays(down, log['state'], True)
    lo = _delays(up, log['state'], False)
    assert np.percentile(td, 90) <= 2 and max(td) <= 3, td
    assert np.percentile(lo, 90) <= 3, lo
    assert _false_touchdowns(log['state'], air) == 0
    # the estimated force of a loaded foot follows the simulator's (1 N below: the leg's weight)
    loaded = truth > 3.0
    err = log['force'][loaded] - truth[loaded]
    assert abs(float(np.median(err))) < 1.5


def test_the_tracking_estimator_without_efforts_sees_touchdowns(monkeypatch):
    """Efforts ignored (``contact_source: tracking``): the force comes from the servos lagging
    their modelled set-points. Weaker than the efforts in this simulator, whose servo is a
    stiff velocity constraint (the lag grows with the load only through the solver's
    softness, and the encoders read 0.1 degree steps): the median touchdown within 4 ticks,
    80 % of them within 15 (0.3 s)."""
    log, rec = _walk(monkeypatch, 6.0, {'contact_source': 'tracking'})
    assert set(np.unique(log['state'][10:])) <= {0, 1, 2}  # never unknown once commanded
    truth = _truth_at(rec, log['t'])
    on, air = truth > 2.0, truth < 0.05
    down, _ = _events(on, air)
    td = _delays(down, log['state'], True)
    assert len(td) >= 6
    assert np.median(td) <= 4, td
    assert np.mean(np.array(td) <= 15) >= 0.8, td


def _first_swing_of_leg1(log):
    swing = np.flatnonzero(log['mask'][:, 0])
    start = int(swing[0])
    end = start + int(np.argmin(log['mask'][start:, 0]))
    return start, end


def test_a_swing_foot_stops_on_a_block_it_meets_early(monkeypatch):
    """A 20 mm block under leg 1's first touchdown: the swing ends on it within its 0.75 s,
    without searching (the vertical descent meets a 20 mm block at 85 % of the swing, the
    servos and the estimator then take about 0.1 s), the foot 20 mm above its lift-off
    height (within the body's own motion, 4 mm)."""
    from myrmex_control.swing import SwingPhase
    from myrmex_sim.terrain import Box

    block = Box((0.35, -0.22, 0.01), (0.10, 0.12, 0.01))
    log, _ = _walk(monkeypatch, 1.5, boxes=(block,))
    start, end = _first_swing_of_leg1(log)
    assert (end - start) * TICK <= 0.75
    assert SwingPhase.SEARCH not in log['phase1'][start:end]
    lift = log['foot1'][end, 2] - log['foot1'][start, 2]
    assert lift == pytest.approx(0.02, abs=0.004)


def test_a_swing_foot_searches_down_a_45_mm_drop(monkeypatch):
    """The robot starts on a 45 mm platform (terrain D's depth) whose edge is just ahead of
    its front feet: leg 1's first swing finds nothing at its touchdown point, searches down
    and lands on the ground below; the other tripod waits for it."""
    from myrmex_sim.terrain import Box

    platform = Box((-0.2, 0.0, 0.0225), (0.45, 0.5, 0.0225))
    log, _ = _walk(monkeypatch, 2.5, boxes=(platform,))
    start, end = _first_swing_of_leg1(log)
    phases = log['phase1'][start:end]
    assert any(p is not None and p.value == 'search' for p in phases)
    drop = log['foot1'][end, 2] - log['foot1'][start, 2]
    assert drop == pytest.approx(-0.045, abs=0.004)
    assert not any(log['no_ground'][start:end + 1])
    # the other tripod did not lift before leg 1 was down
    assert not log['mask'][start:end, [1, 3, 5]].any()


def test_the_robot_climbs_a_50_mm_step_from_flat_ground(monkeypatch):
    """A 50 mm step 0.5 m ahead (the paper climbs obstacles up to 100 mm): the front feet
    are blocked by the riser, lift higher and land on top; in 30 s the body has walked past
    the edge (its middle legs on the step) and risen by more than half the step. The paper's
    swing stalls against the riser (0.26 m in 30 s, the docs)."""
    from myrmex_sim.terrain import Box

    step = Box((1.0, 0.0, 0.025), (0.5, 0.6, 0.025))
    _, rec = _walk(monkeypatch, 30.0, boxes=(step,))
    _, gt = rec.series('gt')
    assert gt[-1, 0] - gt[0, 0] > 0.7
    assert gt[-1, 2] - gt[0, 2] > 0.03
