"""Test-wide settings: quiet, local Prefect and DVC; no analytics."""

import atexit
import os
import shutil
import tempfile
from pathlib import Path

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
