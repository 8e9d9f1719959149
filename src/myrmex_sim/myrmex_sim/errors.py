"""Exceptions of myrmex_sim: configuration errors raise, bad commands are reported."""

from __future__ import annotations

__all__ = ['CommandError', 'ModelError', 'ScenarioError', 'SimError']


class SimError(Exception):
    """Base class of every myrmex_sim error."""


class ScenarioError(SimError, ValueError):
    """A scenario name or scenario parameter is invalid."""


class ModelError(SimError):
    """The robot description cannot be used (missing joint, link or file)."""


class CommandError(SimError, ValueError):
    """A joint command was refused (unknown joint, non-finite value, bad shape).

    The simulator never moves on a refused command; the servos keep their last targets.
    """
