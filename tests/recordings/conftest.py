"""Fixtures of the recordings tests: one Prefect test server per session, a project folder with the demo."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from tests.conftest import run_cli  # noqa: F401 (re-exported for the tests here)

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "data" / "recordings_demo"


def write_params(folder: Path, recordings: dict) -> Path:
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump({"recordings": recordings}, sort_keys=False))
    return path


@pytest.fixture
def demo_project(tmp_path) -> Path:
    """A project folder holding a copy of the demo session and params pointing at it."""
    shutil.copytree(DEMO, tmp_path / "data" / "recordings_demo")
    write_params(tmp_path, {"manifest": "data/recordings_demo/manifest.csv",
                            "task_runner": {"kind": "threads", "workers": 2}})
    return tmp_path
