"""Flow of the ``scenes`` stage (``anavi scenes``, ``python -m flows.scenes``): one task per scene, in
parallel, with retries."""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import ScenesParams
from flows.runner import map_with_progress, retrying, stage_flow, stage_params, stage_run

log = logging.getLogger("anavi")


@task(name="build-scene", task_run_name="build-scene-{spec.scene_id}")
def build_scene_task(spec: stages.SceneSpec, cfg: ScenesParams, out_dir: str, root: str) -> dict:
    return stages.build_scene(spec, cfg, out_dir, root)


@flow(name="scenes")
@stage_flow("scenes")
def scenes(params_path: str = "params.yaml", out_dir: str = "data/scenes", root: str = ".",
           overrides: dict[str, Any] | None = None) -> str:
    """Build every scene of the ``scenes`` block (procedural and imported) into ``out_dir``.

    Parameters
    ----------
    params_path
        The params file (its ``scenes`` block).
    out_dir
        The folder this stage writes (replaced only when every scene succeeded).
    root
        The folder the paths of ``scenes.imports`` are relative to (the project folder).
    overrides
        Keys of the ``scenes`` block to change for this run, e.g. ``{"n_scenes": 4}``.

    Returns
    -------
    str
        The absolute path of ``out_dir``.
    """
    params, ptag = stage_params(params_path, "scenes", overrides)
    cfg = params.scenes
    # absolute paths: a task may run in another process or on another machine
    out, root_dir = Path(out_dir).resolve(), Path(root).resolve()
    specs = stages.plan_scenes(cfg)
    t0 = time.perf_counter()
    with stage_run("scenes", ptag, out, cfg.task_runner) as (tmp, runner):
        rows = map_with_progress(runner, retrying(build_scene_task, cfg.task_runner), specs, "scenes", "scene",
                                 key=lambda s: s.scene_id, scene=lambda s: s.scene_id, cfg=cfg, out_dir=str(tmp),
                                 root=str(root_dir))
        stages.finish_scenes(rows, cfg, tmp)
    log.info("scenes: wrote %d scenes to %s in %.1f s", len(rows), out, time.perf_counter() - t0)
    return str(out)


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.scenes:scenes"))  # the module's own flow object, not __main__'s
