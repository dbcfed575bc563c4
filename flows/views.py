"""Flow of the ``views`` stage: one task per scene (one renderer per scene), in parallel, with retries."""

from __future__ import annotations

import logging
from pathlib import Path

from prefect import flow, task

from anavi import stages
from anavi.config import PosesParams, ViewsParams
from anavi.io import staged_dir
from flows.runner import make_task_runner, map_with_progress, retrying

log = logging.getLogger("anavi")


@task(name="render-scene")
def build_views_task(scene: dict, cfg: ViewsParams, poses_cfg: PosesParams, reciprocity: bool,
                     scenes_dir: str, poses_dir: str, out_dir: str) -> dict:
    return stages.build_views(scene, cfg, poses_cfg, reciprocity, scenes_dir, poses_dir, out_dir)


def run_views(cfg: ViewsParams, poses_cfg: PosesParams, reciprocity: bool, scenes_dir: str | Path,
              poses_dir: str | Path, out_dir: str | Path) -> list[dict]:
    """Panoramas at every robot position of ``poses_dir`` into ``out_dir``."""
    # absolute paths: a task may run in another process or on another machine
    scenes_dir, poses_dir, out_dir = (
        Path(scenes_dir).resolve(), Path(poses_dir).resolve(), Path(out_dir).resolve()
    )

    @flow(name="views", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def views_flow() -> list[dict]:
        scenes = stages.plan_views(poses_dir, scenes_dir)
        with staged_dir(out_dir) as tmp:
            summaries = map_with_progress(
                retrying(build_views_task, cfg.task_runner), scenes, "views", "scene",
                key=lambda s: s["scene_id"], cfg=cfg, poses_cfg=poses_cfg, reciprocity=reciprocity,
                scenes_dir=str(scenes_dir), poses_dir=str(poses_dir), out_dir=str(tmp),
            )
            stages.finish_views(summaries, cfg, poses_dir, tmp)
        log.info("views: %d panoramas of %d scenes", sum(s["n_views"] for s in summaries), len(summaries))
        return summaries

    return views_flow()
