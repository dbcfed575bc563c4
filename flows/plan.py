"""Flow of the ``plan`` stage: one task per test scene with listener maps, then the tables and pictures."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from prefect import flow, task

from anavi.config import PlanParams
from anavi.io import staged_dir
from anavi.stages import plan as plan_stage
from flows.runner import make_task_runner, map_with_progress

log = logging.getLogger("anavi")


@task(name="plan-scene")
def plan_scene_task(unit: dict, cfg: PlanParams, max_step_m: float, poses_dir: str, maps_dir: str, train_dir: str,
                    actions: tuple, out_dir: str) -> dict:
    return plan_stage.plan_scene(unit, cfg, max_step_m, poses_dir, maps_dir, train_dir, actions, out_dir)


def run_plan(cfg: PlanParams, max_step_m: float, poses_dir: str | Path, maps_dir: str | Path,
             train_dir: str | Path, recordings_dir: str | Path | None, out_dir: str | Path) -> dict:
    """Evaluate the planner on the listeners of ``maps_dir`` into ``out_dir``; returns ``summary.json``'s content."""
    # absolute paths: a task may run in another process or on another machine
    poses_dir, maps_dir, train_dir, out_dir = (Path(p).resolve() for p in (poses_dir, maps_dir, train_dir, out_dir))

    @flow(name="plan", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def plan_flow() -> dict:
        t0 = time.perf_counter()
        actions, origin = plan_stage.load_actions(cfg, recordings_dir)
        units = plan_stage.plan_plan(cfg, maps_dir)
        with staged_dir(out_dir) as tmp:
            results = map_with_progress(
                plan_scene_task, units, "plan", "scene", key=lambda u: u["scene_id"], cfg=cfg, max_step_m=max_step_m,
                poses_dir=str(poses_dir), maps_dir=str(maps_dir), train_dir=str(train_dir), actions=actions,
                out_dir=str(tmp),
            )
            summary = plan_stage.finish_plan(results, cfg, actions, origin, tmp)
        seconds = round(time.perf_counter() - t0, 2)  # timings are facts of this run: returned, not written
        log.info("plan: %d triples over %d scenes judged by the simulator, wrote %s in %.1f s",
                 summary["n_triples"], len(units), out_dir, seconds)
        return {**summary, "seconds": seconds, "timings": [r["timing"] for r in results]}

    return plan_flow()
