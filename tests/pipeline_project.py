"""A throw-away copy of the project (dvc.yaml, code, inputs, prefect.yaml) with tiny params, for tests
that run the DVC pipeline for real (``dvc repro`` through the pipeline flow or a deployment)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from anavi.config import apply_overrides, parse_params

ROOT = Path(__file__).resolve().parents[1]
TINY_PARAMS = ROOT / "tests" / "data" / "params-pipeline-tiny.yaml"


def tiny_params() -> dict:
    """The repository's ``params.yaml`` with ``tests/data/params-pipeline-tiny.yaml`` merged into its blocks
    (every key DVC's ``dvc.yaml`` names stays present)."""
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    for block, overrides in yaml.safe_load(TINY_PARAMS.read_text()).items():
        data = apply_overrides(data, block, overrides, str(TINY_PARAMS))
    parse_params(data, str(TINY_PARAMS))  # fails here, naming the key, if the overlay went stale
    return data


def tool_env(**extra: str) -> dict[str, str]:
    """The environment for ``dvc``, ``anavi`` and ``prefect`` subprocesses: this interpreter's scripts first
    on PATH, this tree's ``anavi`` and ``flows`` first on PYTHONPATH, no analytics."""
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])])
    env.update(DVC_NO_ANALYTICS="1", DO_NOT_TRACK="1", PREFECT_SERVER_ANALYTICS_ENABLED="false")
    env.update(extra)
    return env


def make_project(dest: Path) -> Path:
    """Copy what ``dvc repro`` needs into ``dest`` (a DVC project without git) with the tiny params."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("dvc.yaml", "prefect.yaml"):
        shutil.copy(ROOT / name, dest / name)
    for name in ("anavi", "flows"):
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    for name in ("imports", "recordings_demo"):
        shutil.copytree(ROOT / "data" / name, dest / "data" / name, ignore=ignore)
    (dest / "params.yaml").write_text(yaml.safe_dump(tiny_params(), sort_keys=False))
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=dest, env=tool_env(), check=True,
                   capture_output=True, timeout=120)
    return dest
