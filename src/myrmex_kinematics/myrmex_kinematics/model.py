"""The robot description as a constant model: :class:`HexapodModel` and :func:`load_model`.

Everything geometric about Myrmex is read from ``data/myrmex.yaml``; nothing else in the
project writes a leg length, a hip position or a joint limit.

Conventions (README has the full statement):

* Leg order 1..6 (paper numbering, Table 5) = :class:`LegId` 0..5. Legs 1-3 are on the
  right (1 front, 2 middle, 3 rear), 4-6 on the left (4 front, 5 middle, 6 rear).
* Leg arrays are (6, 3), columns [thigh, femur, tibia], radians. Joint vectors of 18 follow
  :data:`JOINT_NAMES` (the row-major flattening of the (6, 3) array).
* All positions are REP-103 ``base_link`` metres (x forward, y left, z up; origin at the
  body centre, 45 mm below the hip plane).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import enum
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ModelError

__all__ = [
    'JOINT_NAMES',
    'JOINT_TYPES',
    'LEG_NAMES',
    'HexapodModel',
    'LegId',
    'default_model_path',
    'load_model',
]

FloatArray = NDArray[np.float64]


class LegId(enum.IntEnum):
    """Leg index (paper numbering minus one) into (6, ...) leg arrays."""

    LEG1 = 0  # right front
    LEG2 = 1  # right middle
    LEG3 = 2  # right rear
    LEG4 = 3  # left front
    LEG5 = 4  # left middle
    LEG6 = 5  # left rear


JOINT_TYPES: tuple[str, str, str] = ('thigh', 'femur', 'tibia')
LEG_NAMES: tuple[str, ...] = tuple(f'leg{i}' for i in range(1, 7))
JOINT_NAMES: tuple[str, ...] = tuple(f'{leg}_{j}' for leg in LEG_NAMES for j in JOINT_TYPES)


def _ro(a: Any) -> FloatArray:
    arr = np.array(a, dtype=np.float64)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class HexapodModel:
    """Constant kinematic and inertial model of Myrmex (SI units, REP-103 base_link).

    Attributes:
        name: robot name.
        joint_names: the 18 joint names, leg1_thigh, leg1_femur, leg1_tibia, leg2_thigh, ...
        leg_names: leg1 .. leg6.
        p_base_hip: (6, 3) m, thigh-joint (hip) centres in base_link (Table 5 via a_4i, theta_i).
        hip_yaw: (6,) rad, direction of each leg at thigh angle 0, about base_link z
            (theta_i - 90 deg).
        theta: (6,) rad, the paper's theta_i (Table 5, about z_B).
        gamma3: (6,) rad, the paper's gamma_3i (+90 deg legs 1-3, -90 deg legs 4-6).
        dh_sign: (6,) +-1, femur/tibia angle of the paper's DH chain = dh_sign * q
            (= -sin gamma_3i; the thigh angle is the same in both).
        a4: (6,) m, hip distance from the body centre in the horizontal plane (a_4i).
        hip_height: m, d_4i, hip plane above the base_link origin.
        coxa_length: m, a_3i (thigh link, 24.9 mm).
        coxa_drop: m, d_3i (-60 mm: the femur joint sits 60 mm below the hip plane).
        femur_length: m, a_2i.
        tibia_length: m, a_1i.
        q_lower, q_upper: (6, 3) rad joint limits.
        servo_zero: (6, 3) rad, library angle of each servo's neutral position.
        max_joint_speed: rad/s, servo speed limit.
        max_joint_effort: N m, servo torque limit.
        body_mass, coxa_mass, femur_mass, tibia_mass: kg, link masses of the URDF
            (per leg for the leg links).
        total_mass: kg.
        standing_height: m, base_link origin above the feet plane in the nominal stance.
        link_radius, foot_radius, body_thickness: m, the URDF's collision and visual shapes
            (leg cylinders, the foot sphere centred on the tip, the body box height).
        p_base_foot_stand: (6, 3) m, nominal standing foot positions in base_link.
        q_stand: (6, 3) rad, the joint angles of the nominal stance.
        source: path of the YAML the model was read from.
    """

    name: str
    joint_names: tuple[str, ...]
    leg_names: tuple[str, ...]
    p_base_hip: FloatArray
    hip_yaw: FloatArray
    theta: FloatArray
    gamma3: FloatArray
    dh_sign: FloatArray
    a4: FloatArray
    hip_height: float
    coxa_length: float
    coxa_drop: float
    femur_length: float
    tibia_length: float
    q_lower: FloatArray
    q_upper: FloatArray
    servo_zero: FloatArray
    max_joint_speed: float
    max_joint_effort: float
    body_mass: float
    coxa_mass: float
    femur_mass: float
    tibia_mass: float
    total_mass: float
    standing_height: float
    p_base_foot_stand: FloatArray
    q_stand: FloatArray
    body_length: float = 0.2
    body_width: float = 0.105
    link_radius: float = 0.008
    foot_radius: float = 0.006
    body_thickness: float = 0.04
    source: str = ''
    mass_items: tuple[tuple[str, float, int, str], ...] = field(default=())

    @property
    def max_reach(self) -> float:
        """Femur joint to foot at full extension, m (a_2i + a_1i)."""
        return self.femur_length + self.tibia_length


def default_model_path() -> Path:
    """Path of the packaged robot description ``data/myrmex.yaml``."""
    return Path(__file__).resolve().parent / 'data' / 'myrmex.yaml'


def _get(mapping: Mapping[str, Any], key: str, where: str) -> Any:
    if not isinstance(mapping, Mapping) or key not in mapping:
        msg = f'robot description: missing {where}.{key}'
        raise ModelError(msg)
    return mapping[key]


def _num(mapping: Mapping[str, Any], key: str, where: str) -> float:
    value = _get(mapping, key, where)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        msg = f'robot description: {where}.{key} must be a finite number, got {value!r}'
        raise ModelError(msg)
    return float(value)


def _positive(mapping: Mapping[str, Any], key: str, where: str) -> float:
    value = _num(mapping, key, where)
    if value <= 0.0:
        msg = f'robot description: {where}.{key} must be positive, got {value!r}'
        raise ModelError(msg)
    return value


def load_model(path: str | Path | None = None) -> HexapodModel:
    """Read a robot description YAML and build the :class:`HexapodModel`.

    Args:
        path: YAML file; default :func:`default_model_path`.

    Raises:
        ModelError: a value is missing or invalid (the message names it), or the nominal
            stance is not reachable within the joint limits.
    """
    import yaml

    src = Path(path) if path is not None else default_model_path()
    try:
        doc = yaml.safe_load(src.read_text(encoding='utf-8'))
    except OSError as exc:
        msg = f'robot description: cannot read {src}: {exc.strerror}'
        raise ModelError(msg) from None
    except yaml.YAMLError as exc:
        msg = f'robot description: {src} is not valid YAML: {exc}'
        raise ModelError(msg) from None
    if not isinstance(doc, Mapping):
        msg = f'robot description: {src} must hold a mapping'
        raise ModelError(msg)

    body = _get(doc, 'body', 'root')
    hip_height = _positive(body, 'height', 'body')
    legs = _get(doc, 'legs', 'root')
    if not isinstance(legs, list) or len(legs) != 6:
        msg = 'robot description: legs must list exactly 6 legs'
        raise ModelError(msg)
    theta = np.empty(6)
    gamma3 = np.empty(6)
    p_b = np.empty((6, 3))
    for i, leg in enumerate(legs):
        where = f'legs[{i}]'
        if _get(leg, 'name', where) != LEG_NAMES[i]:
            msg = f'robot description: {where}.name must be {LEG_NAMES[i]}, got {leg["name"]!r}'
            raise ModelError(msg)
        theta[i] = math.radians(_num(leg, 'theta_deg', where))
        g = _num(leg, 'gamma3_deg', where)
        if g not in (90.0, -90.0):
            msg = f'robot description: {where}.gamma3_deg must be +90 or -90, got {g!r}'
            raise ModelError(msg)
        gamma3[i] = math.radians(g)
        pb = _get(leg, 'p_b', where)
        if not isinstance(pb, list) or len(pb) != 3:
            msg = f'robot description: {where}.p_b must be [x, y, z]'
            raise ModelError(msg)
        p_b[i] = [float(v) for v in pb]
        if abs(p_b[i, 2] - hip_height) > 1e-9:
            msg = (f'robot description: {where}.p_b z = {p_b[i, 2]!r} differs from '
                   f'body.height = {hip_height!r}')
            raise ModelError(msg)
        direction = math.atan2(p_b[i, 1], p_b[i, 0])
        if abs(math.remainder(direction - theta[i], 2 * math.pi)) > math.radians(0.1):
            msg = (f'robot description: {LEG_NAMES[i]}: p_b {p_b[i, :2].tolist()} does not lie '
                   f'along theta = {math.degrees(theta[i])} deg')
            raise ModelError(msg)
    a4 = np.hypot(p_b[:, 0], p_b[:, 1])
    # The DH chain (Table 4) places the hip at a_4i (cos theta_i, sin theta_i, d_4i).
    hip_paper = np.stack([a4 * np.cos(theta), a4 * np.sin(theta), np.full(6, hip_height)], -1)
    p_base_hip = np.stack([hip_paper[:, 1], -hip_paper[:, 0], hip_paper[:, 2]], -1)
    hip_yaw = np.array([math.remainder(t - math.pi / 2, 2 * math.pi) for t in theta])

    links = _get(doc, 'links', 'root')
    shapes = _get(doc, 'shapes', 'root')
    thigh = _get(links, 'thigh', 'links')
    a3 = _positive(thigh, 'a', 'links.thigh')
    d3 = _num(thigh, 'd', 'links.thigh')
    a2 = _positive(_get(links, 'femur', 'links'), 'a', 'links.femur')
    a1 = _positive(_get(links, 'tibia', 'links'), 'a', 'links.tibia')

    servo = _get(doc, 'servo', 'root')
    max_speed = _positive(servo, 'max_speed', 'servo')
    max_effort = _positive(servo, 'max_effort', 'servo')
    joints = _get(doc, 'joints', 'root')
    lower = np.empty(3)
    upper = np.empty(3)
    zero = np.empty(3)
    for j, jt in enumerate(JOINT_TYPES):
        spec = _get(joints, jt, 'joints')
        lower[j] = math.radians(_num(spec, 'lower_deg', f'joints.{jt}'))
        upper[j] = math.radians(_num(spec, 'upper_deg', f'joints.{jt}'))
        zero[j] = math.radians(_num(spec, 'servo_zero_deg', f'joints.{jt}'))
        if not lower[j] < upper[j]:
            msg = f'robot description: joints.{jt}: lower_deg must be below upper_deg'
            raise ModelError(msg)
        if not lower[j] <= zero[j] <= upper[j]:
            msg = f'robot description: joints.{jt}: servo_zero_deg outside the limits'
            raise ModelError(msg)

    items: list[tuple[str, float, int, str]] = []
    per_link = {'base': 0.0, 'coxa': 0.0, 'femur': 0.0, 'tibia': 0.0}
    for k, item in enumerate(_get(doc, 'masses', 'root')):
        where = f'masses[{k}]'
        m = _positive(item, 'mass', where)
        n = int(_num(item, 'quantity', where))
        link = _get(item, 'link', where)
        if link not in per_link:
            msg = f'robot description: {where}.link must be one of {", ".join(per_link)}'
            raise ModelError(msg)
        items.append((str(_get(item, 'item', where)), m, n, str(link)))
        per_link[link] += m * n / (1 if link == 'base' else 6)
    total = per_link['base'] + 6 * (per_link['coxa'] + per_link['femur'] + per_link['tibia'])

    stance = _get(doc, 'stance', 'root')
    h = _positive(stance, 'height', 'stance')
    fx = _positive(stance, 'foot_x', 'stance')
    fy = _positive(stance, 'foot_y', 'stance')
    feet = np.array([[fx, -fy, -h], [0.0, -fy, -h], [-fx, -fy, -h],
                     [fx, fy, -h], [0.0, fy, -h], [-fx, fy, -h]])

    model = HexapodModel(
        name=str(doc.get('name', 'myrmex')),
        joint_names=JOINT_NAMES,
        leg_names=LEG_NAMES,
        p_base_hip=_ro(p_base_hip),
        hip_yaw=_ro(hip_yaw),
        theta=_ro(theta),
        gamma3=_ro(gamma3),
        dh_sign=_ro(-np.sign(np.sin(gamma3))),
        a4=_ro(a4),
        hip_height=hip_height,
        coxa_length=a3,
        coxa_drop=d3,
        femur_length=a2,
        tibia_length=a1,
        q_lower=_ro(np.tile(lower, (6, 1))),
        q_upper=_ro(np.tile(upper, (6, 1))),
        servo_zero=_ro(np.tile(zero, (6, 1))),
        max_joint_speed=max_speed,
        max_joint_effort=max_effort,
        body_mass=per_link['base'],
        coxa_mass=per_link['coxa'],
        femur_mass=per_link['femur'],
        tibia_mass=per_link['tibia'],
        total_mass=total,
        standing_height=h,
        p_base_foot_stand=_ro(feet),
        q_stand=_ro(np.zeros((6, 3))),
        body_length=_positive(body, 'length', 'body'),
        body_width=_positive(body, 'width', 'body'),
        link_radius=_positive(shapes, 'link_radius', 'shapes'),
        foot_radius=_positive(shapes, 'foot_radius', 'shapes'),
        body_thickness=_positive(shapes, 'body_thickness', 'shapes'),
        source=str(src),
        mass_items=tuple(items),
    )
    from .reference import ik_reference

    res = ik_reference(model, feet)
    if not bool(np.all(res.success)):
        bad = [f'{LEG_NAMES[i]} ({res.reason[i]})' for i in range(6) if not res.success[i]]
        msg = f'robot description: nominal stance not reachable: {", ".join(bad)}'
        raise ModelError(msg)
    object.__setattr__(model, 'q_stand', _ro(res.q))
    return model
