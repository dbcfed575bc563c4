"""Flow of the ``labels`` stage (``anavi labels``, ``python -m flows.labels``): first the label checks
(bias calibration, measured noise, from the ``rir`` stage's ``checks/``), then one task per scene with the
bias correction (labels are cheap; DVC decides when they rerun)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from prefect import flow, task

from anavi import stages
from anavi.config import LabelsParams, TaskRunnerParams
from anavi.stages.registry import STAGES
from flows.runner import run_stage, stage_flow

STAGE = STAGES["labels"]


@task(name="label-partition", task_run_name="label-partition-{part[0]}-{part[1]}")
def label_partition_task(part: tuple[str, str], cfg: LabelsParams, rir_dir: str, poses_dir: str, out_dir: str,
                         corrections: dict) -> dict:
    return stages.label_partition(part[0], part[1], cfg, rir_dir, poses_dir, out_dir, corrections)


@flow(name="labels")
@stage_flow("labels")
def labels(params_path: str = "params.yaml", rir_dir: str = STAGE.path("rir"), poses_dir: str = STAGE.path("poses"),
           out_dir: str = STAGE.out, overrides: dict[str, Any] | None = None) -> list[dict]:
    """Max-dB labels and acoustic parameters of every IR of the ``rir`` stage (one task per scene).

    Parameters
    ----------
    params_path
        The params file (its ``labels`` block).
    rir_dir
        Folder of the ``rir`` stage (IRs of ``samples/`` and ``checks/``).
    poses_dir
        Folder of the ``poses`` stage (path types and geodesic distances of the pairs).
    out_dir
        The folder this stage writes (replaced only when every partition succeeded).
    overrides
        Keys of the ``labels`` block to change for this run, e.g. ``{"db_offset": 120.0}``.

    Returns
    -------
    list of dict
        One summary per (split, scene) partition: samples, rejected IRs.
    """
    # absolute paths: a task may run in another process or on another machine
    rir_path, poses_path = Path(rir_dir).resolve(), Path(poses_dir).resolve()
    threads = TaskRunnerParams(kind="threads", workers=os.cpu_count() or 1)  # labels are cheap; numpy frees the GIL
    run = run_stage("labels", label_partition_task, params_path, out_dir, overrides,
                    # the label checks (bias calibration, measured noise) come before any partition
                    plan=lambda p: (stages.plan_labels(rir_path), stages.label_checks(p.labels, rir_path, poses_path)),
                    units=lambda planned, p: planned[0],
                    unit_kwargs=lambda p, tmp, planned: {"cfg": p.labels, "rir_dir": str(rir_path),
                                                         "poses_dir": str(poses_path), "out_dir": str(tmp),
                                                         "corrections": planned[1]["corrections"]},
                    finish=lambda done: stages.finish_labels(done.rows, done.params.labels, done.tmp, done.planned[1]),
                    key=lambda p: p[1], scene=lambda p: p[1], task_runner=lambda p: threads, retry=False)
    return run.rows


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.labels:labels"))  # the module's own flow object, not __main__'s
