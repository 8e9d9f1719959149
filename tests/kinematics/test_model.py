"""The robot description: Tables 1, 4, 5 and Appendix A, errata, limits, stance."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from myrmex_kinematics import (
    JOINT_NAMES,
    HexapodModel,
    LegId,
    ModelError,
    default_model_path,
    fk,
    load_model,
)


def test_joint_names_and_leg_order() -> None:
    assert len(JOINT_NAMES) == 18
    assert JOINT_NAMES[:4] == ('leg1_thigh', 'leg1_femur', 'leg1_tibia', 'leg2_thigh')
    assert JOINT_NAMES[-1] == 'leg6_tibia'
    assert [int(x) for x in LegId] == list(range(6))
    assert LegId.LEG3 == 2


def test_table5_hips_with_leg3_erratum(model: HexapodModel) -> None:
    # Table 5 in the paper frame {B} (x lateral, y forward) -> base_link (x = y_B, y = -x_B).
    table5 = np.array([[52.9, 96.4], [65.0, 0.0], [52.9, -96.4],
                       [-52.9, 96.4], [-65.0, 0.0], [-52.9, -96.4]]) / 1000
    expected = np.stack([table5[:, 1], -table5[:, 0]], axis=-1)
    assert np.allclose(model.p_base_hip[:, :2], expected, atol=5e-5)
    assert np.allclose(model.p_base_hip[:, 2], 0.045)
    dist = np.hypot(model.p_base_hip[:, 0], model.p_base_hip[:, 1])
    assert np.allclose(dist[[0, 2, 3, 5]], 0.110, atol=5e-5)
    assert np.allclose(dist[[1, 4]], 0.065)
    # Legs 1-3 on the right (y < 0), 1 and 4 at the front (x > 0).
    assert np.all(model.p_base_hip[:3, 1] < 0) and np.all(model.p_base_hip[3:, 1] > 0)
    assert model.p_base_hip[0, 0] > 0 and model.p_base_hip[3, 0] > 0
    assert model.p_base_hip[2, 0] < 0 and model.p_base_hip[5, 0] < 0


def test_table4_links(model: HexapodModel) -> None:
    assert model.coxa_length == pytest.approx(0.0249)
    assert model.coxa_drop == pytest.approx(-0.060)
    assert model.femur_length == pytest.approx(0.101)
    assert model.tibia_length == pytest.approx(0.151)
    assert model.hip_height == pytest.approx(0.045)
    assert np.allclose(np.degrees(model.gamma3), [90, 90, 90, -90, -90, -90])
    assert np.allclose(np.degrees(model.theta), [61.25, 0, -61.25, 118.75, 180, -118.75])
    # Fully extended leg: about 275 mm (Section III).
    assert model.coxa_length + model.max_reach == pytest.approx(0.2769)


def test_table1_masses(model: HexapodModel) -> None:
    assert model.total_mass == pytest.approx(3.604)
    legs = 6 * (model.coxa_mass + model.femur_mass + model.tibia_mass)
    assert model.body_mass + legs == pytest.approx(3.604)
    listed = sum(m * n for item, m, n, _ in model.mass_items if not item.startswith('unlisted'))
    assert listed == pytest.approx(3.519)  # the printed total 3.604 is 85 g more
    assert model.tibia_mass == pytest.approx(0.046)
    assert model.coxa_mass == pytest.approx(2 * 0.024 + 0.068)
    assert model.femur_mass == pytest.approx(2 * 0.032 + 0.068)


def test_limits_and_stance(model: HexapodModel) -> None:
    assert model.q_lower.shape == model.q_upper.shape == (6, 3)
    assert np.all(model.q_lower < model.q_upper)
    assert np.all(model.q_stand > model.q_lower) and np.all(model.q_stand < model.q_upper)
    assert np.allclose(fk(model, model.q_stand), model.p_base_foot_stand, atol=1e-12)
    assert model.standing_height == pytest.approx(0.100)
    assert np.allclose(model.p_base_foot_stand[:, 2], -0.100)
    assert model.max_joint_speed == pytest.approx(math.radians(60) / 0.14, rel=1e-3)
    assert not model.q_stand.flags.writeable


def test_default_path_is_packaged() -> None:
    assert default_model_path().name == 'myrmex.yaml'
    assert default_model_path().is_file()


def _write(tmp_path: Path, edit: dict[str, object]) -> Path:
    doc = yaml.safe_load(default_model_path().read_text())
    for dotted, value in edit.items():
        node = doc
        keys = dotted.split('.')
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        if value is None:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
    path = tmp_path / 'robot.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(('edit', 'match'), [
    ({'links.femur.a': -0.1}, r'links\.femur\.a must be positive'),
    ({'links.tibia.a': None}, r'missing links\.tibia\.a'),
    ({'legs.2.p_b': [0.0529, 0.0964, 0.045]}, r'leg3: p_b .* does not lie along theta'),
    ({'legs.0.gamma3_deg': 45.0}, r'legs\[0\]\.gamma3_deg must be \+90 or -90'),
    ({'joints.femur.lower_deg': 95.0}, r'joints\.femur: lower_deg must be below upper_deg'),
    ({'stance.foot_x': 0.5}, r'nominal stance not reachable: leg1 \(unreachable\)'),
    ({'servo.max_speed': 'fast'}, r'servo\.max_speed must be a finite number'),
])
def test_invalid_descriptions_name_the_value(
        tmp_path: Path, edit: dict[str, object], match: str) -> None:
    with pytest.raises(ModelError, match=match):
        load_model(_write(tmp_path, edit))


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r'cannot read .*nope\.yaml'):
        load_model(tmp_path / 'nope.yaml')
