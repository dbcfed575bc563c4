"""Flow of the ``views`` stage: chunks of robot positions fan out (one renderer per chunk) with
retries, and every finished chunk is cached by Prefect like ``rir`` (key: mesh hash + cameras +
render settings + package version, :func:`anavi.stages.views_unit_key`), so an interrupted run resumes.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.config import PosesParams, ViewsParams
from anavi.io import staged_dir
from flows.runner import make_task_runner, retrying, run_cached_chunks

log = logging.getLogger("anavi")


def _views_cache_key(context, parameters) -> str:
    return stages.views_unit_key(parameters["chunk"], parameters["cfg"])


@task(name="render-chunk", cache_policy=CacheKeyFnPolicy(cache_key_fn=_views_cache_key), persist_result=True)
def render_chunk_task(chunk: stages.ViewsChunk, cfg: ViewsParams):
    return stages.render_chunk(chunk, cfg)


def run_views(cfg: ViewsParams, poses_cfg: PosesParams, reciprocity: bool, scenes_dir: str | Path,
              poses_dir: str | Path, out_dir: str | Path) -> dict:
    """Panoramas at every robot position of ``poses_dir`` into ``out_dir``; returns the summary it writes plus this
    run's cache hits and seconds (not written: the run record's)."""
    # absolute paths: a task may run in another process or on another machine
    scenes_dir, poses_dir, out_dir = Path(scenes_dir).resolve(), Path(poses_dir).resolve(), Path(out_dir).resolve()

    @flow(name="views", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def views_flow() -> dict:
        t0 = time.perf_counter()
        chunks = stages.plan_views(cfg, poses_cfg, reciprocity, poses_dir, scenes_dir)
        with staged_dir(out_dir) as tmp:

            def write(table, chunk) -> int:
                stages.write_views_chunk(table, chunk, cfg, tmp)
                return table.num_rows

            counts = run_cached_chunks(
                retrying(render_chunk_task, cfg.task_runner), chunks,
                write,
                "views", "panorama", size=lambda c: len(c.cameras), cfg=cfg,
            )
            summary = {"n_chunks": counts["n_chunks"], "n_rows": counts["n_rows"], "n_views": counts["n_rows"],
                       "scenes": sorted({c.scene_id for c in chunks})}
            stages.finish_views(summary, cfg, poses_dir, tmp)
        # cache hits and timings are facts of this run, not of the data: returned, not written into out_dir
        run = {"n_chunks_cached": counts["n_chunks_cached"], "n_chunks_computed": counts["n_chunks_computed"],
               "seconds": round(time.perf_counter() - t0, 2)}
        log.info("views: %d panoramas in %d chunks (%d cached) in %.1f s", summary["n_views"], len(chunks),
                 run["n_chunks_cached"], run["seconds"])
        return {**summary, **run}

    return views_flow()
