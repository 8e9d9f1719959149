"""Transforms of every URDF link from joint positions: the core of ``state_publisher``.

Pure Python and numpy, no ROS. :meth:`TfTree.from_urdf` reads the joints of a URDF;
:meth:`TfTree.static_transforms` gives the fixed joints (``/tf_static``) and
:meth:`TfTree.transforms` the moving ones (``/tf``) for a set of joint positions, each as
the pose of the child link's frame in the parent link's frame, as robot_state_publisher
computes them: ``T_parent_child = T_origin · T_axis(q)``, with ``T_origin`` the joint's
``<origin xyz rpy>`` (R = Rz(yaw) Ry(pitch) Rx(roll)) and ``T_axis(q)`` a rotation by q
about ``<axis>`` (revolute, continuous) or a translation by q along it (prismatic).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
import math
import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import NDArray

from myrmex_kinematics.quaternion import quat_from_euler, quat_multiply, quat_to_matrix

__all__ = ['MOVING_TYPES', 'Transform', 'TfTree', 'UrdfError', 'UrdfJoint', 'chain_pose']

FloatArray = NDArray[np.float64]
MOVING_TYPES = ('revolute', 'continuous', 'prismatic')
KNOWN_TYPES = (*MOVING_TYPES, 'fixed')


class UrdfError(ValueError):
    """The URDF cannot be turned into a transform tree."""


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its type, links, origin (translation and quaternion) and unit axis."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: FloatArray
    quat: FloatArray
    axis: FloatArray


@dataclass(frozen=True)
class Transform:
    """Pose of frame ``child`` in frame ``parent``: translation (m) and quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: FloatArray
    rotation: FloatArray


def _floats(text: str | None, default: tuple[float, float, float], what: str) -> FloatArray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        msg = f'{what}: expected three finite numbers, got {text!r}'
        raise UrdfError(msg)
    return np.array(values, dtype=float)


def _joint(el: ET.Element) -> UrdfJoint:
    name = el.get('name') or ''
    kind = el.get('type') or ''
    if kind not in KNOWN_TYPES:
        msg = f'joint {name!r}: type {kind!r} is not one of {", ".join(KNOWN_TYPES)}'
        raise UrdfError(msg)
    parent, child = el.find('parent'), el.find('child')
    if parent is None or child is None or not parent.get('link') or not child.get('link'):
        msg = f'joint {name!r}: needs <parent link> and <child link>'
        raise UrdfError(msg)
    origin = el.find('origin')
    xyz = _floats(None if origin is None else origin.get('xyz'), (0, 0, 0), f'{name} xyz')
    rpy = _floats(None if origin is None else origin.get('rpy'), (0, 0, 0), f'{name} rpy')
    axis_el = el.find('axis')
    axis = _floats(None if axis_el is None else axis_el.get('xyz'), (1, 0, 0), f'{name} axis')
    norm = float(np.linalg.norm(axis))
    if kind != 'fixed' and norm < 1e-12:
        msg = f'joint {name!r}: zero axis'
        raise UrdfError(msg)
    return UrdfJoint(name, kind, str(parent.get('link')), str(child.get('link')), xyz,
                     quat_from_euler(*rpy), axis / norm if norm > 0 else axis)


class TfTree:
    """The URDF's joints as a tree of transforms rooted at its one parentless link.

    Attributes:
        root: the root link (``base_link`` for Myrmex).
        links: every link of the URDF.
        joints: the joints, in URDF order.
        moving: names of the joints that move (revolute, continuous, prismatic).
    """

    def __init__(self, links: Iterable[str], joints: Iterable[UrdfJoint]) -> None:
        self.links = tuple(links)
        self.joints = tuple(joints)
        self._by_name = {j.name: j for j in self.joints}
        children = [j.child for j in self.joints]
        twice = sorted({c for c in children if children.count(c) > 1})
        if twice:
            msg = f'links with more than one parent joint: {", ".join(twice)}'
            raise UrdfError(msg)
        unknown = sorted({name for j in self.joints for name in (j.parent, j.child)}
                         - set(self.links))
        if unknown:
            msg = f'joints name links the URDF does not have: {", ".join(unknown)}'
            raise UrdfError(msg)
        roots = [link for link in self.links if link not in children]
        if len(roots) != 1:
            msg = f'expected one root link, found {len(roots)}: {", ".join(roots)}'
            raise UrdfError(msg)
        self.root = roots[0]
        self.moving = tuple(j.name for j in self.joints if j.kind in MOVING_TYPES)

    @classmethod
    def from_urdf(cls, text: str) -> TfTree:
        """Parse URDF XML text.

        Raises:
            UrdfError: not XML, not a ``<robot>``, or joints that do not form a tree.
        """
        try:
            robot = ET.fromstring(text)
        except ET.ParseError as exc:
            msg = f'not XML: {exc}'
            raise UrdfError(msg) from None
        if robot.tag != 'robot':
            msg = f'root element <{robot.tag}>, not <robot>'
            raise UrdfError(msg)
        links = [str(el.get('name')) for el in robot.findall('link')]
        return cls(links, [_joint(el) for el in robot.findall('joint')])

    def static_transforms(self) -> list[Transform]:
        """The transforms of the fixed joints (they never change)."""
        return [Transform(j.parent, j.child, j.xyz.copy(), j.quat.copy())
                for j in self.joints if j.kind == 'fixed']

    def transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """The transforms of the moving joints that ``positions`` names (rad or m).

        Joints absent from ``positions`` are left out, never guessed (as
        robot_state_publisher does); names that are not moving joints are ignored.
        """
        out = []
        for name in self.moving:
            if name not in positions:
                continue
            j = self._by_name[name]
            q = float(positions[name])
            if j.kind == 'prismatic':
                translation = j.xyz + quat_to_matrix(j.quat) @ (j.axis * q)
                out.append(Transform(j.parent, j.child, translation, j.quat.copy()))
            else:
                half = 0.5 * q
                turn = np.array([*(j.axis * math.sin(half)), math.cos(half)])
                out.append(Transform(j.parent, j.child, j.xyz.copy(),
                                     quat_multiply(j.quat, turn)))
        return out


def chain_pose(transforms: Iterable[Transform], parent: str,
               child: str) -> tuple[FloatArray, FloatArray]:
    """(R, p) of frame ``child`` in frame ``parent`` by composing ``transforms`` along the tree.

    Raises:
        KeyError: ``child`` is not below ``parent`` in the given transforms.
    """
    up = {t.child: t for t in transforms}
    R, p = np.eye(3), np.zeros(3)
    frame = child
    while frame != parent:
        t = up[frame]
        Rt = quat_to_matrix(t.rotation)
        R, p = Rt @ R, Rt @ p + t.translation
        frame = t.parent
    return R, p
