"""Fixtures of the recordings tests: one Prefect test server per session, a project folder with the demo."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.support.projects import DEMO, write_params


@pytest.fixture
def demo_project(tmp_path) -> Path:
    """A project folder holding a copy of the demo session and params pointing at it."""
    shutil.copytree(DEMO, tmp_path / "data" / "recordings_demo")
    write_params(tmp_path, {"recordings": {"manifest": "data/recordings_demo/manifest.csv",
                                           "task_runner": {"kind": "threads", "workers": 2}}})
    return tmp_path
