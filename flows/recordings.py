"""Flow of the ``recordings`` stage (``anavi recordings``, ``python -m flows.recordings``): one task per
recording (threads; DVC decides when it reruns)."""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import RecordingsParams
from anavi.recordings.manifest import ManifestRow
from anavi.stages.registry import STAGES
from flows.runner import map_with_progress, retrying, stage_flow, stage_params, stage_run

STAGE = STAGES["recordings"]

log = logging.getLogger("anavi")


@task(name="recording", task_run_name="recording-{item[0].recording_id}")
def recording_task(item: tuple[ManifestRow, dict | None], cfg: RecordingsParams, root: str, out_dir: str) -> dict:
    row, calibration = item
    return stages.process_recording(row, cfg, root, out_dir, calibration)


@flow(name="recordings")
@stage_flow("recordings")
def recordings(params_path: str = "params.yaml", manifest: str | None = None, out_dir: str = STAGE.out,
               root: str = ".", overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Trim, calibrate and level every recording of a manifest; action profiles and the comparison with
    a model.

    The manifest is read before any task starts: a missing file or column fails at once (ManifestError).
    Bad recordings do not fail the flow; they are error rows of ``recordings.parquet`` and ``summary.json``.

    Parameters
    ----------
    params_path
        The params file (its ``recordings`` block).
    manifest
        The manifest CSV (default: ``recordings.manifest`` of the params).
    out_dir
        The folder this stage writes (replaced only when the stage succeeds).
    root
        The folder a ``recordings.compare.checkpoint`` path is relative to (the project folder).
    overrides
        Keys of the ``recordings`` block to change for this run, e.g. ``{"compare.model": "heuristic"}``.

    Returns
    -------
    dict
        The ``summary.json`` it writes, plus this run's ``seconds`` (not written).
    """
    params, ptag = stage_params(params_path, "recordings", overrides)
    cfg = params.recordings
    # absolute paths: a task may run in another thread or process
    manifest_path, out, root_dir = Path(manifest or cfg.manifest).resolve(), Path(out_dir).resolve(), Path(root).resolve()
    plan = stages.plan_recordings(manifest_path)
    predictor = stages.make_predictor(cfg.compare, root_dir)  # a missing checkpoint fails now, before any task
    t0 = time.perf_counter()
    cals = stages.calibrate_recordings(plan, cfg)
    items = [(row, stages.calibration_for(row, cfg, cals)) for row in plan.rows]
    with stage_run("recordings", ptag, out, cfg.task_runner) as (tmp, runner):
        rows = map_with_progress(runner, retrying(recording_task, cfg.task_runner), items, "recordings", "recording",
                                 key=lambda it: it[0].recording_id, cfg=cfg, root=plan.root, out_dir=str(tmp))
        summary = stages.finish_recordings(plan, rows, cfg, tmp, predictor)
    seconds = round(time.perf_counter() - t0, 2)  # a fact of this run: returned, not written into out_dir
    log.info("recordings: read %s (%d rows), wrote %s: %d ok, %d errors in %.1f s", manifest_path, summary["n_rows"],
             out, summary["n_ok"], summary["n_errors"], seconds)
    return {**summary, "seconds": seconds}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.recordings:recordings"))  # the module's own flow object, not __main__'s
