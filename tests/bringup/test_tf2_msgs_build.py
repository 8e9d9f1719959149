"""The workspace's tf2_msgs: Jazzy's type hash, and built only where no sourced ROS has it."""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess

from rosbags.typesys import Stores, get_typestore

REPO = Path(__file__).resolve().parents[2]
BUILT = REPO / 'ros2_ws' / 'install' / 'tf2_msgs' / 'share' / 'tf2_msgs' / 'msg'


def test_built_type_hashes_are_jazzys() -> None:
    """rosbags computes RIHS01 hashes from its own copy of Jazzy's definitions."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for name in ('TFMessage', 'TF2Error'):
        data = json.loads((BUILT / f'{name}.json').read_text(encoding='utf-8'))
        full = f'tf2_msgs/msg/{name}'
        hashes = {h['type_name']: h['hash_string'] for h in data['type_hashes']}
        assert hashes[full] == store.hash_rihs01(full)
    assert store.hash_rihs01('tf2_msgs/msg/TFMessage') == (
        'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087')


def has_package(prefixes: list[Path]) -> int:
    env = {**os.environ, 'AMENT_PREFIX_PATH': os.pathsep.join(str(p) for p in prefixes)}
    return subprocess.run([str(REPO / 'scripts' / 'ros_has_package'), 'tf2_msgs'], env=env,
                          check=False).returncode


def test_a_sourced_ros_with_tf2_msgs_is_used_and_ours_skipped(tmp_path: Path) -> None:
    ros = tmp_path / 'opt_ros_jazzy'
    (ros / 'share' / 'tf2_msgs').mkdir(parents=True)
    (ros / 'share' / 'tf2_msgs' / 'package.xml').write_text('<package/>')
    own = REPO / 'ros2_ws' / 'install' / 'tf2_msgs'
    assert has_package([ros]) == 0
    assert has_package([own]) == 1  # the workspace's own build does not count
    assert has_package([]) == 1

    def make_plan(prefixes: list[Path]) -> str:
        env = {**os.environ, 'AMENT_PREFIX_PATH': os.pathsep.join(str(p) for p in prefixes)}
        return subprocess.run(['make', '-n', 'build'], cwd=REPO,
                              env=env, capture_output=True, text=True, check=True).stdout

    with_ros = make_plan([ros])
    assert '--packages-skip tf2_msgs' in with_ros and 'scripts/build_tools' not in with_ros
    without = make_plan([own])
    assert '--packages-skip' not in without and 'scripts/build_tools' in without
