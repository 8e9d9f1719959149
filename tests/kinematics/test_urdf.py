"""The generated URDF: current, named per the contract, equal to the library FK in pybullet."""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
import pybullet
import pytest

from myrmex_kinematics import JOINT_NAMES, HexapodModel, fk
from myrmex_kinematics.urdf import default_urdf_path, generate_urdf, main


def test_committed_urdf_is_current(model: HexapodModel) -> None:
    assert default_urdf_path().read_text(encoding='utf-8') == generate_urdf(model)
    assert main(['--check']) == 0


def test_main_writes_and_checks(tmp_path: Path) -> None:
    out = tmp_path / 'r.urdf'
    assert main(['--output', str(out), '--check']) == 1
    assert main(['--output', str(out)]) == 0
    assert main(['--output', str(out), '--check']) == 0


def test_links_joints_limits_masses(model: HexapodModel) -> None:
    root = ET.fromstring(generate_urdf(model))
    links = {e.get('name') for e in root.findall('link')}
    expected = {'base_link'} | {f'leg{i}_{s}' for i in range(1, 7)
                                for s in ('coxa', 'femur', 'tibia', 'foot')}
    assert links == expected
    revolute = [j for j in root.findall('joint') if j.get('type') == 'revolute']
    assert tuple(j.get('name') for j in revolute) == JOINT_NAMES
    for k, joint in enumerate(revolute):
        lim = joint.find('limit')
        assert lim is not None
        assert float(lim.get('lower', 'nan')) == pytest.approx(model.q_lower.flat[k])
        assert float(lim.get('upper', 'nan')) == pytest.approx(model.q_upper.flat[k])
        assert float(lim.get('velocity', 'nan')) == pytest.approx(model.max_joint_speed)
        assert float(lim.get('effort', 'nan')) == pytest.approx(model.max_joint_effort)
    total = sum(float(m.get('value', 'nan')) for m in root.iter('mass'))
    assert total == pytest.approx(3.604)


def test_pybullet_fk_matches_library(model: HexapodModel) -> None:
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(default_urdf_path()), useFixedBase=True,
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=client)
        joints: dict[str, int] = {}
        for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
            info = pybullet.getJointInfo(body, j, physicsClientId=client)
            joints[info[1].decode()] = j
            joints['link:' + info[12].decode()] = j
        rng = np.random.default_rng(7)
        for _ in range(25):
            q = rng.uniform(model.q_lower, model.q_upper)
            for k, name in enumerate(JOINT_NAMES):
                pybullet.resetJointState(body, joints[name], float(q.flat[k]),
                                         physicsClientId=client)
            expected = fk(model, q)
            for i in range(6):
                state = pybullet.getLinkState(body, joints[f'link:leg{i + 1}_foot'],
                                              computeForwardKinematics=True,
                                              physicsClientId=client)
                assert np.allclose(state[4], expected[i], atol=1e-6)
    finally:
        pybullet.disconnect(physicsClientId=client)
