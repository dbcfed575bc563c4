"""Flow of the ``poses`` stage (``anavi poses``, ``python -m flows.poses``): one task per scene
(navigability, sampling, preview), with retries."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import PosesParams
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["poses"]

log = logging.getLogger("anavi")


@task(name="build-poses", task_run_name="build-poses-{scene[scene_id]}")
def build_poses_task(scene: dict, cfg: PosesParams, scenes_dir: str, out_dir: str) -> dict:
    return stages.build_poses(scene, cfg, scenes_dir, out_dir)


@flow(name="poses")
@stage_flow("poses")
def poses(params_path: str = "params.yaml", scenes_dir: str = STAGE.path("scenes"), out_dir: str = STAGE.out,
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
    scenes_path = Path(scenes_dir).resolve()  # absolute: a task may run in another process or on another machine
    run = run_stage("poses", build_poses_task, params_path, out_dir, overrides,
                    plan=lambda p: stages.plan_poses(scenes_path),
                    unit_kwargs=lambda p, tmp: {"cfg": p.poses, "scenes_dir": str(scenes_path), "out_dir": str(tmp)},
                    finish=lambda rows, p, tmp: stages.finish_poses(rows, p.poses, tmp),
                    key=lambda s: s["scene_id"], scene=lambda s: s["scene_id"])
    n = sum(r["n_samples"] for r in run.rows)
    log.info("poses: wrote %d samples of %d scenes to %s in %.1f s", n, len(run.rows), run.out, run.seconds)
    return str(run.out)


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.poses:poses"))  # the module's own flow object, not __main__'s
