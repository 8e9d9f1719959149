"""The Foxglove layout and the RViz config in myrmex_viz: well formed, installed, and naming
only topics and frames of the contract (docs/interfaces.md)."""

from __future__ import annotations

import json
from pathlib import Path
import re

import yaml

REPO = Path(__file__).resolve().parents[2]
VIZ = REPO / 'src' / 'myrmex_viz'
CONTRACT = (REPO / 'docs' / 'interfaces.md').read_text(encoding='utf-8')


def contract_topics() -> set[str]:
    return {'/' + t.lstrip('/') for t in re.findall(r'^\| `([^`]+)` \|', CONTRACT, re.M)}


def test_foxglove_layout_names_contract_topics() -> None:
    layout = json.loads((VIZ / 'layouts' / 'myrmex.json').read_text(encoding='utf-8'))
    panels = layout['configById']
    three_d = panels['3D!myrmex']
    assert three_d['followTf'] == 'base_link'
    assert three_d['topics']['/robot_description']['visible']
    paths = [p['value'] for panel in panels.values() for p in panel.get('paths', [])]
    topics = {re.match(r'(/[a-z_/]+?)\.', p).group(1) for p in paths}  # type: ignore[union-attr]
    topics |= set(three_d['topics'])
    assert topics <= contract_topics(), sorted(topics - contract_topics())

    def leaves(node: object) -> list[str]:
        if isinstance(node, str):
            return [node]
        assert isinstance(node, dict)
        return leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(panels)


def test_rviz_config_shows_the_robot_from_odom() -> None:
    config = yaml.safe_load((VIZ / 'rviz' / 'myrmex.rviz').read_text(encoding='utf-8'))
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'odom'
    displays = {d['Class']: d for d in manager['Displays']}
    model = displays['rviz_default_plugins/RobotModel']
    assert model['Description Topic']['Value'] == '/robot_description'
    assert model['Description Topic']['Durability Policy'] == 'Transient Local'
    assert displays['rviz_default_plugins/Odometry']['Topic']['Value'] == '/odom'
    assert 'rviz_default_plugins/TF' in displays


def test_view_files_are_installed() -> None:
    setup = (VIZ / 'setup.py').read_text(encoding='utf-8')
    assert "_share('layouts')" in setup and "_share('rviz')" in setup
