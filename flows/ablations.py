"""Flow of ``anavi ablations`` (``make ablations``, ``python -m flows.ablations``): train the models of
``params/ablations.yaml`` and evaluate them against the claims' reference, into ``data/ablations/``
(:mod:`anavi.stages.ablations`).  Not a DVC stage: the default pipeline stays within its time budget, and the
report shows these results when ``data/ablations/evaluate`` exists.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from prefect import flow

from anavi.config import load_params
from anavi.stages.ablations import ABLATIONS_FILE, prepare_ablations
from anavi.stages.registry import STAGES
from anavi.stages.train import train_run
from flows.evaluate import evaluate

STAGE = STAGES["ablations"]


@flow(name="ablations")
def ablations(params_path: str = "params.yaml", overlay_path: str = ABLATIONS_FILE, labels_dir: str = STAGE.path("labels"),
              views_dir: str = STAGE.path("views"), poses_dir: str = STAGE.path("poses"), train_dir: str = STAGE.path("train"),
              out_dir: str = STAGE.out, progress: bool = False) -> dict[str, Any]:
    """Train every model of ``overlay_path`` into ``out_dir/train/<key>`` and evaluate them with the reference
    candidates (copied from ``train_dir``) into ``out_dir/evaluate``.

    Returns
    -------
    dict with ``models`` (the ablation keys), ``params`` (the merged params file) and ``metrics`` (the
    evaluate flow's result).
    """
    out = Path(out_dir).resolve()
    merged, keys = prepare_ablations(params_path, overlay_path, train_dir, out)
    params = load_params(merged)
    for key in keys:
        train_run(key, params.train, Path(labels_dir).resolve(), Path(views_dir).resolve(), out / "train" / key,
                  progress=progress)
    metrics = evaluate(params_path=str(merged), labels_dir=labels_dir, views_dir=views_dir, poses_dir=poses_dir,
                       train_dir=str(out / "train"), maps_dir=str(out / "no-maps"), scenes_dir=str(out / "no-scenes"),
                       out_dir=str(out / "evaluate"))
    return {"models": keys, "params": str(merged), "metrics": metrics}


if __name__ == "__main__":
    from flows.api import script

    sys.exit(script("flows.ablations:ablations"))
