"""The rir and labels stages end to end: shards, caching, resume after a kill, retries."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pyarrow.dataset as ds

from anavi import stages
from anavi.acoustics.labels import PARAMETER_KEYS, max_db
from anavi.config import load_params
from anavi.io import read_dataset
from anavi.schemas import POSES, RIR, labels_schema

from .conftest import run_cli


def test_rir_rows_and_ir_storage(pipeline):
    poses = read_dataset(pipeline / "data/poses/samples", POSES)
    rir = read_dataset(pipeline / "data/rir/samples", RIR)
    assert rir.num_rows == poses.num_rows
    assert sorted(rir.column("sample_id").to_pylist()) == sorted(poses.column("sample_id").to_pylist())
    summary = json.loads((pipeline / "data/rir/summary.json").read_text())
    assert summary["n_samples"] == poses.num_rows
    row = rir.slice(0, 1).to_pylist()[0]
    ir = stages.decode_ir(np.asarray(row["ir_pcm"]), row["ir_scale"])
    assert 0 < len(ir) <= row["ir_length"]
    assert np.isclose(np.abs(ir).max(), row["ir_scale"], rtol=1e-4)
    assert row["engine"] == "rlr" and len(row["engine_settings_hash"]) == 16


def test_int16_storage_keeps_the_label():
    rng = np.random.default_rng(0)
    t = np.arange(44100) / 44100
    ir = rng.standard_normal(t.size) * np.exp(-6.9 * t / 0.6) * 0.01
    pcm, scale = stages.encode_ir(ir, -90.0)
    assert abs(max_db(stages.decode_ir(pcm, scale)) - max_db(ir)) < 0.05  # trim at -90 dB: 0.02 dB here


def test_labels_rows_and_ranges(pipeline):
    rir = read_dataset(pipeline / "data/rir/samples", RIR)
    labels = read_dataset(pipeline / "data/labels/samples", labels_schema(PARAMETER_KEYS)).to_pandas()
    assert len(labels) == rir.num_rows
    assert labels.max_db.between(0, 128).all() and labels.y.between(0, 1).all()
    np.testing.assert_allclose(labels.y, labels.max_db / 128, atol=1e-12)
    assert (labels.audible_max_db <= labels.max_db + 1e-9).all()
    assert (pipeline / "data/labels/histogram.png").stat().st_size > 10_000
    assert json.loads((pipeline / "data/labels/summary.json").read_text())["n_rejected"] == 0


def test_labels_rerun_alone_is_identical(pipeline, tmp_path):
    cfg = load_params(pipeline / "params.yaml").labels
    parts = stages.plan_labels(pipeline / "data/rir")
    split, scene = parts[0]
    stages.label_partition(split, scene, cfg, pipeline / "data/rir", tmp_path)
    f = ds.field("scene_id") == scene
    schema = labels_schema(PARAMETER_KEYS)
    mine = read_dataset(tmp_path / "samples", schema).to_pandas()
    theirs = read_dataset(pipeline / "data/labels/samples", schema, filter=f).to_pandas()
    pd.testing.assert_frame_equal(mine, theirs)  # NaN-aware (decay times of short IRs are NaN)


def test_bad_irs_are_rejected_and_reported(pipeline, tmp_path):
    import pyarrow as pa

    from anavi.io import write_partition

    cfg = load_params(pipeline / "params.yaml").labels
    split, scene = stages.plan_labels(pipeline / "data/rir")[0]
    rir = read_dataset(pipeline / "data/rir/samples", RIR, filter=ds.field("scene_id") == scene)
    rows = rir.to_pylist()
    rows[0]["ir_pcm"] = []
    rows[1]["ir_pcm"] = [0] * 100
    rows[2]["ir_scale"] = float("nan")
    write_partition(pa.Table.from_pylist(rows, schema=RIR), tmp_path / "rir" / "samples", RIR)
    summary = stages.label_partition(split, scene, cfg, tmp_path / "rir", tmp_path / "labels")
    bad = {r["sample_id"] for r in summary["rejected"]}
    assert bad == {rows[0]["sample_id"], rows[1]["sample_id"], rows[2]["sample_id"]}
    assert summary["n_samples"] == len(rows) - 3
    written = read_dataset(tmp_path / "labels" / "samples", labels_schema(PARAMETER_KEYS))
    assert not bad & set(written.column("sample_id").to_pylist())


def test_second_run_is_served_from_the_cache(pipeline, tmp_path):
    assert run_cli(pipeline, "rir", "--out", str(tmp_path / "rir2")) == 0
    summary = json.loads((tmp_path / "rir2/summary.json").read_text())
    assert summary["n_chunks_cached"] == summary["n_chunks"] > 0
    assert read_dataset(tmp_path / "rir2/samples", RIR).equals(read_dataset(pipeline / "data/rir/samples", RIR))


def test_injected_transient_failures_are_retried(pipeline, tmp_path, monkeypatch):
    monkeypatch.setenv("ANAVI_INJECT_TRANSIENT", "2")
    monkeypatch.setenv("PREFECT_TASKS_REFRESH_CACHE", "true")
    assert run_cli(pipeline, "rir", "--out", str(tmp_path / "rir3")) == 0
    summary = json.loads((tmp_path / "rir3/summary.json").read_text())
    assert summary["n_chunks_cached"] == 0
    assert read_dataset(tmp_path / "rir3/samples", RIR).equals(read_dataset(pipeline / "data/rir/samples", RIR))


def _complete_json(path) -> bool:
    try:
        json.loads(path.read_bytes())
    except ValueError:
        return False
    return True


def test_killed_run_resumes_with_only_unfinished_chunks(pipeline, tmp_path):
    """SIGKILL a real `anavi rir` half way; the rerun computes only the chunks that had not finished."""
    import yaml

    params = yaml.safe_load((pipeline / "params.yaml").read_text())
    params["rir"]["trim_floor_db"] = -89.5  # a config of its own: a cold cache
    params["rir"]["task_runner"] = {"kind": "threads", "workers": 1}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    (tmp_path / "data").symlink_to(pipeline / "data")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_API")}
    env.update(PREFECT_HOME=str(tmp_path / "prefect"), PREFECT_SERVER_ANALYTICS_ENABLED="false")
    cmd = [sys.executable, "-m", "anavi.cli", "--params", str(tmp_path / "params.yaml"), "rir",
           "--out", str(tmp_path / "out")]
    storage = tmp_path / "prefect" / "storage"
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if storage.is_dir() and len([p for p in storage.iterdir() if p.name.startswith("rir-")]) >= 2:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # a result being written at the kill is a truncated file (Prefect does not write them atomically)
    done = len([p for p in storage.iterdir() if p.name.startswith("rir-") and _complete_json(p)])
    assert not (tmp_path / "out").exists()
    result = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((tmp_path / "out/summary.json").read_text())
    assert summary["n_chunks_cached"] >= done >= 2
    assert summary["n_chunks_computed"] == summary["n_chunks"] - summary["n_chunks_cached"] > 0
    assert read_dataset(tmp_path / "out/samples", RIR).num_rows == read_dataset(pipeline / "data/rir/samples", RIR).num_rows


def test_rir_on_a_dask_cluster_address_equals_the_local_run(pipeline, tmp_path, monkeypatch):
    """rir.task_runner.address: the chunks run on an existing Dask cluster (here a local one)."""
    import yaml
    from distributed import LocalCluster

    monkeypatch.setenv("PREFECT_TASKS_REFRESH_CACHE", "true")  # really compute on the cluster
    params = yaml.safe_load((pipeline / "params.yaml").read_text())
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        params["rir"]["task_runner"] = {"kind": "dask", "address": cluster.scheduler_address}
        (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
        (tmp_path / "data").symlink_to(pipeline / "data")
        assert run_cli(tmp_path, "rir", "--out", str(tmp_path / "out")) == 0
    summary = json.loads((tmp_path / "out/summary.json").read_text())
    assert summary["n_chunks_computed"] == summary["n_chunks"]
    assert read_dataset(tmp_path / "out/samples", RIR).equals(read_dataset(pipeline / "data/rir/samples", RIR))


def test_reciprocity_adds_the_swapped_sample(pipeline):
    cfg = load_params(pipeline / "params.yaml").rir.model_copy(update={"reciprocity": True})
    chunk = stages.plan_rir(cfg, pipeline / "data/poses", pipeline / "data/scenes")[0]
    rows = stages.simulate_chunk(chunk, cfg).to_pylist()
    assert len(rows) == 2 * chunk.n_samples
    by_id = {r["sample_id"]: r for r in rows}
    for r in rows:
        if r["swapped"]:
            orig = by_id[r["sample_id"].removesuffix("-swap")]
            assert r["pose_id"] == r["sample_id"]
            assert (r["source_x"], r["source_y"], r["source_z"]) == (orig["listener_x"], orig["listener_y"],
                                                                     orig["listener_z"])
            assert r["ir_pcm"] == orig["ir_pcm"]  # one simulation, both directions (reciprocity)
