"""Flow of the ``rir`` stage (``anavi rir``, ``python -m flows.rir``, deployment ``rir``).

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
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.config import RirParams
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["rir"]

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


@task(name="simulate-chunk", task_run_name="simulate-chunk-{chunk.scene_id}-{chunk.purpose}-{chunk.index}",
      cache_policy=CacheKeyFnPolicy(cache_key_fn=_rir_cache_key), persist_result=True)
def simulate_chunk_task(chunk: stages.RirChunk, cfg: RirParams):
    _maybe_inject_failure(chunk)
    return stages.simulate_chunk(chunk, cfg)


@flow(name="rir")
@stage_flow("rir")
def rir(params_path: str = "params.yaml", poses_dir: str = STAGE.path("poses"), scenes_dir: str = STAGE.path("scenes"),
        out_dir: str = STAGE.out, overrides: dict[str, Any] | None = None) -> dict:
    """Room impulse responses of every robot/listener pair of the ``poses`` stage.

    Parameters
    ----------
    params_path
        The params file (its ``rir`` block; relative paths are relative to the working directory).
    poses_dir, scenes_dir
        Folders of the ``poses`` and ``scenes`` stages.
    out_dir
        The folder this stage writes (replaced only when every chunk succeeded).
    overrides
        Keys of the ``rir`` block to change for this run, e.g. ``{"rlr.indirect_ray_count": 1000}``
        or ``{"task_runner": {"address": "tcp://scheduler:8786"}}``.

    Returns
    -------
    dict
        The ``summary.json`` it writes (chunks, IR rows, fidelities per split), plus this run's cache hits
        and seconds (not written: the run record's).
    """
    # absolute paths: a task may run in another process or on another machine
    poses, scenes = Path(poses_dir).resolve(), Path(scenes_dir).resolve()

    def write(result: stages.SimulatedChunk, chunk: stages.RirChunk, params, tmp: Path) -> int:
        stages.write_rir_chunk(result.table, chunk, params.rir, tmp)
        return result.table.num_rows

    def finish(done) -> dict:
        cfg, chunks = done.params.rir, done.units
        summary = {"n_chunks": done.rows["n_chunks"], "n_rows": done.rows["n_rows"], **stages.rir_summary(chunks, cfg),
                   "n_samples": sum(c.n_samples for c in chunks if c.purpose == "label")}
        stages.finish_rir(summary, done.tmp, cfg)
        return summary

    run = run_stage("rir", simulate_chunk_task, params_path, out_dir, overrides,
                    plan=lambda p: stages.plan_rir(p.rir, poses, scenes), unit_kwargs=lambda p, tmp, _: {"cfg": p.rir},
                    write=write, size=lambda c, p: c.n_irs(p.rir), scene=lambda c: c.scene_id,
                    computed_facts=lambda r: {"engine_s": r.engine_s, "unit_s": r.unit_s}, finish=finish)
    summary, counts = run.finished, run.rows
    # cache hits and timings are facts of this run, not of the data: returned, not written into out_dir
    facts = {"n_chunks_cached": counts["n_chunks_cached"], "n_chunks_computed": counts["n_chunks_computed"],
             "seconds": round(run.seconds, 2), **engine_time(counts, run.params.rir.task_runner.workers)}
    log.info("rir: %d chunks (%d cached, %d computed), %d IR rows in %.1f s; engine %.1f s on %d workers, "
             "fan-out %.1f s (%.2f x engine / workers)", counts["n_chunks"], facts["n_chunks_cached"],
             facts["n_chunks_computed"], summary["n_rows"], facts["seconds"], facts["engine_s"], facts["workers"],
             facts["fan_out_s"], facts["fan_out_vs_engine"])
    return {**summary, **facts}


def engine_time(counts: dict, workers: int) -> dict:
    """Where the computed chunks' time went (run facts): engine seconds and unit seconds summed over the
    computed chunks, the workers, the fan-out's wall seconds and its ratio to engine seconds / workers
    (1.0: the workers did nothing but simulate; NaN-free: 0 when nothing was computed)."""
    engine = counts["computed"].get("engine_s", 0.0)
    fan_out = counts["fan_out_s"]
    return {"engine_s": round(engine, 2), "unit_s": round(counts["computed"].get("unit_s", 0.0), 2),
            "workers": workers, "fan_out_s": round(fan_out, 2),
            "fan_out_vs_engine": round(fan_out / (engine / workers), 3) if engine > 0 else 0.0}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.rir:rir"))  # the module's own flow object, not __main__'s
