"""Flow of the ``pretrain`` stage: the image encoder trained on the ``views`` stage's renders (``anavi
pretrain``, ``python -m flows.pretrain``), for the models with ``weights: sim``.

Pretraining is one job on one device, as ``train``: no fan-out to orchestrate and no transient failure to
retry.  ``anavi pretrain`` therefore runs this flow only when a Prefect API is configured (a server a
person watches, or the pipeline's), and otherwise calls :func:`run_pretrain` (what the flow runs) without
starting a temporary Prefect server (see :mod:`flows.train`).  The output folder is built in a staging
sibling and swapped in only when training finished, so an interrupted or failed run leaves
``data/pretrain`` as it was.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from prefect import flow

from anavi.config import PretrainParams
from anavi.io import staged_dir
from anavi.stages.pretrain import pretrain_run
from anavi.stages.registry import STAGES
from flows.runner import stage_flow, stage_params

STAGE = STAGES["pretrain"]


def run_pretrain(cfg: PretrainParams, views_dir: str | Path, out_dir: str | Path, progress: bool = True) -> dict:
    """Pretrain the image encoder on ``views_dir``'s renders into ``out_dir``; returns its summary."""
    with staged_dir(Path(out_dir).resolve()) as tmp:
        return pretrain_run(cfg, Path(views_dir).resolve(), tmp, progress=progress)


@flow(name="pretrain")
@stage_flow("pretrain")
def pretrain(params_path: str = "params.yaml", views_dir: str = STAGE.path("views"), out_dir: str = STAGE.out,
             progress: bool = False, overrides: dict[str, Any] | None = None) -> dict:
    """Pretrain the image encoder (per-pixel depth and category from RGB, depth or RGB-D) on the train split's
    panoramas of the ``views`` stage.

    Parameters
    ----------
    params_path
        The params file (its ``pretrain`` block).
    views_dir
        Folder of the ``views`` stage.
    out_dir
        The folder this stage writes (``encoder.pt``, ``summary.json``; replaced only when training finished).
    progress
        tqdm bars over epochs.
    overrides
        Keys of the ``pretrain`` block to change for this run, e.g. ``{"epochs": 1}``.

    Returns
    -------
    dict
        The ``summary.json`` it writes (panoramas, validation metrics, seconds).
    """
    params, _ = stage_params(params_path, "pretrain", overrides)
    return run_pretrain(params.pretrain, views_dir, out_dir, progress=progress)


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.pretrain:pretrain"))  # the module's own flow object, not __main__'s
