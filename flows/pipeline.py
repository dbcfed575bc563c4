"""The DVC pipeline as one Prefect flow (``anavi pipeline``, ``python -m flows.pipeline``, deployment
``pipeline``).

One task per DVC stage of ``dvc.yaml`` (a ``foreach`` group such as ``train@*`` is one task), in the
file's order with every stage after the stages it depends on.  Each task runs ``dvc repro <stage>``, so
DVC still decides what reruns (a stage that is up to date takes a second).  The stages it starts report
to the pipeline's Prefect API, as children of their task run and tagged ``pipeline:<flow run id>``, so
the UI shows one pipeline run with its stages, their units, retries and cached chunks.

A stage that fails on bad input (the stage's exit status 2) fails the pipeline at once, with the stage's
one-line error as the state message; any other failure (a crash, a killed worker) is retried with
back-off, then fails the pipeline naming the stage.
"""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

from prefect import flow, task
from prefect.cache_policies import NO_CACHE
from prefect.context import FlowRunContext, TaskRunContext

from anavi.config import block_hash, load_params
from flows.api import PARENT_TASK_RUN_ENV, RUN_TAGS_ENV, one_line
from flows.runner import retry_if_transient, stage_flow, tag_flow_run

log = logging.getLogger("anavi")

ERROR_LINE = re.compile(r"^anavi [\w-]+: error: .+")
RAN_LINE = re.compile(r"Running stage '([^']+)'")


class StageInputError(ValueError):
    """A stage refused its input (its exit status 2): deterministic, never retried."""


class StageFailed(RuntimeError):
    """A stage crashed (any other non-zero exit): may be transient, retried."""


def dvc_stages(root: str | Path) -> list[str]:
    """The DVC stages of ``root/dvc.yaml`` (``foreach`` groups by their name), each after the stages it
    depends on, otherwise in the file's order.

    Raises
    ------
    ValueError
        ``root`` is not a DVC project, or its ``dvc.yaml`` cannot be read (the message names it).
    """
    from dvc.exceptions import DvcException, NotDvcRepoError
    from dvc.repo import Repo

    root = Path(root)
    if not (root / "dvc.yaml").is_file():
        raise ValueError(f"{root / 'dvc.yaml'}: no such file (run the pipeline in the project folder)")
    try:
        with Repo(str(root)) as repo:
            stages = list(repo.index.stages)
            edges = [(a.addressing, b.addressing) for a, b in repo.index.graph.edges]
    except NotDvcRepoError:
        raise ValueError(f"{root}: not a DVC project (no .dvc folder; run `dvc init`, as `make repro` does)") from None
    except DvcException as err:
        raise ValueError(f"{root / 'dvc.yaml'}: {one_line(err)}") from None

    def group(address: str) -> str:
        return address.split("@", 1)[0]

    order = list(dict.fromkeys(group(s.addressing) for s in stages))
    needs: dict[str, set[str]] = {g: set() for g in order}
    for stage, dep in edges:  # DVC's graph: stage -> a stage it depends on
        if group(stage) != group(dep):
            needs[group(stage)].add(group(dep))
    rank = {g: i for i, g in enumerate(order)}
    done: list[str] = []
    ready = deque(g for g in order if not needs[g])
    while ready:
        g = ready.popleft()
        done.append(g)
        for h in order:
            if g in needs[h]:
                needs[h].discard(g)
                if not needs[h] and h not in done and h not in ready:
                    ready.append(h)
        ready = deque(sorted(ready, key=rank.__getitem__))
    return done


def _api_url() -> str | None:
    from prefect.settings import PREFECT_API_URL

    url = PREFECT_API_URL.value()
    ctx = FlowRunContext.get()
    if not url and ctx is not None and ctx.client is not None:
        url = str(ctx.client.api_url).rstrip("/")
    return url


