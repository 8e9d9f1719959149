"""Servo calibration: per-joint servo id, zero offset, direction and tick <-> radian scale.

Servo ticks exist only inside ``myrmex_hw``. For each joint::

    servo_angle = direction * (q - zero) + offset   (rad)
    tick        = center + ticks_per_rad * servo_angle

where ``q`` is the joint angle of the kinematic model (``myrmex_kinematics``), ``zero`` is
the model's ``servo_zero`` (the joint angle at which the servo sits at its neutral: the
paper's zero-pose offset between the DH zero and the servo zero, from the robot
description), ``offset`` is this robot's measured trim (servo angle error at that pose,
from the calibration procedure) and ``direction`` is +1 or -1 for a servo mounted the
other way round. ``center``, ``tick_min`` and
``tick_max`` are the servo's neutral and mechanical range in ticks.

The file format is ``config/calibration.yaml``; every key is documented there.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import yaml

from myrmex_hw.errors import CalibrationError
from myrmex_kinematics import JOINT_NAMES

__all__ = [
    'JOINT_NAMES',
    'PROTOCOLS',
    'JointCalibration',
    'ServoCalibration',
    'default_calibration_path',
    'load_calibration',
]

PROTOCOLS = ('hmi', 'dynamixel', 'mock')


@dataclass(frozen=True)
class JointCalibration:
    """Calibration of one joint's servo.

    Attributes:
        name: joint name ``leg<i>_<thigh|femur|tibia>``.
        servo_id: bus id of the servo.
        offset: measured trim, servo angle when the joint is at ``zero`` (rad).
        direction: +1 or -1.
        ticks_per_rad: servo ticks per radian of servo angle.
        center: tick at servo angle 0.
        tick_min: lowest tick the servo accepts.
        tick_max: highest tick the servo accepts.
    """

    name: str
    servo_id: int
    offset: float
    direction: int
    ticks_per_rad: float
    center: int
    tick_min: int
    tick_max: int
    zero: float = 0.0

    def to_tick(self, q: float) -> int:
        """Tick for joint angle ``q`` (rad), rounded; raises if outside the servo range."""
        if not math.isfinite(q):
            msg = f'{self.name}: joint angle {q!r} is not finite'
            raise CalibrationError(msg)
        servo = self.direction * (q - self.zero) + self.offset
        tick = round(self.center + self.ticks_per_rad * servo)
        if not self.tick_min <= tick <= self.tick_max:
            msg = (f'{self.name} (servo {self.servo_id}): {q:.4f} rad is tick {tick}, '
                   f'outside the servo range [{self.tick_min}, {self.tick_max}]')
            raise CalibrationError(msg)
        return int(tick)

    def to_rad(self, tick: float) -> float:
        """Joint angle (rad) for servo reading ``tick``."""
        servo = (tick - self.center) / self.ticks_per_rad - self.offset
        return self.direction * servo + self.zero

    def servo_limits(self) -> tuple[float, float]:
        """Joint-angle interval (rad) the servo range covers, ``(low, high)``."""
        a, b = self.to_rad(self.tick_min), self.to_rad(self.tick_max)
        return (min(a, b), max(a, b))


class ServoCalibration:
    """Calibration of all 18 joints of one bus, in :data:`JOINT_NAMES` order."""

    def __init__(self, protocol: str, joints: list[JointCalibration]) -> None:
        names = [j.name for j in joints]
        if sorted(names) != sorted(JOINT_NAMES):
            missing = sorted(set(JOINT_NAMES) - set(names))
            extra = sorted(set(names) - set(JOINT_NAMES))
            msg = f'calibration joints: missing {missing}, unknown {extra}'
            raise CalibrationError(msg)
        ids = [j.servo_id for j in joints]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            msg = f'calibration: servo ids used twice: {dup}'
            raise CalibrationError(msg)
        order = {n: k for k, n in enumerate(JOINT_NAMES)}
        self.protocol = protocol
        self.joints: tuple[JointCalibration, ...] = tuple(sorted(joints,
                                                                 key=lambda j: order[j.name]))
        self.by_name: Mapping[str, JointCalibration] = {j.name: j for j in self.joints}
        self.by_id: Mapping[int, JointCalibration] = {j.servo_id: j for j in self.joints}

    @property
    def ids(self) -> tuple[int, ...]:
        """Servo ids in joint order."""
        return tuple(j.servo_id for j in self.joints)

    def __iter__(self) -> Iterator[JointCalibration]:
        return iter(self.joints)


def default_calibration_path() -> Path:
    """``config/calibration.yaml`` of this package (source tree or symlink install)."""
    return Path(__file__).resolve().parents[1] / 'config' / 'calibration.yaml'


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value):
        msg = f'calibration {where}: expected a finite number, got {value!r}'
        raise CalibrationError(msg)
    return float(value)


def load_calibration(path: str | Path | None, protocol: str,
                     zero: Mapping[str, float] | None = None) -> ServoCalibration:
    """Load the calibration of ``protocol`` (``hmi``, ``dynamixel`` or ``mock``).

    ``mock`` uses the Dynamixel scale. ``path`` ``None`` or empty uses
    :func:`default_calibration_path`. ``zero`` maps joint names to the model's
    ``servo_zero`` (rad); missing joints use 0.

    Raises:
        CalibrationError: unreadable file, missing or invalid entry (named in the message).
    """
    if protocol not in PROTOCOLS:
        msg = f'calibration: unknown protocol {protocol!r} (expected one of {PROTOCOLS})'
        raise CalibrationError(msg)
    file = Path(path) if path else default_calibration_path()
    try:
        doc = yaml.safe_load(file.read_text())
    except (OSError, yaml.YAMLError) as exc:
        msg = f'calibration file {file}: {exc}'
        raise CalibrationError(msg) from None
    if not isinstance(doc, dict):
        msg = f'calibration file {file}: expected a mapping at the top level'
        raise CalibrationError(msg)
    scale_key = 'dynamixel' if protocol == 'mock' else protocol
    scale = doc.get(scale_key)
    joints_doc = doc.get('joints')
    if not isinstance(scale, dict) or not isinstance(joints_doc, dict):
        msg = f'calibration file {file}: needs mappings "{scale_key}" and "joints"'
        raise CalibrationError(msg)
    id_key = f'{scale_key}_id'
    joints = []
    for name, entry in joints_doc.items():
        if not isinstance(entry, dict):
            msg = f'calibration {name}: expected a mapping'
            raise CalibrationError(msg)
        merged = {**scale, **entry}
        try:
            servo_id = merged.get(id_key, merged['servo_id'])
            direction = merged.get('direction', 1)
            fields = {k: _number(f'{name}.{k}', merged[k])
                      for k in ('ticks_per_rad', 'center', 'tick_min', 'tick_max')}
            offset = _number(f'{name}.offset', merged.get('offset', 0.0))
        except KeyError as exc:
            msg = f'calibration {name}: missing key {exc.args[0]}'
            raise CalibrationError(msg) from None
        if direction not in (1, -1):
            msg = f'calibration {name}.direction: must be 1 or -1, got {direction!r}'
            raise CalibrationError(msg)
        if not isinstance(servo_id, int) or isinstance(servo_id, bool) or not 0 <= servo_id <= 252:
            msg = f'calibration {name}.servo_id: must be an integer 0..252, got {servo_id!r}'
            raise CalibrationError(msg)
        if fields['ticks_per_rad'] <= 0 or not fields['tick_min'] < fields['tick_max']:
            msg = f'calibration {name}: need ticks_per_rad > 0 and tick_min < tick_max'
            raise CalibrationError(msg)
        joints.append(JointCalibration(
            name=str(name), servo_id=servo_id, offset=offset, direction=int(direction),
            ticks_per_rad=fields['ticks_per_rad'], center=int(fields['center']),
            tick_min=int(fields['tick_min']), tick_max=int(fields['tick_max']),
            zero=float((zero or {}).get(str(name), 0.0))))
    return ServoCalibration(protocol, joints)
