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


def _dvc_params() -> dict[str, list[str]]:
    """stage name (``train@pano`` for a foreach entry) -> the params keys dvc.yaml lists for it."""
    import yaml

    out = {}
    for name, st in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].items():
        out[name] = list((st.get("do") or st).get("params") or [])
    return out


def test_params_deps_are_the_result_keys_of_each_block():
    """A whole block would make its task runner a dep; a missing key would leave a stage stale when it
    changes.  Each block a stage lists is there as exactly its result keys (every key but the execution
    settings), and no execution setting is listed anywhere."""
    from anavi.config import Params, result_keys

    blocks = {name: f.annotation for name, f in Params.model_fields.items()}
    for stage, keys in _dvc_params().items():
        assert not [k for k in keys if k in blocks], f"dvc.yaml stage {stage!r} lists a whole block"
        assert not [k for k in keys if "task_runner" in k.split(".")], f"dvc.yaml stage {stage!r} lists a runner"
        for block in {k.split(".")[0] for k in keys}:
            listed = [k.split(".", 1)[1] for k in keys if k.split(".")[0] == block]
            if stage == "train":  # one stage per model: the model's own entry
                assert listed == ["models.${key}"], listed
            elif block == stage:  # its own block: all of it that changes results
                assert listed == result_keys(blocks[block]), (
                    f"dvc.yaml stage {stage!r}: params of block {block!r} are not its result keys "
                    f"(missing {sorted(set(result_keys(blocks[block])) - set(listed))}, "
                    f"extra {sorted(set(listed) - set(result_keys(blocks[block])))})")
            else:
                for key in listed:
                    assert key.split(".")[0] in result_keys(blocks[block]), f"dvc.yaml stage {stage!r}: {block}.{key}"


def test_report_depends_on_every_result_key():
    """The report prints the params of every block: each result key is a dep of its stage."""
    from anavi.config import Params, result_keys

    keys = set(_dvc_params()["report"])
    for block, f in Params.model_fields.items():
        assert {f"{block}.{k}" for k in result_keys(f.annotation)} <= keys, block


def _dvc_data() -> dict[str, tuple[str, list[str], list[str]]]:
    """stage name (``train`` for the foreach) -> (cmd, data deps, outs) as ``dvc.yaml`` writes them."""
    import yaml

    out = {}
    for name, st in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].items():
        st = st.get("do") or st
        outs = [o if isinstance(o, str) else next(iter(o)) for o in st.get("outs") or []]
        out[name] = (st["cmd"], [d for d in st.get("deps") or [] if d.startswith("data/")], outs)
    return out


def test_dvc_stages_are_the_registry_stages():
    """``anavi.stages.registry`` is the one table of the stages: each of its DVC stages is a ``dvc.yaml`` stage of
    the same name that runs ``anavi <name>``, reads (as data deps) the folders the registry says it reads and
    writes its folder; every stage folder ``dvc.yaml`` lists as a dep is an input of the registry entry."""
    from anavi.stages.registry import DATA, STAGES

    dvc = _dvc_data()
    assert sorted(dvc) == sorted(name for name, st in STAGES.items() if st.dvc)
    folders = {st.out: name for name, st in STAGES.items()}
    for name, (cmd, deps, outs) in dvc.items():
        st = STAGES[name]
        assert cmd.split()[:2] == ["anavi", name], f"dvc.yaml stage {name!r}: cmd {cmd!r}"
        assert outs and all(o == st.out or o.startswith(f"{st.out}/") for o in outs), (name, outs, st.out)
        listed = {i.path for i in st.inputs if i.dvc}
        assert listed <= set(deps), f"dvc.yaml stage {name!r} misses the data deps {sorted(listed - set(deps))}"
        unlisted = sorted(d for d in deps if d in folders and d not in listed)
        assert not unlisted, f"dvc.yaml stage {name!r} reads stage folders the registry does not list: {unlisted}"
        assert all(d.startswith(f"{DATA}/") for d in deps)


def test_registry_names_functions_that_exist():
    """The plan / unit / finish functions of every registry entry and its flow object exist."""
    import importlib

    from anavi.stages.registry import STAGES

    for name, st in STAGES.items():
        module, obj = st.flow.split(":")
        assert getattr(importlib.import_module(module), obj).name == name
        for dotted in (st.plan, st.unit, st.finish):
            if dotted is not None:
                mod, fn = dotted.rsplit(".", 1)
                assert callable(getattr(importlib.import_module(mod), fn)), f"registry {name!r}: {dotted}"
