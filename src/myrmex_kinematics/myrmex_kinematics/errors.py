"""Exceptions of myrmex_kinematics.

Configuration and programming errors raise; an unreachable foot target does not (see
:class:`myrmex_kinematics.leg.IKResult`).
"""

from __future__ import annotations

__all__ = ['KinematicsError', 'ModelError', 'ShapeError']


class KinematicsError(Exception):
    """Base class of every error raised by myrmex_kinematics."""


class ModelError(KinematicsError, ValueError):
    """The robot description is missing a value or holds an invalid one."""


class ShapeError(KinematicsError, ValueError):
    """An array argument has the wrong shape."""
