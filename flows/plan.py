"""Flow of the ``plan`` stage (``anavi plan``, ``python -m flows.plan``): one task per test scene with
listener maps, then the tables and pictures."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi.config import PlanParams
from anavi.stages import plan as plan_stage
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["plan"]

log = logging.getLogger("anavi")


@task(name="plan-scene", task_run_name="plan-scene-{unit[scene_id]}")
def plan_scene_task(unit: dict, cfg: PlanParams, max_step_m: float, poses_dir: str, maps_dir: str, train_dir: str,
                    actions: tuple, out_dir: str, scenes_dir: str | None = None) -> dict:
    return plan_stage.plan_scene(unit, cfg, max_step_m, poses_dir, maps_dir, train_dir, actions, out_dir, scenes_dir)


@flow(name="plan")
@stage_flow("plan")
def plan(params_path: str = "params.yaml", poses_dir: str = STAGE.path("poses"), maps_dir: str = STAGE.path("maps"),
         train_dir: str = STAGE.path("train"), recordings_dir: str | None = STAGE.path("recordings"), out_dir: str = STAGE.out,
         overrides: dict[str, Any] | None = None, scenes_dir: str | None = STAGE.path("scenes")) -> dict:
    """The noise-aware planner on the listeners of the ``maps`` stage, judged by the simulator.

    Parameters
    ----------
    params_path
        The params file (its ``plan`` block; ``poses.max_step_m``).
    poses_dir, maps_dir, train_dir
        Folders of the ``poses``, ``maps`` and ``train`` stages.
    recordings_dir
        Folder of the ``recordings`` stage: its action profiles set the actions' levels when present.
    scenes_dir
        Folder of the ``scenes`` stage: the example pictures draw its meshes' walls (skipped when it does not exist).
    out_dir
        The folder this stage writes (replaced only when the stage succeeds).
    overrides
        Keys of the ``plan`` block to change for this run, e.g. ``{"n_triples": 20}``.

    Returns
    -------
    dict
        ``summary.json``'s content, plus this run's ``seconds`` and per-scene ``timings`` (not written).
    """
    # absolute paths: a task may run in another process or on another machine
    poses, maps, train = (Path(p).resolve() for p in (poses_dir, maps_dir, train_dir))
    scenes = str(Path(scenes_dir).resolve()) if scenes_dir is not None and Path(scenes_dir).is_dir() else None
    run = run_stage("plan", plan_scene_task, params_path, out_dir, overrides,
                    plan=lambda p: plan_stage.load_actions(p.plan, recordings_dir),  # (actions, their origin)
                    units=lambda _, p: plan_stage.path_planning_units(p.plan, maps),
                    unit_kwargs=lambda p, tmp, planned: {
                        "cfg": p.plan, "max_step_m": p.poses.max_step_m, "poses_dir": str(poses), "maps_dir": str(maps),
                        "train_dir": str(train), "actions": planned[0], "out_dir": str(tmp), "scenes_dir": scenes},
                    finish=lambda done: plan_stage.finish_plan(done.rows, done.params.plan, *done.planned, done.tmp),
                    key=lambda u: u["scene_id"], scene=lambda u: u["scene_id"], retry=False)
    summary, seconds = run.finished, round(run.seconds, 2)  # timings are facts of this run: returned, not written
    log.info("plan: %d triples over %d scenes judged by the simulator, wrote %s in %.1f s",
             summary["n_triples"], len(run.rows), run.out, seconds)
    return {**summary, "seconds": seconds, "timings": [r["timing"] for r in run.rows]}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.plan:plan"))  # the module's own flow object, not __main__'s
