"""The rir and labels stages end to end: shards, caching, resume after a kill, retries."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pytest

from anavi import stages
from anavi.acoustics.labels import PARAMETER_KEYS, max_db
from anavi.config import load_params
from anavi.io import read_dataset
from anavi.io.runs import read_run_record
from anavi.schemas import POSES, RIR, VIEWS, labels_schema
from tests.support.projects import ROOT, run_cli


def test_rir_rows_and_ir_storage(pipeline):
    poses = read_dataset(pipeline / "data/poses/samples", POSES)
    rir = read_dataset(pipeline / "data/rir/samples", RIR).to_pandas()
    cfg = load_params(pipeline / "params.yaml").rir
    assert sorted(rir.sample_id.unique()) == sorted(poses.column("sample_id").to_pylist())
    for split, rows in rir.groupby("split"):  # each split at its fidelity: rays and calls per pair
        fid = cfg.fidelity(split)
        assert set(rows.fidelity) == {cfg.split_fidelity[split]} and set(rows.rays) == {fid.rays}
        assert (rows.groupby("sample_id").call.nunique() == fid.calls).all(), split
    assert set(rir.purpose) == {"label"}
    summary = json.loads((pipeline / "data/rir/summary.json").read_text())
    assert summary["n_samples"] == poses.num_rows
    assert summary["splits"]["test"]["fidelity"] == "reference" and summary["splits"]["train"]["fidelity"] == "cheap"
    row = read_dataset(pipeline / "data/rir/samples", RIR).slice(0, 1).to_pylist()[0]
    ir = stages.decode_ir(np.asarray(row["ir_pcm"]), row["ir_scale"])
    assert 0 < len(ir) <= row["ir_length"]
    assert np.isclose(np.abs(ir).max(), row["ir_scale"], rtol=1e-4)
    assert row["engine"] == "rlr" and len(row["engine_settings_hash"]) == 16


def test_checks_are_simulated_beside_the_labels(pipeline):
    """Noise rows: further calls of test pairs (and of the calibration pairs at the cheap fidelity) on the
    same context; calibration rows: train pairs again at the test fidelity.  The label rows of those
    pairs are the first calls of the same contexts, bit for bit."""
    cfg = load_params(pipeline / "params.yaml").rir
    checks = read_dataset(pipeline / "data/rir/checks", RIR).to_pandas()
    labels = read_dataset(pipeline / "data/rir/samples", RIR).to_pandas()
    noise = checks[checks.purpose == "noise"]
    calib = checks[checks.purpose == "calibration"]
    test_noise = noise[noise.split == "test"]
    assert test_noise.sample_id.nunique() >= cfg.checks.noise_pairs
    assert set(test_noise.call) == set(range(cfg.fidelity("test").calls,
                                             cfg.fidelity("test").calls + cfg.checks.noise_extra_calls))
    assert calib.sample_id.nunique() >= cfg.checks.calibration_pairs and set(calib.split) == {"train"}
    assert set(calib.fidelity) == {"reference"} and set(calib.call) == set(range(cfg.fidelity("test").calls))
    assert set(noise[noise.split == "train"].sample_id) == set(calib.sample_id)  # cheap noise on the same pairs
    poses = {r["sample_id"]: r for r in read_dataset(pipeline / "data/poses/samples", POSES).to_pylist()}
    kinds = {stages_path_type(poses[s]) for s in calib.sample_id.unique()}
    assert len(kinds) >= 2  # stratified by path type
    assert set(checks.sample_id) <= set(labels.sample_id)


def stages_path_type(pose: dict) -> str:
    from anavi.acoustics.label_quality import path_type

    return path_type(pose["line_of_sight"], pose["same_room"])


def test_int16_storage_keeps_the_label():
    rng = np.random.default_rng(0)
    t = np.arange(44100) / 44100
    ir = rng.standard_normal(t.size) * np.exp(-6.9 * t / 0.6) * 0.01
    pcm, scale = stages.encode_ir(ir, -90.0)
    assert abs(max_db(stages.decode_ir(pcm, scale)) - max_db(ir)) < 0.05  # trim at -90 dB: 0.02 dB here


def test_labels_rows_and_ranges(pipeline):
    poses = read_dataset(pipeline / "data/poses/samples", POSES).to_pandas()
    labels = read_dataset(pipeline / "data/labels/samples", labels_schema(PARAMETER_KEYS)).to_pandas()
    assert len(labels) == 2 * len(poses)  # reciprocity: every pair also as the swapped sample
    assert labels.max_db.between(0, 128).all() and labels.y.between(0, 1).all()
    np.testing.assert_allclose(labels.y, labels.max_db / 128, atol=1e-12)
    np.testing.assert_allclose(labels.max_db, labels.max_db_raw + labels.bias_correction_db, atol=1e-12)
    assert (labels.audible_max_db <= labels.max_db_raw + 1e-9).all()
    assert (pipeline / "data/labels/histogram.png").stat().st_size > 10_000
    summary = json.loads((pipeline / "data/labels/summary.json").read_text())
    assert summary["n_rejected"] == 0 and summary["n_pairs"] == len(poses)
    cfg = load_params(pipeline / "params.yaml").rir
    assert {s: v["fidelity"] for s, v in summary["splits"].items()} == dict(cfg.split_fidelity)
    for s, v in summary["splits"].items():  # numpy over the stored rows: the same bits on every run
        assert v["max_db_mean"] == float(labels.max_db[labels.split == s].to_numpy().mean())
        assert v["n_samples"] == int((labels.split == s).sum())
    assert (labels.groupby("split").n_calls.first().to_dict()
            == {s: cfg.fidelity(s).calls for s in ("train", "val", "test")})
    merged = labels[~labels.swapped].merge(poses, on="sample_id", suffixes=("", "_pose"))
    assert (merged.line_of_sight == merged.line_of_sight_pose).all()
    np.testing.assert_allclose(merged.geodesic_m, merged.geodesic_m_pose)


def test_swapped_samples_stay_in_their_split_with_robot_and_listener_exchanged(pipeline):
    labels = read_dataset(pipeline / "data/labels/samples", labels_schema(PARAMETER_KEYS)).to_pandas()
    swapped = labels[labels.swapped].set_index("sample_id")
    orig = labels[~labels.swapped].set_index("sample_id")
    assert len(swapped) == len(orig)
    for sid, r in swapped.iterrows():
        o = orig.loc[sid.removesuffix("-swap")]
        assert r.split == o.split and r.scene_id == o.scene_id and r.pose_id == sid
        assert (r.source_x, r.source_y, r.source_z) == (o.listener_x, o.listener_y, o.listener_z)
        assert (r.listener_x, r.listener_y, r.listener_z) == (o.source_x, o.source_y, o.source_z)
        assert r.max_db == o.max_db and r.distance_m == pytest.approx(o.distance_m)
        assert r.direction_deg == pytest.approx((o.direction_deg + 180.0) % 360.0, abs=1e-9)
    views = read_dataset(pipeline / "data/views/samples", VIEWS).column("pose_id").to_pylist()
    assert set(swapped.index) <= set(views)  # a panorama at every swapped robot position


def test_labels_summary_reports_calibration_and_measured_noise(pipeline):
    summary = json.loads((pipeline / "data/labels/summary.json").read_text())
    cal = summary["calibration"]
    assert cal["cheap"] == "cheap" and cal["reference"] == "reference" and cal["n_pairs"] >= 6
    assert cal["n_fit"] + cal["n_holdout"] == cal["n_pairs"] and isinstance(cal["applied"], bool)
    labels = read_dataset(pipeline / "data/labels/samples", labels_schema(PARAMETER_KEYS)).to_pandas()
    for _, r in labels.iterrows():  # the correction is on the cheap labels only, per path type
        want = summary["corrections"]["cheap"][r.path_type] if r.fidelity == "cheap" else 0.0
        assert r.bias_correction_db == pytest.approx(want if cal["applied"] else 0.0)
    for fid, calls in (("reference", 2), ("cheap", 1)):
        noise = summary["noise"][fid]
        assert noise["calls"] == calls and noise["dof"] > 0 and noise["call_sd_db"] > 0
        lo, hi = noise["label_sd_ci_db"]
        assert lo < noise["label_sd_db"] < hi


def test_labels_rerun_alone_is_identical(pipeline, tmp_path):
    cfg = load_params(pipeline / "params.yaml").labels
    parts = stages.plan_labels(pipeline / "data/rir")
    split, scene = parts[0]
    corrections = json.loads((pipeline / "data/labels/summary.json").read_text())["corrections"]
    stages.label_partition(split, scene, cfg, pipeline / "data/rir", pipeline / "data/poses", tmp_path, corrections)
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
    # without the rir stage's free-field reference the gains cannot be measured: one line naming the file
    with pytest.raises(FileNotFoundError, match=r"rir/free_field.json: no free-field reference \(rerun the rir stage\)"):
        stages.label_partition(split, scene, cfg, tmp_path / "rir", pipeline / "data/poses", tmp_path / "labels")
    shutil.copy(pipeline / "data/rir/free_field.json", tmp_path / "rir" / "free_field.json")
    summary = stages.label_partition(split, scene, cfg, tmp_path / "rir", pipeline / "data/poses", tmp_path / "labels")
    bad = {r["sample_id"] for r in summary["rejected"]}
    assert bad == {rows[0]["sample_id"], rows[1]["sample_id"], rows[2]["sample_id"]}
    n_pairs = len({r["sample_id"] for r in rows})
    assert summary["n_pairs"] == n_pairs - 3 and summary["n_samples"] == 2 * (n_pairs - 3)  # no swap of a bad pair
    written = read_dataset(tmp_path / "labels" / "samples", labels_schema(PARAMETER_KEYS))
    ids = set(written.column("sample_id").to_pylist())
    assert not (bad | {f"{b}-swap" for b in bad}) & ids


def test_second_run_is_served_from_the_cache(pipeline, tmp_path):
    assert run_cli(pipeline, "rir", "--out", str(tmp_path / "rir2")) == 0
    summary = json.loads((tmp_path / "rir2/summary.json").read_text())
    run = read_run_record(tmp_path / "rir2")["facts"]  # cache hits are a fact of the run, not of the data
    assert run["n_chunks_cached"] == summary["n_chunks"] > 0
    assert (tmp_path / "rir2/summary.json").read_bytes() == (pipeline / "data/rir/summary.json").read_bytes()
    assert read_dataset(tmp_path / "rir2/samples", RIR).equals(read_dataset(pipeline / "data/rir/samples", RIR))


def test_injected_transient_failures_are_retried(pipeline, tmp_path, monkeypatch):
    monkeypatch.setenv("ANAVI_INJECT_TRANSIENT", "2")
    monkeypatch.setenv("PREFECT_TASKS_REFRESH_CACHE", "true")
    assert run_cli(pipeline, "rir", "--out", str(tmp_path / "rir3")) == 0
    assert read_run_record(tmp_path / "rir3")["facts"]["n_chunks_cached"] == 0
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
    run = read_run_record(tmp_path / "out")["facts"]
    assert run["n_chunks_cached"] >= done >= 2
    assert run["n_chunks_computed"] == summary["n_chunks"] - run["n_chunks_cached"] > 0
    assert read_dataset(tmp_path / "out/samples", RIR).num_rows == read_dataset(pipeline / "data/rir/samples", RIR).num_rows


def test_rir_on_a_dask_cluster_address_equals_the_local_run(pipeline, tmp_path, monkeypatch):
    """rir.task_runner.address: the chunks run on an existing Dask cluster (here a local one), and every file
    of the output is the same bytes as the local run's (the runner is in no output byte)."""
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
    assert read_run_record(tmp_path / "out")["facts"]["n_chunks_computed"] == summary["n_chunks"]
    assert read_dataset(tmp_path / "out/samples", RIR).equals(read_dataset(pipeline / "data/rir/samples", RIR))
    ours = {str(p.relative_to(tmp_path / "out")): p.read_bytes() for p in (tmp_path / "out").rglob("*") if p.is_file()}
    local = {str(p.relative_to(pipeline / "data/rir")): p.read_bytes()
             for p in (pipeline / "data/rir").rglob("*") if p.is_file()}
    assert ours.keys() == local.keys()
    assert not [k for k in ours if ours[k] != local[k]]


