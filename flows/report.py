"""Flow of the ``report`` stage: read the pipeline's outputs and write ``data/report`` (one step, no fan-out)."""

from __future__ import annotations

import time
from pathlib import Path

from prefect import flow

from anavi import stages
from anavi.config import Params
from anavi.io import staged_dir


def run_report(params: Params, evaluate_dir: str | Path, train_dir: str | Path | None,
               recordings_dir: str | Path | None, plan_dir: str | Path | None, out_dir: str | Path,
               labels_dir: str | Path | None = None, pretrain_dir: str | Path | None = None) -> dict:
    """Write ``out_dir/report.md``, ``report.html`` and ``figures/``; returns what was written (paths)."""
    evaluate_dir, out_dir = Path(evaluate_dir).resolve(), Path(out_dir).resolve()

    @flow(name="report", validate_parameters=False)
    def report_flow() -> dict:
        t0 = time.perf_counter()
        inp = stages.read_report_inputs(params, evaluate_dir, train_dir, recordings_dir, plan_dir,
                                        labels_dir=labels_dir, pretrain_dir=pretrain_dir)
        with staged_dir(out_dir) as tmp:
            written = stages.write_report(inp, params.report, tmp)
        return {**written, "out_dir": str(out_dir), "seconds": round(time.perf_counter() - t0, 2)}

    return report_flow()
