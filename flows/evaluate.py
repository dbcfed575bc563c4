"""Flow of the ``evaluate`` stage: one prediction task per trained model, one acoustic-maps task per test
scene of the ``maps`` stage, then the metrics, tables and figures of all of them (:mod:`anavi.stages.evaluate`).

Predictions are cheap next to training and DVC reruns the stage only when a model, the data or the
params change, so the tasks are not cached by Prefect; a failed unit fails the stage, naming it.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from prefect import flow, task
from prefect.cache_policies import NO_CACHE

from anavi import stages
from anavi.config import EvaluateParams, TrainParams
from anavi.io import staged_dir
from flows.runner import make_task_runner, map_with_progress, retrying

log = logging.getLogger("anavi")


@task(name="evaluate-model", cache_policy=NO_CACHE)
def predict_task(unit: tuple[str, str], labels_dir: str, views_dir: str, split: str, device: str,
                 batch_size: int) -> dict:
    return stages.predict_run(unit[0], unit[1], labels_dir, views_dir, split, device, batch_size)


@task(name="evaluate-maps", cache_policy=NO_CACHE)
def maps_task(scene_id: str, cfg: EvaluateParams, checkpoints: dict, maps_dir: str, poses_dir: str,
              scenes_dir: str | None, out_dir: str) -> list[dict]:
    return stages.map_scene(scene_id, cfg, checkpoints, maps_dir, poses_dir, scenes_dir, out_dir)


def run_evaluate(cfg: EvaluateParams, train: TrainParams | None, labels_dir: str | Path, views_dir: str | Path,
                 poses_dir: str | Path, train_dir: str | Path, maps_dir: str | Path | None,
                 out_dir: str | Path, scenes_dir: str | Path | None = None) -> dict:
    """Evaluate every trained model of ``train_dir`` on ``cfg.split`` into ``out_dir``; returns the metrics.

    ``maps_dir`` is the ``maps`` stage folder (simulator acoustic maps), or None to skip the maps;
    ``scenes_dir`` (optional) gives the map pictures their walls.
    """
    # absolute paths: a task may run in another process or on another machine
    labels_dir, views_dir, poses_dir, train_dir, out_dir = (
        Path(p).resolve() for p in (labels_dir, views_dir, poses_dir, train_dir, out_dir))
    maps_dir = Path(maps_dir).resolve() if maps_dir is not None else None
    scenes_dir = str(Path(scenes_dir).resolve()) if scenes_dir is not None else None

    @flow(name="evaluate", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def evaluate_flow() -> dict:
        t0 = time.perf_counter()
        units = stages.plan_evaluate(cfg, train, train_dir)
        scenes = stages.plan_map_scenes(cfg, units, maps_dir) if maps_dir is not None and cfg.map_models else []
        with staged_dir(out_dir) as tmp:
            results = map_with_progress(retrying(predict_task, cfg.task_runner), units, "evaluate", "model",
                                        key=lambda u: u[0], labels_dir=str(labels_dir), views_dir=str(views_dir),
                                        split=cfg.split, device=cfg.device, batch_size=cfg.batch_size)
            t1 = time.perf_counter()
            maps = None
            if scenes:
                rows = map_with_progress(retrying(maps_task, cfg.task_runner), scenes, "evaluate maps", "scene",
                                         cfg=cfg, checkpoints=dict(units), maps_dir=str(maps_dir),
                                         poses_dir=str(poses_dir), scenes_dir=scenes_dir, out_dir=str(tmp))
                maps = stages.maps_metrics(cfg, [r for scene_rows in rows for r in scene_rows])
            t2 = time.perf_counter()
            metrics = stages.finish_evaluate(cfg, results, labels_dir, poses_dir, tmp, maps)
        log.info("evaluate: predictions %.1f s, maps %.1f s (%d scenes), metrics/tables/figures %.1f s",
                 t1 - t0, t2 - t1, len(scenes), time.perf_counter() - t2)
        # timings are facts of this run (not written into out_dir): returned for the run record
        metrics["run"] = {"predict_seconds": {r["model"]: round(r["seconds"], 3) for r in results},
                          "maps_seconds": round(t2 - t1, 2), "finish_seconds": round(time.perf_counter() - t2, 2)}
        return metrics

    return evaluate_flow()
