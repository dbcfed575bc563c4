"""Fixtures of the recordings tests: one Prefect test server per session, a project folder with the demo."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "data" / "recordings_demo"


@pytest.fixture(scope="session")
def prefect_server():
    """One temporary Prefect server for the whole session (instead of one per flow run)."""
    from prefect.testing.utilities import prefect_test_harness

    with prefect_test_harness(server_startup_timeout=120):
        yield


def write_params(folder: Path, recordings: dict) -> Path:
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump({"recordings": recordings}, sort_keys=False))
    return path


def run_cli(workdir: Path, *args: str) -> int:
    from anavi.cli import main

    old = Path.cwd()
    os.chdir(workdir)
    try:
        return main(["--params", "params.yaml", *args])
    finally:
        os.chdir(old)


@pytest.fixture
def demo_project(tmp_path) -> Path:
    """A project folder holding a copy of the demo session and params pointing at it."""
    shutil.copytree(DEMO, tmp_path / "data" / "recordings_demo")
    write_params(tmp_path, {"manifest": "data/recordings_demo/manifest.csv",
                            "task_runner": {"kind": "threads", "workers": 2}})
    return tmp_path
