"""The pipeline as a Prefect deployment, for real: the session's Prefect server (a free loopback port), a
process work pool, `prefect deploy --all` of the project's prefect.yaml, a `prefect worker start` process,
a run triggered through the API on the tiny params (the ``pipeline`` variant, tests/support/params.py) with one
injected transient engine failure per scene, and its outputs and task states checked.  Bounded in time;
the worker is stopped also when the test fails."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from prefect import get_client
from prefect.client.schemas.filters import FlowRunFilter, LogFilter, LogFilterFlowRunId

from anavi.io import checks_dir, read_dataset, samples_dir
from anavi.io.runs import read_run_record
from anavi.schemas import RIR
from flows.deployments import run_deployment
from tests.support.projects import make_dvc_project, tool_env

STAGES = ["scenes", "poses", "rir"]
RUN_TIMEOUT_S = 600


def _prefect(*args: str, cwd: Path, env: dict, timeout: float = 180) -> str:
    res = subprocess.run([sys.executable, "-m", "prefect", "--no-prompt", *args], check=False, cwd=cwd, env=env,
                         capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"prefect {' '.join(args)}:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"
    return res.stdout


def _stop(proc: subprocess.Popen) -> None:
    """Stop a Prefect worker: SIGINT (a second one makes its CLI stop at once); its process group is
    killed if it still runs after 15 s."""
    for sig, wait_s in ((signal.SIGINT, 2), (signal.SIGINT, 15)):
        if proc.poll() is not None:
            return
        os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            pass
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.fixture(scope="module")
def deployed(tmp_path_factory, prefect_server):
    """The project with tiny params, its deployments and a process worker of pool `anavi` (stopped after)."""
    project = make_dvc_project(tmp_path_factory.mktemp("deployed") / "project")
    env = tool_env(PREFECT_API_URL=prefect_server, PREFECT_HOME=str(project / ".prefect"),
                   PREFECT_WORKER_QUERY_SECONDS="1", PREFECT_LOGGING_LEVEL="INFO",
                   PREFECT_LOGGING_TO_API_ENABLED="true", ANAVI_INJECT_TRANSIENT="2")
    env.pop("PREFECT_LOGGING_HANDLERS_CONSOLE_LEVEL", None)
    _prefect("work-pool", "create", "anavi", "--type", "process", "--overwrite", cwd=project, env=env)
    out = _prefect("deploy", "--all", cwd=project, env=env)
    for name in ("pipeline/anavi", "rir/anavi", "views/anavi"):
        assert name in out, out[-2000:]
    log = (project / "worker.log").open("w")
    worker = subprocess.Popen([sys.executable, "-m", "prefect", "worker", "start", "--pool", "anavi", "--type",
                               "process"], cwd=project, env=env, stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    try:
        yield project
    finally:
        _stop(worker)
        log.close()


def test_pipeline_deployment_run_completes_with_a_retried_chunk(deployed):
    t0 = time.monotonic()
    res = run_deployment("pipeline/anavi", {"stages": STAGES}, timeout_s=RUN_TIMEOUT_S)
    log = (deployed / "worker.log").read_text()[-4000:]
    assert res["final"], f"still {res['state']} after {RUN_TIMEOUT_S} s\n{log}"
    assert res["state"] == "COMPLETED", f"{res['message']}\n{log}"
    print(f"deployment run: {time.monotonic() - t0:.0f} s")

    # outputs: DVC ran the stages in the project; rir wrote every sample's IRs and the label checks' IRs
    lock = (deployed / "dvc.lock").read_text()
    assert all(f"  {s}:" in lock for s in STAGES)
    summary = json.loads((deployed / "data/rir/summary.json").read_text())
    samples = read_dataset(samples_dir(deployed / "data/rir"), RIR)
    checks = read_dataset(checks_dir(deployed / "data/rir"), RIR)
    assert len(set(samples.column("sample_id").to_pylist())) == summary["n_samples"] > 0
    assert checks.num_rows > 0 and samples.num_rows + checks.num_rows == summary["n_rows"]
    assert "n_chunks_computed" not in summary  # a fact of the run: in its run record, not in the data
    record = read_run_record(deployed / "data/rir")
    assert record["facts"]["n_chunks_computed"] == summary["n_chunks"], record

    with get_client(sync_client=True) as client:
        run_id = res["flow_run_id"]
        pipeline_tasks = {t.name: t for t in client.read_task_runs(flow_run_filter=FlowRunFilter(id={"any_": [run_id]}))}
        assert sorted(pipeline_tasks) == sorted(f"dvc-repro-{s}" for s in STAGES)
        assert all(t.state.is_completed() for t in pipeline_tasks.values())
        # each stage's flow run is a child of its pipeline task and tagged with the pipeline run
        children = {client.read_flow(r.flow_id).name: r for r in
                    client.read_flow_runs(flow_run_filter=FlowRunFilter(tags={"all_": [f"pipeline:{run_id}"]}))}
        assert sorted(children) == sorted(STAGES)
        for stage, child in children.items():
            assert child.state.is_completed(), stage
            assert child.parent_task_run_id == pipeline_tasks[f"dvc-repro-{stage}"].id
            assert f"stage:{stage}" in child.tags and any(t.startswith("params:") for t in child.tags)
        # the injected transient failure: chunk 0 of every scene failed once and shows as retried
        chunks = client.read_task_runs(flow_run_filter=FlowRunFilter(id={"any_": [children["rir"].id]}))
        assert len(chunks) == summary["n_chunks"] and all(t.state.is_completed() for t in chunks)
        retried = [t for t in chunks if t.run_count == 2]
        assert {t.name for t in retried} == {t.name for t in chunks if int(t.name.rsplit("-", 1)[1]) % 2 == 0}
        assert {t.name.rsplit("-", 1)[1] for t in retried} >= {"0"}
        for t in retried:
            assert any(tag.startswith("scene:") for tag in t.tags)
            states = [s.name for s in client.read_task_run_states(t.id)]
            assert "AwaitingRetry" in states and "Retrying" in states and states[-1] == "Completed", states
        # anavi's own log lines are in the stage's run logs
        logs = client.read_logs(LogFilter(flow_run_id=LogFilterFlowRunId(any_=[children["rir"].id])))
        assert any(rec.name == "anavi" and rec.message.startswith("rir: ") for rec in logs)


def test_a_run_against_a_deleted_work_pool_fails_at_once(deployed, prefect_server):
    from prefect.client.schemas.actions import WorkPoolCreate

    with get_client(sync_client=True) as client:
        client.create_work_pool(WorkPoolCreate(name="anavi-gone", type="process"), overwrite=True)
        flow_id = client.read_deployment_by_name("rir/anavi").flow_id
        client.create_deployment(flow_id=flow_id, name="gone", work_pool_name="anavi-gone",
                                 entrypoint="flows/rir.py:rir", path=str(deployed))
        client.delete_work_pool("anavi-gone")
    before = sorted(p.name for p in (deployed / "data").iterdir())
    with pytest.raises(ValueError, match="rir/gone") as err:
        run_deployment("rir/gone", {"out_dir": "data/rir-gone"}, timeout_s=30)
    line = str(err.value)
    assert "\n" not in line and "work pool" in line
    with get_client(sync_client=True) as client:
        runs = client.read_flow_runs(flow_run_filter=FlowRunFilter(deployment_id={"any_": [
            client.read_deployment_by_name("rir/gone").id]}))
    assert len(runs) == 1 and runs[0].state.is_failed()
    assert runs[0].state.message == f"anavi run-deployment: error: {line}"
    assert sorted(p.name for p in (deployed / "data").iterdir()) == before


def test_run_deployment_without_a_server_says_to_start_one():
    """A refused connection (no server at PREFECT_API_URL) is a one-line error naming the address and the fix."""
    import socket

    from prefect.settings import PREFECT_API_URL, temporary_settings

    with socket.socket() as s:  # a loopback port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with temporary_settings({PREFECT_API_URL: f"http://127.0.0.1:{port}/api"}):
        with pytest.raises(ValueError, match=f"no Prefect server answers at http://127.0.0.1:{port}/api.*prefect server start"):
            run_deployment("pipeline/anavi-pipeline")
