"""Fixtures of the planning tests (their synthetic grids: tests/support/planning.py)."""

from __future__ import annotations

import pytest

from tests.support.planning import two_route_scene


@pytest.fixture
def two_routes():
    return two_route_scene()
