"""Flow of the ``train`` stage: one model per ``anavi train KEY`` process.

Training is one job on one device, so there is no fan-out to orchestrate and no transient failure to
retry: this runs the stage glue directly, without Prefect.  (Prefect's temporary server takes 6-10 s
to start, longer than a baseline's whole fit, and there are ten DVC ``train`` stages.)  DVC decides
when a model retrains; an interrupted run resumes from its ``last.pt``.
"""

from __future__ import annotations

from pathlib import Path

from anavi.config import TrainParams
from anavi.stages.train import train_run


def run_train(key: str, cfg: TrainParams, labels_dir: str | Path, views_dir: str | Path, out_dir: str | Path,
              device: str | None = None, progress: bool = True) -> dict:
    """Train model ``key`` of ``cfg.models`` into ``out_dir``; returns its summary (see ``train_run``)."""
    return train_run(key, cfg, Path(labels_dir).resolve(), Path(views_dir).resolve(), Path(out_dir).resolve(),
                     device=device, progress=progress)
