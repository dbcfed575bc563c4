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
def prefect_server() -> str:
    """One Prefect server for the whole session, on a free loopback port, with the session's database;
    every flow run of the session and every process it starts (stages, Dask workers, Prefect workers)
    reports to it.  Yields its API URL; stopped at the end of the session."""
    from flows.api import LocalApi

    api = LocalApi(timeout_s=300)
    try:
        yield api.wait()
    finally:
        api.close()

