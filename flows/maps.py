"""Flow of the ``maps`` stage (``anavi maps``, ``python -m flows.maps``): simulate / render / check units
of the chosen test scenes fan out over the task runner (local Dask processes by default: the engine holds
the GIL, so threads would not run two simulations at once), the most expensive first, with retries on
transient errors; every finished unit is cached by Prefect (key: :func:`anavi.stages.maps_unit_key`), so
an interrupted run resumes.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["maps"]

log = logging.getLogger("anavi")


def _maps_cache_key(context, parameters) -> str:
    return stages.maps_unit_key(parameters["unit"], parameters["settings"])


@task(name="maps-unit", task_run_name="maps-{unit.task}-{unit.scene.scene_id}-{unit.index}",
      cache_policy=CacheKeyFnPolicy(cache_key_fn=_maps_cache_key), persist_result=True)
def maps_unit_task(unit: stages.MapsUnit, settings: stages.MapsSettings) -> dict:
    return stages.run_maps_unit(unit, settings)


@flow(name="maps")
@stage_flow("maps")
def maps(params_path: str = "params.yaml", scenes_dir: str = STAGE.path("scenes"), poses_dir: str = STAGE.path("poses"),
         out_dir: str = STAGE.out, overrides: dict[str, Any] | None = None) -> dict:
    """Acoustic maps of the chosen test scenes (simulator levels per coarse cell, a panorama per cell).

    Parameters
    ----------
    params_path
        The params file (its ``maps`` block; ``poses``, ``rir`` and ``views`` for the geometry, the
        engine and the renderer).
    scenes_dir, poses_dir
        Folders of the ``scenes`` and ``poses`` stages.
    out_dir
        The folder this stage writes (replaced only when every unit succeeded).
    overrides
        Keys of the ``maps`` block to change for this run, e.g. ``{"max_cells_per_scene": 20}``.

    Returns
    -------
    dict
        The ``summary.json`` it writes.
    """
    # absolute paths: a task may run in another process or on another machine
    scenes_path, poses_path = Path(scenes_dir).resolve(), Path(poses_dir).resolve()
    results: dict[str, dict] = {}

    def write(result: dict, unit: stages.MapsUnit, params, tmp: Path) -> int:
        results[unit.name] = stages.write_maps_unit(result, unit, stages.MapsSettings.from_params(params), tmp)
        return 1

    def finish(done) -> dict:
        counts = {"n_units": done.rows["n_chunks"], "n_units_cached": done.rows["n_chunks_cached"],
                  "n_units_computed": done.rows["n_chunks_computed"]}
        return stages.finish_maps(done.planned, results, stages.MapsSettings.from_params(done.params), done.tmp,
                                  counts, done.plan_s, done.t0)

    run = run_stage("maps", maps_unit_task, params_path, out_dir, overrides,
                    plan=lambda p: stages.plan_maps(p, scenes_path, poses_path),
                    units=lambda scenes, p: stages.maps_units(scenes, p.maps),
                    unit_kwargs=lambda p, tmp, _: {"settings": stages.MapsSettings.from_params(p)}, write=write,
                    size=lambda u, p: u.size, scene=lambda u: u.scene.scene_id, finish=finish)
    summary = run.finished
    log.info("maps: %d maps of %d scenes (%d cells) in %.1f s (%d of %d units cached)", summary["n_maps"],
             summary["n_scenes"], summary["n_cells"], summary["seconds"], summary["n_units_cached"],
             summary["n_units"])
    return summary


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.maps:maps"))  # the module's own flow object, not __main__'s
