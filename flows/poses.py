"""Flow of the ``poses`` stage: one task per scene (navigability, sampling, preview), with retries."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from prefect import flow, task

from anavi import stages
from anavi.config import PosesParams
from anavi.io import staged_dir
from flows.runner import make_task_runner, map_with_progress, retrying

log = logging.getLogger("anavi")


@task(name="build-poses")
def build_poses_task(scene: dict, cfg: PosesParams, scenes_dir: str, out_dir: str) -> dict:
    return stages.build_poses(scene, cfg, scenes_dir, out_dir)


def run_poses(cfg: PosesParams, scenes_dir: str | Path, out_dir: str | Path) -> Path:
    """Navigability and pose sampling for every scene in ``scenes_dir`` into ``out_dir``."""
    # absolute paths: a task may run in another process or on another machine
    scenes_dir, out_dir = (
        Path(scenes_dir).resolve(), Path(out_dir).resolve()
    )

    @flow(name="poses", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def poses_flow() -> Path:
        scenes = stages.plan_poses(scenes_dir)
        t0 = time.perf_counter()
        with staged_dir(out_dir) as tmp:
            rows = map_with_progress(
                retrying(build_poses_task, cfg.task_runner), scenes, "poses", "scene",
                key=lambda s: s["scene_id"], cfg=cfg, scenes_dir=str(scenes_dir), out_dir=str(tmp),
            )
            stages.finish_poses(rows, cfg, tmp)
        n = sum(r["n_samples"] for r in rows)
        log.info("poses: wrote %d samples of %d scenes to %s in %.1f s", n, len(rows), out_dir,
                 time.perf_counter() - t0)
        return Path(out_dir)

    return poses_flow()