# ------------------------------------------------------------------------------------------ faults at scale
PROGRESS_LINE = re.compile(r"^\d\d:\d\d:\d\d INFO\s+anavi: ")
SERVER = ("import sys, time; from flows.api import LocalApi; api = LocalApi(); print(api.wait(), flush=True); "
          "time.sleep(3600)")


def _cold_rir(pipeline, tmp_path, trim_floor_db: float, task_runner: dict, api_url: str) -> tuple[list, dict, object]:
    """A project in ``tmp_path`` with the pipeline's data, rir params of their own (a cold result cache) and
    its own Prefect home, reporting to ``api_url``: the ``anavi rir`` command, its environment, its storage."""
    import yaml

    params = yaml.safe_load((pipeline / "params.yaml").read_text())
    params["rir"]["trim_floor_db"] = trim_floor_db
    params["rir"]["task_runner"] = task_runner
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    (tmp_path / "data").symlink_to(pipeline / "data")
    env = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_API")}
    env.update(PREFECT_HOME=str(tmp_path / "prefect"), PREFECT_SERVER_ANALYTICS_ENABLED="false", PREFECT_API_URL=api_url)
    cmd = [sys.executable, "-m", "anavi.cli", "--params", str(tmp_path / "params.yaml"), "rir",
           "--out", str(tmp_path / "out")]
    return cmd, env, tmp_path / "prefect" / "storage"


