"""Copies of this repository in temporary folders, and ``dvc`` / ``anavi`` run in them as a user would.

:func:`make_repo` copies the files git knows (tracked, and untracked ones that are not ignored: what a
commit of the working tree would hold) into a new git repository with one commit.  The commit's author,
committer and dates are fixed, so two copies of the same tree have the same commit id (the report names
it), like two clones of one commit.  :func:`tool_env` is the environment a command runs with there: this
interpreter's ``bin`` first on ``PATH`` (``dvc``, ``anavi``), the copy's own code on ``PYTHONPATH``, its own
Prefect home (no result cache shared with another copy), analytics off.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[2]
TINY_PARAMS = ROOT / "tests" / "data" / "params-tiny.yaml"
GIT_ID = {"GIT_AUTHOR_NAME": "anavi-test", "GIT_AUTHOR_EMAIL": "test@anavi.invalid",
          "GIT_COMMITTER_NAME": "anavi-test", "GIT_COMMITTER_EMAIL": "test@anavi.invalid",
          "GIT_AUTHOR_DATE": "2000-01-01T00:00:00Z", "GIT_COMMITTER_DATE": "2000-01-01T00:00:00Z"}
#: The keys whose mapping the tiny params replace instead of merging into (the models to train).
REPLACED = {("train", "models")}


def merge(base: Any, over: Any, path: tuple[str, ...] = ()) -> Any:
    """``over`` merged into ``base``: mappings key by key (except :data:`REPLACED`), anything else replaced."""
    if isinstance(base, dict) and isinstance(over, dict) and path not in REPLACED:
        out = dict(base)
        for k, v in over.items():
            out[k] = merge(base.get(k), v, (*path, k)) if k in base else v
        return out
    return over


def tiny_params(**overrides: Any) -> dict:
    """The repository's ``params.yaml`` with ``tests/data/params-tiny.yaml`` (and ``overrides``) merged in."""
    base = yaml.safe_load((ROOT / "params.yaml").read_text())
    return merge(merge(base, yaml.safe_load(TINY_PARAMS.read_text())), overrides)


def git(repo: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = {**os.environ, **GIT_ID}
    return subprocess.run(["git", "-c", "commit.gpgsign=false", "-c", "init.defaultBranch=main", *args], cwd=repo,
                          env=env, capture_output=True, text=True, check=check)


def source_files() -> list[str]:
    """Paths (relative to the repository) of the files a commit of the working tree would hold."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, check=True).stdout.decode()
    return sorted(p for p in out.split("\0") if p and (ROOT / p).is_file())


def make_repo(dest: Path, params: dict | None = None) -> Path:
    """A git repository at ``dest`` holding this working tree (one commit); ``params`` replaces ``params.yaml``."""
    dest.mkdir(parents=True, exist_ok=False)
    for rel in source_files():
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, target)
    if params is not None:
        (dest / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    git(dest, "init", "-q")
    git(dest, "add", "-A")
    git(dest, "commit", "-q", "-m", "snapshot of the working tree")
    return dest


def clone_repo(src: Path, dest: Path) -> Path:
    """``git clone src dest`` (a second checkout of the same commit)."""
    git(src.parent, "clone", "-q", str(src), str(dest))
    return dest


def tool_env(repo: Path, prefect_api_url: str | None = None, **extra: str) -> dict[str, str]:
    """Environment of ``dvc`` / ``anavi`` in ``repo`` (see the module docstring)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "PYTEST_"))}
    env.update({
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}",
        "PYTHONPATH": str(repo), "PREFECT_HOME": str(repo / ".prefect"), "PREFECT_LOGGING_LEVEL": "CRITICAL",
        "PREFECT_SERVER_ANALYTICS_ENABLED": "false", "DO_NOT_TRACK": "1", "DVC_NO_ANALYTICS": "1",
        "MPLBACKEND": "Agg",
    })
    if prefect_api_url:
        env["PREFECT_API_URL"] = prefect_api_url
    env.update(extra)
    return env


def run(repo: Path, *cmd: str, env: dict[str, str] | None = None, timeout: float = 900,
        check: bool = True) -> subprocess.CompletedProcess:
    """Run ``cmd`` in ``repo`` with :func:`tool_env` (or ``env``); the completed process (text output)."""
    proc = subprocess.run(list(cmd), cwd=repo, env=env or tool_env(repo), capture_output=True, text=True,
                          timeout=timeout, check=False)
    if check and proc.returncode != 0:
        tail = (proc.stdout + proc.stderr)[-4000:]
        raise AssertionError(f"{' '.join(cmd)} in {repo} exited with {proc.returncode}:\n{tail}")
    return proc
