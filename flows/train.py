"""Flow of the ``train`` stage: one model per run (``anavi train KEY``, ``python -m flows.train``).

Training is one job on one device, so there is no fan-out to orchestrate and no transient failure to
retry.  ``anavi train`` therefore runs this flow only when a Prefect API is configured (a server a person
watches, or the pipeline's): there it costs nothing and shows in the UI.  Without one it calls the same
stage function (:func:`anavi.stages.train.train_run`) directly, since starting a temporary Prefect server
would outlast a baseline's whole fit, and there are ten DVC ``train`` stages.  DVC decides when a model
retrains; an interrupted run resumes from its ``last.pt``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from prefect import flow

from anavi.stages.registry import STAGES
from anavi.stages.train import train_run
from flows.runner import stage_flow, stage_params

STAGE = STAGES["train"]


@flow(name="train", flow_run_name="train-{model}")
@stage_flow("train")
def train(model: str, params_path: str = "params.yaml", labels_dir: str = STAGE.path("labels"), views_dir: str = STAGE.path("views"),
          out_dir: str | None = None, device: str | None = None, progress: bool = False,
          overrides: dict[str, Any] | None = None) -> dict:
    """Train model ``model`` of ``train.models`` into ``out_dir`` (default ``data/train/<model>``).

    Parameters
    ----------
    model
        Key in ``train.models`` (the run's name and output folder).
    params_path
        The params file (its ``train`` block).
    labels_dir, views_dir
        Folders of the ``labels`` and ``views`` stages.
    out_dir
        The folder this run writes (default ``data/train/<model>``).
    device
        ``cpu``, ``cuda`` or None (CUDA when available).
    progress
        tqdm bars over epochs.
    overrides
        Keys of the ``train`` block to change for this run, e.g. ``{"models.pano.epochs": 5}``.

    Returns
    -------
    dict
        The ``summary.json`` it writes (best epoch, validation MAE).
    """
    params, _ = stage_params(params_path, "train", overrides)
    out = Path(out_dir or f"{STAGE.out}/{model}").resolve()
    return train_run(model, params.train, Path(labels_dir).resolve(), Path(views_dir).resolve(), out,
                     device=device, progress=progress)


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.train:train"))  # the module's own flow object, not __main__'s
