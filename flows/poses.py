"""Flow of the ``poses`` stage (``anavi poses``, ``python -m flows.poses``): one task per scene
(navigability, sampling, preview), with retries."""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import PosesParams
from flows.runner import map_with_progress, retrying, stage_flow, stage_params, stage_run

log = logging.getLogger("anavi")


@task(name="build-poses", task_run_name="build-poses-{scene[scene_id]}")
def build_poses_task(scene: dict, cfg: PosesParams, scenes_dir: str, out_dir: str) -> dict:
    return stages.build_poses(scene, cfg, scenes_dir, out_dir)


@flow(name="poses")
@stage_flow("poses")
def poses(params_path: str = "params.yaml", scenes_dir: str = "data/scenes", out_dir: str = "data/poses",
          overrides: dict[str, Any] | None = None) -> str:
    """Navigability grids and robot/listener samples of every scene of the ``scenes`` stage.

    Parameters
    ----------
    params_path
        The params file (its ``poses`` block).
    scenes_dir
        Folder of the ``scenes`` stage.
    out_dir
        The folder this stage writes (replaced only when every scene succeeded).
    overrides
        Keys of the ``poses`` block to change for this run, e.g. ``{"listeners_per_robot": 4}``.

    Returns
    -------
    str
        The absolute path of ``out_dir``.
    """
    params, ptag = stage_params(params_path, "poses", overrides)
    cfg = params.poses
    # absolute paths: a task may run in another process or on another machine
    scenes_path, out = Path(scenes_dir).resolve(), Path(out_dir).resolve()
    rows_in = stages.plan_poses(scenes_path)
    t0 = time.perf_counter()
    with stage_run("poses", ptag, out, cfg.task_runner) as (tmp, runner):
        rows = map_with_progress(runner, retrying(build_poses_task, cfg.task_runner), rows_in, "poses", "scene",
                                 key=lambda s: s["scene_id"], scene=lambda s: s["scene_id"], cfg=cfg,
                                 scenes_dir=str(scenes_path), out_dir=str(tmp))
        stages.finish_poses(rows, cfg, tmp)
    n = sum(r["n_samples"] for r in rows)
    log.info("poses: wrote %d samples of %d scenes to %s in %.1f s", n, len(rows), out, time.perf_counter() - t0)
    return str(out)


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.poses:poses"))  # the module's own flow object, not __main__'s
