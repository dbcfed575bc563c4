"""Every params file the repository ships runs: ``dvc repro --dry`` resolves ``dvc.yaml`` against it and plans
every stage; and ``params.yaml`` and ``params-paper.yaml`` equal the code's defaults except where their tables in
``anavi/config/departures.py`` give a reason (one place holds each default).

The dry run happens in a scratch DVC project (``dvc init --no-scm``) holding ``dvc.yaml``, the params file under
test, links to the code and the committed inputs, and an empty placeholder for every stage output: DVC refuses
to plan a stage whose deps do not exist yet, even with ``--dry`` (treeverse/dvc#9021).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from anavi.config import OVERRIDE_TABLES, Params, check_table, departures
from anavi.stages.ablations import ABLATIONS_FILE, overlay
from tests.support.params import merge
from tests.support.params import pipeline_params as pipeline_tiny_params

ROOT = Path(__file__).resolve().parents[1]


def _load(path: str) -> dict[str, Any]:
    return yaml.safe_load((ROOT / path).read_text())


def _tiny() -> dict[str, Any]:
    return merge(_load("params.yaml"), _load("tests/data/params-tiny.yaml"))


#: name -> the params a user (or a test) runs dvc.yaml with
PARAMS_FILES = {
    "params.yaml": lambda: _load("params.yaml"),
    "params-paper.yaml": lambda: _load("params-paper.yaml"),
    "params.yaml + params/ablations.yaml": lambda: overlay(_load("params.yaml"), _load(ABLATIONS_FILE)),
    "tests/data/params-tiny.yaml": _tiny,  # the smoke variant of tests/support/params.py
    "tiny pipeline variant (tests/support/params.py)": pipeline_tiny_params,
}


def _env() -> dict[str, str]:
    return {**os.environ, "DVC_NO_ANALYTICS": "1", "DVC_SITE_CACHE_DIR": os.environ.get("TMPDIR", "/tmp")}


def _dvc(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dvc", *args], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=300, check=False)


def _scratch_project(tmp: Path, params: dict[str, Any]) -> list[tuple[str, list[str]]]:
    """A DVC project in ``tmp`` ready for ``dvc repro --dry``; returns (stage, outs) as DVC resolves them."""
    from dvc.repo import Repo

    assert _dvc(tmp, "init", "--no-scm", "-q").returncode == 0
    (tmp / "dvc.yaml").write_text((ROOT / "dvc.yaml").read_text())
    (tmp / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    with Repo(str(tmp)) as repo:
        stages = [(st.name, [o.def_path for o in st.outs], [d.def_path for d in st.deps])
                  for st in repo.index.stages]
    outs = {o for _, so, _ in stages for o in so}
    for out in sorted(outs):
        p = tmp / out
        if p.suffix:
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text("{}")
        else:
            p.mkdir(parents=True, exist_ok=True)
    for _, _, deps in stages:  # committed inputs and code: linked from the checkout
        for dep in deps:
            if dep in outs or any(Path(o) in Path(dep).parents for o in outs) or (tmp / dep).exists():
                continue
            src = ROOT / dep
            assert src.exists(), f"dvc.yaml dep {dep} is neither a stage output nor in the repository"
            (tmp / dep).parent.mkdir(parents=True, exist_ok=True)
            (tmp / dep).symlink_to(src, target_is_directory=src.is_dir())
    return [(name, so) for name, so, _ in stages]


@pytest.mark.parametrize("name", sorted(PARAMS_FILES))
def test_dvc_repro_dry_plans_every_stage(name, tmp_path):
    stages = _scratch_project(tmp_path, PARAMS_FILES[name]())
    names = [s for s, _ in stages]
    assert {"scenes", "rir", "labels", "train@dislinreg", "evaluate", "plan", "report"} <= set(names), names
    run = _dvc(tmp_path, "repro", "--dry")
    assert run.returncode == 0, f"{name}: dvc repro --dry failed:\n{run.stdout}\n{run.stderr}"
    planned = [s for s in names if f"Running stage '{s}'" not in run.stdout]
    assert not planned, f"{name}: dvc repro --dry did not plan {planned}:\n{run.stdout}"


@pytest.mark.parametrize("name", sorted(OVERRIDE_TABLES))
def test_params_file_departs_from_the_code_defaults_only_where_its_table_says(name):
    """Every leaf where the file differs from ``Params()`` lies under a key of its table (anavi/config/departures.py),
    and every key of the table has such a leaf: one place holds each default, and each override has a reason."""
    problems = check_table(Params.model_validate(_load(name)), OVERRIDE_TABLES[name], name)
    assert not problems, "\n".join(problems)


def test_override_tables_give_a_reason_per_key():
    for name, table in OVERRIDE_TABLES.items():
        for key, why in table.items():
            assert why.strip(), f"{name}: {key}: no reason given"
            assert key.split(".")[0] in Params.model_fields, f"{name}: {key}: no such params block"


def test_check_table_names_undocumented_and_stale_keys():
    params = Params().model_copy(update={"poses": Params().poses.model_copy(update={"n_centres": 50})})
    assert list(departures(params)) == ["poses.n_centres"]
    assert check_table(params, {"poses": "covers the whole block"}) == []
    undocumented = check_table(params, {}, "p.yaml")
    assert len(undocumented) == 1 and undocumented[0].startswith("p.yaml: poses.n_centres: 50 differs")
    stale = check_table(params, {"poses.n_centres": "ok", "scenes.seed": "stale"}, "p.yaml")
    assert stale == ["p.yaml: scenes.seed: in the table but equal to the code default (remove the entry)"]
