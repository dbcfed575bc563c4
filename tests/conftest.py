"""Test-wide settings: quiet, local Prefect and DVC; no analytics."""

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
os.environ.setdefault("DO_NOT_TRACK", "1")
os.environ.setdefault("DVC_NO_ANALYTICS", "1")
# a Prefect home (database, result cache) of this test session only: no state shared with the
# repository's .prefect or with another test run on the same machine
os.environ["PREFECT_HOME"] = tempfile.mkdtemp(prefix="anavi-test-prefect-")
atexit.register(shutil.rmtree, os.environ["PREFECT_HOME"], ignore_errors=True)
os.environ.setdefault("PREFECT_LOGGING_LEVEL", "CRITICAL")
os.environ.setdefault("PREFECT_LOGGING_TO_API_ENABLED", "false")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "120")  # a loaded 2-core CI machine


@pytest.fixture(scope="session")
def prefect_server():
    """One temporary Prefect server for the whole session (instead of one per flow run)."""
    from prefect.testing.utilities import prefect_test_harness

    with prefect_test_harness(server_startup_timeout=120):
        yield


def run_cli(workdir: Path, *args: str) -> int:
    """``anavi --params params.yaml ARGS`` run in ``workdir``; the exit status."""
    from anavi.cli import main

    old = Path.cwd()
    os.chdir(workdir)
    try:
        return main(["--params", "params.yaml", *args])
    finally:
        os.chdir(old)
