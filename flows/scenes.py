"""Flow of the ``scenes`` stage (``anavi scenes``, ``python -m flows.scenes``): one task per scene, in
parallel, with retries."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import ScenesParams
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["scenes"]

log = logging.getLogger("anavi")


@task(name="build-scene", task_run_name="build-scene-{spec.scene_id}")
def build_scene_task(spec: stages.SceneSpec, cfg: ScenesParams, out_dir: str, root: str) -> dict:
    return stages.build_scene(spec, cfg, out_dir, root)


@flow(name="scenes")
@stage_flow("scenes")
def scenes(params_path: str = "params.yaml", out_dir: str = STAGE.out, root: str = ".",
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
    root_dir = Path(root).resolve()  # absolute: a task may run in another process or on another machine
    run = run_stage("scenes", build_scene_task, params_path, out_dir, overrides,
                    plan=lambda p: stages.plan_scenes(p.scenes),
                    unit_kwargs=lambda p, tmp, _: {"cfg": p.scenes, "out_dir": str(tmp), "root": str(root_dir)},
                    finish=lambda done: stages.finish_scenes(done.rows, done.params.scenes, done.tmp),
                    key=lambda s: s.scene_id, scene=lambda s: s.scene_id)
    log.info("scenes: wrote %d scenes to %s in %.1f s", len(run.rows), run.out, run.seconds)
    return str(run.out)


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.scenes:scenes"))  # the module's own flow object, not __main__'s
