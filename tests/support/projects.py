"""``anavi`` run in-process in a project folder, and copies of this repository where ``dvc`` / ``anavi`` /
``prefect`` run as a user would run them.

:func:`make_repo` copies the files git knows (tracked, and untracked ones that are not ignored: what a
commit of the working tree would hold) into a new git repository with one commit.  The commit's author,
committer and dates are fixed, so two copies of the same tree have the same commit id (the report names
it), like two clones of one commit.  :func:`make_dvc_project` copies what ``dvc repro`` needs into a DVC
project without git.  :func:`tool_env` is the environment a command runs with.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from tests.support.params import tiny_params

ROOT = Path(__file__).resolve().parents[2]
#: The demo recording session the recordings stage reads.
DEMO = ROOT / "data" / "recordings_demo"
GIT_ID = {"GIT_AUTHOR_NAME": "anavi-test", "GIT_AUTHOR_EMAIL": "test@anavi.invalid",
          "GIT_COMMITTER_NAME": "anavi-test", "GIT_COMMITTER_EMAIL": "test@anavi.invalid",
          "GIT_AUTHOR_DATE": "2000-01-01T00:00:00Z", "GIT_COMMITTER_DATE": "2000-01-01T00:00:00Z"}


def run_cli(workdir: Path, *args: str) -> int:
    """``anavi --params params.yaml ARGS`` run in ``workdir``; the exit status."""
    from anavi.cli import main

    old = Path.cwd()
    os.chdir(workdir)
    try:
        return main(["--params", "params.yaml", *args])
    finally:
        os.chdir(old)


def write_params(folder: Path, data: dict) -> Path:
    """``data`` written as ``folder/params.yaml`` (key order kept); the path."""
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def tool_env(repo: Path | None = None, prefect_api_url: str | None = None, **extra: str) -> dict[str, str]:
    """The environment of ``dvc``, ``anavi`` and ``prefect`` subprocesses: this interpreter's scripts first on
    ``PATH``, analytics off, ``extra`` last.

    With ``repo`` (a copy made by :func:`make_repo`): the copy's own code alone on ``PYTHONPATH``, its own Prefect
    home (no result cache shared with another copy), none of this session's ``PREFECT_*`` / ``PYTEST_*``
    variables, quiet logging, and ``PREFECT_API_URL`` = ``prefect_api_url`` when given.  Without: this session's
    environment with this tree's ``anavi`` and ``flows`` first on ``PYTHONPATH``.
    """
    if repo is None:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])])
    else:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "PYTEST_"))}
        env.update({"PYTHONPATH": str(repo), "PREFECT_HOME": str(repo / ".prefect"),
                    "PREFECT_LOGGING_LEVEL": "CRITICAL", "MPLBACKEND": "Agg"})
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env.update({"PREFECT_SERVER_ANALYTICS_ENABLED": "false", "DO_NOT_TRACK": "1", "DVC_NO_ANALYTICS": "1"})
    if prefect_api_url:
        env["PREFECT_API_URL"] = prefect_api_url
    env.update(extra)
    return env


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


def run(repo: Path, *cmd: str, env: dict[str, str] | None = None, timeout: float = 900,
        check: bool = True) -> subprocess.CompletedProcess:
    """Run ``cmd`` in ``repo`` with :func:`tool_env` (or ``env``); the completed process (text output)."""
    proc = subprocess.run(list(cmd), cwd=repo, env=env or tool_env(repo), capture_output=True, text=True,
                          timeout=timeout, check=False)
    if check and proc.returncode != 0:
        tail = (proc.stdout + proc.stderr)[-4000:]
        raise AssertionError(f"{' '.join(cmd)} in {repo} exited with {proc.returncode}:\n{tail}")
    return proc


def make_dvc_project(dest: Path) -> Path:
    """Copy what ``dvc repro`` needs (dvc.yaml, code, inputs, prefect.yaml) into ``dest`` (a DVC project without
    git) with the ``pipeline`` tiny params, for the tests that run the DVC pipeline through Prefect."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("dvc.yaml", "prefect.yaml"):
        shutil.copy(ROOT / name, dest / name)
    for name in ("anavi", "flows"):
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    for name in ("imports", "recordings_demo"):
        shutil.copytree(ROOT / "data" / name, dest / "data" / name, ignore=ignore)
    (dest / "params.yaml").write_text(yaml.safe_dump(tiny_params("pipeline"), sort_keys=False))
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=dest, env=tool_env(), check=True,
                   capture_output=True, timeout=120)
    return dest
