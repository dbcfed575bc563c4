"""Errors of a model's acoustic map against the simulator's, and their summary over maps.

* :func:`map_errors` -- one map and one model: cells compared, MAE/RMSE/bias (dB) and the loud cells
  (>= ``mark_db``) of both, with the precision and recall of the model's loud cells;
* :func:`loud_scores` -- precision and recall from the counts of loud cells (None where undefined);
* :func:`maps_metrics` -- the ``maps`` entry of ``metrics.json``: those rows, and per model the errors over
  all cells of all maps (weighted by cells) and the loud cells' precision and recall over all of them.

Loud cells
----------
A cell is loud at ``mark_db`` or above (the paper's 96 dB mark).  Of the cells where both maps have a value,
``loud_cells_true`` are loud in the simulator's map, ``loud_cells_pred`` in the model's and ``loud_cells_both``
in both.  Then

    ``loud_precision = loud_cells_both / loud_cells_pred``   (of the cells the model calls loud, the share that is)
    ``loud_recall = loud_cells_both / loud_cells_true``      (of the truly loud cells, the share the model finds)

Precision is undefined (NaN in a row, None in JSON: "n/a") when the model calls no cell loud, recall when the
simulator has no loud cell; with neither, both are.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from anavi.config import EvaluateParams
from anavi.evaluation.metrics import jsonable

__all__ = ["LOUD_KEYS", "loud_scores", "map_errors", "maps_metrics"]

#: the loud-cell entries of a map row: counts, then precision and recall (shares in [0, 1])
LOUD_KEYS = ("loud_cells_true", "loud_cells_pred", "loud_cells_both", "loud_precision", "loud_recall")


def loud_scores(n_true: int, n_pred: int, n_both: int) -> tuple[float, float]:
    """(precision, recall) of the model's loud cells from the counts; NaN where the denominator is 0.

    Parameters
    ----------
    n_true : loud cells of the simulator's map
    n_pred : loud cells of the model's map
    n_both : cells loud in both (at most ``min(n_true, n_pred)``)
    """
    return (n_both / n_pred if n_pred else math.nan, n_both / n_true if n_true else math.nan)


def map_errors(simulator_db: np.ndarray, error_db: np.ndarray, predicted_db: np.ndarray, mark_db: float
               ) -> dict[str, Any]:
    """The errors of one model's map against the simulator's on the same cells.

    Parameters
    ----------
    simulator_db, predicted_db : (K,) max dB per cell of the simulator's and the model's map (NaN: no value)
    error_db : (K,) predicted - simulator, dB (NaN where either has no value: ``anavi.maps.difference``)
    mark_db : a cell is loud at this level or above, dB

    Returns
    -------
    dict: ``n_cells`` (cells with an error), ``mae_db``, ``rmse_db``, ``bias_db`` (NaN without cells), and over
    the cells with both values ``loud_cells_true``, ``loud_cells_pred``, ``loud_cells_both`` (counts) with
    ``loud_precision`` and ``loud_recall`` (module docstring; NaN where undefined).
    """
    err = error_db[np.isfinite(error_db)]
    both = np.isfinite(simulator_db) & np.isfinite(predicted_db)
    t_loud, p_loud = simulator_db[both] >= mark_db, predicted_db[both] >= mark_db
    n_true, n_pred, n_both = int(t_loud.sum()), int(p_loud.sum()), int((t_loud & p_loud).sum())
    precision, recall = loud_scores(n_true, n_pred, n_both)
    return {"n_cells": int(err.size),
            "mae_db": float(np.abs(err).mean()) if err.size else math.nan,
            "rmse_db": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
            "bias_db": float(err.mean()) if err.size else math.nan,
            "loud_cells_true": n_true, "loud_cells_pred": n_pred, "loud_cells_both": n_both,
            "loud_precision": precision, "loud_recall": recall}


def maps_metrics(cfg: EvaluateParams, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``maps`` entry of ``metrics.json``: per map and model rows, and per model the errors over all
    cells of all maps (``by_model``: n_maps, n_cells, mae_db, rmse_db, bias_db weighted by cells; the loud
    cells of simulator, model and both summed over the maps, and the precision and recall of those sums:
    None where undefined)."""
    by_model = {}
    for run in dict.fromkeys(r["model"] for r in rows):
        rs = [r for r in rows if r["model"] == run and r["n_cells"]]
        n = sum(r["n_cells"] for r in rs)
        w = [r["n_cells"] / n for r in rs] if n else []
        counts = {k: sum(int(r.get(k) or 0) for r in rs) for k in LOUD_KEYS[:3]}
        precision, recall = loud_scores(counts["loud_cells_true"], counts["loud_cells_pred"], counts["loud_cells_both"])
        by_model[run] = {
            "n_maps": len(rs), "n_cells": n,
            "mae_db": sum(x * r["mae_db"] for x, r in zip(w, rs)) if n else math.nan,
            "rmse_db": math.sqrt(sum(x * r["rmse_db"] ** 2 for x, r in zip(w, rs))) if n else math.nan,
            "bias_db": sum(x * r["bias_db"] for x, r in zip(w, rs)) if n else math.nan,
            **counts, "loud_precision": precision, "loud_recall": recall}
    return jsonable({"mark_db": cfg.mark_db, "models": list(cfg.map_models), "by_model": by_model, "maps": rows})
