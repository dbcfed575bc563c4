"""Flow of the ``evaluate`` stage (``anavi evaluate``, ``python -m flows.evaluate``): one prediction task
per trained model, one acoustic-maps task per test scene of the ``maps`` stage, then the metrics, tables
and figures of all of them (:mod:`anavi.stages.evaluate`).

Predictions are cheap next to training and DVC reruns the stage only when a model, the data or the
params change, so the tasks are not cached by Prefect; a failed unit fails the stage, naming it.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import Any

from prefect import flow, task
from prefect.cache_policies import NO_CACHE

from anavi import stages
from anavi.config import EvaluateParams
from anavi.stages.registry import STAGES
from flows.runner import map_with_progress, retrying, run_stage, stage_flow

STAGE = STAGES["evaluate"]

log = logging.getLogger("anavi")


@task(name="evaluate-model", task_run_name="evaluate-model-{unit[0]}", cache_policy=NO_CACHE)
def predict_task(unit: tuple[str, str], labels_dir: str, views_dir: str, split: str, device: str,
                 batch_size: int) -> dict:
    return stages.predict_run(unit[0], unit[1], labels_dir, views_dir, split, device, batch_size)


@task(name="evaluate-maps", task_run_name="evaluate-maps-{scene_id}", cache_policy=NO_CACHE)
def maps_task(scene_id: str, cfg: EvaluateParams, checkpoints: dict, maps_dir: str, poses_dir: str,
              scenes_dir: str | None, out_dir: str) -> list[dict]:
    return stages.map_scene(scene_id, cfg, checkpoints, maps_dir, poses_dir, scenes_dir, out_dir)


@flow(name="evaluate")
@stage_flow("evaluate")
def evaluate(params_path: str = "params.yaml", labels_dir: str = STAGE.path("labels"), views_dir: str = STAGE.path("views"),
             poses_dir: str = STAGE.path("poses"), train_dir: str = STAGE.path("train"), maps_dir: str = STAGE.path("maps"),
             scenes_dir: str = STAGE.path("scenes"), rir_dir: str = STAGE.path("rir"), recordings_dir: str = STAGE.path("recordings"),
             out_dir: str = STAGE.out,
             overrides: dict[str, Any] | None = None) -> dict:
    """Every trained model on the held-out split: metrics, tables, figures and acoustic maps.

    Parameters
    ----------
    params_path
        The params file (its ``evaluate`` block; ``train.models`` names the runs).
    labels_dir, views_dir, poses_dir, train_dir
        Folders of the ``labels``, ``views``, ``poses`` and ``train`` stages.
    maps_dir
        Folder of the ``maps`` stage (simulator maps); the maps part is skipped when it does not exist.
    scenes_dir
        Folder of the ``scenes`` stage (walls of the map pictures; drawn without when it does not exist).
    rir_dir, recordings_dir
        Folders of the ``rir`` and ``recordings`` stages: the listener's dB(A) of each recorded action
        (:mod:`anavi.stages.listener`); skipped when either does not exist.
    out_dir
        The folder this stage writes (replaced only when the stage succeeds).
    overrides
        Keys of the ``evaluate`` block to change for this run, e.g. ``{"bootstrap": 200}``.

    Returns
    -------
    dict
        ``metrics.json``'s content, plus ``run``: this run's timings (not written; the run record's).
    """
    # absolute paths: a task may run in another process or on another machine
    labels, views, poses, train = (Path(p).resolve() for p in (labels_dir, views_dir, poses_dir, train_dir))
    maps_path = Path(maps_dir).resolve() if Path(maps_dir).is_dir() else None
    scenes_path = str(Path(scenes_dir).resolve()) if Path(scenes_dir).is_dir() else None
    rir_path = Path(rir_dir).resolve() if Path(rir_dir).is_dir() else None
    rec_path = Path(recordings_dir).resolve() if Path(recordings_dir).is_dir() else None
    seconds: dict[str, float] = {}

    def plan(cfg, units: list) -> tuple[list, list]:
        """The models to predict with and the test scenes of the maps stage to map them on."""
        return units, stages.plan_map_scenes(cfg, units, maps_path) if maps_path is not None and cfg.map_models else []

    def finish(done) -> dict:
        cfg, units, scenes = done.params.evaluate, done.units, done.planned[1]
        t1 = time.perf_counter()
        maps = None
        if scenes:  # the second fan-out: one acoustic-maps task per test scene of the maps stage
            rows = map_with_progress(done.runner, retrying(maps_task, cfg.task_runner), scenes, "evaluate maps",
                                     "scene", scene=lambda s: s, cfg=cfg, checkpoints=dict(units),
                                     maps_dir=str(maps_path), poses_dir=str(poses), scenes_dir=scenes_path,
                                     out_dir=str(done.tmp))
            maps = stages.maps_metrics(cfg, [r for scene_rows in rows for r in scene_rows])
        t2 = time.perf_counter()
        metrics = stages.finish_evaluate(cfg, done.rows, labels, poses, done.tmp, maps, rir_path, rec_path, maps_path,
                                         scenes_path)
        seconds.update(predict=t1 - done.t0, maps=t2 - t1, finish=time.perf_counter() - t2, n_scenes=len(scenes))
        return metrics

    run = run_stage("evaluate", predict_task, params_path, out_dir, overrides,
                    plan=lambda p: plan(p.evaluate, stages.plan_evaluate(p.evaluate, p.train, train)),
                    units=lambda planned, p: planned[0],
                    unit_kwargs=lambda p, tmp, _: {"labels_dir": str(labels), "views_dir": str(views),
                                                   "split": p.evaluate.split, "device": p.evaluate.device,
                                                   "batch_size": p.evaluate.batch_size},
                    key=lambda u: u[0], finish=finish)
    metrics = run.finished
    log.info("evaluate: predictions %.1f s, maps %.1f s (%d scenes), metrics/tables/figures %.1f s",
             seconds["predict"], seconds["maps"], seconds["n_scenes"], seconds["finish"])
    # timings are facts of this run (not written into out_dir): returned for the run record
    metrics["run"] = {"predict_seconds": {r["model"]: round(r["seconds"], 3) for r in run.rows},
                      "maps_seconds": round(seconds["maps"], 2), "finish_seconds": round(seconds["finish"], 2)}
    return metrics


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.evaluate:evaluate"))  # the module's own flow object, not __main__'s