def _wait_for_chunks(storage, n: int, proc, timeout_s: float = 240) -> None:
    deadline = time.time() + timeout_s
    while time.time() < deadline and proc.poll() is None:
        if storage.is_dir() and len([p for p in storage.iterdir() if p.name.startswith("rir-")]) >= n:
            return
        time.sleep(0.1)
    assert proc.poll() is None, "the run finished before the fault could be injected"
    raise AssertionError(f"fewer than {n} chunks after {timeout_s} s")


def test_a_second_rir_in_one_project_refuses_with_one_line_and_the_first_finishes(pipeline, tmp_path, prefect_server):
    cmd, env, storage = _cold_rir(pipeline, tmp_path, -89.0, {"kind": "threads", "workers": 1}, prefect_server)
    first = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _wait_for_chunks(storage, 1, first)
    second = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert first.poll() is None, "the first run ended before the second one was refused"
    lines = second.stderr.strip().splitlines()
    assert second.returncode != 0 and len(lines) == 1, second.stderr[-2000:]
    assert "another anavi run is writing this folder" in lines[0] and str(tmp_path / "out") in lines[0]
    assert first.wait(timeout=600) == 0, first.stderr.read()[-2000:]
    summary = json.loads((tmp_path / "out/summary.json").read_text())
    assert read_run_record(tmp_path / "out")["facts"]["n_chunks_computed"] == summary["n_chunks"]
    assert read_dataset(tmp_path / "out/samples", RIR).num_rows == read_dataset(pipeline / "data/rir/samples", RIR).num_rows


