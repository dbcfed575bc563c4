"""The stage flows as Prefect objects: importable module-level flows, their runs in the API (state
messages of bad input, tags), one API for a stage and all its workers, the same outputs from
``anavi <stage>`` and from the flow run as ``python -m flows.<stage>``, and a run without any API
configured (one temporary server, a clean terminal)."""

from __future__ import annotations

import os
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest
import yaml
from prefect import flow, get_client, task

from flows.runner import fan_out, map_with_progress
from tests.support.projects import ROOT, run_cli, tool_env

#: Two small procedural homes: the cheapest stage run there is (a few seconds).
SCENES = {"scenes": {"seed": 3, "n_scenes": 2, "office_fraction": 0.0, "n_spaces": [2, 3],
                     "home_area_m2": [30, 40], "imports": [], "task_runner": {"kind": "threads", "workers": 2}}}


def _project(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "params.yaml").write_text(yaml.safe_dump(SCENES))
    return folder


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _api_run(flow_run_id):
    with get_client(sync_client=True) as client:
        return client.read_flow_run(flow_run_id)


def test_every_stage_has_a_module_level_flow():
    """Each registry stage's flow is a module-level Prefect flow object (deployable by its entrypoint)."""
    import importlib

    from anavi.stages.registry import STAGES

    entrypoints = {name: st.flow for name, st in STAGES.items()} | {"pipeline": "flows.pipeline:pipeline"}
    for stage, entrypoint in entrypoints.items():
        module, _, name = entrypoint.partition(":")
        obj = getattr(importlib.import_module(module), name)
        assert obj.name == stage and obj.description, stage
        assert "params_path" in obj.parameters.properties or stage == "pipeline", stage


def test_a_uniform_flow_has_the_registry_entrys_folders_as_parameters():
    """``flows/uniform.py`` builds the flow of a stage from its registry entry alone (poses: no flow code)."""
    from anavi.stages.registry import STAGES
    from flows.uniform import FLOWS, poses

    assert "poses" in FLOWS and STAGES["poses"].flow == "flows.uniform:poses"
    props = poses.parameters.properties
    assert list(props) == ["params_path", "scenes_dir", "out_dir", "overrides"]
    assert props["scenes_dir"]["default"] == "data/scenes" and props["out_dir"]["default"] == "data/poses"


@pytest.mark.parametrize("case", ["missing params", "unknown override"])
def test_bad_input_fails_the_run_with_the_one_line_error(case, tmp_path, prefect_server):
    from flows.scenes import scenes

    project = _project(tmp_path)
    if case == "missing params":
        kwargs, want = {"params_path": str(tmp_path / "nope.yaml")}, f"{tmp_path / 'nope.yaml'}: cannot read params file"
    else:
        kwargs, want = {"params_path": str(project / "params.yaml"), "overrides": {"n_scenez": 2}}, "scenes.n_scenez: unknown key"
    state = scenes(out_dir=str(tmp_path / "out"), **kwargs, return_state=True)
    assert state.is_failed()
    assert state.message.startswith("anavi scenes: error: ") and want in state.message
    assert "\n" not in state.message
    stored = _api_run(state.state_details.flow_run_id).state
    assert stored.is_failed() and stored.message == state.message
    assert not (tmp_path / "out").exists()


