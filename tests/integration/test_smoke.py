"""Every stage of ``dvc.yaml`` end to end, as a user runs it: ``dvc repro`` on tiny params in two copies of this
repository (``tests/support/projects.py``), side by side (the ``smoke`` fixture of ``conftest.py``).

The two copies are independent runs (each its own Prefect result cache; one Prefect server serves both, as a
user's own server would), so equal bytes mean the pipeline is reproducible: same code + same params = same
``dvc.lock``.  The tests then read every stage's outputs, compare the report with ``metrics.json``, and check
that editing ``anavi/schemas.py`` makes ``dvc status`` name every stage whose code reads it.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

import yaml

from anavi.config import parse_params
from anavi.evaluation.metrics import COMPACT_KEYS, fmt
from anavi.io import read_dataset, read_table, samples_dir
from anavi.io.runs import read_run_record
from anavi.stages import robot_positions
from tests.code_deps import ROOT, stage_code
from tests.support.params import tiny_params
from tests.support.projects import run, tool_env


def _stages(repo: Path) -> dict[str, str]:
    """name -> cmd of every stage of ``repo``'s ``dvc.yaml`` as DVC resolves it with its params (``train@pano``, ...)."""
    from dvc.repo import Repo

    with Repo(str(repo)) as r:
        return {st.name: st.cmd for st in r.index.stages}


