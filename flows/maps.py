"""Flow of the ``maps`` stage: simulate / render / check units of the chosen test scenes fan out over
the task runner (local Dask processes by default: the engine holds the GIL, so threads would not run
two simulations at once), the most expensive first, with retries on transient errors; every finished
unit is cached by Prefect (key: :func:`anavi.stages.maps_unit_key`), so an interrupted run resumes.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from prefect import flow, task
from prefect.cache_policies import CacheKeyFnPolicy

from anavi import stages
from anavi.config import Params
from anavi.io import staged_dir
from flows.runner import make_task_runner, retrying, run_cached_chunks

log = logging.getLogger("anavi")


def _maps_cache_key(context, parameters) -> str:
    return stages.maps_unit_key(parameters["unit"], parameters["settings"])


@task(name="maps-unit", cache_policy=CacheKeyFnPolicy(cache_key_fn=_maps_cache_key), persist_result=True)
def maps_unit_task(unit: stages.MapsUnit, settings: stages.MapsSettings) -> dict:
    return stages.run_maps_unit(unit, settings)


def run_maps(params: Params, scenes_dir: str | Path, poses_dir: str | Path, out_dir: str | Path) -> dict:
    """Acoustic maps of the chosen test scenes into ``out_dir``; returns the summary it writes (plus the
    timings and cache hits of this run, which are not written)."""
    # absolute paths: a task may run in another process or on another machine
    scenes_dir, poses_dir, out_dir = Path(scenes_dir).resolve(), Path(poses_dir).resolve(), Path(out_dir).resolve()
    settings = stages.MapsSettings.from_params(params)

    @flow(name="maps", task_runner=make_task_runner(params.maps.task_runner), validate_parameters=False)
    def maps_flow() -> dict:
        t0 = time.perf_counter()
        scenes = stages.plan_maps(params, scenes_dir, poses_dir)
        units = stages.maps_units(scenes, params.maps)
        plan_s = time.perf_counter() - t0
        with staged_dir(out_dir) as tmp:
            results: dict[str, dict] = {}

            def write(result: dict, unit: stages.MapsUnit) -> int:
                results[unit.name] = stages.write_maps_unit(result, unit, settings, tmp)
                return 1

            counts = run_cached_chunks(retrying(maps_unit_task, params.maps.task_runner), units, write,
                                       "maps", "job", size=lambda u: u.size, settings=settings)
            counts = {"n_units": counts["n_chunks"], "n_units_cached": counts["n_chunks_cached"],
                      "n_units_computed": counts["n_chunks_computed"]}
            summary = stages.finish_maps(scenes, results, settings, tmp, counts, plan_s, t0)
        log.info("maps: %d maps of %d scenes (%d cells) in %.1f s (%d of %d units cached)", summary["n_maps"],
                 summary["n_scenes"], summary["n_cells"], summary["seconds"], counts["n_units_cached"],
                 counts["n_units"])
        return summary

    return maps_flow()
