"""What the simulator needs to know about the robot, read from ``myrmex_kinematics``.

The simulator never states leg geometry itself: the URDF (links, joints, masses, limits)
and the standing pose come from the kinematics package's model.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myrmex_sim.errors import ModelError

__all__ = ['JOINT_NAMES', 'RobotInfo', 'foot_names', 'load_robot_info']

N_LEGS = 6


def _joint_names() -> tuple[str, ...]:
    return tuple(f'leg{i}_{j}' for i in range(1, N_LEGS + 1)
                 for j in ('thigh', 'femur', 'tibia'))


#: The 18 joint names in leg order 1..6, columns thigh, femur, tibia.
JOINT_NAMES = _joint_names()


def foot_names() -> tuple[str, ...]:
    """Names of the six foot contacts, ``leg<i>_foot``, i = 1..6."""
    return tuple(f'leg{i}_foot' for i in range(1, N_LEGS + 1))


@dataclass(frozen=True)
class RobotInfo:
    """Robot description used by the simulator.

    Attributes:
        urdf_path: path of the URDF file.
        joint_names: the 18 joint names, leg order 1..6, columns thigh, femur, tibia.
        q_stand: standing pose, rad, shape ``(18,)`` in ``joint_names`` order.
        q_lower: lower joint limits, rad, shape ``(18,)``.
        q_upper: upper joint limits, rad, shape ``(18,)``.
        max_joint_speed: the model's joint speed limit, rad/s (for cross-checks).
    """

    urdf_path: Path
    joint_names: tuple[str, ...]
    q_stand: NDArray[np.float64]
    q_lower: NDArray[np.float64]
    q_upper: NDArray[np.float64]
    max_joint_speed: float


def _flat(value: Any, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3 * N_LEGS,):
        msg = f'robot model: {name} must have 18 values (6 legs x 3 joints), got {arr.shape}'
        raise ModelError(msg)
    return arr


def load_robot_info(urdf_path: str | Path | None = None) -> RobotInfo:
    """Read the robot from ``myrmex_kinematics``; ``urdf_path`` overrides its URDF.

    Raises:
        ModelError: the kinematics package, its URDF, or a field of its model is missing.
    """
    try:
        from myrmex_kinematics.model import load_model
        from myrmex_kinematics.urdf import default_urdf_path
    except ImportError as exc:
        msg = f'robot model: myrmex_kinematics is not usable ({exc})'
        raise ModelError(msg) from None
    model = load_model()
    path = Path(urdf_path) if urdf_path else Path(default_urdf_path())
    if not path.is_file():
        msg = f'robot model: URDF {path} does not exist'
        raise ModelError(msg)
    names = tuple(str(n) for n in np.asarray(model.joint_names).reshape(-1))
    if names != JOINT_NAMES:
        msg = f'robot model: joint names {names} are not leg<i>_thigh|femur|tibia in order'
        raise ModelError(msg)
    speed = np.asarray(model.max_joint_speed, dtype=np.float64)
    return RobotInfo(
        urdf_path=path,
        joint_names=names,
        q_stand=_flat(model.q_stand, 'q_stand'),
        q_lower=_flat(model.q_lower, 'q_lower'),
        q_upper=_flat(model.q_upper, 'q_upper'),
        max_joint_speed=float(speed.min()),
    )
