"""Exception hierarchy of myrmex_control.

Cores raise these for programming and input errors; configuration errors use
:class:`myrmex_ros_util.params.ParameterConfigError`. Messages name the sensor, leg,
joint or parameter at fault.
"""

from __future__ import annotations

__all__ = ['ControlError', 'FusionInputError', 'GaitError']


class ControlError(Exception):
    """Base class of every myrmex_control error."""


class FusionInputError(ControlError, ValueError):
    """An IMU sample the attitude filter cannot use (non-finite, wrong shape, bad dt)."""


class GaitError(ControlError, ValueError):
    """An input the gait planner cannot use (wrong shape, non-finite command or state)."""