def test_the_prefect_api_going_away_fails_the_stage_in_one_line_and_the_rerun_resumes(pipeline, tmp_path,
                                                                                      prefect_server):
    """The API server dies mid-stage: the stage stops with one line on stderr and no output folder; the rerun
    (against another API) serves the chunks that had finished from the result cache and computes the rest."""
    server_env = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_API")}
    server_env.update(PREFECT_HOME=str(tmp_path / "server-home"), PREFECT_SERVER_ANALYTICS_ENABLED="false")
    server = subprocess.Popen([sys.executable, "-c", SERVER], cwd=ROOT, env=server_env, stdout=subprocess.PIPE,
                              stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        url = server.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), url
        cmd, env, storage = _cold_rir(pipeline, tmp_path, -88.5, {"kind": "threads", "workers": 1}, url)
        proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True)
        _wait_for_chunks(storage, 2, proc)
    finally:
        os.killpg(server.pid, signal.SIGKILL)  # the server goes with it (it dies with its parent)
        server.wait()
    t0 = time.time()
    _, err = proc.communicate(timeout=600)
    assert time.time() - t0 < 60, f"the stage took {time.time() - t0:.0f} s to notice"
    lines = [line for line in err.strip().splitlines() if not PROGRESS_LINE.match(line)]  # anavi's own progress
    assert proc.returncode != 0 and len(lines) == 1, err[-3000:]
    assert lines[0].startswith("anavi rir: error: the Prefect API at ") and "stopped answering" in lines[0], lines
    assert not (tmp_path / "out").exists()
    done = len([p for p in storage.iterdir() if p.name.startswith("rir-") and _complete_json(p)])
    env["PREFECT_API_URL"] = prefect_server
    res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    facts = read_run_record(tmp_path / "out")["facts"]
    assert facts["n_chunks_cached"] >= done >= 2


def test_a_killed_dask_worker_changes_no_ir(pipeline, tmp_path, prefect_server):
    """An external scheduler with two workers on loopback; one worker (nanny and process) is killed with
    SIGKILL at about 15 % of the chunks: the other finishes the stage, and every IR column equals the local run."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    denv = {**os.environ, "PREFECT_API_URL": prefect_server, "DASK_LOGGING__DISTRIBUTED": "error"}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              env=denv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1",
                                           "--no-dashboard"], env=denv, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True))
        from distributed import Client

        with Client(address, timeout=120) as client:
            client.wait_for_workers(2, timeout=120)
        n_chunks = json.loads((pipeline / "data/rir/summary.json").read_text())["n_chunks"]
        cmd, env, storage = _cold_rir(pipeline, tmp_path, -90.0, {"kind": "dask", "address": address},
                                      prefect_server)
        params = load_params(pipeline / "params.yaml")
        assert params.rir.trim_floor_db == -90.0  # the pipeline's own rir settings: the same IRs
        proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True)
        _wait_for_chunks(storage, max(1, round(0.15 * n_chunks)), proc)
        os.killpg(procs[1].pid, signal.SIGKILL)  # the nanny and its worker process
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-3000:]
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    ours, local = read_dataset(tmp_path / "out/samples", RIR), read_dataset(pipeline / "data/rir/samples", RIR)
    assert ours.equals(local)
