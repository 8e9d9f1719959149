"""The state publisher's core: URDF joints to transforms, equal to the library FK."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
import pytest

from myrmex_description.tf_tree import TfTree, UrdfError, chain_pose
import myrmex_kinematics as mk
from myrmex_kinematics.urdf import default_urdf_path

MODEL = mk.load_model()
TREE = TfTree.from_urdf(default_urdf_path().read_text(encoding='utf-8'))
LINKS = ['base_link'] + [f'leg{i}_{s}' for i in range(1, 7)
                         for s in ('coxa', 'femur', 'tibia', 'foot')]

unit = arrays(np.float64, (6, 3), elements=st.floats(0.0, 1.0))


def joint_angles(u: np.ndarray) -> np.ndarray:
    return MODEL.q_lower + u * (MODEL.q_upper - MODEL.q_lower)


def test_tree_of_the_packaged_urdf() -> None:
    assert TREE.root == 'base_link'
    assert sorted(TREE.links) == sorted(LINKS)
    assert TREE.moving == mk.JOINT_NAMES
    static = TREE.static_transforms()
    assert sorted(t.child for t in static) == [f'leg{i}_foot' for i in range(1, 7)]


@settings(max_examples=200, deadline=None)
@given(unit)
def test_every_foot_frame_is_the_library_fk(u: np.ndarray) -> None:
    """Composing the static and moving transforms from base_link to leg<i>_foot gives
    fk(model, q) within 1e-9 m, for joint angles anywhere within the limits."""
    q = joint_angles(u)
    transforms = TREE.static_transforms() + TREE.transforms(
        dict(zip(mk.JOINT_NAMES, q.ravel(), strict=True)))
    feet = mk.fk(MODEL, q)
    for i in range(6):
        _, p = chain_pose(transforms, 'base_link', f'leg{i + 1}_foot')
        assert np.max(np.abs(p - feet[i])) < 1e-9


def test_partial_joint_states_publish_only_the_named_joints() -> None:
    out = TREE.transforms({'leg2_femur': 0.1, 'not_a_joint': 3.0})
    assert [t.child for t in out] == ['leg2_femur']


@pytest.mark.parametrize(('text', 'needle'), [
    ('<robot', 'not XML'),
    ('<model/>', 'not <robot>'),
    ('<robot><link name="a"/><link name="b"/></robot>', 'one root link'),
    ('<robot><link name="a"/><joint name="j" type="ball"><parent link="a"/>'
     '<child link="a"/></joint></robot>', 'type'),
    ('<robot><link name="a"/><link name="b"/><joint name="j" type="revolute">'
     '<parent link="a"/><child link="b"/><origin xyz="0 nan 0"/></joint></robot>', 'finite'),
    ('<robot><link name="a"/><joint name="j" type="fixed"><parent link="a"/>'
     '<child link="c"/></joint></robot>', 'does not have'),
])
def test_bad_urdf_is_refused_with_a_reason(text: str, needle: str) -> None:
    with pytest.raises(UrdfError, match=needle):
        TfTree.from_urdf(text)