def _tree(repo: Path, folder: str = "data") -> dict[str, str]:
    """sha256 of every file under ``repo/folder`` that git does not track (the pipeline's outputs)."""
    tracked = set(subprocess.run(["git", "ls-files", folder], cwd=repo, capture_output=True, text=True,
                                 check=True).stdout.split())
    return {str(p.relative_to(repo)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((repo / folder).rglob("*")) if p.is_file() and str(p.relative_to(repo)) not in tracked}


def test_every_stage_ran_and_dvc_status_is_clean(smoke):
    a = smoke["a"]
    models = tiny_params()["train"]["models"]
    want = {"scenes", "poses", "rir", "labels", "views", "recordings", "maps", "pretrain", "evaluate", "plan", "report",
            *(f"train@{m}" for m in models)}
    assert set(_stages(a)) == want
    lock = yaml.safe_load((a / "dvc.lock").read_text())["stages"]
    assert all(lock[name]["outs"] for name in want)  # each ran and recorded its outputs
    assert "Data and pipelines are up to date." in run(a, "dvc", "status").stdout


def test_two_copies_write_the_same_bytes(smoke):
    a, b = smoke["a"], smoke["b"]
    ta, tb = _tree(a), _tree(b)
    differ = sorted(k for k in ta.keys() | tb.keys() if ta.get(k) != tb.get(k) and not k.endswith(".run.json"))
    assert not differ, f"outputs that differ between two runs of the same code and params: {differ[:20]}"
    assert (a / "dvc.lock").read_bytes() == (b / "dvc.lock").read_bytes()


def test_git_status_lists_only_the_lock_and_the_metrics(smoke):
    """Nothing a run writes is left untracked or unignored (run records, caches, DVC's own .gitignore entries):
    ``git status`` names only what the tiny params change, the committed ``dvc.lock``, ``metrics.json`` and the
    per-model ``metrics/<model>.json`` (the tiny params' models: new, changed, or a committed model's gone)."""
    out = run(smoke["a"], "git", "status", "--porcelain", "--untracked-files=all").stdout.splitlines()
    changed = {line[3:] for line in out}
    per_model = {p for p in changed if p.startswith("data/evaluate/metrics/") and p.endswith(".json")}
    assert changed - per_model <= {"dvc.lock", "data/evaluate/metrics.json"}, out


def test_run_records_beside_the_outputs(smoke):
    a = smoke["a"]
    for stage in ("scenes", "rir", "views", "maps", "evaluate", "plan", "report"):
        rec = read_run_record(a / "data" / stage)
        assert rec["stage"] == stage and rec["seconds"] >= 0 and rec["host"] and rec["cpu"]
    rir = read_run_record(a / "data" / "rir")["facts"]
    assert rir["n_chunks_cached"] + rir["n_chunks_computed"] == json.loads(
        (a / "data/rir/summary.json").read_text())["n_chunks"]
    # where the rir time went: engine seconds inside the units, the units inside the fan-out
    if rir["n_chunks_computed"]:
        assert 0 < rir["engine_s"] <= rir["unit_s"] and rir["workers"] >= 1
        assert rir["unit_s"] / rir["workers"] <= rir["fan_out_s"] * 1.05 <= rir["seconds"] * 1.05
        ratio = rir["fan_out_s"] / (rir["engine_s"] / rir["workers"])  # of the rounded facts
        assert abs(rir["fan_out_vs_engine"] - ratio) <= 0.01 * ratio
    assert "resumed" in read_run_record(a / "data" / "train" / "pano")["facts"]


def test_stage_outputs_are_readable(smoke):
    from anavi.acoustics.labels import PARAMETER_KEYS
    from anavi.maps import load_cells, load_maps
    from anavi.models.predict import load_checkpoint
    from anavi.schemas import (
        NAVIGABILITY,
        POSES,
        PREDICTIONS,
        RECORDINGS,
        RIR,
        SCENES,
        VIEWS,
        labels_schema,
    )

    d = smoke["a"] / "data"
    scenes = read_table(d / "scenes/scenes.parquet", SCENES)
    assert scenes.num_rows == 3 and set(scenes.column("split").to_pylist()) == {"train", "val", "test"}
    assert read_table(d / "poses/navigability.parquet", NAVIGABILITY).num_rows == 3
    poses = read_dataset(samples_dir(d / "poses"), POSES)
    rir = read_dataset(samples_dir(d / "rir"), RIR)  # one row per sample and engine call of its split's fidelity
    cfg = parse_params(tiny_params()).rir
    assert len(set(rir.column("sample_id").to_pylist())) == poses.num_rows == 32
    assert rir.num_rows == sum(cfg.fidelity(s).calls for s in poses.column("split").to_pylist())
    swaps = 2 if parse_params(tiny_params()).labels.reciprocity else 1  # every pair also as its swapped sample
    assert read_dataset(samples_dir(d / "labels"), labels_schema(PARAMETER_KEYS)).num_rows == swaps * poses.num_rows
    cfg_all = parse_params(tiny_params())  # a panorama per robot position, and per listener place with reciprocity
    positions = robot_positions(poses, cfg_all.poses.camera_height_m, cfg_all.labels.reciprocity)
    assert read_dataset(samples_dir(d / "views"), VIEWS).num_rows == len(positions)
    for model in tiny_params()["train"]["models"]:
        load_checkpoint(d / "train" / model / "best.pt", expect_name=model)
    maps = load_maps(d / "maps")
    assert {m.kind for m in maps} == {"fixed_listener", "fixed_robot"}
    assert all(m.judge_db is not None for m in maps if m.kind == "fixed_listener")
    assert len(load_cells(d / "maps", maps[0].scene_id)) == len(maps[0])
    assert read_table(d / "recordings/recordings.parquet", RECORDINGS).num_rows == 15
    pred = read_table(d / "evaluate/predictions.parquet", PREDICTIONS)
    assert set(pred.column("model").to_pylist()) == set(tiny_params()["train"]["models"])
    evaluation = json.loads((d / "evaluate/evaluation.json").read_text())
    assert list(evaluation["models"]) == list(tiny_params()["train"]["models"])  # params order
    plan = json.loads((d / "plan/summary.json").read_text())
    assert plan["n_triples"] == 4 and plan["judge_independent"]
    assert plan["pictures"] and all((d / "plan" / p).is_file() for p in plan["pictures"])
    assert (d / "report/report.md").read_text().startswith("# anavi")
    assert (d / "report/report.html").stat().st_size > 100_000
    assert not list(d.rglob(".*.tmp")) and not list(d.glob(".*.old"))  # no staging folder left


def test_report_numbers_equal_metrics_json(smoke):
    """The models table of the report shows exactly the compact metrics.json, rounded by the one formatter."""
    d = smoke["a"] / "data"
    metrics = json.loads((d / "evaluate/metrics.json").read_text())
    assert set(metrics) == {"n_pairs", "n_scenes", "reference", "models", "noise_ceiling", "listener"}
    assert all(set(m) == {*COMPACT_KEYS, "ratio_vs_reference"} for m in metrics["models"].values())
    ref = metrics["reference"]
    assert ref in tiny_params()["evaluate"]["reference_candidates"]
    assert metrics["models"][ref]["ratio_vs_reference"] == 1
    md = (d / "report/report.md").read_text()
    heads = {"MAE (dB)": "mae_db", "RMSE (dB)": "rmse_db", "acc ≤1 dB": "acc_1db", "acc ≤3 dB": "acc_3db",
             "acc ≤5 dB": "acc_5db"}
    lines = [ln for ln in md.splitlines() if ln.startswith("| ")]
    head = next(ln for ln in lines if "MAE (dB)" in ln and "acc ≤1 dB" in ln)
    cols = [c.strip() for c in head.strip("|").split(" | ")]
    rows = {}
    for ln in lines[lines.index(head) + 2:]:
        cells = dict(zip(cols, (c.strip() for c in ln.strip("|").split(" | "))))
        if cells.get("model") not in metrics["models"] or cells["model"] in rows:
            break
        rows[cells["model"]] = cells
    assert list(rows) == list(metrics["models"])
    for model, cells in rows.items():
        for head_, key in heads.items():
            assert cells[head_] == fmt(metrics["models"][model][key], key), (model, head_)
    # "What the listener hears": each action's table shows metrics.json's listener LAeq MAE per model
    assert set(metrics["listener"]) >= {"stretch/move_forward/fast", "vacuum/clean/normal"}
    for action, per_model in metrics["listener"].items():
        block = md.split(f"### `{action}`", 1)[1].split("###", 1)[0]
        table_rows = {r.split(" | ")[0].strip("| "): r.split(" | ")[1].strip() for r in block.splitlines()
                      if r.startswith("| ") and not r.startswith("| model") and not r.startswith("| ---")}
        for model, mae in per_model.items():
            if model == "shortcut_mae_db":
                assert table_rows["octave shortcut (the simulated gains)"] == fmt(mae, "mae_db"), action
            elif model in table_rows:
                assert table_rows[model] == fmt(mae, "mae_db"), (action, model)
        assert per_model["shortcut_mae_db"] <= 0.5, (action, "the octave shortcut's target")


def test_dvc_metrics_show_the_compact_summary(smoke):
    """``dvc metrics show`` reads per model: one row per model (``data/evaluate/metrics/<model>.json``), the same
    few columns each, the numbers of metrics.json (no longer a dvc metric), within 200 columns."""
    from anavi.evaluation.dvc_metrics import MODEL_METRIC_KEYS

    a = smoke["a"]
    shown = json.loads(run(a, "dvc", "metrics", "show", "--json").stdout)
    files = next(iter(shown.values()))["data"]
    compact = json.loads((a / "data/evaluate/metrics.json").read_text())["models"]
    assert sorted(files) == sorted(f"data/evaluate/metrics/{m}.json" for m in compact)
    for path, f in files.items():
        model = path.rsplit("/", 1)[1].removesuffix(".json")
        assert set(f["data"]) <= set(MODEL_METRIC_KEYS) and {*COMPACT_KEYS} <= set(f["data"])  # None: not shown
        shown_compact = {k: v for k, v in f["data"].items() if k in compact[model]}
        assert shown_compact == {k: v for k, v in compact[model].items() if v is not None}
    table = run(a, "dvc", "metrics", "show", env=tool_env(a, COLUMNS="200")).stdout.splitlines()
    assert len(table) == 1 + len(compact) and max(map(len, table)) <= 200, table


def test_report_says_what_the_recordings_and_the_planning_judge_are(smoke):
    md = (smoke["a"] / "data/report/report.md").read_text()
    assert "## Synthetic recordings (not measurements)" in md and "## Real recordings" not in md
    assert "15 of them are synthetic" in md
    assert "judged by the simulator on an independent realisation of its maps" in md
    assert "In sample vs out of sample" in md
    assert "**Exposure** is the listener's sound exposure level over the whole path" in md  # defined where used
    assert "At lambda" not in md and "loud agreement" not in md.lower()


def test_maps_rerun_comes_from_the_cache_with_the_same_bytes(smoke):
    """``anavi maps`` again in a copy: every unit is served from Prefect's result cache, same bytes as DVC's run."""
    from prefect.settings import PREFECT_API_URL

    a = smoke["a"]
    run(a, "anavi", "maps", "--out", "data/maps_again", env=tool_env(a, PREFECT_API_URL.value()))
    facts = read_run_record(a / "data/maps_again")["facts"]
    assert facts["n_units_cached"] == json.loads((a / "data/maps/summary.json").read_text())["n_units"] > 0
    again = {k.replace("data/maps_again/", ""): v for k, v in _tree(a, "data/maps_again").items()}
    assert again == {k.replace("data/maps/", ""): v for k, v in _tree(a, "data/maps").items()}


def test_editing_a_schema_reruns_every_stage_that_reads_it(smoke):
    """``anavi/schemas.py`` changed in a copy: ``dvc status`` names exactly the stages whose code imports it."""
    b = smoke["b"]
    readers = {name for name, cmd in _stages(b).items() if ROOT / "anavi/schemas.py" in stage_code(cmd)}
    assert {"scenes", "rir", "train@pano", "evaluate", "report"} <= readers
    schemas = b / "anavi" / "schemas.py"
    original = schemas.read_bytes()
    try:
        schemas.write_bytes(original + b"\n# an edit\n")
        status = json.loads(run(b, "dvc", "status", "--json").stdout)
        edited = Path("anavi/schemas.py")

        def names_it(dep: str) -> bool:  # the file, or a folder holding it (the report depends on anavi/)
            return Path(dep) == edited or Path(dep) in edited.parents

        changed = {name for name, items in status.items()
                   if any(isinstance(i, dict) and any(map(names_it, i.get("changed deps", {}))) for i in items)}
        assert changed == readers
    finally:
        schemas.write_bytes(original)
    assert "Data and pipelines are up to date." in run(b, "dvc", "status").stdout


def test_execution_settings_rerun_nothing_and_result_keys_do(smoke):
    """Every task runner switched (rir to an external cluster, other workers, retries, runner kinds): ``dvc
    status`` stays clean, as the params deps are the result keys only; a result key of rir is still a dep."""
    b = smoke["b"]
    params = b / "params.yaml"
    original = params.read_text()
    data = yaml.safe_load(original)
    data["rir"]["task_runner"] = {"kind": "dask", "address": "tcp://192.0.2.1:8786", "workers": 7, "retries": 5}
    for block in ("scenes", "poses", "views", "maps", "recordings", "evaluate", "plan"):
        data[block]["task_runner"] = {"kind": "sequential", "workers": 1, "retries": 0}
    try:
        params.write_text(yaml.safe_dump(data, sort_keys=False))
        assert "Data and pipelines are up to date." in run(b, "dvc", "status").stdout
        data["rir"]["trim_floor_db"] = float(data["rir"]["trim_floor_db"]) - 1.0
        params.write_text(yaml.safe_dump(data, sort_keys=False))
        status = json.loads(run(b, "dvc", "status", "--json").stdout)
        assert "rir" in status and "scenes" not in status
    finally:
        params.write_text(original)
    assert "Data and pipelines are up to date." in run(b, "dvc", "status").stdout


def _files(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_evaluate_and_plan_again_write_the_same_bytes(smoke, tmp_path):
    """``evaluate`` and ``plan`` run again in a copy, from a cold feature cache (every image encoded afresh,
    not read from what training cached) and with another hash seed: the same bytes as DVC's runs, image
    models' maps included (the tiny params map ``pano``)."""
    from prefect.settings import PREFECT_API_URL

    a = smoke["a"]
    assert "pano" in tiny_params()["evaluate"]["map_models"]
    env = tool_env(a, PREFECT_API_URL.value())
    env.update(ANAVI_CACHE=str(tmp_path / "cold-cache"), PYTHONHASHSEED="12345")
    for stage in ("evaluate", "plan"):
        run(a, "anavi", stage, "--out", str(tmp_path / stage), env=env)
        again, first = _files(tmp_path / stage), _files(a / "data" / stage)
        assert again.keys() == first.keys(), stage
        assert not [k for k in first if first[k] != again[k]], stage