@task(name="dvc-repro", task_run_name="dvc-repro-{stage}", cache_policy=NO_CACHE, retry_condition_fn=retry_if_transient)
def dvc_repro_task(stage: str, root: str, force: bool = False) -> dict:
    """``dvc repro <stage>`` in ``root``; its output goes to this task run's logs.

    Returns the DVC stages that ran (empty: up to date) and the seconds it took.
    """
    from prefect.logging import get_run_logger

    logger = get_run_logger()
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])  # `anavi`, `dvc`
    env.setdefault("DVC_NO_ANALYTICS", "1")
    if url := _api_url():
        env["PREFECT_API_URL"] = url  # the stages report to this run's API instead of starting their own
    run = TaskRunContext.get().task_run
    env[PARENT_TASK_RUN_ENV] = str(run.id)
    env[RUN_TAGS_ENV] = f"pipeline:{run.flow_run_id}"
    cmd = [sys.executable, "-m", "dvc", "repro", *(["--force", "--single-item"] if force else []), stage]
    t0 = time.perf_counter()
    ran: list[str] = []
    tail: deque[str] = deque(maxlen=200)
    with subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          bufsize=1, errors="replace") as proc:
        for line in proc.stdout:
            line = line.rstrip()
            if not line:
                continue
            tail.append(line)
            if m := RAN_LINE.search(line):
                ran.append(m.group(1))
            logger.info("%s", line)
    seconds = round(time.perf_counter() - t0, 2)
    if proc.returncode:
        errors = [ln for ln in tail if ERROR_LINE.match(ln)]
        if errors:  # the stage refused its input (exit 2)
            raise StageInputError(errors[-1])
        last = next((ln for ln in reversed(tail) if ln.startswith("ERROR")), tail[-1] if tail else "no output")
        if last.startswith("ERROR") and "failed to run:" not in last:  # DVC refused (params, deps, dvc.yaml)
            raise StageInputError(f"dvc repro {stage}: {last.removeprefix('ERROR:').strip()}")
        raise StageFailed(f"dvc repro {stage} exited with status {proc.returncode}: {last}")
    return {"stage": stage, "ran": ran, "seconds": seconds}


@flow(name="pipeline")
@stage_flow("pipeline")
def pipeline(root: str = ".", stages: list[str] | None = None, force: bool = False, retries: int = 1,
             retry_delay_s: float = 5.0) -> dict:
    """Run the DVC pipeline of ``root`` stage by stage (``dvc repro <stage>`` each).

    Parameters
    ----------
    root
        The project folder (``dvc.yaml``, ``params.yaml``, ``.dvc``).
    stages
        The stages to run, in pipeline order whatever order they are given in (default: all).  DVC also
        reruns what they depend on when that changed.
    force
        Rerun every chosen stage even when DVC finds it up to date (``dvc repro --force --single-item``).
    retries, retry_delay_s
        Retries of a stage that crashed (not of bad input), with this delay doubling each time (s).

    Returns
    -------
    dict
        Per stage: the DVC stages that ran and the seconds taken; the total seconds.
    """
    root_path = Path(root).resolve()
    params = load_params(root_path / "params.yaml")  # bad params fail here, before any stage runs
    order = dvc_stages(root_path)
    if stages:
        unknown = [s for s in stages if s not in order]
        if unknown:
            raise ValueError(f"{root_path / 'dvc.yaml'}: no stage {', '.join(map(repr, unknown))} "
                             f"(stages: {', '.join(order)})")
        order = [s for s in order if s in set(stages)]
    if retries < 0 or retry_delay_s < 0:
        raise ValueError(f"pipeline: retries and retry_delay_s must be >= 0, got {retries} and {retry_delay_s}")
    tag_flow_run("stage:pipeline", f"params:{block_hash(params)}")
    repro = dvc_repro_task.with_options(retries=retries,
                                        retry_delay_seconds=[retry_delay_s * 2**k for k in range(retries)] or 0)
    t0 = time.perf_counter()
    results = {}
    for stage in order:
        results[stage] = repro(stage, str(root_path), force)
    summary = {"stages": results, "seconds": round(time.perf_counter() - t0, 2)}
    ran = [s for r in results.values() for s in r["ran"]]
    log.info("pipeline: %d stages, %d DVC stages ran (%s) in %.1f s", len(order), len(ran),
             ", ".join(ran) or "all up to date", summary["seconds"])
    return summary


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.pipeline:pipeline"))  # the module's own flow object, not __main__'s
