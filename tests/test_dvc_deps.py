"""``dvc.yaml`` lists the code of every stage: each module of ``anavi/`` and ``flows/`` that a stage's command
runs (derived from the imports, ``tests/code_deps.py``) is a dep of the stage, itself or through its folder.

A stage added to ``dvc.yaml`` is covered as soon as its ``cmd`` is an ``anavi`` command; a new import in a
stage's code fails here until the module is listed.  (That DVC then reruns the stage on an edit of such a
module is checked end to end in ``tests/integration/test_smoke.py``.)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.code_deps import ROOT, stage_code


def dvc_stages() -> dict[str, tuple[str, list[str]]]:
    """name -> (cmd, deps) of every stage of the repository's ``dvc.yaml``, as DVC resolves them."""
    from dvc.repo import Repo

    with Repo(str(ROOT)) as repo:
        return {st.name: (st.cmd, [d.def_path for d in st.deps]) for st in repo.index.stages}


STAGES = dvc_stages()


def covered(path: Path, deps: list[str]) -> bool:
    rel = path.relative_to(ROOT)
    return any(rel == Path(d) or Path(d) in rel.parents for d in deps)


@pytest.mark.parametrize("name", sorted(STAGES))
def test_stage_lists_all_the_code_it_runs(name):
    cmd, deps = STAGES[name]
    missing = sorted(str(f.relative_to(ROOT)) for f in stage_code(cmd) if not covered(f, deps))
    assert not missing, f"dvc.yaml stage {name!r} ({cmd}) runs code it does not list as deps: {', '.join(missing)}"


def test_every_code_dep_exists():
    for name, (_, deps) in STAGES.items():
        for d in deps:
            if d.startswith(("anavi", "flows")):
                assert (ROOT / d).exists(), f"dvc.yaml stage {name!r}: dep {d} does not exist"


def test_the_closure_follows_lazy_imports_and_package_reexports():
    """What the derivation must see: imports inside functions, names re-exported by a package ``__init__``, and
    not every module a package's ``__init__`` imports."""
    labels = {str(f.relative_to(ROOT)) for f in stage_code("anavi labels")}
    assert {"flows/labels.py", "anavi/stages/labels.py", "anavi/acoustics/labels.py",  # lazy, inside functions
            "anavi/stages/__init__.py", "anavi/schemas.py",
            "anavi/config/__init__.py", "anavi/config/params.py"} <= labels  # load_params, through the re-export
    assert "anavi/stages/maps.py" not in labels and "anavi/vision/render.py" not in labels  # other stages' code
    assert not any(f.startswith("anavi/cli/") for f in labels)  # the cli package: argument parsing only
    rir = {str(f.relative_to(ROOT)) for f in stage_code("anavi --params params.yaml rir")}
    assert "anavi/semantics/materials/materials.json" in rir  # package data beside a module
