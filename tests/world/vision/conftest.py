"""Shared fixtures for the vision tests."""

from __future__ import annotations

import pytest

from kerberos.world.field import FieldConfig
from kerberos.world.robot import RobotConfig
from kerberos.world.vision.colors import ColorTable


@pytest.fixture(scope="session")
def table() -> ColorTable:
    return ColorTable.from_hsv()


@pytest.fixture(scope="session")
def robot() -> RobotConfig:
    return RobotConfig()


@pytest.fixture(scope="session")
def field() -> FieldConfig:
    return FieldConfig()
