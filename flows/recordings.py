"""Flow of the ``recordings`` stage: one task per recording (threads; DVC decides when it reruns)."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import RecordingsParams
from anavi.io import staged_dir
from anavi.recordings.manifest import ManifestRow
from flows.runner import make_task_runner, map_with_progress, retrying

log = logging.getLogger("anavi")


@task(name="recording")
def recording_task(item: tuple[ManifestRow, dict | None], cfg: RecordingsParams, root: str, out_dir: str) -> dict:
    row, calibration = item
    return stages.process_recording(row, cfg, root, out_dir, calibration)


def run_recordings(cfg: RecordingsParams, manifest: str | Path, out_dir: str | Path,
                   root: str | Path = ".") -> dict[str, Any]:
    """Process every recording of ``manifest`` into ``out_dir`` (replaced only when the stage succeeds).

    The manifest is read before any task starts: a missing file or column fails at once (ManifestError).
    Bad recordings do not fail the flow; they are error rows of ``recordings.parquet`` and ``summary.json``.
    ``root`` is the folder a ``recordings.compare.checkpoint`` path is relative to.
    """
    # absolute paths: a task may run in another thread or process
    manifest, out_dir, root = Path(manifest).resolve(), Path(out_dir).resolve(), Path(root).resolve()
    plan = stages.plan_recordings(manifest)
    predictor = stages.make_predictor(cfg.compare, root)  # a missing checkpoint fails now, before any task

    @flow(name="recordings", task_runner=make_task_runner(cfg.task_runner), validate_parameters=False)
    def recordings_flow() -> dict[str, Any]:
        t0 = time.perf_counter()
        cals = stages.calibrate_recordings(plan, cfg)
        items = [(row, stages.calibration_for(row, cfg, cals)) for row in plan.rows]
        with staged_dir(out_dir) as tmp:
            rows = map_with_progress(retrying(recording_task, cfg.task_runner), items, "recordings", "recording",
                                     key=lambda it: it[0].recording_id, cfg=cfg, root=plan.root, out_dir=str(tmp))
            summary = stages.finish_recordings(plan, rows, cfg, tmp, predictor)
        seconds = round(time.perf_counter() - t0, 2)  # a fact of this run: returned, not written into out_dir
        log.info("recordings: read %s (%d rows), wrote %s: %d ok, %d errors in %.1f s", manifest, summary["n_rows"],
                 out_dir, summary["n_ok"], summary["n_errors"], seconds)
        return {**summary, "seconds": seconds}

    return recordings_flow()
