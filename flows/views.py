"""Flow of the ``views`` stage (``anavi views``, ``python -m flows.views``, deployment ``views``): chunks
of robot positions fan out (one renderer per chunk) with retries, and every finished chunk is cached by
Prefect like ``rir`` (key: mesh hash + cameras + render settings + package version,
:func:`anavi.stages.views_unit_key`), so an interrupted run resumes.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.config import ViewsParams
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["views"]

log = logging.getLogger("anavi")


def _views_cache_key(context, parameters) -> str:
    return stages.views_unit_key(parameters["chunk"], parameters["cfg"])


@task(name="render-chunk", task_run_name="render-chunk-{chunk.scene_id}-{chunk.index}",
      cache_policy=CacheKeyFnPolicy(cache_key_fn=_views_cache_key), persist_result=True)
def render_chunk_task(chunk: stages.ViewsChunk, cfg: ViewsParams):
    return stages.render_chunk(chunk, cfg)


@flow(name="views")
@stage_flow("views")
def views(params_path: str = "params.yaml", scenes_dir: str = STAGE.path("scenes"), poses_dir: str = STAGE.path("poses"),
          out_dir: str = STAGE.out, overrides: dict[str, Any] | None = None) -> dict:
    """RGB, depth and id panoramas at every robot position of the ``poses`` stage.

    Parameters
    ----------
    params_path
        The params file (its ``views`` block; ``poses`` for camera heights, ``labels.reciprocity`` for
        the swapped robot positions).
    scenes_dir, poses_dir
        Folders of the ``scenes`` and ``poses`` stages.
    out_dir
        The folder this stage writes (replaced only when every chunk succeeded).
    overrides
        Keys of the ``views`` block to change for this run, e.g. ``{"width_px": 128, "height_px": 128}``
        or ``{"task_runner.address": "tcp://scheduler:8786"}``.

    Returns
    -------
    dict
        The ``summary.json`` it writes (panoramas, chunks, scenes), plus this run's cache hits and seconds
        (not written: the run record's).
    """
    # absolute paths: a task may run in another process or on another machine
    scenes_path, poses_path = Path(scenes_dir).resolve(), Path(poses_dir).resolve()

    def write(table, chunk: stages.ViewsChunk, params, tmp: Path) -> int:
        stages.write_views_chunk(table, chunk, params.views, tmp)
        return table.num_rows

    def finish(done) -> dict:
        counts = done.rows
        summary = {"n_chunks": counts["n_chunks"], "n_rows": counts["n_rows"], "n_views": counts["n_rows"],
                   "scenes": sorted({c.scene_id for c in done.units})}
        stages.finish_views(summary, done.params.views, poses_path, done.tmp)
        return summary

    run = run_stage("views", render_chunk_task, params_path, out_dir, overrides,
                    plan=lambda p: stages.plan_views(p.views, p.poses, p.labels.reciprocity, poses_path, scenes_path),
                    unit_kwargs=lambda p, tmp, _: {"cfg": p.views}, write=write, size=lambda c, p: len(c.cameras),
                    scene=lambda c: c.scene_id, finish=finish)
    summary, counts = run.finished, run.rows
    # cache hits and timings are facts of this run, not of the data: returned, not written into out_dir
    facts = {"n_chunks_cached": counts["n_chunks_cached"], "n_chunks_computed": counts["n_chunks_computed"],
             "seconds": round(run.seconds, 2)}
    log.info("views: %d panoramas in %d chunks (%d cached) in %.1f s", summary["n_views"], counts["n_chunks"],
             facts["n_chunks_cached"], facts["seconds"])
    return {**summary, **facts}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.views:views"))  # the module's own flow object, not __main__'s
