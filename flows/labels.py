"""Flow of the ``labels`` stage: one task per scene (labels are cheap; DVC decides when they rerun)."""

from __future__ import annotations

from pathlib import Path

from prefect import flow, task

from anavi import stages
from anavi.config import LabelsParams
from anavi.io import staged_dir
from flows.runner import map_with_progress


@task(name="label-partition")
def label_partition_task(part: tuple[str, str], cfg: LabelsParams, rir_dir: str, poses_dir: str, out_dir: str,
                         corrections: dict) -> dict:
    return stages.label_partition(part[0], part[1], cfg, rir_dir, poses_dir, out_dir, corrections)


def run_labels(cfg: LabelsParams, rir_dir: str | Path, poses_dir: str | Path, out_dir: str | Path) -> list[dict]:
    """Labels and acoustic parameters of every IR in ``rir_dir`` into ``out_dir``: first the label
    checks (bias calibration, measured noise), then one task per scene with the bias correction."""
    # absolute paths: a task may run in another process or on another machine
    rir_dir, poses_dir, out_dir = Path(rir_dir).resolve(), Path(poses_dir).resolve(), Path(out_dir).resolve()

    @flow(name="labels", validate_parameters=False)
    def labels_flow() -> list[dict]:
        parts = stages.plan_labels(rir_dir)
        checks = stages.label_checks(cfg, rir_dir, poses_dir)
        with staged_dir(out_dir) as tmp:
            summaries = map_with_progress(label_partition_task, parts, "labels", "scene", key=lambda p: p[1],
                                          cfg=cfg, rir_dir=str(rir_dir), poses_dir=str(poses_dir), out_dir=str(tmp),
                                          corrections=checks["corrections"])
            stages.finish_labels(summaries, cfg, tmp, checks)
        return summaries

    return labels_flow()
