"""Flow of the ``maps`` stage (``anavi maps``, ``python -m flows.maps``): simulate / render / check units
of the chosen test scenes fan out over the task runner (local Dask processes by default: the engine holds
the GIL, so threads would not run two simulations at once), the most expensive first, with retries on
transient errors; every finished unit is cached by Prefect (key: :func:`anavi.stages.maps_unit_key`), so
an interrupted run resumes.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import Any

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.stages.registry import STAGES
from flows.runner import retrying, run_cached_chunks, stage_flow, stage_params, stage_run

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
    params, ptag = stage_params(params_path, "maps", overrides)
    # absolute paths: a task may run in another process or on another machine
    scenes_path, poses_path, out = Path(scenes_dir).resolve(), Path(poses_dir).resolve(), Path(out_dir).resolve()
    settings = stages.MapsSettings.from_params(params)
    t0 = time.perf_counter()
    scenes = stages.plan_maps(params, scenes_path, poses_path)
    units = stages.maps_units(scenes, params.maps)
    plan_s = time.perf_counter() - t0
    with stage_run("maps", ptag, out, params.maps.task_runner) as (tmp, runner):
        results: dict[str, dict] = {}

        def write(result: dict, unit: stages.MapsUnit) -> int:
            results[unit.name] = stages.write_maps_unit(result, unit, settings, tmp)
            return 1

        counts = run_cached_chunks(runner, retrying(maps_unit_task, params.maps.task_runner), units, write, "maps",
                                   "job", size=lambda u: u.size, scene=lambda u: u.scene.scene_id, settings=settings)
        counts = {"n_units": counts["n_chunks"], "n_units_cached": counts["n_chunks_cached"],
                  "n_units_computed": counts["n_chunks_computed"]}
        summary = stages.finish_maps(scenes, results, settings, tmp, counts, plan_s, t0)
    log.info("maps: %d maps of %d scenes (%d cells) in %.1f s (%d of %d units cached)", summary["n_maps"],
             summary["n_scenes"], summary["n_cells"], summary["seconds"], counts["n_units_cached"],
             counts["n_units"])
    return summary


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.maps:maps"))  # the module's own flow object, not __main__'s
