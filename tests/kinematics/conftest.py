"""Fixtures of the kinematics tests."""

from __future__ import annotations

import pytest

from myrmex_kinematics import HexapodModel, load_model


@pytest.fixture(scope='session')
def model() -> HexapodModel:
    """The packaged robot description."""
    return load_model()
