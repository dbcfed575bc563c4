"""Errors of a model's acoustic map against the simulator's, and their summary over maps.

* :func:`map_errors` -- one map and one model: cells compared, MAE/RMSE/bias (dB) and the loud cells
  (>= ``mark_db``) of both;
* :func:`maps_metrics` -- the ``maps`` entry of ``metrics.json``: those rows, and per model the errors over
  all cells of all maps (weighted by cells).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from anavi.config import EvaluateParams
from anavi.evaluation.metrics import jsonable

__all__ = ["map_errors", "maps_metrics"]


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
    dict: ``n_cells`` (cells with an error), ``mae_db``, ``rmse_db``, ``bias_db`` (NaN without cells),
    ``loud_cells_true``, ``loud_cells_pred`` and ``loud_agreement`` (share of the cells with both values
    where both agree on loud or not; NaN when neither map has a loud cell).
    """
    err = error_db[np.isfinite(error_db)]
    both = np.isfinite(simulator_db) & np.isfinite(predicted_db)
    t_loud, p_loud = simulator_db[both] >= mark_db, predicted_db[both] >= mark_db
    return {"n_cells": int(err.size),
            "mae_db": float(np.abs(err).mean()) if err.size else math.nan,
            "rmse_db": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
            "bias_db": float(err.mean()) if err.size else math.nan,
            "loud_cells_true": int(t_loud.sum()), "loud_cells_pred": int(p_loud.sum()),
            "loud_agreement": float(np.mean(t_loud == p_loud)) if (t_loud | p_loud).any() else math.nan}


def _finite(v: Any) -> bool:
    return v is not None and math.isfinite(v)


def _cell_weighted(rows: list[dict[str, Any]], key: str) -> float:
    """The mean of ``key`` over the maps of ``rows`` weighted by their cells (NaN without rows)."""
    n = sum(r["n_cells"] for r in rows)
    return sum(r["n_cells"] * r[key] for r in rows) / n if n else math.nan


def maps_metrics(cfg: EvaluateParams, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``maps`` entry of ``metrics.json``: per map and model rows, and per model the errors over all
    cells of all maps (``by_model``: n_cells, mae_db, rmse_db, bias_db, the loud cells of simulator and model,
    and loud_agreement over the cells of the maps that have a loud cell: NaN when none has)."""
    by_model = {}
    for run in dict.fromkeys(r["model"] for r in rows):
        rs = [r for r in rows if r["model"] == run and r["n_cells"]]
        n = sum(r["n_cells"] for r in rs)
        w = [r["n_cells"] / n for r in rs] if n else []
        by_model[run] = {
            "n_maps": len(rs), "n_cells": n,
            "mae_db": sum(x * r["mae_db"] for x, r in zip(w, rs)) if n else math.nan,
            "rmse_db": math.sqrt(sum(x * r["rmse_db"] ** 2 for x, r in zip(w, rs))) if n else math.nan,
            "bias_db": sum(x * r["bias_db"] for x, r in zip(w, rs)) if n else math.nan,
            "loud_cells_true": sum(r["loud_cells_true"] for r in rs), "loud_cells_pred": sum(r["loud_cells_pred"] for r in rs),
            "loud_agreement": _cell_weighted([r for r in rs if _finite(r["loud_agreement"])], "loud_agreement")}
    return jsonable({"mark_db": cfg.mark_db, "models": list(cfg.map_models), "by_model": by_model, "maps": rows})
