"""Flow of the ``scenes`` stage: one task per scene, in parallel, with retries."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from prefect import flow, task

from anavi import stages
from anavi.config import ScenesParams
from anavi.io import staged_dir
from flows.runner import make_task_runner, map_with_progress, retrying

log = logging.getLogger("anavi")


@task(name="build-scene")
def build_scene_task(spec: stages.SceneSpec, cfg: ScenesParams, out_dir: str, root: str) -> dict:
    return stages.build_scene(spec, cfg, out_dir, root)


def run_scenes(cfg: ScenesParams, out_dir: str | Path, root: str | Path = ".") -> Path:
    """Build every scene of ``cfg`` into ``out_dir`` (replaced only when all scenes succeed)."""
    # absolute paths: a task may run in another process or on another machine
    out_dir, root = (
        Path(out_dir).resolve(), Path(root).resolve()
    )

    @flow(name="scenes", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def scenes_flow() -> Path:
        specs = stages.plan_scenes(cfg)
        t0 = time.perf_counter()
        with staged_dir(out_dir) as tmp:
            rows = map_with_progress(
                retrying(build_scene_task, cfg.task_runner), specs, "scenes", "scene",
                key=lambda s: s.scene_id, cfg=cfg, out_dir=str(tmp), root=str(root),
            )
            stages.finish_scenes(rows, cfg, tmp)
        log.info("scenes: wrote %d scenes to %s in %.1f s", len(rows), out_dir, time.perf_counter() - t0)
        return Path(out_dir)

    return scenes_flow()
