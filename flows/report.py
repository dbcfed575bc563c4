"""Flow of the ``report`` stage (``anavi report``, ``python -m flows.report``): read the pipeline's outputs
and write ``data/report`` (one step, no fan-out)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from prefect import flow

from anavi import stages
from anavi.io import staged_dir
from anavi.stages.registry import STAGES
from flows.runner import stage_flow, stage_params

STAGE = STAGES["report"]


@flow(name="report")
@stage_flow("report")
def report(params_path: str = "params.yaml", evaluate_dir: str = STAGE.path("evaluate"), train_dir: str | None = STAGE.path("train"),
           recordings_dir: str | None = STAGE.path("recordings"), plan_dir: str | None = STAGE.path("plan"),
           labels_dir: str | None = STAGE.path("labels"), pretrain_dir: str | None = STAGE.path("pretrain"),
           ablations_dir: str | None = STAGE.path("ablations"), out_dir: str = STAGE.out, overrides: dict[str, Any] | None = None) -> dict:
    """``report.md``, a self-contained ``report.html`` and ``figures/`` from the pipeline's outputs.

    Parameters
    ----------
    params_path
        The params file (its ``report`` block, and every block the report quotes).
    evaluate_dir, train_dir, recordings_dir, plan_dir
        Folders of the ``evaluate``, ``train``, ``recordings`` and ``plan`` stages.
    labels_dir, pretrain_dir
        Folders of the ``labels`` (label fidelity, calibration, measured noise) and ``pretrain`` stages;
        their sections are left out when a folder does not exist.
    out_dir
        The folder this stage writes (replaced only when the stage succeeds).
    overrides
        Keys of the ``report`` block to change for this run, e.g. ``{"title": "..."}``.

    Returns
    -------
    dict
        What was written (paths) and the seconds it took.
    """
    params, _ = stage_params(params_path, "report", overrides)
    evaluate_path, out = Path(evaluate_dir).resolve(), Path(out_dir).resolve()
    t0 = time.perf_counter()
    inp = stages.read_report_inputs(params, evaluate_path, train_dir, recordings_dir, plan_dir,
                                    labels_dir=labels_dir, pretrain_dir=pretrain_dir, ablations_dir=ablations_dir)
    with staged_dir(out) as tmp:
        written = stages.write_report(inp, params.report, tmp)
    return {**written, "out_dir": str(out), "seconds": round(time.perf_counter() - t0, 2)}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.report:report"))  # the module's own flow object, not __main__'s
