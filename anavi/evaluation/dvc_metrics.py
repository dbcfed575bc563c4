"""The per-model metrics files that ``dvc metrics show`` and ``dvc exp show`` print.

``dvc metrics show`` prints one row per metrics file and one column per key, so the ``evaluate`` stage writes
one small file per model, ``data/evaluate/metrics/<model>.json``, each with the same few keys
(:data:`MODEL_METRIC_KEYS`): a table of one row per model and eight columns.  The compact ``metrics.json``
(:func:`anavi.evaluation.metrics.compact_metrics`: the same numbers in one file, plus the noise ceiling and the
listener's dB(A)) stays for the report and the tests that read it, but is no DVC metric: as one file it is
one row of 93 values.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anavi.evaluation.metrics import COMPACT_KEYS, compact_metrics, jsonable

#: The folder of the per-model files inside the ``evaluate`` stage folder (``dvc.yaml``'s metrics entry).
METRICS_DIR = "metrics"

#: The keys of every per-model file: MAE and RMSE (dB), the accuracy within 1, 3 and 5 dB (fraction of test
#: samples), the MAE ratio to the claims' reference (model / reference over the test pairs) and its 95 %
#: scene-cluster bootstrap interval (descriptive, not corrected for the number of claims; None for the
#: reference itself or without a reference among the baselines).
MODEL_METRIC_KEYS: tuple[str, ...] = (*COMPACT_KEYS, "ratio_vs_reference", "ratio_ci95_low", "ratio_ci95_high")


def model_metrics(metrics: Mapping[str, Any]) -> dict[str, dict[str, float | None]]:
    """``{model: {MODEL_METRIC_KEYS...}}`` of an :func:`anavi.evaluation.metrics.evaluate_models` result (with
    its ``claims``), in the result's model order: the content of ``metrics/<model>.json``."""
    compact = compact_metrics(metrics)
    ref = compact["reference"]
    out = {}
    for run, row in compact["models"].items():
        ci = (metrics["models"][run].get("vs_baselines") or {}).get(ref, {}).get("ratio_ci95") or [None, None]
        out[run] = {**row, "ratio_ci95_low": ci[0], "ratio_ci95_high": ci[1]}
    return jsonable(out)


__all__ = ["METRICS_DIR", "MODEL_METRIC_KEYS", "model_metrics"]