def test_cli_and_flow_write_identical_outputs_and_the_run_is_tagged(tmp_path, prefect_server):
    """`anavi scenes` in-process (reporting to the session's API) and `python -m flows.scenes` in a
    subprocess without any API configured: its own temporary server, a clean stderr, its run kept in
    ``$PREFECT_HOME/prefect.db``."""
    import sqlite3

    from prefect.client.schemas.filters import FlowRunFilter

    cli = _project(tmp_path / "cli")
    assert run_cli(cli, "scenes") == 0
    with get_client(sync_client=True) as client:
        runs = client.read_flow_runs(flow_run_filter=FlowRunFilter(tags={"all_": ["stage:scenes"]}))
    assert any(r.state.is_completed() and any(t.startswith("params:") for t in r.tags) for r in runs)

    script = _project(tmp_path / "script")
    env = {k: v for k, v in tool_env(PREFECT_HOME=str(tmp_path / "home")).items() if k != "PREFECT_API_URL"}
    res = subprocess.run([sys.executable, "-m", "flows.scenes", "--params-path", "params.yaml", "--out-dir",
                          "data/scenes", "--overrides", '{"seed": 3}'], check=False, cwd=script, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and "Error" not in res.stderr, res.stderr[-2000:]
    a, b = _files(cli / "data/scenes"), _files(script / "data/scenes")
    assert set(a) == set(b) and len(a) > 4
    assert [k for k in a if a[k] != b[k]] == []
    with sqlite3.connect(tmp_path / "home" / "prefect.db") as db:
        assert db.execute("select state_type from flow_run").fetchall() == [("COMPLETED",)]


@task(name="probe")
def _probe(i: int) -> dict:
    from prefect.server.api.server import SubprocessASGIServer
    from prefect.settings import PREFECT_API_URL

    return {"api": PREFECT_API_URL.value(), "servers": len(SubprocessASGIServer._instances)}


@flow(name="probe-flow")
def _probe_flow(n: int) -> list[dict]:
    from anavi.config import TaskRunnerParams

    with fan_out(TaskRunnerParams(kind="dask", workers=2, retries=0)) as runner:
        return map_with_progress(runner, _probe, list(range(n)), "probe", "unit")


def test_dask_workers_report_to_the_flows_api_and_start_no_server(prefect_server):
    out = _probe_flow(4)
    assert [o["api"].rstrip("/") for o in out] == [prefect_server.rstrip("/")] * 4
    assert all(o["servers"] == 0 for o in out)


def test_with_api_runs_a_command_against_one_temporary_api(tmp_path):
    """``python -m flows.api CMD`` (``make repro``): CMD sees a live API in ``PREFECT_API_URL``, its exit
    status comes back, and the server is gone afterwards; no command is a usage error."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PREFECT_")}
    env.update(PREFECT_HOME=str(tmp_path / "home"), PREFECT_SERVER_ANALYTICS_ENABLED="false")
    probe = ("import os, sys, urllib.request; u = os.environ['PREFECT_API_URL']; print(u); "
             "sys.exit(3 if urllib.request.urlopen(u + '/health', timeout=10).status == 200 else 1)")
    env["PYTHONPATH"] = str(ROOT)
    done = subprocess.run([sys.executable, "-m", "flows.api", sys.executable, "-c", probe], check=False, env=env,
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)  # no params.yaml: no cluster
    assert done.returncode == 3, done.stderr
    url = done.stdout.strip().splitlines()[-1]
    assert url.startswith("http://127.0.0.1:")
    with pytest.raises(OSError):
        urllib.request.urlopen(url + "/health", timeout=5)
    usage = subprocess.run([sys.executable, "-m", "flows.api"], check=False, env=env, capture_output=True, text=True)
    assert usage.returncode == 2 and usage.stderr.startswith("usage: python -m flows.api CMD")


def test_with_api_shares_one_warm_dask_cluster_with_the_stages(tmp_path):
    """``python -m flows.api CMD`` in a project whose params ask for a local Dask cluster starts it once:
    CMD finds it in ``ANAVI_DASK_CLUSTERS`` (for its working directory), its workers already hold the Dask
    stages' modules, and it is stopped when CMD ends."""
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({"rir": {"task_runner": {"kind": "dask", "workers": 2}}}))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "ANAVI_"))}
    env.update(PREFECT_HOME=str(tmp_path / "home"), PREFECT_SERVER_ANALYTICS_ENABLED="false", PYTHONPATH=str(ROOT))
    probe = ("import os, sys; from distributed import Client; from flows import cluster; "
             "a = cluster.shared(2); print(a); c = Client(a, timeout=30); "
             "w = c.run(lambda: sorted(m for m in ('anavi.stages.rir', 'anavi.stages.views', 'flows.maps') "
             "if m in sys.modules)); print(len(w), sorted(set(map(tuple, w.values())))); "
             "print(cluster.take(2) == a, cluster.shared(3)); c.close()")
    done = subprocess.run([sys.executable, "-m", "flows.api", sys.executable, "-c", probe], check=False, env=env,
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    address, workers, take = done.stdout.strip().splitlines()[-3:]
    assert address.startswith("tcp://127.0.0.1:")
    assert workers == "2 [('anavi.stages.rir', 'anavi.stages.views', 'flows.maps')]"
    assert take == "True None"  # the stage's task runner connects to it; another size is not shared
    from distributed import Client

    with pytest.raises(OSError):
        Client(address, timeout=3)


def test_a_shared_cluster_serves_only_its_size_and_working_directory(tmp_path, monkeypatch):
    from flows import cluster
    from flows.api import dask_worker_counts

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(cluster.SHARED_ENV, f"2=tcp://127.0.0.1:1@{tmp_path},4=tcp://127.0.0.1:2@/elsewhere")
    assert cluster.shared(2) == "tcp://127.0.0.1:1" and cluster.take(2) == "tcp://127.0.0.1:1"
    assert cluster.shared(4) is None  # another working directory: its relative paths would resolve elsewhere
    assert cluster.shared(3) is None
    params = tmp_path / "params.yaml"
    assert dask_worker_counts(params) == []  # no file
    params.write_text(yaml.safe_dump({"rir": {"task_runner": {"kind": "dask", "workers": 3}},
                                      "views": {"task_runner": {"kind": "dask", "workers": 2,
                                                                "address": "tcp://10.0.0.1:8786"}},
                                      "maps": {"task_runner": {"kind": "threads", "workers": 2}}}))
    assert dask_worker_counts(params) == [3]  # a cluster at an address is not started
    params.write_text("rir: {task_runner: {kind: dask, workers: 0}}\n")
    assert dask_worker_counts(params) == []  # invalid: the stage reports it


def test_pipeline_orders_the_dvc_stages():
    from flows.pipeline import dvc_stages

    order = dvc_stages(ROOT)
    assert set(order) >= {"scenes", "poses", "rir", "labels", "views", "recordings", "maps", "pretrain", "train",
                          "plan", "evaluate", "report"}
    pos = order.index
    for before, after in [("scenes", "poses"), ("poses", "rir"), ("rir", "labels"), ("poses", "labels"),
                          ("labels", "train"), ("views", "pretrain"), ("pretrain", "train"), ("views", "train"),
                          ("train", "recordings"), ("maps", "plan"), ("train", "evaluate"),
                          ("plan", "report"), ("evaluate", "report"), ("recordings", "report")]:
        assert pos(before) < pos(after), (before, after)
    assert order[0] == "scenes" and order[-1] == "report"


def test_clusters_started_here_are_quiet_unless_the_user_says_otherwise(monkeypatch):
    """Idle workers of a shared cluster must not slow the stages beside them (no profiler, slow ticks);
    a ``DASK_*`` setting of the user's own wins."""
    import dask

    from flows import cluster

    for key in cluster.QUIET_DASK:
        monkeypatch.delenv("DASK_" + key.upper().replace(".", "__").replace("-", "_"), raising=False)
    monkeypatch.setenv("DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL", "20ms")
    with dask.config.set({"distributed.admin.tick.interval": "20ms"}):
        cluster.quiet_dask()
        assert os.environ["DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"] == "False"
        assert dask.config.get("distributed.worker.profile.enabled") is False
        assert os.environ["DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL"] == "20ms"
        assert dask.config.get("distributed.admin.tick.interval") == "20ms"


def test_flow_folder_defaults_and_cli_options_come_from_the_registry():
    """Every stage of :data:`anavi.stages.registry.STAGES` has its flow's ``<option>_dir`` defaults and
    ``out_dir`` from the entry, and its subcommand an option per folder it reads with the same default."""
    import importlib
    import inspect

    from anavi.cli.parser import build_parser
    from anavi.stages.registry import STAGES

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, st in STAGES.items():
        module, obj = st.flow.split(":")
        params = inspect.signature(getattr(importlib.import_module(module), obj).fn).parameters
        if name != "train":  # train writes data/train/MODEL (out_dir default None)
            assert params["out_dir"].default == st.out, name
        options = {a.dest: a.default for a in sub.choices[name]._actions}
        for inp in st.inputs:
            if inp.flow:
                assert params[inp.param].default == inp.path, (name, inp.param)
            if inp.cli:
                assert options[inp.option] == inp.path, (name, inp.option)
    assert '"data/' not in (ROOT / "anavi" / "cli" / "parser.py").read_text()
