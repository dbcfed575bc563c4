"""Run the real stages end to end, once per session, on tiny params (shared by the tests here): the ``stages``
variant (tests/support/params.py) in one project folder, and the ``smoke`` variant in copies of the repository."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from tests.support.params import TINY, TINY_MODELS, tiny_params
from tests.support.projects import ROOT, clone_repo, make_repo, run_cli, tool_env, write_params


@pytest.fixture(scope="session")
def workdir(tmp_path_factory) -> Path:
    """A project folder with the repository's data/imports and tiny params."""
    d = tmp_path_factory.mktemp("project")
    shutil.copytree(ROOT / "data" / "imports", d / "data" / "imports")
    write_params(d, TINY)
    return d


@pytest.fixture(scope="session")
def pipeline(workdir, prefect_server) -> Path:
    """scenes -> poses -> rir -> labels -> views on the tiny params; returns the project folder."""
    for stage in ("scenes", "poses", "rir", "labels", "views"):
        assert run_cli(workdir, stage) == 0, stage
    return workdir


@pytest.fixture(scope="session")
def trained(pipeline) -> Path:
    """The encoder pretrained (``anavi pretrain``) and every model of the tiny params trained by ``anavi train
    KEY`` into data/train/KEY; the project folder."""
    assert run_cli(pipeline, "pretrain", "--no-progress") == 0
    for key in TINY_MODELS:
        assert run_cli(pipeline, "train", key, "--no-progress") == 0, key
    return pipeline


@pytest.fixture(scope="session")
def e2e_project(request) -> Path:
    """A project through every stage (scenes -> report) on the tiny params; the project folder.

    ``ANAVI_E2E_PROJECT`` names an already built one instead (e.g. the output folder of a tiny-params
    ``dvc repro`` smoke test), so that tests reading a whole run need not build their own.
    """
    given = os.environ.get("ANAVI_E2E_PROJECT")
    if given:
        return Path(given)
    d = request.getfixturevalue("trained")
    shutil.copytree(ROOT / "data" / "recordings_demo", d / "data" / "recordings_demo", dirs_exist_ok=True)
    for stage in ("recordings", "maps", "evaluate", "plan", "report"):
        assert run_cli(d, stage) == 0, stage
    return d


#: Wall-clock limit of the two side-by-side runs, s (they take 2-4 minutes on 2 quiet cores).
REPRO_TIMEOUT_S = 1200


@pytest.fixture(scope="session")
def smoke(tmp_path_factory, prefect_server) -> dict:
    """``dvc repro`` in two copies of the repository on the tiny params; their folders and the wall time.

    ``ANAVI_SMOKE_REUSE=DIR`` reuses the copies ``DIR/a`` and ``DIR/b`` of an earlier run (the ``smoke0``
    folder of its pytest temporary directory), to work on the tests without running the pipeline again.
    """
    from prefect.settings import PREFECT_API_URL

    if os.environ.get("ANAVI_SMOKE_REUSE"):
        reuse = Path(os.environ["ANAVI_SMOKE_REUSE"])
        return {"a": reuse / "a", "b": reuse / "b", "seconds": float("nan")}
    root = tmp_path_factory.mktemp("smoke")
    a = make_repo(root / "a", tiny_params())
    b = clone_repo(a, root / "b")
    t0 = time.perf_counter()
    procs = {}
    for repo in (a, b):
        log = (root / f"repro-{repo.name}.log").open("w")  # beside the copy: nothing untracked inside it
        procs[repo] = (subprocess.Popen(["dvc", "repro"], cwd=repo, env=tool_env(repo, PREFECT_API_URL.value()),
                                        stdout=log, stderr=subprocess.STDOUT), log)
    for repo, (proc, log) in procs.items():
        try:
            proc.wait(timeout=max(1.0, REPRO_TIMEOUT_S - (time.perf_counter() - t0)))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
    seconds = time.perf_counter() - t0
    for repo, (proc, _) in procs.items():
        assert proc.returncode == 0, (f"dvc repro in {repo} exited with {proc.returncode} after {seconds:.0f} s:\n"
                                      + (root / f"repro-{repo.name}.log").read_text()[-4000:])
    print(f"smoke: two side-by-side `dvc repro` of the tiny params took {seconds:.0f} s")
    return {"a": a, "b": b, "seconds": seconds}
