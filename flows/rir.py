"""Flow of the ``rir`` stage.

``rir`` is the expensive stage: chunks of robot positions fan out over a task runner (local Dask
processes by default, or a remote Dask cluster), a chunk that crashes the engine is retried with
back-off, and every finished chunk's IRs are cached by Prefect (result persistence under
``$PREFECT_HOME/storage``) keyed on mesh hash + poses + engine config + material database + package
version (:func:`anavi.stages.rir_unit_key`).  An interrupted run therefore resumes: rerunning
recomputes only the chunks that had not finished.

Fault injection for tests and drills: ``ANAVI_INJECT_TRANSIENT=N`` makes every N-th chunk (index %
N == 0) fail once with a transient ``SimulationError`` on its first attempt.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.config import RirParams
from anavi.io import staged_dir
from flows.runner import make_task_runner, retrying, run_cached_chunks

log = logging.getLogger("anavi")


def _rir_cache_key(context, parameters) -> str:
    return stages.rir_unit_key(parameters["chunk"], parameters["cfg"])


def _maybe_inject_failure(chunk: stages.RirChunk) -> None:
    every = int(os.environ.get("ANAVI_INJECT_TRANSIENT", "0") or 0)
    if every <= 0 or chunk.index % every:
        return
    from prefect.runtime import task_run

    if task_run.run_count <= 1:
        from anavi.acoustics.backends import SimulationError

        raise SimulationError(f"injected transient failure in chunk {chunk.scene_id}/{chunk.index}")


@task(name="simulate-chunk", cache_policy=CacheKeyFnPolicy(cache_key_fn=_rir_cache_key), persist_result=True)
def simulate_chunk_task(chunk: stages.RirChunk, cfg: RirParams):
    _maybe_inject_failure(chunk)
    return stages.simulate_chunk(chunk, cfg)


def run_rir(cfg: RirParams, poses_dir: str | Path, scenes_dir: str | Path, out_dir: str | Path) -> dict:
    """Simulate every pose of ``poses_dir`` into ``out_dir``; returns the summary it writes plus this run's cache
    hits and seconds (not written: the run record's)."""
    # absolute paths: a task may run in another process or on another machine
    poses_dir, scenes_dir, out_dir = (
        Path(poses_dir).resolve(), Path(scenes_dir).resolve(), Path(out_dir).resolve()
    )

    @flow(name="rir", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def rir_flow() -> dict:
        t0 = time.perf_counter()
        chunks = stages.plan_rir(cfg, poses_dir, scenes_dir)
        with staged_dir(out_dir) as tmp:

            def write(table, chunk) -> int:
                stages.write_rir_chunk(table, chunk, cfg, tmp)
                return table.num_rows

            counts = run_cached_chunks(
                retrying(simulate_chunk_task, cfg.task_runner), chunks,
                write,
                "rir", "IR", size=lambda c: c.n_irs(cfg), cfg=cfg,
            )
            summary = {"n_chunks": counts["n_chunks"], "n_rows": counts["n_rows"], **stages.rir_summary(chunks, cfg),
                       "n_samples": sum(c.n_samples for c in chunks if c.purpose == "label")}
            stages.finish_rir(summary, tmp)
        # cache hits and timings are facts of this run, not of the data: returned, not written into out_dir
        run = {"n_chunks_cached": counts["n_chunks_cached"], "n_chunks_computed": counts["n_chunks_computed"],
               "seconds": round(time.perf_counter() - t0, 2)}
        log.info("rir: %d chunks (%d cached, %d computed), %d IR rows in %.1f s", len(chunks),
                 run["n_chunks_cached"], run["n_chunks_computed"], summary["n_rows"], run["seconds"])
        return {**summary, **run}

    return rir_flow()
