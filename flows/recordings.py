"""Flow of the ``recordings`` stage (``anavi recordings``, ``python -m flows.recordings``): one task per
recording (threads; DVC decides when it reruns)."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import RecordingsParams
from anavi.recordings.manifest import ManifestRow
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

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
    # absolute paths: a task may run in another thread or process
    root_dir = Path(root).resolve()

    def plan(params) -> tuple:
        """The manifest (read before any task: a missing file or column fails at once) and the predictor."""
        cfg = params.recordings
        manifest_path = Path(manifest or cfg.manifest).resolve()
        # a missing checkpoint fails now, before any task
        return manifest_path, stages.plan_recordings(manifest_path), stages.make_predictor(cfg.compare, root_dir)

    def units(planned, params) -> list:
        _, rec_plan, _ = planned
        cals = stages.calibrate_recordings(rec_plan, params.recordings)
        return [(row, stages.calibration_for(row, params.recordings, cals)) for row in rec_plan.rows]

    run = run_stage("recordings", recording_task, params_path, out_dir, overrides, plan=plan, units=units,
                    unit_kwargs=lambda p, tmp, planned: {"cfg": p.recordings, "root": planned[1].root,
                                                         "out_dir": str(tmp)},
                    finish=lambda done: stages.finish_recordings(done.planned[1], done.rows, done.params.recordings,
                                                                 done.tmp, done.planned[2]),
                    key=lambda it: it[0].recording_id)
    summary, seconds = run.finished, round(run.seconds, 2)  # a fact of this run: returned, not written into out_dir
    log.info("recordings: read %s (%d rows), wrote %s: %d ok, %d errors in %.1f s", run.planned[0],
             summary["n_rows"], run.out,
             summary["n_ok"], summary["n_errors"], seconds)
    return {**summary, "seconds": seconds}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.recordings:recordings"))  # the module's own flow object, not __main__'s
