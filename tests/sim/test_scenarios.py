"""Walking scenarios: the start before the feature, the heightfield's statistics, the step.

Seeds, heights and start distances are drawn by hypothesis, so no value is special.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from myrmex_sim.errors import ScenarioError
from myrmex_sim.params import SIM_PARAMS, config_from_params
from myrmex_sim.scenarios import SCENARIOS, ScenarioOptions, make_scenario, scenario_catalog
from myrmex_sim.terrain import ROUGH_CORRELATION, Heightfield, rough_terrain, step_terrain

SEEDS = st.integers(0, 2**31 - 1)


def _grid(hf: Heightfield) -> tuple[np.ndarray, np.ndarray]:
    ny, nx = hf.heights.shape
    xs = hf.origin[0] + np.arange(nx) * hf.cell
    ys = hf.origin[1] + np.arange(ny) * hf.cell
    return np.meshgrid(xs, ys)


def test_catalog_names_every_scenario_with_a_line() -> None:
    catalog = scenario_catalog()
    assert tuple(catalog) == SCENARIOS
    assert {'rough', 'step', 'table2_A', 'flat'} <= set(catalog)
    assert all(isinstance(v, str) and v and '\n' not in v for v in catalog.values())
    catalog['flat'] = 'changed'                      # a copy: the vocabulary stays
    assert scenario_catalog()['flat'] != 'changed'


@settings(max_examples=12, deadline=None)
@given(seed=SEEDS, rms=st.floats(0.004, 0.03), start=st.floats(0.3, 0.8))
def test_rough_patch_has_its_rms_and_level_ground_before_it(seed: int, rms: float,
                                                            start: float) -> None:
    terrain = make_scenario('rough', seed, ScenarioOptions(roughness=rms,
                                                           terrain_start=start)).terrain
    hf = terrain.heightfield
    assert hf is not None and terrain.extent is not None
    X, Y = _grid(hf)
    x0, x1, y0, y1 = terrain.extent
    assert x0 == pytest.approx(start) and x1 - x0 >= 1.5 + 0.23   # 1.5 m of walking on it
    h = hf.heights
    border = 3 * ROUGH_CORRELATION
    core = (X >= x0 + border) & (X <= x1 - border) & (np.abs(Y) <= (y1 - y0) / 2 - border)
    assert float(np.sqrt(np.mean(h[core] ** 2))) == pytest.approx(rms, rel=1e-6)
    assert abs(float(np.mean(h[core]))) < 1e-9
    # Level everywhere outside the patch: at the start and for 0.5 m around it.
    assert np.all(h[(X <= x0) | (X >= x1)] == 0.0)
    assert X.min() <= -0.5 and np.all(np.abs(h[np.hypot(X, Y) < start]) == 0.0)
    # The heights vary on the stated correlation length: neighbours one cell apart are
    # strongly correlated, samples 4 sigma apart nearly independent.
    a = h[core.nonzero()[0].min():core.nonzero()[0].max(), :]
    lag1 = np.corrcoef(a[:, 1:].ravel(), a[:, :-1].ravel())[0, 1]
    far = round(4 * ROUGH_CORRELATION / hf.cell)
    lag_far = np.corrcoef(a[:, far:].ravel(), a[:, :-far].ravel())[0, 1]
    assert lag1 > 0.8 and abs(lag_far) < 0.3


@settings(max_examples=6, deadline=None)
@given(seed=SEEDS)
def test_rough_seeds_give_different_patches(seed: int) -> None:
    a = rough_terrain(0.02, seed).heightfield
    b = rough_terrain(0.02, seed + 1).heightfield
    assert a is not None and b is not None
    assert not np.array_equal(a.heights, b.heights)
    assert np.array_equal(a.heights, rough_terrain(0.02, seed).heightfield.heights)  # type: ignore[union-attr]


@settings(max_examples=12, deadline=None)
@given(height=st.floats(0.005, 0.15), start=st.floats(0.2, 1.0), length=st.floats(0.2, 1.5))
def test_step_rises_by_its_height_at_its_start(height: float, start: float,
                                               length: float) -> None:
    scen = make_scenario('step', 0, ScenarioOptions(step_height=height, step_length=length,
                                                    terrain_start=start))
    (box,) = scen.terrain.boxes
    assert box.top == pytest.approx(height)
    assert box.center[2] - box.half_extents[2] == pytest.approx(0.0)     # on the ground
    assert box.center[0] - box.half_extents[0] == pytest.approx(start)   # step up here
    assert box.center[0] + box.half_extents[0] == pytest.approx(start + length)  # and down
    assert scen.terrain.ground and scen.terrain.extent == pytest.approx(
        (start, start + length, -box.half_extents[1], box.half_extents[1]))
    with pytest.raises(ValueError, match='step terrain: need height'):
        step_terrain(-height)
    with pytest.raises(ScenarioError, match='step terrain: need height'):
        make_scenario('step', 0, ScenarioOptions(step_height=0.0))


@pytest.mark.parametrize('name', [n for n in SCENARIOS if n.startswith('table2_')]
                         + ['rough', 'step'])
def test_walking_scenarios_start_half_a_metre_before_their_feature(name: str) -> None:
    """The paper's start (Section VI-B), the default of the sim node's parameters."""
    cfg = config_from_params(SIM_PARAMS.validated({'scenario': name}))
    scen = make_scenario(name, cfg.seed, cfg.options)
    assert scen.terrain.extent is not None
    assert scen.terrain.extent[0] == pytest.approx(0.5)
    for box in scen.terrain.boxes:     # nothing under the standing robot (feet within 0.3 m)
        assert box.center[0] - abs(box.half_extents[0]) - abs(box.half_extents[2]) > 0.3
    assert math.isfinite(scen.terrain.extent[1])
